#!/usr/bin/env bash
# The long run (not in CI): a 30-minute generated sequence that loops through the hall
# (preset loop_long, 25 s laps), vins_run on it with loop closure, the resident memory of the
# process sampled every 5 s, then the checks:
#   - memory: RSS at the end minus RSS after the first minute of data < 10 % of the latter;
#   - summary.json failure_resets == 0;
#   - the pose graph's keyframe count (summary.json loop_keyframes) within its bound: the graph
#     keeps every keyframe after the first 10 as a vertex, except that it uses only every
#     (skip_cnt + 1)-th one and only after skip_dis of travel (both 0 by default), so the bound is
#     ceil((frames - 10) / (skip_cnt + 1)) and, with skip_dis > 0, path length / skip_dis + 1
#     (the vertices grow with the time flown: a few hundred bytes each);
#   - the loop-detection database (summary.json loop_keyframes_held: the keyframes whose
#     descriptors and points are kept) bounded by the space explored: at most twice (plus 10) the
#     keyframes that the same downsampling rule (database_min_dis, database_min_angle: a keyframe
#     within both of a held one is not held) keeps on the ground truth sampled at 10 Hz;
# a table, build/long_run/report.json, then scripts/fuzz.sh for FUZZ_SECONDS per target.
#   scripts/long_run.sh
# Environment: LONG_RUN_MINUTES (default 30; rendering 30 min takes over an hour on two cores),
# LONG_RUN_BUILD (the plain build holding vins_run and vins_sim_generate, default build/core),
# LONG_RUN_OUT (default build/long_run), LONG_RUN_SEED (default 1), FUZZ_SECONDS (default 300;
# 0 skips the fuzzing). The sequence is kept in <out>/seq and reused for the same minutes and seed.
set -eo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"
minutes="${LONG_RUN_MINUTES:-30}"
build="${LONG_RUN_BUILD:-$root/build/core}"
out="${LONG_RUN_OUT:-$root/build/long_run}"
seed="${LONG_RUN_SEED:-1}"
fuzz_seconds="${FUZZ_SECONDS:-300}"
period_s=5
[[ "$minutes" =~ ^[0-9]+$ && "$minutes" -ge 2 && "$minutes" -le 30 ]] || {
  echo "long_run.sh: LONG_RUN_MINUTES must be an integer in [2, 30]" >&2; exit 2; }
generate="$build/test/sim/vins_sim_generate" run="$build/tools/vins_run"
for exe in "$generate" "$run"; do
  [[ -x "$exe" ]] || { echo "long_run.sh: $exe missing (make build-core)" >&2; exit 2; }
done
mkdir -p "$out"
seq="$out/seq" tag="loop_long seed $seed ${minutes} min"

# 1. The sequence (rendering dominates: about 0.14 s per image, 20 images per second of data).
if [[ "$(cat "$seq/.long_run" 2>/dev/null)" != "$tag" ]]; then
  rm -rf "$seq"
  echo "long_run: generating $tag into $seq"
  nice -n 10 "$generate" --preset loop_long --seed "$seed" --duration $((minutes * 60)) \
    --supersampling 1 --out "$seq" >"$out/generate.log" 2>&1 || { tail "$out/generate.log"; exit 1; }
  echo "$tag" >"$seq/.long_run"
else
  echo "long_run: reusing $seq ($tag)"
fi

# 2. Loop closure on in a copy of the generated config (relative paths resolve against $out).
config="$out/vins_config.yaml"
sed -E 's/^loop_closure:.*/loop_closure: 1/' "$seq/vins_config.yaml" >"$config"
grep -q '^loop_closure: 1' "$config" || echo "loop_closure: 1" >>"$config"

# 3. vins_run, its VmRSS every period_s, with the data time reached (the newest row of
# vins_result_no_loop.csv: its stamp minus the first image's).
rm -rf "$out/run"
mkdir -p "$out/run"
t0_ns=$(awk -F, '!/^#/ && NF >= 2 {print $1; exit}' "$seq/mav0/cam0/data.csv")
samples="$out/rss.csv"
echo "wall_s,data_s,rss_kb,hwm_kb" >"$samples"
start=$(date +%s.%N)
nice -n 10 "$run" --config "$config" --dataset "$seq" --out "$out/run" --no-progress \
  >"$out/run.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null || true' EXIT
