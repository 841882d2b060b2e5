#!/usr/bin/env bash
# ROS integration test of the estimator node through euroc.launch, from the colcon install tree:
# generates a short sequence and its bag, starts `roslaunch -p PORT vins euroc.launch` (its own
# master on a free port), plays the bag, and checks the outputs (odometry seen, the result file's
# rows, unit quaternions, ATE after yaw + position alignment, imu_propagate at the IMU rate), the
# errors for a missing or invalid config, and a clean Ctrl-C (exit 0, no std::terminate). Stops
# exactly the processes it started.
#   test_ros_estimator.sh <workspace install folder> <venv python> <asl_to_rosbag.py> [generator]
# The sequence generator is `rosrun vins vins_sim_generate` unless a path to it is given.
set -uo pipefail
install_dir="$1" venv_python="$2" asl_to_rosbag="$3" generator="${4:-}"
here="$(cd "$(dirname "$0")" && pwd)"
max_ate="${VINS_TEST_MAX_ATE:-0.1}"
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
launch_pid="" counter_pid="" idle_pid=""
# Job control: background jobs get their own process group and keep SIGINT (without it, bash
# makes them ignore SIGINT, and python programs like roslaunch would never see Ctrl-C).
set -m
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
  [[ -n "$idle_pid" ]] && stop "$idle_pid" INT 10
  [[ -n "$counter_pid" ]] && stop "$counter_pid" INT 10
  [[ -n "$launch_pid" ]] && stop "$launch_pid" INT 30
  [[ -n "${VINS_TEST_KEEP:-}" ]] && echo "kept $tmp" || rm -rf "$tmp"
}
trap cleanup EXIT

# 1. The data: 8 s of the short preset and its bag.
seq_dir="$tmp/seq"
if [[ -n "$generator" ]]; then gen=("$generator"); else gen=(rosrun vins vins_sim_generate); fi
"${gen[@]}" --preset short --duration 8 --supersampling 1 --out "$seq_dir" \
  >"$tmp/generate.log" 2>&1 || { cat "$tmp/generate.log"; fail "vins_sim_generate failed"; }
"$venv_python" "$asl_to_rosbag" "$seq_dir" "$tmp/seq.bag" >"$tmp/bag.log" 2>&1 \
  || { cat "$tmp/bag.log"; fail "asl_to_rosbag.py failed"; }
config="$seq_dir/vins_config.yaml"
out_dir="$tmp/output"
sed -i "s|^output_path:.*|output_path: \"$out_dir/\"|" "$config"
result="$out_dir/vins_result_no_loop.csv"
echo "sequence and bag in $tmp"

# 2. The launch, with its own master.
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
roslaunch -p "$port" vins euroc.launch config_path:="$config" >"$tmp/launch.log" 2>&1 &
launch_pid=$!
echo "roslaunch (pid $launch_pid) with its master on port $port"
# Wait until the tracker listens to the images and the estimator to the IMU and the features.
ready=0
for _ in $(seq 600); do
  kill -0 "$launch_pid" 2>/dev/null || { cat "$tmp/launch.log"; fail "roslaunch ended early"; }
  if /usr/bin/python3 - <<'EOF' 2>/dev/null
import sys, rosgraph
state = rosgraph.Master("/check").getSystemState()
subs = {topic: nodes for topic, nodes in state[1]}
need = {"/cam0/image_raw": "/feature_tracker", "/imu0": "/vins_estimator",
        "/feature_tracker/feature": "/vins_estimator"}
sys.exit(0 if all(node in subs.get(topic, []) for topic, node in need.items()) else 1)
EOF
  then ready=1; break; fi
  sleep 0.1
done
[[ $ready -eq 1 ]] || { cat "$tmp/launch.log"; fail "the nodes did not subscribe within 60 s"; }

/usr/bin/python3 "$here/count_topics.py" "$tmp/counts.json" >"$tmp/counter.log" 2>&1 &
counter_pid=$!
sleep 2  # let the counter connect to the node's publishers
kill -0 "$counter_pid" 2>/dev/null || { cat "$tmp/counter.log"; fail "the topic counter died"; }

