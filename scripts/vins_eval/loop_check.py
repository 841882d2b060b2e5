"""Loop edges against the ground truth: how many of the accepted loops are false.

vins_run writes one row per accepted loop to loop_edges.csv:
  query_t_ns, old_t_ns, px, py, pz, qw, qx, qy, qz
the relative pose T_old_query of the query keyframe's body in the old keyframe's body (the body
is the ground truth's frame: EuRoC's IMU). Each edge is compared with the ground truth's
relative pose at the same two stamps; one further off than max_m or max_deg is false.
"""

import numpy as np

from . import EvalError
from .quat import rotation_from_wxyz


def read_loop_edges(path: str) -> dict:
    """The rows of a loop_edges.csv: query_t_ns, old_t_ns (int64), p (N, 3), q_wxyz (N, 4)."""
    rows = []
    try:
        with open(path) as f:
            for lineno, line in enumerate(f, 1):
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                tok = [t for t in line.split(",") if t.strip()]
                if len(tok) != 9:
                    raise EvalError(f"{path}:{lineno}: expected 9 columns, found {len(tok)}")
                try:
                    rows.append((int(tok[0]), int(tok[1]), *[float(t) for t in tok[2:]]))
                except ValueError:
                    raise EvalError(f"{path}:{lineno}: not a number") from None
    except OSError as e:
        raise EvalError(f"{path}: cannot be read ({e.strerror})") from None
    a = np.array(rows, dtype=object).reshape(-1, 9)
    return {
        "query_t_ns": a[:, 0].astype(np.int64),
        "old_t_ns": a[:, 1].astype(np.int64),
        "p": a[:, 2:5].astype(float),
        "q_wxyz": a[:, 5:9].astype(float),
    }


def _nearest(gt, t_s: float, max_diff_s: float):
    i = int(np.searchsorted(gt.t_s, t_s))
    best = None
    for k in (i - 1, i):
        if 0 <= k < len(gt.t_s) and (best is None or abs(gt.t_s[k] - t_s) < abs(gt.t_s[best] - t_s)):
            best = k
    if best is None or abs(gt.t_s[best] - t_s) > max_diff_s:
        return None
    return rotation_from_wxyz(gt.q_w_b_wxyz[best]), gt.p_w_b[best]


def check_loop_edges(gt, edges: dict, max_m: float = 0.3, max_deg: float = 5.0,
                     max_diff_s: float = 0.003) -> dict:
    """Compares every edge with the ground truth @p gt (a readers.Trajectory). Edges whose stamps
    have no ground truth within @p max_diff_s are counted as unmatched."""
    err_m, err_deg, false_edges = [], [], []
    unmatched = 0
    for k in range(len(edges["query_t_ns"])):
        tq, to = int(edges["query_t_ns"][k]), int(edges["old_t_ns"][k])
        q = _nearest(gt, tq * 1e-9, max_diff_s)
        o = _nearest(gt, to * 1e-9, max_diff_s)
        if q is None or o is None:
            unmatched += 1
            continue
        (R_q, p_q), (R_o, p_o) = q, o
        R_true = R_o.inv() * R_q
        p_true = R_o.inv().apply(p_q - p_o)
        R_est = rotation_from_wxyz(edges["q_wxyz"][k])
        dm = float(np.linalg.norm(edges["p"][k] - p_true))
        ddeg = float(np.degrees((R_true.inv() * R_est).magnitude()))
        err_m.append(dm)
        err_deg.append(ddeg)
        if dm > max_m or ddeg > max_deg:
            false_edges.append({"query_t_ns": tq, "old_t_ns": to, "error_m": dm, "error_deg": ddeg})
    if not err_m and len(edges["query_t_ns"]) > 0:
        raise EvalError("no loop edge has ground truth at its stamps")

    def summary(v):
        return {"median": float(np.median(v)), "max": float(np.max(v))} if v else None

    return {
        "edges": int(len(edges["query_t_ns"])),
        "matched": len(err_m),
        "unmatched": unmatched,
        "false": len(false_edges),
        "false_edges": false_edges,
        "max_m": max_m,
        "max_deg": max_deg,
        "translation_error_m": summary(err_m),
        "rotation_error_deg": summary(err_deg),
    }
