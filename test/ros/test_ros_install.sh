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

# rosrun vins vins_config_from_kalibr (installed without its .py) makes a config the check takes.
kalibr_dir=$(mktemp -d)
cat >"$kalibr_dir/camchain-imucam.yaml" <<'EOF'
cam0:
  T_cam_imu:
  - [0.0, -1.0, 0.0, 0.01]
  - [0.0, 0.0, -1.0, 0.02]
  - [1.0, 0.0, 0.0, -0.05]
  - [0.0, 0.0, 0.0, 1.0]
  camera_model: pinhole
  distortion_coeffs: [-0.28, 0.07, 0.0002, 1.8e-05]
  distortion_model: radtan
  intrinsics: [458.6, 457.3, 367.2, 248.4]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
  timeshift_cam_imu: 0.004
EOF
cat >"$kalibr_dir/imu.yaml" <<'EOF'
accelerometer_noise_density: 2.0e-3
accelerometer_random_walk: 3.0e-3
gyroscope_noise_density: 1.6968e-04
gyroscope_random_walk: 1.9393e-05
rostopic: /imu0
update_rate: 200.0
EOF
out=$(rosrun vins vins_config_from_kalibr --camchain "$kalibr_dir/camchain-imucam.yaml" \
  --imu "$kalibr_dir/imu.yaml" --out "$kalibr_dir/vins.yaml" 2>&1) \
  || { rm -rf "$kalibr_dir"; fail "rosrun vins vins_config_from_kalibr failed: $out"; }
out=$(rosrun vins vins_config_check --quiet "$kalibr_dir/vins.yaml" 2>&1) \
  || { rm -rf "$kalibr_dir"; fail "the converted config does not pass vins_config_check: $out"; }
rm -rf "$kalibr_dir"
echo "rosrun vins vins_config_from_kalibr: converted config passes vins_config_check"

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