while kill -0 "$pid" 2>/dev/null; do
  mem=$(awk '/^VmRSS:/ {r = $2} /^VmHWM:/ {h = $2} END {if (r != "") print r, h}' \
    "/proc/$pid/status" 2>/dev/null || true)
  rss=${mem%% *} hwm=${mem##* }
  if [[ -n "$rss" ]]; then
    t_ns=$(tail -c 2000 "$out/run/vins_result_no_loop.csv" 2>/dev/null |
      awk -F, 'NF >= 8 && $1 ~ /^[0-9]+$/ {t = $1} END {print t}' || true)
    data_s=$(awk -v t="${t_ns:-0}" -v t0="$t0_ns" 'BEGIN {printf "%.1f", (t > 0 ? (t - t0) * 1e-9 : 0)}')
    wall=$(awk -v a="$(date +%s.%N)" -v b="$start" 'BEGIN {printf "%.1f", a - b}')
    echo "$wall,$data_s,$rss,${hwm:-$rss}" >>"$samples"
  fi
  sleep "$period_s"
done
wait "$pid" && run_rc=0 || run_rc=$?
wall_s=$(awk -v a="$(date +%s.%N)" -v b="$start" 'BEGIN {printf "%.0f", a - b}')
[[ $run_rc -eq 0 ]] || { echo "long_run: vins_run exited with $run_rc"; tail "$out/run.log"; }

# 4. Checks, table and report.json.
status=0
python3 - "$samples" "$out/run/summary.json" "$config" "$seq" "$out/report.json" "$minutes" \
  "$run_rc" "$wall_s" <<'EOF' || status=1
import csv, json, math, os, sys

samples_path, summary_path, config_path, seq, report_path, minutes, run_rc, wall_s = sys.argv[1:]
rows = [(float(r["wall_s"]), float(r["data_s"]), int(r["rss_kb"]), int(r["hwm_kb"]))
        for r in csv.DictReader(open(samples_path))]
summary = json.load(open(summary_path)) if os.path.exists(summary_path) else {}

def config_value(key, default):
    for line in open(config_path):
        if line.split(":")[0].strip() == key:
            return float(line.split(":", 1)[1].split("#")[0])
    return default

# RSS after the first minute of data: the first sample at or past 60 s of data.
after_1min = next((r for r in rows if r[1] >= 60.0), None)
end = rows[-1] if rows else None
growth = (end[2] - after_1min[2]) / after_1min[2] if after_1min and end else float("nan")

skip_first = 10  # LoopClosureParams::skip_first (the original's SKIP_FIRST_CNT)
skip_cnt = int(config_value("skip_cnt", 0))
skip_dis = config_value("skip_dis", 0.0)
frames = int(summary.get("frames", 0))
bound = max(0, math.ceil((frames - skip_first) / (skip_cnt + 1)))
path_m = None
if skip_dis > 0:
    gt = os.path.join(seq, "mav0", "state_groundtruth_estimate0", "data.csv")
    pts = [tuple(map(float, l.split(",")[1:4])) for l in open(gt) if l[0] != "#"]
    path_m = sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))
    bound = min(bound, int(path_m / skip_dis) + 1)
keyframes = int(summary.get("loop_keyframes", -1))

# The database's bound: the downsampling rule (LoopClosure) applied to the ground truth.
min_dis = config_value("database_min_dis", 0.3)
min_angle = config_value("database_min_angle", 15.0)
cos_half = math.cos(math.radians(min_angle) / 2.0)
gt_held, last_t = [], None
gt_path = os.path.join(seq, "mav0", "state_groundtruth_estimate0", "data.csv")
for line in open(gt_path):
    if line[0] == "#":
        continue
    f = line.split(",")
    t = int(f[0]) * 1e-9
    if last_t is not None and t - last_t < 0.1:
        continue
    last_t = t
    p, q = tuple(map(float, f[1:4])), tuple(map(float, f[4:8]))
    if not any(math.dist(p, hp) < min_dis and abs(sum(a * b for a, b in zip(q, hq))) > cos_half
               for hp, hq in gt_held):
        gt_held.append((p, q))
