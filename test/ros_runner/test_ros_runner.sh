#!/usr/bin/env bash
# vins_run --dataset file.bag (ROS builds only): generates a short sequence and its bag, runs
# vins_run on both and checks that they give the same bytes (vins_result_no_loop.csv,
# vins_result_loop.csv) and the same summary counts; the same for a copy of the bag whose images
# are bgr8/rgb8/bgra8/rgba8; one mono16 image is counted as unreadable and skipped; the records of
# a damaged region are skipped, counted and reported. Then the errors: a missing file, a file that
# is not a bag, a truncated bag, topics the bag does not have or of the wrong type: one clear
# message each, exit code 1, no crash. No ROS master needed.
#   test_ros_runner.sh <vins_run> <vins_sim_generate> <venv python> <asl_to_rosbag.py>
set -uo pipefail
vins_run="$1" generator="$2" venv_python="$3" asl_to_rosbag="$4"
here="$(cd "$(dirname "$0")" && pwd)"
fail() { echo "FAIL: $*"; exit 1; }
[[ -x "$vins_run" ]] || fail "no vins_run at $vins_run"
[[ -x "$venv_python" ]] || fail "no venv python at $venv_python (scripts/install_deps.sh)"

tmp=$(mktemp -d)
cleanup() { [[ -n "${VINS_TEST_KEEP:-}" ]] && echo "kept $tmp" || rm -rf "$tmp"; }
trap cleanup EXIT

# 1. The data: 6 s of the short preset, its bag, and re-encoded copies.
seq_dir="$tmp/seq"
"$generator" --preset short --duration 6 --supersampling 1 --out "$seq_dir" >"$tmp/generate.log" 2>&1 \
  || { cat "$tmp/generate.log"; fail "vins_sim_generate failed"; }
bag="$tmp/seq.bag"
"$venv_python" "$asl_to_rosbag" "$seq_dir" "$bag" >"$tmp/bag.log" 2>&1 \
  || { cat "$tmp/bag.log"; fail "asl_to_rosbag.py failed"; }
"$venv_python" "$here/recode_bag.py" "$bag" "$tmp/colour.bag" >"$tmp/recode.log" 2>&1 \
  && "$venv_python" "$here/recode_bag.py" "$bag" "$tmp/mono16.bag" --mono16 20 >>"$tmp/recode.log" 2>&1 \
  || { cat "$tmp/recode.log"; fail "recode_bag.py failed"; }
config="$seq_dir/vins_config.yaml"
echo "sequence and bags in $tmp"

# run NAME DATASET [CONFIG]: vins_run into $tmp/NAME, its output in $tmp/NAME.log; exit code.
run() {
  "$vins_run" --config "${3:-$config}" --dataset "$2" --out "$tmp/$1" --no-progress \
    >"$tmp/$1.log" 2>&1
}
# field FILE KEY: one top-level (or "dropped") value of a summary.json.
field() {
  "$venv_python" -c 'import json, sys
s = json.load(open(sys.argv[1])); k = sys.argv[2]
print(s["dropped"][k] if k in s["dropped"] else s[k])' "$1" "$2"
}

# 2. The folder and the bag: the same bytes.
run folder "$seq_dir" || { cat "$tmp/folder.log"; fail "vins_run on the folder failed"; }
run bag "$bag" || { cat "$tmp/bag.log"; fail "vins_run on the bag failed"; }
same() {  # same NAME: NAME's results equal the folder's
  local f
  for f in vins_result_no_loop.csv vins_result_loop.csv; do
    [[ -f "$tmp/folder/$f" ]] || continue
    cmp "$tmp/folder/$f" "$tmp/$1/$f" || fail "$1: $f differs from the folder's"
  done
  for k in frames images tracked_frames initialized_at_s failure_resets loop_keyframes loops \
           imu_malformed_rows image_malformed_rows image_unreadable; do
    [[ "$(field "$tmp/folder/summary.json" $k)" == "$(field "$tmp/$1/summary.json" $k)" ]] \
      || fail "$1: summary.json $k differs from the folder's"
  done
}
rows=$(wc -l <"$tmp/folder/vins_result_no_loop.csv")
[[ $rows -gt 20 ]] || { cat "$tmp/folder.log"; fail "only $rows result rows on the folder"; }
same bag
echo "folder and bag: identical results ($rows rows, $(field "$tmp/bag/summary.json" frames) frames)"

