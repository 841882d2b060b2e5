#!/usr/bin/env bash
# ROS integration test of the feature_tracker node. Starts its own master on a free port, runs the
# node and vins_ros_feature_tracker_check against it on real EuRoC images, checks a clean Ctrl-C
# exit and the errors for a missing or invalid config, and stops exactly what it started.
#   ros_feature_tracker_test.sh NODE CHECK CONFIG CAM_DIR
set -uo pipefail
node_bin="$1" check_bin="$2" config="$3" cam_dir="$4"
if [[ ! -f "$cam_dir/data.csv" ]]; then
  echo "SKIP: real EuRoC images not found at $cam_dir (VINS_SHARED_DATA_DIR)"
  exit 77
fi
export PATH="/usr/bin:$PATH"
fail() { echo "FAIL: $*"; exit 1; }

port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_HOME
ROS_HOME=$(mktemp -d)
master_pid="" node_pid=""
# Background jobs of a script ignore SIGINT unless they install a handler: roscpp does (so the
# node gets a real Ctrl-C), rosmaster does not, so it gets SIGTERM.
stop() {  # stop PID SIGNAL: signal, wait up to 10 s, then SIGKILL
  local pid="$1" sig="$2"
  kill -0 "$pid" 2>/dev/null || return 0
  kill "-$sig" "$pid"
  for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && kill -KILL "$pid"
  wait "$pid" 2>/dev/null
}
cleanup() {
  [[ -n "$node_pid" ]] && stop "$node_pid" INT
  [[ -n "$master_pid" ]] && stop "$master_pid" TERM
  rm -rf "$ROS_HOME"
}
trap cleanup EXIT

rosmaster --core -p "$port" >"$ROS_HOME/master.log" 2>&1 &
master_pid=$!
for _ in $(seq 100); do
  /usr/bin/python3 -c 'import rosgraph,sys; sys.exit(0 if rosgraph.is_master_online() else 1)' 2>/dev/null && break
  sleep 0.1
done
/usr/bin/python3 -c 'import rosgraph,sys; sys.exit(0 if rosgraph.is_master_online() else 1)' || fail "no master on port $port"
echo "master on port $port (pid $master_pid)"

# Missing and invalid configs: a clear error and a non-zero exit.
out=$(timeout 30 "$node_bin" __name:=ft_no_config 2>&1) && fail "the node ran without ~config_file"
grep -q "config_file" <<<"$out" || fail "no message about ~config_file: $out"
bad="$ROS_HOME/bad.yaml"
sed 's/^max_cnt: .*/max_cnt: -5/' "$config" >"$bad"
out=$(timeout 30 "$node_bin" __name:=ft_bad_config _config_file:="$bad" 2>&1) && fail "the node ran with a bad config"
grep -q "key 'max_cnt'" <<<"$out" || fail "the bad key is not named: $out"
echo "missing / invalid config: reported, non-zero exit"

"$node_bin" __name:=feature_tracker _config_file:="$config" >"$ROS_HOME/node.log" 2>&1 &
node_pid=$!
timeout 90 "$check_bin" "$cam_dir"
check_rc=$?
kill -0 "$node_pid" 2>/dev/null || { cat "$ROS_HOME/node.log"; fail "the node died"; }
grep -q "dropped: unsupported encoding '16UC1'" "$ROS_HOME/node.log" || { cat "$ROS_HOME/node.log"; fail "no warning for the 16UC1 image"; }
kill -INT "$node_pid"
for _ in $(seq 100); do kill -0 "$node_pid" 2>/dev/null || break; sleep 0.1; done
kill -0 "$node_pid" 2>/dev/null && fail "the node did not stop within 10 s of SIGINT"
wait "$node_pid"
node_rc=$?
node_pid=""
if [[ $check_rc -ne 0 ]]; then cat "$ROS_HOME/node.log"; fail "the checks failed"; fi
[[ $node_rc -eq 0 ]] || { cat "$ROS_HOME/node.log"; fail "the node exited with $node_rc on SIGINT"; }
grep -q "terminate called" "$ROS_HOME/node.log" && fail "std::terminate on shutdown"
echo "PASS"
