#!/usr/bin/env bash
# After `colcon build`: `source install/setup.bash` must let rosrun and roslaunch find the
# package's executables, launch and config files. Starts its own master (via roslaunch) on a free
# port and stops exactly what it started.
#   test_ros_install.sh <workspace install folder>
set -eo pipefail
install_dir="$1"
[[ -f "$install_dir/setup.bash" ]] || { echo "FAIL: no $install_dir/setup.bash (run colcon build first)"; exit 1; }
export PATH="/usr/bin:$PATH"
# shellcheck disable=SC1091
source "$install_dir/setup.bash"

fail() { echo "FAIL: $*"; exit 1; }

share=$(rospack find vins) || fail "rospack cannot find the package vins"
echo "rospack find vins -> $share"
case "$share" in "$install_dir"/*) ;; *) fail "vins resolved to $share, not inside $install_dir" ;; esac
[[ -f "$share/config/euroc/euroc_config.yaml" ]] || fail "config not installed in $share"
[[ -f "$share/launch/check_config.launch" ]] || fail "launch file not installed in $share"

# The installed programs find the package's libraries without setup.bash's LD_LIBRARY_PATH.
runner=$(catkin_find --first-only vins vins_run 2>/dev/null || true)
[[ -x "$runner" ]] || runner="$install_dir/vins/lib/vins/vins_run"
[[ -x "$runner" ]] || fail "no installed vins_run"
env -u LD_LIBRARY_PATH "$runner" --help >/dev/null 2>&1 \
  || fail "$runner does not start without LD_LIBRARY_PATH: $(env -u LD_LIBRARY_PATH "$runner" --help 2>&1 | head -n 2)"
echo "installed vins_run starts without LD_LIBRARY_PATH"

out=$(rosrun vins vins_config_check --quiet "$share/config/euroc/euroc_config.yaml") \
  || fail "rosrun vins vins_config_check failed: $out"
grep -q "is a valid vins config" <<<"$out" || fail "unexpected output: $out"
echo "rosrun: $out"

# roslaunch starts a master of its own on the port we give; the node is required, so roslaunch
# ends when it exits.
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_HOME
ROS_HOME=$(mktemp -d)
trap 'rm -rf "$ROS_HOME"' EXIT
log="$ROS_HOME/launch.log"
timeout -s INT 60 roslaunch -p "$port" vins check_config.launch >"$log" 2>&1 || true
grep -q "is a valid vins config" "$log" || { cat "$log"; fail "roslaunch vins check_config.launch did not run the check"; }
echo "roslaunch: ok (master on port $port)"

# A broken config makes the launched check fail with the key in the message.
bad="$ROS_HOME/bad.yaml"
sed 's/^acc_n: .*/acc_n: -1/' "$share/config/euroc/euroc_config.yaml" >"$bad"
timeout -s INT 60 roslaunch -p "$port" vins check_config.launch config_path:="$bad" >"$log" 2>&1 || true
grep -q "key 'acc_n'" "$log" || { cat "$log"; fail "broken config not reported through roslaunch"; }
echo "roslaunch with a broken config: error reported"
if pgrep -f "rosmaster.*$port" >/dev/null; then fail "a master on port $port is still running"; fi
echo "PASS"
