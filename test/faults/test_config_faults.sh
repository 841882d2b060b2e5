#!/usr/bin/env bash
# Config faults at start-up: every program that reads the config must exit non-zero (not crash,
# not hang) with one message that names the problem.
#   test_config_faults.sh <euroc config> <vins_run> <vins_config_check>   core programs
#   test_config_faults.sh <euroc config> --ros <install folder>     the nodes, on a master of
#                                                                   their own (a free port)
# Faults: a missing file, a misspelled key, a wrong type, a NaN and a negative noise, an unknown
# camera model, a malformed YAML file. Each program is given the faults of the keys it reads
# (the tracker does not read the IMU noise, the estimator not the camera model).
set -uo pipefail
config="$1"
mode="${2:-}"
export PATH="/usr/bin:$PATH"
fail() { echo "FAIL: $*"; exit 1; }
[[ -f "$config" ]] || fail "no config $config"
tmp=$(mktemp -d)
master_pid=""
cleanup() {
  if [[ -n "$master_pid" ]]; then
    kill -INT "$master_pid" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$master_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$master_pid" 2>/dev/null
    wait "$master_pid" 2>/dev/null
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT

# name | sed expression on the config ('' = the file does not exist) | text the message must hold
faults_tracker=(
  "missing_file||does not exist"
  "misspelled_key|s/^max_cnt: /max_cnts: /|'max_cnts': misspelled?"
  "wrong_type|s/^max_cnt: .*/max_cnt: \"many\"/|key 'max_cnt'"
  "unknown_model|s/^model_type: PINHOLE/model_type: PINHOL/|PINHOL"
  "malformed_yaml|s/^max_cnt: .*/max_cnt: [150/|malformed YAML"
)
faults_estimator=(
  "missing_file||does not exist"
  "misspelled_key|s/^acc_n: /acc_nn: /|'acc_nn': misspelled?"
  "wrong_type|s/^acc_n: .*/acc_n: \"0.08\"/|key 'acc_n'"
  "nan_noise|s/^acc_w: .*/acc_w: .nan/|key 'acc_w'"
  "negative_noise|s/^gyr_n: .*/gyr_n: -0.004/|key 'gyr_n'"
  "malformed_yaml|s/^acc_n: .*/acc_n: [0.08/|malformed YAML"
)
faults_all=("${faults_tracker[@]}" "${faults_estimator[@]:1}")

make_config() {  # make_config NAME SED -> prints the path
  local path="$tmp/$1.yaml"
  if [[ -n "$2" ]]; then
    sed "$2" "$config" >"$path"
    cmp -s "$config" "$path" && { echo "the fault $1 changed nothing" >&2; return 1; }
  fi
  echo "$path"
}

# check LABEL EXPECTED COMMAND...: non-zero exit (not a signal, not a timeout) and exactly one
# line of error that holds EXPECTED.
checked=0
check() {
  local label="$1" expected="$2"
  shift 2
  local out rc
  out=$(timeout 30 "$@" 2>&1)
  rc=$?
  [[ $rc -ne 0 ]] || fail "$label: exit 0 with a broken config: $out"
  [[ $rc -ne 124 ]] || fail "$label: still running after 30 s"
  [[ $rc -lt 128 ]] || fail "$label: killed by signal $((rc - 128)): $out"
  local lines
  lines=$(grep -cE 'error|FATAL|ERROR' <<<"$out")
  [[ "$lines" -eq 1 ]] || fail "$label: expected one error line, got $lines: $out"
  grep -qF -- "$expected" <<<"$out" || fail "$label: the message does not hold \"$expected\": $out"
  echo "ok   $label (exit $rc): $(grep -E 'error|FATAL|ERROR' <<<"$out")"
  checked=$((checked + 1))
}

if [[ "$mode" != "--ros" ]]; then
  vins_run="$2" config_check="${3:-}"
  [[ -x "$vins_run" ]] || fail "no vins_run at '$vins_run'"
  [[ -x "$config_check" ]] || fail "no vins_config_check at '$config_check'"
  for f in "${faults_all[@]}"; do
    IFS='|' read -r name expr expected <<<"$f"
    path=$(make_config "$name" "$expr") || fail "$name"
    [[ -n "$expr" ]] || path="$tmp/does_not_exist.yaml"
    check "vins_run $name" "$expected" "$vins_run" --config "$path" --dataset "$tmp/nothing" --no-progress
    check "vins_config_check $name" "$expected" "$config_check" --quiet "$path"
  done
else
  install_dir="$3"
  [[ -f "$install_dir/setup.bash" ]] || fail "no $install_dir/setup.bash (run colcon build first)"
  set +u
  # shellcheck disable=SC1091
  source "$install_dir/setup.bash"
  set -u
  port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
  export ROS_MASTER_URI="http://127.0.0.1:$port"
  export ROS_HOME="$tmp/ros_home"
  mkdir -p "$ROS_HOME"
  rosmaster --core -p "$port" >"$tmp/master.log" 2>&1 &
  master_pid=$!
  for _ in $(seq 100); do
    /usr/bin/python3 -c 'import rosgraph,sys; sys.exit(0 if rosgraph.is_master_online() else 1)' \
      2>/dev/null && break
    sleep 0.1
  done
  /usr/bin/python3 -c 'import rosgraph,sys; sys.exit(0 if rosgraph.is_master_online() else 1)' \
    || { cat "$tmp/master.log"; fail "no master on port $port"; }
  for node in feature_tracker vins_estimator; do
    if [[ $node == feature_tracker ]]; then list=("${faults_tracker[@]}"); else list=("${faults_estimator[@]}"); fi
    for f in "${list[@]}"; do
      IFS='|' read -r name expr expected <<<"$f"
      path=$(make_config "$node-$name" "$expr") || fail "$name"
      [[ -n "$expr" ]] || path="$tmp/does_not_exist.yaml"
      check "$node $name" "$expected" rosrun vins "$node" "__name:=cfg_$name" _config_file:="$path"
    done
  done
fi
echo "PASS ($checked faults reported)"
