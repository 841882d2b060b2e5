"""The readable stdout table and report.json.

report.json (format_version 1) keys:

  tool, format_version
  inputs.{gt,est}: path, format ("vins_csv" | "euroc_csv" | "tum"), time_unit ("s" | "ns"),
      poses, start_s, end_s, duration_s, notes (list of strings)
  options: align (list), rpe_deltas_m, max_diff_s, time_unit
  association: max_diff_s, matched_poses, start_s, end_s, duration_s (the time overlap),
      stamp_diff_max_s, stamp_diff_mean_s,
      est / gt: poses, matched_poses, unmatched_poses, unmatched_fraction, start_s, end_s,
          duration_s, time_before_overlap_s, time_after_overlap_s
  path_length_m: gt, est (matched poses, unaligned)
  ate.<se3|sim3|posyaw>:
      alignment: rotation_matrix (3x3), rotation_rpy_deg [roll, pitch, yaw] (R = Rz Ry Rx),
          translation_m [x, y, z], scale          (p_gt ~= scale * R @ p_est + t)
      position_m / rotation_deg: rmse, mean, median, std, min, max
      notes (optional)          -- or {"error": "..."} when the alignment was degenerate
  rpe: delta_unit ("m"), pairs, rel_delta_tol,
      deltas: [{delta_m, pairs, translation_m: {stats}, rotation_deg: {stats}}],
      skipped: [{delta_m, reason}]
  plots: {trajectory_top, ate_over_time} file names in the output folder, or {} with --no-plots
"""

import json
import math
import os

from . import EvalError
from .evaluate import ALIGNMENT_TITLES

FORMAT_VERSION = 1


def input_dict(traj) -> dict:
    return {
        "path": os.path.abspath(traj.path),
        "format": traj.fmt,
        "time_unit": traj.time_unit,
        "poses": traj.num_poses,
        "start_s": float(traj.t_s[0]),
        "end_s": float(traj.t_s[-1]),
        "duration_s": float(traj.t_s[-1] - traj.t_s[0]),
        "notes": list(traj.notes),
    }


def build_report(gt, est, options: dict, result: dict, plots: dict) -> dict:
    report = {
        "tool": "vins_evaluate",
        "format_version": FORMAT_VERSION,
        "inputs": {"gt": input_dict(gt), "est": input_dict(est)},
        "options": options,
    }
    report.update(result)
    report["plots"] = plots
    return report


def write_json(report: dict, out_dir: str) -> str:
    path = os.path.join(out_dir, "report.json")
    try:
        with open(path, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2, allow_nan=True)
            f.write("\n")
    except OSError as e:
        raise EvalError(f"{path}: cannot write ({e.strerror})") from None
    return path


def _z(x, digits):
    """x rounded for display, without the '-0.000' of tiny negatives."""
    return round(x, digits) + 0.0


def _pct(x):
    return f"{100.0 * x:.1f} %"


def format_table(report: dict) -> str:
    """The human-readable summary printed to stdout."""
    lines = []
    add = lines.append
    for key, title in (("gt", "ground truth"), ("est", "estimate")):
        d = report["inputs"][key]
        add(
            f"{title + ':':14s}{d['path']}\n{'':14s}{d['format']}, stamps in {d['time_unit']}, "
            f"{d['poses']} poses, {d['start_s']:.3f} .. {d['end_s']:.3f} s "
            f"({d['duration_s']:.2f} s)"
        )
        for note in d["notes"]:
            add(f"{'':14s}note: {note}")
    a = report["association"]
    add("")
    add(
        f"time overlap: {a['start_s']:.3f} .. {a['end_s']:.3f} s ({a['duration_s']:.2f} s), "
        f"{a['matched_poses']} matched poses (max diff {a['max_diff_s']:g} s, "
        f"largest {a['stamp_diff_max_s'] * 1e3:.2f} ms)"
    )
    for key, title in (("est", "estimate"), ("gt", "ground truth")):
        s = a[key]
        add(
            f"  {title + ':':14s}{s['unmatched_poses']} of {s['poses']} poses unmatched "
            f"({_pct(s['unmatched_fraction'])}); {s['time_before_overlap_s']:.2f} s before, "
            f"{s['time_after_overlap_s']:.2f} s after the overlap"
        )
    pl = report["path_length_m"]
    add(f"  path length of the matched poses: gt {pl['gt']:.2f} m, est {pl['est']:.2f} m")

    add("")
    add("ATE after alignment (position in m; orientation in deg)")
    add(
        f"  {'alignment':18s}{'rmse':>9s}{'mean':>9s}{'median':>9s}{'max':>9s}"
        f"{'rot rmse':>10s}{'rot max':>9s}"
    )
    for method, entry in report["ate"].items():
        title = ALIGNMENT_TITLES[method]
        if "error" in entry:
            add(f"  {title:18s}{entry['error']}")
            continue
        p, r = entry["position_m"], entry["rotation_deg"]
        add(
            f"  {title:18s}{p['rmse']:9.4f}{p['mean']:9.4f}{p['median']:9.4f}{p['max']:9.4f}"
            f"{r['rmse']:10.3f}{r['max']:9.3f}"
        )
    add("")
    add("alignment used: p_gt = s * R(roll, pitch, yaw) * p_est + t")
    add(
        f"  {'alignment':18s}{'roll':>9s}{'pitch':>9s}{'yaw':>9s}   "
        f"{'t_x':>9s}{'t_y':>9s}{'t_z':>9s}{'s':>10s}"
    )
    for method, entry in report["ate"].items():
        if "error" in entry:
            continue
        al = entry["alignment"]
        rpy, t = al["rotation_rpy_deg"], al["translation_m"]
        add(
            f"  {ALIGNMENT_TITLES[method]:18s}"
            + "".join(f"{_z(v, 3):9.3f}" for v in rpy)
            + "   "
            + "".join(f"{_z(v, 4):9.4f}" for v in t)
            + f"{al['scale']:10.6f}"
        )
        for note in entry.get("notes", []):
            add(f"  {'':18s}note: {note}")

    rp = report["rpe"]
    add("")
    add(f"RPE over path length ({rp['pairs']}, unaligned estimate)")
    add(
        f"  {'delta [m]':>9s}{'pairs':>7s}{'t rmse':>9s}{'t mean':>9s}{'t max':>9s}"
        f"{'t/delta':>9s}{'r rmse':>9s}{'r mean':>9s}{'r max':>9s}"
    )
    for e in rp["deltas"]:
        t, r = e["translation_m"], e["rotation_deg"]
        ratio = t["rmse"] / e["delta_m"] if e["delta_m"] > 0 else math.nan
        add(
            f"  {e['delta_m']:9g}{e['pairs']:7d}{t['rmse']:9.4f}{t['mean']:9.4f}{t['max']:9.4f}"
            f"{_pct(ratio):>9s}{r['rmse']:9.3f}{r['mean']:9.3f}{r['max']:9.3f}"
        )
    add(f"  {'':9s}(t: translation in m, r: rotation in deg)")
    for s in rp["skipped"]:
        add(f"  skipped delta {s['delta_m']:g} m: {s['reason']}")
    if report.get("plots"):
        add("")
        add("plots: " + ", ".join(report["plots"].values()))
    return "\n".join(lines)
