#!/usr/bin/env python3
"""Evaluates vins' visual-inertial initialization against ground truth.

Usage: vins_init_report.py <initialization.json | run output folder> <gt csv | folder with mav0>
                           [--index N] [--window aligned|optimized] [--json OUT]
                           [--motion-speed 0.2] [--motion-rate 0.2] [--check]
                           [--max-delay 3] [--max-scale-pct 3] [--max-gravity-deg 1]
                           [--max-gyro-bias 0.005] [--max-velocity 0.1]

Inputs: the runner's initialization.json (tools/runner/include/vins/runner/initialization_json.h)
and an EuRoC ASL ground truth (state_groundtruth_estimate0/data.csv: t_ns, p, q_wxyz, v, b_w,
b_a of the body in the world). The ground truth is interpolated at each window state's IMU time
t_ns + td_s (linear in p, v, b_w; slerp in q).

Metrics of one window (both windows of the report are evaluated, "aligned" right after the
visual-inertial alignment and "optimized" after the first optimization; --window picks the one
--check tests):
  scale_error_pct  100 (1/s - 1), s the scale of the Sim(3) (Umeyama) alignment p_gt ~ s R p_est
                   + t of the window positions: positive when the estimate is too large. The
                   window spans ~1 s: the alignment is refused (null) when the ground-truth
                   positions spread less than 1 cm.
  gravity_deg      angle between R_w_b^T e_z of the estimate and of the ground truth at each
                   state (yaw-free: the tilt of the gravity direction seen in the body), mean
                   and max over the window.
  gyro_bias        |b_g,est - b_g,gt| [rad/s] at each state, mean and max.
  velocity         after the yaw alignment R_z(psi) of the estimated world to the ground truth,
                   RMS and max of |R_z(psi) v_est - v_gt| [m/s]. psi comes from the ORIENTATIONS
                   (the least-squares yaw of sum_i R_gt,i R_est,i^T, exact when the estimate
                   differs from the truth by a world yaw and a world tilt), so a position or
                   scale error does not enter it.
  delay_s          initialization time (newest window state) minus max(motion start, first frame
                   the estimator saw); motion start is the first ground-truth sample whose speed
                   exceeds --motion-speed or body rate --motion-rate. Also reported: the time
                   after motion start and after the first frame separately.

Exit status: 0; with --check, 1 when a target is missed; 2 on bad input (one-line message).
"""

import argparse
import json
import math
import os
import sys

import numpy as np

FORMAT = "vins-initialization-1"
GT_RELPATHS = (
    os.path.join("mav0", "state_groundtruth_estimate0", "data.csv"),
    os.path.join("state_groundtruth_estimate0", "data.csv"),
)
#: Ground-truth positions spreading less than this [m] make the Sim(3) scale meaningless.
MIN_SPREAD_M = 0.01
#: The targets --check applies unless a --max-* option changes them.
DEFAULT_TARGETS = {
    "max_delay_s": 3.0,
    "max_scale_pct": 3.0,
    "max_gravity_deg": 1.0,
    "max_gyro_bias": 0.005,
    "max_velocity": 0.1,
}


class InputError(Exception):
    """A user-facing problem with an input file (printed on one line, exit status 2)."""


# ---------------------------------------------------------------------------------------------
# Rotations (Hamilton quaternions, w first)


def quat_to_rot(q):
    """(N, 4) or (4,) unit quaternions wxyz -> (N, 3, 3) or (3, 3) rotation matrices."""
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R[0] if single else R