# 3. Missing and invalid configs (with the master up): one clear error, non-zero exit.
out=$(timeout 30 rosrun vins vins_estimator __name:=est_no_config 2>&1) && fail "the node ran without ~config_file"
grep -q "config_file" <<<"$out" || fail "no message about ~config_file: $out"
bad="$tmp/bad.yaml"
sed 's/^acc_n: .*/acc_n: -1/' "$config" >"$bad"
out=$(timeout 30 rosrun vins vins_estimator __name:=est_bad_config _config_file:="$bad" 2>&1) \
  && fail "the node ran with an invalid config"
grep -q "key 'acc_n'" <<<"$out" || fail "the bad key is not named: $out"
echo "missing / invalid config: reported, non-zero exit"
# A node started directly (roslaunch does not show its nodes' exit codes on shutdown): Ctrl-C
# while idle gives exit 0.
idle_config="$tmp/idle.yaml"
sed "s|^output_path:.*|output_path: \"$tmp/idle_output/\"|" "$config" >"$idle_config"
rosrun vins vins_estimator __name:=est_idle _config_file:="$idle_config" >"$tmp/idle.log" 2>&1 &
idle_pid=$!
for _ in $(seq 100); do grep -q "writing" "$tmp/idle.log" && break; sleep 0.1; done
stop "$idle_pid" INT 10
idle_rc=$?
idle_pid=""
[[ $idle_rc -eq 0 ]] || { cat "$tmp/idle.log"; fail "the idle node exited with $idle_rc on SIGINT"; }
grep -q "terminate called" "$tmp/idle.log" && fail "std::terminate on the idle node's shutdown"
echo "idle node: exit 0 on SIGINT"

# 4. Play the bag in real time, then wait until the estimator has caught up (no new row for 3 s).
rosbag play -q -d 1 "$tmp/seq.bag" >"$tmp/play.log" 2>&1 || { cat "$tmp/play.log"; fail "rosbag play failed"; }
echo "bag played"
last=-1 still=0
for _ in $(seq 60); do
  n=$(cat "$result" 2>/dev/null | wc -l)
  if [[ "$n" == "$last" ]]; then still=$((still + 1)); else still=0; last="$n"; fi
  [[ $still -ge 3 ]] && break
  sleep 1
done
kill -0 "$launch_pid" 2>/dev/null || { cat "$tmp/launch.log"; fail "roslaunch died during the run"; }

stop "$counter_pid" INT 10
counter_pid=""
[[ -f "$tmp/counts.json" ]] || { cat "$tmp/counter.log"; fail "the counter wrote nothing"; }

# 5. Ctrl-C: the launch (and the node) exit cleanly.
stop "$launch_pid" INT 30
launch_rc=$?
launch_pid=""
echo "roslaunch exit code after SIGINT: $launch_rc"
grep "vins_estimator summary" "$tmp/launch.log" || { cat "$tmp/launch.log"; fail "the node printed no summary on shutdown"; }
[[ $launch_rc -eq 0 ]] || { cat "$tmp/launch.log"; fail "roslaunch exited with $launch_rc on SIGINT"; }
if grep -q "terminate called" "$tmp/launch.log"; then cat "$tmp/launch.log"; fail "std::terminate on shutdown"; fi
if grep -q "process has died" "$tmp/launch.log"; then cat "$tmp/launch.log"; fail "a node died"; fi
if grep -q "escalating to SIG" "$tmp/launch.log"; then cat "$tmp/launch.log"; fail "a node ignored SIGINT"; fi
if pgrep -f "rosmaster.*$port" >/dev/null; then fail "a master on port $port is still running"; fi

# 6. The outputs.
[[ -s "$result" ]] || { cat "$tmp/launch.log"; fail "no rows in $result"; }
/usr/bin/python3 "$here/check_result.py" "$result" "$seq_dir" "$tmp/counts.json" --max-ate "$max_ate" \
  || { tail -n 40 "$tmp/launch.log"; fail "the outputs are wrong"; }
echo "PASS"
