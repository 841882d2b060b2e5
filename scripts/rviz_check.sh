#!/usr/bin/env bash
# make rviz-check: rviz for real, headless. Starts Xvfb on a free display, its own ROS master on a
# free port, `roslaunch vins euroc.launch` and `roslaunch vins vins_rviz.launch`, plays a bag,
# takes a screenshot of the virtual screen while it plays, and fails when rviz reports an error
# (a display that cannot load, a missing plugin) or dies. Stops everything it started.
#   scripts/rviz_check.sh [bag config] [screenshot.png]
# Without a bag it generates the `short` preset cut to 12 s (about a minute of rendering).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:$PATH"
fail() { echo "rviz-check: $*" >&2; exit 1; }
for tool in Xvfb rviz import; do
  command -v "$tool" >/dev/null || fail "$tool is missing (apt-get install xvfb rviz imagemagick)"
done
[[ -f "$root/install/setup.bash" ]] || fail "no install/setup.bash: run make build first"
set +u
# shellcheck disable=SC1091
source "$root/install/setup.bash"
set -u
out="$root/build/rviz_check/$(date +%Y%m%d-%H%M%S)"
mkdir -p "$out"
bag="${1:-}" config="${2:-}" shot="${3:-$out/rviz.png}"
if [[ -z "$bag" ]]; then
  echo "rviz-check: generating a 12 s 'short' sequence into $out/seq"
  rosrun vins vins_sim_generate --preset short --duration 12 --out "$out/seq" >"$out/generate.log" 2>&1 \
    || fail "vins_sim_generate failed (see $out/generate.log)"
  "$root/build/venv/bin/python" "$root/scripts/asl_to_rosbag.py" "$out/seq" "$out/seq.bag" \
    || fail "asl_to_rosbag.py failed"
  bag="$out/seq.bag" config="$out/seq/vins_config.yaml"
fi
[[ -f "$bag" && -f "$config" ]] || fail "need a bag and its config"
sed "s|^output_path:.*|output_path: \"$out/output/\"|" "$config" >"$out/config.yaml"

export ROS_HOME="$out/ros_home"
mkdir -p "$ROS_HOME"
pids=()
set -m
cleanup() {
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    local p="${pids[$i]}"
    kill -0 "$p" 2>/dev/null || continue
    kill -INT "$p" 2>/dev/null
    for _ in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && kill -KILL -- "-$p" 2>/dev/null
    wait "$p" 2>/dev/null
  done
  pids=()
}
trap cleanup EXIT

display=""
for n in $(seq 90 140); do
  [[ -e "/tmp/.X11-unix/X$n" || -e "/tmp/.X$n-lock" ]] && continue
  display=":$n"
  break
done
[[ -n "$display" ]] || fail "no free X display number"
Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >"$out/xvfb.log" 2>&1 &
pids+=($!)
export DISPLAY="$display"
for _ in $(seq 50); do [[ -e "/tmp/.X11-unix/X${display#:}" ]] && break; sleep 0.1; done

port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
roslaunch -p "$port" vins euroc.launch config_path:="$out/config.yaml" >"$out/launch.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do rostopic list >/dev/null 2>&1 && break; sleep 0.2; done
# rviz's OGRE needs GL: Mesa's software renderer under Xvfb.
LIBGL_ALWAYS_SOFTWARE=1 roslaunch vins vins_rviz.launch >"$out/rviz_launch.log" 2>&1 &
pids+=($!)
sleep 8
echo "rviz-check: playing $bag (display $display, master port $port)"
rosbag play -q -d 1 "$bag" >"$out/play.log" 2>&1 &
play_pid=$!
duration=$(rosbag info -y -k duration "$bag" 2>/dev/null | cut -d. -f1)
sleep $(( ${duration:-10} * 3 / 4 + 1 ))
import -window root "$shot" || fail "screenshot failed"
wait "$play_pid"
sleep 2
rviz_log=$(ls "$ROS_HOME"/log/latest/rvizvisualisation*.log 2>/dev/null | head -n 1)
rviz_alive=0
rosnode list 2>/dev/null | grep -q rvizvisualisation && rviz_alive=1
cleanup
errors=$(grep -hE "\[ERROR\]|ERROR|Segmentation|could not load|Failed to" \
  "$out/rviz_launch.log" ${rviz_log:+"$rviz_log"} 2>/dev/null | grep -v "^$" || true)
echo "rviz-check: screenshot $shot"
[[ $rviz_alive == 1 ]] || { tail -n 20 "$out/rviz_launch.log"; fail "rviz was not running at the end"; }
if [[ -n "$errors" ]]; then
  echo "$errors" | head -n 20
  fail "rviz reported errors (logs in $out)"
fi
echo "rviz-check: rviz ran through the bag without errors (logs in $out)"