def slerp(q0, q1, u):
    """Row-wise slerp between (N, 4) quaternions q0 and q1 at fractions u (N,)."""
    q0 = q0 / np.linalg.norm(q0, axis=1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=1, keepdims=True)
    d = np.sum(q0 * q1, axis=1)
    q1 = np.where(d[:, None] < 0, -q1, q1)
    d = np.abs(d)
    out = np.empty_like(q0)
    near = d > 1.0 - 1e-12
    out[near] = q0[near] + u[near, None] * (q1[near] - q0[near])
    far = ~near
    theta = np.arccos(np.clip(d[far], -1.0, 1.0))
    s = np.sin(theta)
    a = np.sin((1.0 - u[far]) * theta) / s
    b = np.sin(u[far] * theta) / s
    out[far] = a[:, None] * q0[far] + b[:, None] * q1[far]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def rot_z(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def best_yaw(M):
    """The angle psi maximizing trace(R_z(psi)^T M) (the yaw closest to M)."""
    return math.atan2(M[1, 0] - M[0, 1], M[0, 0] + M[1, 1])


# ---------------------------------------------------------------------------------------------
# Inputs


def resolve_gt(path):
    if os.path.isdir(path):
        for rel in GT_RELPATHS:
            candidate = os.path.join(path, rel)
            if os.path.isfile(candidate):
                return candidate
        raise InputError(f"{path}: no {GT_RELPATHS[0]} inside")
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    return path


def read_groundtruth(path):
    """EuRoC ASL ground truth -> dict of t_ns (int64), p, q (wxyz), v, bg, ba arrays."""
    path = resolve_gt(path)
    t, rows = [], []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            tok = [x for x in line.split(",") if x.strip() != ""]
            if len(tok) < 17:
                raise InputError(f"{path}:{lineno}: expected 17 columns (t, p, q, v, b_w, b_a), "
                                 f"got {len(tok)}")
            try:
                t.append(int(tok[0]))
                rows.append([float(x) for x in tok[1:17]])
            except ValueError as err:
                raise InputError(f"{path}:{lineno}: {err}") from None
    if len(t) < 2:
        raise InputError(f"{path}: fewer than two ground-truth rows")
    t = np.asarray(t, dtype=np.int64)
    a = np.asarray(rows)
    order = np.argsort(t, kind="stable")
    t, a = t[order], a[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, a = t[keep], a[keep]
    return {"path": path, "t_ns": t, "p": a[:, 0:3], "q": a[:, 3:7], "v": a[:, 7:10],
            "bg": a[:, 10:13], "ba": a[:, 13:16]}


def interpolate_gt(gt, t_ns):
    """Ground truth at the stamps t_ns (int64 array), linear / slerp between samples."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    g = gt["t_ns"]
    if t_ns.min() < g[0] or t_ns.max() > g[-1]:
        raise InputError(f"{gt['path']}: window stamps {t_ns.min()}..{t_ns.max()} ns are outside "
                         f"the ground truth {g[0]}..{g[-1]} ns")
    hi = np.clip(np.searchsorted(g, t_ns, side="left"), 1, len(g) - 1)
    lo = hi - 1
    u = (t_ns - g[lo]).astype(float) / (g[hi] - g[lo]).astype(float)
    exact = g[hi] == t_ns
    u[exact] = 1.0
    out = {}
    for key in ("p", "v", "bg", "ba"):
        out[key] = gt[key][lo] + u[:, None] * (gt[key][hi] - gt[key][lo])
    out["q"] = slerp(gt["q"][lo], gt["q"][hi], u)
    return out


def read_report(path, index=None):
    """initialization.json (or a folder holding it) -> the report of initialization @p index
    (1-based, None: the first one)."""
    if os.path.isdir(path):
        path = os.path.join(path, "initialization.json")
    try:
        with open(path) as f:
            doc = json.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: not JSON ({err})") from None
    if doc.get("format") != FORMAT:
        raise InputError(f"{path}: format {doc.get('format')!r}, expected {FORMAT!r}")
    inits = doc.get("initializations", [])
    if not inits:
        raise InputError(f"{path}: the run never initialized")
    if index is None:
        return inits[0], len(inits)
    for r in inits:
        if r.get("index") == index:
            return r, len(inits)
    raise InputError(f"{path}: no initialization with index {index} (there are {len(inits)})")


def window_arrays(report, name):
    states = report.get(name) or []
    if len(states) < 2:
        return None
    td_ns = int(round(float(report.get("td_s", 0.0)) * 1e9))
    return {
        "t_ns": np.array([int(s["t_ns"]) for s in states], dtype=np.int64) + td_ns,
        "p": np.array([s["p"] for s in states], dtype=float),
        "q": np.array([s["q_wxyz"] for s in states], dtype=float),
        "v": np.array([s["v"] for s in states], dtype=float),
        "bg": np.array([s["bg"] for s in states], dtype=float),
    }


# ---------------------------------------------------------------------------------------------
# Metrics


def umeyama_sim3(src, dst):
    """(s, R, t) minimizing sum |dst - (s R src + t)|^2 (Umeyama 1991)."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    var_s = np.mean(np.sum(xs * xs, axis=1))
    C = xd.T @ xs / len(src)
    U, D, Vt = np.linalg.svd(C)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1.0
    R = U @ S @ Vt
    s = float(np.trace(np.diag(D) @ S) / var_s)
    t = mu_d - s * R @ mu_s
    return s, R, t


def motion_start_ns(gt, speed_thresh, rate_thresh):
    """First ground-truth stamp whose speed or body rate exceeds the thresholds."""
    speed = np.linalg.norm(gt["v"], axis=1)
    R = quat_to_rot(gt["q"])
    dt = np.diff(gt["t_ns"]).astype(float) * 1e-9
    dR = np.einsum("nji,njk->nik", R[:-1], R[1:])  # R_k^T R_{k+1}
    angle = np.arccos(np.clip((np.trace(dR, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    rate = np.concatenate([angle / dt, [0.0]])
    moving = np.nonzero((speed > speed_thresh) | (rate > rate_thresh))[0]
    return int(gt["t_ns"][moving[0]]) if len(moving) else None


def evaluate_window(w, gt):
    """Metrics of one window (see the module doc)."""
    truth = interpolate_gt(gt, w["t_ns"])
    R_est, R_gt = quat_to_rot(w["q"]), quat_to_rot(truth["q"])
    out = {"states": int(len(w["t_ns"]))}
    spread = float(np.sqrt(np.mean(np.sum((truth["p"] - truth["p"].mean(0)) ** 2, axis=1))))
    out["gt_spread_m"] = spread
    if spread >= MIN_SPREAD_M and np.ptp(w["p"], axis=0).max() > 0.0:
        s, R, t = umeyama_sim3(w["p"], truth["p"])
        out["scale_error_pct"] = 100.0 * (1.0 / s - 1.0)
        resid = truth["p"] - (s * (R @ w["p"].T).T + t)
        out["position_rmse_sim3_m"] = float(np.sqrt(np.mean(np.sum(resid ** 2, axis=1))))
    else:
        out["scale_error_pct"] = None
        out["position_rmse_sim3_m"] = None
    ez = np.array([0.0, 0.0, 1.0])
    up_est = R_est.transpose(0, 2, 1) @ ez
    up_gt = R_gt.transpose(0, 2, 1) @ ez
    cosang = np.clip(np.sum(up_est * up_gt, axis=1), -1.0, 1.0)
    grav = np.degrees(np.arccos(cosang))
    out["gravity_deg_mean"] = float(grav.mean())
    out["gravity_deg_max"] = float(grav.max())
    bg = np.linalg.norm(w["bg"] - truth["bg"], axis=1)
    out["gyro_bias_err_mean"] = float(bg.mean())
    out["gyro_bias_err_max"] = float(bg.max())
    out["gyro_bias_gt_norm"] = float(np.linalg.norm(truth["bg"], axis=1).mean())
    psi = best_yaw(np.einsum("nij,nkj->ik", R_gt, R_est))  # sum_i R_gt,i R_est,i^T
    Rz = rot_z(psi)
    dv = np.linalg.norm((Rz @ w["v"].T).T - truth["v"], axis=1)
    out["yaw_offset_deg"] = math.degrees(psi)
    out["velocity_rms"] = float(np.sqrt(np.mean(dv ** 2)))
    out["velocity_max"] = float(dv.max())
    out["speed_gt_mean"] = float(np.linalg.norm(truth["v"], axis=1).mean())
    return out


def evaluate(report, gt, speed_thresh=0.2, rate_thresh=0.2):
    """Everything the command prints, as a dict."""
    td_ns = int(round(float(report.get("td_s", 0.0)) * 1e9))
    t_init = int(report["t_ns"]) + td_ns
    t_first = int(report.get("first_frame_ns", report["t_ns"])) + td_ns
    t_since = int(report.get("initializing_since_ns", t_first - td_ns)) + td_ns
    t_motion = motion_start_ns(gt, speed_thresh, rate_thresh)
    out = {
        "index": report.get("index"),
        "tries": report.get("tries"),
        "rejection_counts": report.get("rejection_counts", {}),
        "scale_reported": report.get("scale"),
        "external": bool(report.get("external", False)),
        "motion_start_ns": t_motion,
        "after_first_frame_s": 1e-9 * (t_init - t_first),
        "after_initializing_since_s": 1e-9 * (t_init - t_since),
        "after_motion_start_s": None if t_motion is None else 1e-9 * (t_init - t_motion),
        "delay_s": 1e-9 * (t_init - (t_first if t_motion is None else max(t_motion, t_first))),
        "windows": {},
    }
    for name in ("aligned", "optimized"):
        w = window_arrays(report, name)
        out["windows"][name] = None if w is None else evaluate_window(w, gt)
    return out


def check_targets(result, window, targets):
    """List of (metric, value, limit) that miss the targets."""
    w = result["windows"].get(window)
    if w is None:
        return [(f"{window} window", None, "present")]
    misses = []

    def test(name, value, limit):
        if value is None or not (abs(value) <= limit):
            misses.append((name, value, limit))

    test("delay_s", result["delay_s"], targets["max_delay_s"])
    test("scale_error_pct", w["scale_error_pct"], targets["max_scale_pct"])
    test("gravity_deg_max", w["gravity_deg_max"], targets["max_gravity_deg"])
    test("gyro_bias_err_max", w["gyro_bias_err_max"], targets["max_gyro_bias"])
    test("velocity_rms", w["velocity_rms"], targets["max_velocity"])
    return misses


def _fmt(x, spec):
    return "-" if x is None else format(x, spec)


def format_table(result):
    lines = [
        f"initialization #{result['index']}: {result['tries']} tries, rejected "
        + (", ".join(f"{k} {v}" for k, v in sorted(result["rejection_counts"].items())) or "none"),
        f"  time: {_fmt(result['delay_s'], '.2f')} s after max(motion start, first frame) "
        f"({_fmt(result['after_motion_start_s'], '.2f')} s after motion start, "
        f"{_fmt(result['after_first_frame_s'], '.2f')} s after the first frame)",
        f"  {'window':<10} {'scale %':>8} {'grav mean':>9} {'grav max':>8} {'bg err':>8} "
        f"{'v rms':>7} {'v max':>7} {'pos rmse':>8}",
    ]
    for name, w in result["windows"].items():
        if w is None:
            lines.append(f"  {name:<10} (absent)")
            continue
        lines.append(
            f"  {name:<10} {_fmt(w['scale_error_pct'], '+8.2f')} {w['gravity_deg_mean']:9.3f} "
            f"{w['gravity_deg_max']:8.3f} {w['gyro_bias_err_max']:8.5f} {w['velocity_rms']:7.3f} "
            f"{w['velocity_max']:7.3f} {_fmt(w['position_rmse_sim3_m'], '8.4f')}")
    lines.append("  (scale %: Sim(3) of the window positions; grav: deg; bg err: rad/s max; "
                 "v: m/s after the yaw alignment)")
    return "\n".join(lines)


def make_parser():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("init_json", help="initialization.json or the run's output folder")
    p.add_argument("gt", help="EuRoC ground-truth csv, or a folder holding mav0/")
    p.add_argument("--index", type=int, default=None,
                   help="which initialization (1-based index; default: the first)")
    p.add_argument("--window", choices=("aligned", "optimized"), default="aligned",
                   help="the window --check tests (default: aligned)")
    p.add_argument("--json", help="also write the result to this file")
    p.add_argument("--motion-speed", type=float, default=0.2, help="motion start: speed [m/s]")
    p.add_argument("--motion-rate", type=float, default=0.2, help="motion start: rate [rad/s]")
    p.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    p.add_argument("--max-delay", type=float, default=DEFAULT_TARGETS["max_delay_s"])
    p.add_argument("--max-scale-pct", type=float, default=DEFAULT_TARGETS["max_scale_pct"])
    p.add_argument("--max-gravity-deg", type=float, default=DEFAULT_TARGETS["max_gravity_deg"])
    p.add_argument("--max-gyro-bias", type=float, default=DEFAULT_TARGETS["max_gyro_bias"])
    p.add_argument("--max-velocity", type=float, default=DEFAULT_TARGETS["max_velocity"])
    return p


def main(argv=None):
    args = make_parser().parse_args(argv)
    try:
        report, count = read_report(args.init_json, args.index)
        gt = read_groundtruth(args.gt)
        result = evaluate(report, gt, args.motion_speed, args.motion_rate)
    except InputError as err:
        print(f"vins_init_report: {err}", file=sys.stderr)
        return 2
    result["initializations_in_file"] = count
    targets = {"max_delay_s": args.max_delay, "max_scale_pct": args.max_scale_pct,
               "max_gravity_deg": args.max_gravity_deg, "max_gyro_bias": args.max_gyro_bias,
               "max_velocity": args.max_velocity}
    misses = check_targets(result, args.window, targets)
    result["targets"] = targets
    result["checked_window"] = args.window
    result["missed"] = [{"metric": m, "value": v, "limit": lim} for m, v, lim in misses]
    print(format_table(result))
    for m, v, lim in misses:
        print(f"  MISSED {m}: {_fmt(v, '.4g') if isinstance(v, float) else v} (limit {lim})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 1 if (args.check and misses) else 0


if __name__ == "__main__":
    sys.exit(main())
