#!/usr/bin/env bash
# The ROS shell tools against the installed nodes, from the colcon install tree: starts
# `roslaunch -p PORT vins euroc.launch` (its own master on a free port; the three nodes, no data),
# then check_ros_tools.py: every message type the nodes publish decodes in `rostopic echo` (a
# sample of it published with `rostopic pub`), and `rosservice call` works on every service of
# the nodes; then checks that ~save_map saved a map and ~new_sequence reached the pose graph.
# Fails when a Python message package (python3-nav-msgs, python3-std-srvs, ...) is missing.
# Stops exactly the processes it started.
#   test_ros_tools.sh <workspace install folder>
set -uo pipefail
install_dir="$1"
here="$(cd "$(dirname "$0")" && pwd)"
fail() { echo "FAIL: $*"; exit 1; }
[[ -f "$install_dir/setup.bash" ]] || fail "no $install_dir/setup.bash (run colcon build first)"
export PATH="/usr/bin:$PATH"
set +u  # the colcon and catkin setup files read unset variables
# shellcheck disable=SC1091
source "$install_dir/setup.bash"
set -u
share=$(rospack find vins) || fail "rospack cannot find the package vins"

tmp=$(mktemp -d)
export ROS_HOME="$tmp/ros_home"
mkdir -p "$ROS_HOME"
launch_pid=""
set -m  # the background roslaunch keeps SIGINT (see test_ros_estimator.sh)
stop_launch() {  # Ctrl-C to roslaunch (it stops the nodes and its master); SIGKILL after 30 s
  [[ -n "$launch_pid" ]] || return 0
  kill -INT "$launch_pid" 2>/dev/null
  timeout 30 tail --pid="$launch_pid" -f /dev/null || kill -KILL -- "-$launch_pid" 2>/dev/null
  wait "$launch_pid"
  local rc=$?
  launch_pid=""
  return $rc
}
trap 'stop_launch; [[ -n "${VINS_TEST_KEEP:-}" ]] && echo "kept $tmp" || rm -rf "$tmp"' EXIT

# The installed EuRoC config, writing into the test's folder.
config="$tmp/euroc_config.yaml"
map_dir="$tmp/map"
sed "s|^output_path:.*|output_path: \"$tmp/output/\"|
     s|^pose_graph_save_path:.*|pose_graph_save_path: \"$map_dir/\"|" \
  "$share/config/euroc/euroc_config.yaml" >"$config"
grep -q "^pose_graph_save_path: \"$map_dir/\"" "$config" \
  || fail "could not set pose_graph_save_path in $config"

port=$(/usr/bin/python3 -c \
  'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
roslaunch -p "$port" vins euroc.launch config_path:="$config" >"$tmp/launch.log" 2>&1 &
launch_pid=$!
echo "roslaunch (pid $launch_pid) with its master on port $port"
sleep 1
kill -0 "$launch_pid" 2>/dev/null || { cat "$tmp/launch.log"; fail "roslaunch ended at once"; }
/usr/bin/python3 -u "$here/check_ros_tools.py" --wait 60 \
  --service /pose_graph/save_map --service /pose_graph/new_sequence \
  /feature_tracker /vins_estimator /pose_graph \
  || { tail -n 30 "$tmp/launch.log"; fail "a ROS shell tool failed on the nodes' topics/services"; }

# The calls reached the pose graph: the (empty) map is saved, the new sequence logged.
[[ -f "$map_dir/pose_graph.txt" ]] \
  || { tail -n 30 "$tmp/launch.log"; fail "~save_map saved no map in $map_dir"; }
new_seq_line="a new sequence starts (service)"
for _ in $(seq 50); do grep -qF "$new_seq_line" "$tmp/launch.log" && break; sleep 0.1; done
grep -qF "$new_seq_line" "$tmp/launch.log" \
  || { tail -n 30 "$tmp/launch.log"; fail "~new_sequence did not reach the pose graph"; }
echo "~save_map wrote $map_dir/pose_graph.txt; ~new_sequence reached the pose graph"
stop_launch
launch_rc=$?
[[ $launch_rc -eq 0 ]] || { cat "$tmp/launch.log"; fail "roslaunch: exit code $launch_rc on SIGINT"; }
if pgrep -f "rosmaster.*$port" >/dev/null; then fail "a master on port $port is still running"; fi
echo "PASS"