held = int(summary.get("loop_keyframes_held", -1))
held_bound = 2 * len(gt_held) + 10

checks = {
    "vins_run_exit_0": int(run_rc) == 0,
    "rss_growth_under_10_percent": bool(after_1min and end and growth < 0.10),
    "failure_resets_0": summary.get("failure_resets", -1) == 0,
    "keyframes_within_bound": 0 <= keyframes <= bound,
    "database_within_explored_space": 0 <= held <= held_bound,
}
data_min = end[1] / 60.0 if end else 0.0
report = {
    "minutes": int(minutes), "wall_s": int(wall_s), "samples": len(rows),
    "rss_after_1min_kb": after_1min[2] if after_1min else None,
    "rss_end_kb": end[2] if end else None,
    "rss_peak_kb": max(r[2] for r in rows) if rows else None,
    # VmHWM: the resident high-water mark, including the moments between samples (a solve).
    "hwm_after_1min_kb": after_1min[3] if after_1min else None,
    "hwm_end_kb": end[3] if end else None,
    "rss_growth": growth,
    "frames": frames, "failure_resets": summary.get("failure_resets"),
    "loop_keyframes": keyframes, "loops": summary.get("loops"),
    "keyframe_bound": bound, "skip_cnt": skip_cnt, "skip_dis_m": skip_dis, "path_m": path_m,
    "loop_keyframes_held": held,
    "loop_keyframes_dropped": summary.get("loop_keyframes_dropped"),
    "loop_detection_bytes": summary.get("loop_detection_bytes"),
    "database_bound": held_bound, "ground_truth_held": len(gt_held),
    "database_min_dis_m": min_dis, "database_min_angle_deg": min_angle,
    # Keyframes come at a steady rate: those added after the 1-minute sample, pro rata.
    "rss_growth_per_keyframe_kb": (end[2] - after_1min[2])
        / max(1.0, keyframes * (end[1] - after_1min[1]) / end[1])
        if after_1min and end and end[1] > 0 else None,
    "checks": checks, "pass": all(checks.values()),
}
json.dump(report, open(report_path, "w"), indent=2)

def kb(v):
    return "-" if v is None else f"{v / 1024:.1f} MB"
print(f"\nlong run: {minutes} min of data ({data_min:.1f} min reached in the samples), "
      f"{wall_s} s wall, {len(rows)} RSS samples")
table = [
    ("RSS after 1 min of data", kb(report["rss_after_1min_kb"]), ""),
    ("RSS at the end", kb(report["rss_end_kb"]), ""),
    ("peak RSS (VmHWM) 1 min / end",
     f"{kb(report['hwm_after_1min_kb'])} / {kb(report['hwm_end_kb'])}", ""),
    ("RSS growth", f"{100 * growth:.1f} %", "< 10 %"),
    ("failure_resets", str(report["failure_resets"]), "0"),
    ("loop_keyframes / loops", f"{keyframes} / {report['loops']}", f"<= {bound}"),
    ("held in the database", str(held), f"<= {held_bound}"),
    ("loop detection memory", kb(summary["loop_detection_bytes"] / 1024)
     if summary.get("loop_detection_bytes") is not None else "-", ""),
]
for name, value, limit in table:
    print(f"  {name:<30} {value:>20}   {limit}")
for name, ok in checks.items():
    print(f"  {'PASS' if ok else 'FAIL'}  {name}")
print(f"report: {report_path}")
sys.exit(0 if report["pass"] else 1)
EOF

# 5. The fuzzers, bounded.
if [[ "$fuzz_seconds" -gt 0 ]]; then
  bash "$root/scripts/fuzz.sh" "$fuzz_seconds" || status=1
fi
[[ $status -eq 0 ]] && echo "long: PASS" || echo "long: FAIL"
exit $status
