#!/usr/bin/env bash
# The nodes' input guards over ROS: feature_tracker and vins_estimator on a master of their own
# (a free port) get images and IMU samples with known faults (publish_input_faults.py: NaN/inf,
# saturated, duplicate and out-of-order IMU samples, a 1 s IMU gap; a frozen, a wrong-size, a
# black image, a duplicate and a backward image stamp). Each node must keep running, log the
# drops, and on Ctrl-C print counts equal to what was sent (exit 0). Stops exactly what it started.
#   test_node_input_faults.sh <workspace install folder> <euroc config>
set -uo pipefail
install_dir="$1" config="$2"
here="$(cd "$(dirname "$0")" && pwd)"
export PATH="/usr/bin:$PATH"
fail() { echo "FAIL: $*"; exit 1; }
[[ -f "$install_dir/setup.bash" ]] || fail "no $install_dir/setup.bash (run colcon build first)"
set +u
# shellcheck disable=SC1091
source "$install_dir/setup.bash"
set -u
/usr/bin/python3 -c 'import rospy, numpy' || fail "/usr/bin/python3 lacks rospy or numpy"

tmp=$(mktemp -d)
export ROS_HOME="$tmp/ros_home"
mkdir -p "$ROS_HOME"
master_pid="" tracker_pid="" estimator_pid=""
set -m  # background jobs in their own process group, SIGINT not ignored
stop() {  # stop PID: SIGINT, wait up to 15 s, then SIGKILL; returns the exit code
  local pid="$1"
  kill -0 "$pid" 2>/dev/null || { wait "$pid" 2>/dev/null; return $?; }
  kill -INT "$pid"
  for _ in $(seq 150); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && { echo "pid $pid ignored SIGINT: killed"; kill -KILL "$pid"; }
  wait "$pid" 2>/dev/null
}
cleanup() {
  [[ -n "$tracker_pid" ]] && stop "$tracker_pid"
  [[ -n "$estimator_pid" ]] && stop "$estimator_pid"
  [[ -n "$master_pid" ]] && stop "$master_pid"
  [[ -n "${VINS_TEST_KEEP:-}" ]] && echo "kept $tmp" || rm -rf "$tmp"
}
trap cleanup EXIT

port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
rosmaster --core -p "$port" >"$tmp/master.log" 2>&1 &
master_pid=$!
for _ in $(seq 100); do
  /usr/bin/python3 -c 'import rosgraph,sys; sys.exit(0 if rosgraph.is_master_online() else 1)' \
    2>/dev/null && break
  sleep 0.1
done

cfg="$tmp/config.yaml"
sed "s|^output_path:.*|output_path: \"$tmp/output/\"|" "$config" >"$cfg"
mkdir -p "$tmp/output"
width=$(sed -n 's/^image_width: *\([0-9]*\).*/\1/p' "$cfg")
height=$(sed -n 's/^image_height: *\([0-9]*\).*/\1/p' "$cfg")
image_topic=$(sed -n 's/^image_topic: *"\(.*\)".*/\1/p' "$cfg")
imu_topic=$(sed -n 's/^imu_topic: *"\(.*\)".*/\1/p' "$cfg")
rosrun vins feature_tracker _config_file:="$cfg" >"$tmp/tracker.log" 2>&1 &
tracker_pid=$!
rosrun vins vins_estimator _config_file:="$cfg" >"$tmp/estimator.log" 2>&1 &
estimator_pid=$!

/usr/bin/python3 "$here/publish_input_faults.py" "$image_topic" "$imu_topic" "$width" "$height" \
  >"$tmp/publish.log" 2>&1 || { cat "$tmp/publish.log" "$tmp/tracker.log" "$tmp/estimator.log"; fail "publisher failed"; }
kill -0 "$tracker_pid" 2>/dev/null || { cat "$tmp/tracker.log"; fail "feature_tracker died"; }
kill -0 "$estimator_pid" 2>/dev/null || { cat "$tmp/estimator.log"; fail "vins_estimator died"; }
stop "$tracker_pid"; tracker_rc=$?; tracker_pid=""
stop "$estimator_pid"; estimator_rc=$?; estimator_pid=""
[[ $tracker_rc -eq 0 ]] || { cat "$tmp/tracker.log"; fail "feature_tracker exited with $tracker_rc"; }
[[ $estimator_rc -eq 0 ]] || { cat "$tmp/estimator.log"; fail "vins_estimator exited with $estimator_rc"; }

status=0
while read -r _ node pairs; do
  case "$node" in feature_tracker) log="$tmp/tracker.log" ;; *) log="$tmp/estimator.log" ;; esac
  summary=$(grep "^$node summary:" "$log")
  [[ -n "$summary" ]] || { echo "no summary line from $node"; status=1; continue; }
  echo "$summary"
  for kv in $pairs; do
    grep -qw -- "$kv" <<<"$summary" || { echo "FAIL: $node: expected $kv"; status=1; }
  done
done < <(grep '^expect ' "$tmp/publish.log")
grep -q "^expect " "$tmp/publish.log" || { cat "$tmp/publish.log"; fail "no expectations printed"; }
# The drops were logged, the gap as a re-initialization.
grep -q "image at .* dropped: the image is 640x$height but the config" "$tmp/tracker.log" \
  || { echo "FAIL: no wrong-size message"; status=1; }
grep -q "IMU: gap of .* re-initializing" "$tmp/estimator.log" \
  || { echo "FAIL: no gap message"; status=1; }
grep -q "terminate called" "$tmp/tracker.log" "$tmp/estimator.log" && { echo "FAIL: std::terminate"; status=1; }
[[ $status -eq 0 ]] || { cat "$tmp/tracker.log" "$tmp/estimator.log"; fail "counts or messages wrong"; }
echo "PASS"
