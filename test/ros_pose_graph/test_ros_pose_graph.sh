#!/usr/bin/env bash
# ROS integration test of the pose_graph node through euroc.launch, from the colcon install tree:
# generates the looping preset (two laps of the same path) and its bag, starts
# `roslaunch -p PORT vins euroc.launch` (its own master on a free port), plays the bag, saves the
# map through ~save_map, stops with Ctrl-C and checks: a clean exit (no std::terminate, no dead
# node), the summary line, loops found, vins_result_loop.csv (rows, stamps, quaternions, ATE not
# worse than the VIO's), the saved map; then the errors for a missing vocabulary; then a second
# node that loads the map (load_previous_pose_graph: 1) and exits cleanly. Stops exactly the
# processes it started.
#   test_ros_pose_graph.sh <workspace install folder> <venv python> <asl_to_rosbag.py> [generator]
set -uo pipefail
install_dir="$1" venv_python="$2" asl_to_rosbag="$3" generator="${4:-}"
here="$(cd "$(dirname "$0")" && pwd)"
duration="${VINS_TEST_POSE_GRAPH_DURATION:-55}"
fail() { echo "FAIL: $*"; exit 1; }
[[ -f "$install_dir/setup.bash" ]] || fail "no $install_dir/setup.bash (run colcon build first)"
[[ -x "$venv_python" ]] || fail "no venv python at $venv_python (scripts/install_deps.sh)"
export PATH="/usr/bin:$PATH"
set +u  # the colcon and catkin setup files read unset variables
# shellcheck disable=SC1091
source "$install_dir/setup.bash"
set -u
/usr/bin/python3 -c 'import rospy, rosbag, numpy' || fail "/usr/bin/python3 lacks rospy, rosbag or numpy"

tmp=$(mktemp -d)
export ROS_HOME="$tmp/ros_home"
mkdir -p "$ROS_HOME"
launch_pid="" core_pid="" node_pid="" counter_pid=""
set -m  # background jobs keep SIGINT (see test_ros_estimator.sh)
stop() {  # stop PID SIGNAL SECONDS: signal, wait, then SIGKILL; returns the exit code
  local pid="$1" sig="$2" secs="$3"
  kill -0 "$pid" 2>/dev/null || { wait "$pid" 2>/dev/null; return $?; }
  kill "-$sig" "$pid"
  for _ in $(seq $((secs * 10))); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then
    echo "process $pid still running ${secs} s after SIG$sig: killing its group"
    kill -KILL -- "-$pid" 2>/dev/null
  fi
  wait "$pid" 2>/dev/null
}
cleanup() {
  [[ -n "$counter_pid" ]] && stop "$counter_pid" INT 10
  [[ -n "$node_pid" ]] && stop "$node_pid" INT 10
  [[ -n "$core_pid" ]] && stop "$core_pid" INT 20
  [[ -n "$launch_pid" ]] && stop "$launch_pid" INT 30
  [[ -n "${VINS_TEST_KEEP:-}" ]] && echo "kept $tmp" || rm -rf "$tmp"
}
trap cleanup EXIT
free_port() {
  /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}

# 1. The data: the loop preset (25 s laps) and its bag.
seq_dir="$tmp/seq"
if [[ -n "$generator" ]]; then gen=("$generator"); else gen=(rosrun vins vins_sim_generate); fi
"${gen[@]}" --preset loop --duration "$duration" --supersampling 1 --out "$seq_dir" \
  >"$tmp/generate.log" 2>&1 || { cat "$tmp/generate.log"; fail "vins_sim_generate failed"; }
"$venv_python" "$asl_to_rosbag" "$seq_dir" "$tmp/seq.bag" >"$tmp/bag.log" 2>&1 \
  || { cat "$tmp/bag.log"; fail "asl_to_rosbag.py failed"; }
config="$seq_dir/vins_config.yaml"
out_dir="$tmp/output"
map_dir="$tmp/map"
# With fast relocalization: the pose graph sends each loop's matches to the estimator
# (match_points), which relocalizes its window and returns the refined loop (relo_relative_pose).
sed -i "s|^output_path:.*|output_path: \"$out_dir/\"|; s|^pose_graph_save_path:.*|pose_graph_save_path: \"$map_dir/\"|; s|^fast_relocalization:.*|fast_relocalization: 1|" "$config"
grep -q "^fast_relocalization: 1" "$config" || fail "could not turn fast_relocalization on in $config"
echo "sequence ($duration s of the loop preset) and bag in $tmp"

# 2. The launch, with its own master.
port=$(free_port)
export ROS_MASTER_URI="http://127.0.0.1:$port"
roslaunch -p "$port" vins euroc.launch config_path:="$config" >"$tmp/launch.log" 2>&1 &
launch_pid=$!
echo "roslaunch (pid $launch_pid) with its master on port $port"
ready=0
for _ in $(seq 600); do
  kill -0 "$launch_pid" 2>/dev/null || { cat "$tmp/launch.log"; fail "roslaunch ended early"; }
  if /usr/bin/python3 - <<'EOF' 2>/dev/null
