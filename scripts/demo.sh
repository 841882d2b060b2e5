#!/usr/bin/env bash
# make demo: the whole system the ROS way on a generated EuRoC-style sequence.
# Generates the default sequence (preset `short`, 20 s, rendered images + IMU + ground truth) and
# its rosbag, starts its own master on a free port with `roslaunch vins euroc.launch`, plays the
# bag, records the estimator's result csv, evaluates it against the ground truth (ATE, plots) and
# stops everything it started. Results stay in build/demo/<date-time>/, printed at the end.
#   scripts/demo.sh [preset]
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
preset="${1:-short}"
export PATH="/usr/bin:$PATH"
fail() { echo "demo: $*" >&2; exit 1; }
[[ -f "$root/install/setup.bash" ]] || fail "no install/setup.bash: run make build first"
set +u  # catkin's setup files read unset variables
# shellcheck disable=SC1091
source "$root/install/setup.bash"
set -u
venv_python="$root/build/venv/bin/python"
out="$root/build/demo/$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out"
export ROS_HOME="$out/ros_home"
mkdir -p "$ROS_HOME"
launch_pid=""
set -m  # background jobs keep SIGINT, so roslaunch sees Ctrl-C
cleanup() {
  if [[ -n "$launch_pid" ]] && kill -0 "$launch_pid" 2>/dev/null; then
    kill -INT "$launch_pid"
    for _ in $(seq 300); do kill -0 "$launch_pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$launch_pid" 2>/dev/null && kill -KILL -- "-$launch_pid" 2>/dev/null
    wait "$launch_pid" 2>/dev/null
  fi
}
trap cleanup EXIT

echo "demo: generating the '$preset' sequence into $out/seq (about a minute)"
rosrun vins vins_sim_generate --preset "$preset" --out "$out/seq" >"$out/generate.log" 2>&1 \
  || { tail "$out/generate.log"; fail "vins_sim_generate failed"; }
tail -n 1 "$out/generate.log"
"$venv_python" "$root/scripts/asl_to_rosbag.py" "$out/seq" "$out/seq.bag" || fail "asl_to_rosbag.py failed"
config="$out/seq/vins_config.yaml"
sed -i "s|^output_path:.*|output_path: \"$out/output/\"|" "$config"
result="$out/output/vins_result_no_loop.csv"

port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
roslaunch -p "$port" vins euroc.launch config_path:="$config" >"$out/launch.log" 2>&1 &
launch_pid=$!
echo "demo: roslaunch vins euroc.launch (master on port $port, log $out/launch.log)"
for _ in $(seq 600); do
  kill -0 "$launch_pid" 2>/dev/null || { tail "$out/launch.log"; fail "roslaunch ended early"; }
  /usr/bin/python3 - <<'PY' 2>/dev/null && break
import sys, rosgraph
subs = {t: n for t, n in rosgraph.Master("/demo").getSystemState()[1]}
sys.exit(0 if "/feature_tracker" in subs.get("/cam0/image_raw", []) and
         "/vins_estimator" in subs.get("/imu0", []) else 1)
PY
  sleep 0.1
done
echo "demo: playing $out/seq.bag"
rosbag play -q -d 1 "$out/seq.bag" || fail "rosbag play failed"
last=-1 still=0
for _ in $(seq 60); do  # until the estimator has caught up
  n=$(cat "$result" 2>/dev/null | wc -l)
  if [[ "$n" == "$last" ]]; then still=$((still + 1)); else still=0; last="$n"; fi
  [[ $still -ge 3 ]] && break
  sleep 1
done
cleanup
launch_pid=""
[[ -s "$result" ]] || { tail -n 30 "$out/launch.log"; fail "the estimator wrote no result"; }
echo "demo: evaluating $(wc -l <"$result") poses against the ground truth"
"$venv_python" "$root/scripts/vins_evaluate.py" --gt "$out/seq" --est "$result" --out "$out/eval" \
  | tee "$out/evaluation.txt" | sed -n '/^ATE/,/^$/p'
echo "demo: results in $out (trajectory plot: $out/eval/trajectory_top.png)"