# 3. Colour encodings give the same grey images; a mono16 image is counted and skipped.
run colour "$tmp/colour.bag" || { cat "$tmp/colour.log"; fail "vins_run on the colour bag failed"; }
same colour
echo "bgr8/rgb8/bgra8/rgba8 bag: identical results"
run mono16 "$tmp/mono16.bag" || { cat "$tmp/mono16.log"; fail "vins_run on the mono16 bag failed"; }
[[ "$(field "$tmp/mono16/summary.json" image_unreadable)" == 1 ]] \
  || { cat "$tmp/mono16.log"; fail "the mono16 image is not counted as unreadable"; }
grep -q "image 20 on /cam0/image_raw .*unsupported encoding 'mono16'.*skipped" "$tmp/mono16.log" \
  || { cat "$tmp/mono16.log"; fail "no message about the mono16 image"; }
echo "mono16 image: counted as unreadable, skipped"

# 4. Errors: one clear message, exit code 1, no crash.
# refuse NAME DATASET CONFIG PATTERN...: vins_run exits with 1 and prints every PATTERN.
refuse() {
  local name="$1" dataset="$2" cfg="$3" rc p
  shift 3
  run "$name" "$dataset" "$cfg"
  rc=$?
  [[ $rc -eq 1 ]] || { cat "$tmp/$name.log"; fail "$name: exit code $rc, expected 1"; }
  grep -qE "terminate called|Segmentation|Aborted|core dumped" "$tmp/$name.log" \
    && { cat "$tmp/$name.log"; fail "$name: crashed"; }
  for p in "$@"; do
    grep -qF -- "$p" "$tmp/$name.log" || { cat "$tmp/$name.log"; fail "$name: no '$p' in the message"; }
  done
  echo "$name: $(head -n 1 "$tmp/$name.log")"
}
refuse missing "$tmp/none.bag" "$config" "vins_run: error: bag $tmp/none.bag does not exist"
echo "not a bag" >"$tmp/text.bag"
refuse not_a_bag "$tmp/text.bag" "$config" "is not a ROS bag"
head -c $(($(stat -c %s "$bag") / 2)) "$bag" >"$tmp/truncated.bag"
refuse truncated "$tmp/truncated.bag" "$config" "truncated, damaged or not indexed" \
  "rosbag reindex $tmp/truncated.bag"
# A bag that opens but has 400 kB of zeros inside a chunk (more than an image: some record headers
# are hit; the chunk headers and the index are not): those records are skipped, counted and
# reported, the run goes on.
chunk=$("$venv_python" -c 'import sys
from rosbags.rosbag1 import Reader
with Reader(sys.argv[1]) as r:
    print(r.chunk_infos[len(r.chunk_infos) // 2].pos)' "$bag") || fail "cannot list the bag's chunks"
cp "$bag" "$tmp/damaged.bag"
dd if=/dev/zero of="$tmp/damaged.bag" bs=1000 seek=$((chunk + 1000)) count=400 \
  oflag=seek_bytes conv=notrunc status=none
run damaged "$tmp/damaged.bag" || { cat "$tmp/damaged.log"; fail "vins_run on the damaged bag failed"; }
grep -q "message(s) on /.* cannot be read .*the bag is damaged or truncated; skipped" "$tmp/damaged.log" \
  || { cat "$tmp/damaged.log"; fail "damaged: no message about the skipped records"; }
skipped=$(($(field "$tmp/damaged/summary.json" imu_malformed_rows) + \
           $(field "$tmp/damaged/summary.json" image_malformed_rows)))
[[ $skipped -gt 0 ]] || fail "damaged: no skipped message counted in summary.json"
echo "damaged: $skipped messages skipped and counted, $(field "$tmp/damaged/summary.json" frames) frames"
sed 's|^imu_topic:.*|imu_topic: "/imu1"|' "$config" >"$tmp/imu1.yaml"
refuse imu_topic "$bag" "$tmp/imu1.yaml" "has no topic '/imu1' (the config's imu_topic)" \
  "sensor_msgs/Image topics: /cam0/image_raw" "sensor_msgs/Imu topics: /imu0"
sed 's|^image_topic:.*|image_topic: "/cam1/image_raw"|' "$config" >"$tmp/cam1.yaml"
refuse image_topic "$bag" "$tmp/cam1.yaml" "has no topic '/cam1/image_raw' (the config's image_topic)" \
  "sensor_msgs/Image topics: /cam0/image_raw"
sed 's|^image_topic:.*|image_topic: "/imu0"|' "$config" >"$tmp/wrong_type.yaml"
refuse wrong_type "$bag" "$tmp/wrong_type.yaml" "topic '/imu0' (the config's image_topic) holds sensor_msgs/Imu, not sensor_msgs/Image"
echo "PASS"