import sys, rosgraph
state = rosgraph.Master("/check").getSystemState()
subs = {topic: nodes for topic, nodes in state[1]}
srvs = {name for name, _ in state[2]}
need = {"/cam0/image_raw": "/pose_graph", "/vins_estimator/keyframe_pose": "/pose_graph",
        "/vins_estimator/keyframe_point": "/pose_graph", "/imu0": "/vins_estimator"}
ok = all(node in subs.get(topic, []) for topic, node in need.items()) and "/pose_graph/save_map" in srvs
sys.exit(0 if ok else 1)
EOF
  then ready=1; break; fi
  sleep 0.1
done
[[ $ready -eq 1 ]] || { cat "$tmp/launch.log"; fail "the nodes did not subscribe within 60 s"; }

# 3. A missing vocabulary: one clear error, non-zero exit (the original aborts without a word).
out=$(timeout 30 rosrun vins pose_graph __name:=pg_no_voc _config_file:="$config" \
  _vocabulary_file:="$tmp/none.bin" 2>&1) && fail "the node ran without a vocabulary"
grep -q "vocabulary" <<<"$out" || fail "no message about the vocabulary: $out"
out=$(timeout 30 rosrun vins pose_graph __name:=pg_no_config 2>&1) && fail "the node ran without ~config_file"
grep -q "config_file" <<<"$out" || fail "no message about ~config_file: $out"
echo "missing vocabulary / config: reported, non-zero exit"
# Strict parameters: a private skip_cnt that contradicts the config's key, a negative
# optimization period.
conflict="$tmp/conflict.yaml"
{ grep -v "^skip_cnt:" "$config"; echo "skip_cnt: 0"; } >"$conflict"
out=$(timeout 30 rosrun vins pose_graph __name:=pg_conflict _config_file:="$conflict" _skip_cnt:=3 2>&1) \
  && fail "the node ran with ~skip_cnt contradicting the config"
grep -q "skip_cnt" <<<"$out" || fail "the contradiction is not named: $out"
out=$(timeout 30 rosrun vins pose_graph __name:=pg_bad_period _config_file:="$config" \
  _optimization_period:=-1.0 2>&1) && fail "the node ran with a negative optimization period"
grep -q "optimization_period" <<<"$out" || fail "the bad period is not named: $out"
echo "contradicting / invalid private parameters: reported, non-zero exit"

# The original's topics (its rviz file shows them), counted while the bag plays.
graph_topics=(/pose_graph/pose_graph_path /pose_graph/base_path /pose_graph/path_1
  /pose_graph/no_loop_path /pose_graph/pose_graph /pose_graph/camera_pose_visual
  /pose_graph/key_odometrys)
/usr/bin/python3 "$here/count_messages.py" "$tmp/graph_counts.json" "${graph_topics[@]}" \
  >"$tmp/counter.log" 2>&1 &
counter_pid=$!
sleep 2
kill -0 "$counter_pid" 2>/dev/null || { cat "$tmp/counter.log"; fail "the message counter died"; }

# 4. Play the bag in real time, wait until the pose graph has caught up, save the map.
rosbag play -q -d 1 "$tmp/seq.bag" >"$tmp/play.log" 2>&1 || { cat "$tmp/play.log"; fail "rosbag play failed"; }
echo "bag played"
loop_csv="$out_dir/vins_result_loop.csv"
last=-1 still=0
for _ in $(seq 60); do
  n=$(cat "$loop_csv" 2>/dev/null | wc -l)
  if [[ "$n" == "$last" ]]; then still=$((still + 1)); else still=0; last="$n"; fi
  [[ $still -ge 4 ]] && break
  sleep 1
done
kill -0 "$launch_pid" 2>/dev/null || { cat "$tmp/launch.log"; fail "roslaunch died during the run"; }
stop "$counter_pid" INT 10
counter_pid=""
/usr/bin/python3 - "$tmp/graph_counts.json" <<'EOF' || fail "a topic of the original's pose graph stayed silent"
import json, sys
counts = json.load(open(sys.argv[1]))
print("pose graph topics: " + ", ".join(f"{t} {n}" for t, n in counts.items()))
sys.exit(0 if all(n > 0 for n in counts.values()) else 1)
EOF
/usr/bin/python3 "$here/call_empty_service.py" /pose_graph/save_map 60 >"$tmp/save.log" 2>&1 \
  || { cat "$tmp/save.log"; fail "the ~save_map call failed"; }
[[ -s "$map_dir/pose_graph.txt" && -s "$map_dir/keyframes.bin" ]] || fail "no map in $map_dir"
echo "map saved: $(du -sh "$map_dir" | cut -f1)"

# 5. Ctrl-C: everything exits cleanly.
stop "$launch_pid" INT 30
launch_rc=$?
launch_pid=""
echo "roslaunch exit code after SIGINT: $launch_rc"
summary=$(grep "pose_graph summary" "$tmp/launch.log") || { cat "$tmp/launch.log"; fail "no pose_graph summary on shutdown"; }
echo "$summary"
[[ $launch_rc -eq 0 ]] || { cat "$tmp/launch.log"; fail "roslaunch exited with $launch_rc on SIGINT"; }
if grep -q "terminate called" "$tmp/launch.log"; then cat "$tmp/launch.log"; fail "std::terminate on shutdown"; fi
if grep -q "process has died" "$tmp/launch.log"; then cat "$tmp/launch.log"; fail "a node died"; fi
if grep -q "escalating to SIG" "$tmp/launch.log"; then cat "$tmp/launch.log"; fail "a node ignored SIGINT"; fi
grep "pose graph:" "$tmp/launch.log" | tail -n 3
est_summary=$(grep "vins_estimator summary" "$tmp/launch.log") || fail "no vins_estimator summary on shutdown"
relo_received=$(grep -o "relo_received=[0-9]*" <<<"$est_summary" | cut -d= -f2)
relo_used=$(grep -o "relo_used=[0-9]*" <<<"$est_summary" | cut -d= -f2)
refined=$(grep -o "loops_refined=[0-9]*" <<<"$summary" | cut -d= -f2)
loops=$(grep -o " loops=[0-9]*" <<<"$summary" | cut -d= -f2)
echo "relocalization: $loops loops, $relo_received match_points received by the estimator, $relo_used used in a solve, $refined loop edges refined"
[[ "$relo_received" -ge 1 && "$relo_received" -le "$loops" ]] \
  || fail "the estimator received $relo_received match_points for $loops loops"
[[ "$relo_used" -ge 1 && "$refined" -ge 1 ]] || fail "no relocalization was used (used $relo_used, refined $refined)"

# 6. The outputs.
/usr/bin/python3 "$here/check_loop_result.py" "$loop_csv" "$out_dir/vins_result_no_loop.csv" \
  "$seq_dir" "$map_dir" "$summary" --min-loops 1 \
  || { tail -n 60 "$tmp/launch.log"; fail "the outputs are wrong"; }

# 7. A second node loads the map and exits cleanly on Ctrl-C.
port2=$(free_port)
export ROS_MASTER_URI="http://127.0.0.1:$port2"
roscore -p "$port2" >"$tmp/core.log" 2>&1 &
core_pid=$!
for _ in $(seq 300); do rosparam list >/dev/null 2>&1 && break; sleep 0.1; done
load_config="$tmp/load.yaml"
sed "s|^load_previous_pose_graph:.*|load_previous_pose_graph: 1|; s|^output_path:.*|output_path: \"$tmp/output2/\"|" "$config" >"$load_config"
stdbuf -oL -eL rosrun vins pose_graph _config_file:="$load_config" </dev/null >"$tmp/load.log" 2>&1 &
node_pid=$!
for _ in $(seq 300); do grep -q "writing" "$tmp/load.log" && break; sleep 0.1; done
grep -q "loaded [0-9]* keyframes" "$tmp/load.log" || { cat "$tmp/load.log"; fail "the map was not loaded"; }
grep "loaded [0-9]* keyframes" "$tmp/load.log"
stop "$node_pid" INT 10
node_rc=$?
node_pid=""
[[ $node_rc -eq 0 ]] || { cat "$tmp/load.log"; fail "the loading node exited with $node_rc on SIGINT"; }
grep -q "terminate called" "$tmp/load.log" && fail "std::terminate on the loading node's shutdown"
grep -q "type s + Enter" "$tmp/load.log" && fail "a key reader without a terminal"
# The original's keys in a terminal: n starts a new sequence, s saves the map, Ctrl-C exits.
/usr/bin/python3 "$here/keys_in_terminal.py" "$tmp/keys.log" \
  rosrun vins pose_graph __name:=pg_keys _config_file:="$load_config" \
  || { cat "$tmp/keys.log"; fail "the keys in the terminal"; }
grep -q "terminate called" "$tmp/keys.log" && fail "std::terminate on the keyed node's shutdown"
echo "keys: n and s in a terminal, clean exit"
n_loaded=$(grep -o "loaded=[0-9]*" "$tmp/load.log" | cut -d= -f2)
n_rows=$(wc -l <"$loop_csv")
[[ "$n_loaded" == "$n_rows" ]] || fail "loaded $n_loaded keyframes, the first run had $n_rows"
[[ $(wc -l <"$tmp/output2/vins_result_loop.csv") -eq $n_rows ]] || fail "the loaded map's vins_result_loop.csv"
echo "PASS"
