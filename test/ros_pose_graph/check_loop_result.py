#!/usr/bin/python3
"""Checks the pose_graph node's outputs of a run on a generated sequence.

    check_loop_result.py LOOP_CSV NO_LOOP_CSV SEQUENCE_DIR MAP_DIR SUMMARY_LINE [--min-loops N]

- every vins_result_loop.csv row `t_ns,px,py,pz,qw,qx,qy,qz,` parses, stamps strictly increase,
  every stamp is a row of vins_result_no_loop.csv (keyframes are processed frames), quaternions
  are of unit norm (1e-6);
- the row count equals keyframes_added of the node's summary line, loops >= --min-loops;
- the saved map (pose_graph.txt) lists as many keyframes as the csv has rows;
- ATE (RMSE after a yaw + translation alignment, the 4 unobservable DOF) of the loop result and of
  the no-loop result at the same stamps against the ground truth: printed; the loop result may
  not be worse than the no-loop one by more than 10 % + 1 cm.
Exits 1 on a failed check.
"""
import argparse
import math
import os
import re
import sys

import numpy as np


def read_rows(path, ncols):
    rows = []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            fields = line.strip().split(",")
            if fields and fields[-1] == "":
                fields = fields[:-1]
            if len(fields) != ncols:
                raise ValueError(f"{path}:{lineno}: {len(fields)} fields, expected {ncols}")
            rows.append([int(fields[0])] + [float(x) for x in fields[1:]])
    return rows


def read_groundtruth(path):
    t, p = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            fields = line.split(",")
            t.append(int(fields[0]))
            p.append([float(x) for x in fields[1:4]])
    return np.array(t, dtype=np.int64), np.array(p)


def ate_yaw_aligned(p_est, p_gt):
    me, mg = p_est.mean(axis=0), p_gt.mean(axis=0)
    e, g = p_est - me, p_gt - mg
    yaw = math.atan2(np.sum(e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0]),
                     np.sum(e[:, 0] * g[:, 0] + e[:, 1] * g[:, 1]))
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    err = np.linalg.norm(e @ R.T + mg - p_gt, axis=1)
    return math.sqrt(np.mean(err ** 2))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("loop_csv")
    ap.add_argument("no_loop_csv")
    ap.add_argument("sequence_dir")
    ap.add_argument("map_dir")
    ap.add_argument("summary")
    ap.add_argument("--min-loops", type=int, default=1)
    a = ap.parse_args()
    ok = True

    def check(cond, what):
        nonlocal ok
        print(("ok   " if cond else "FAIL ") + what)
        ok = ok and cond

    loop = read_rows(a.loop_csv, 8)
    no_loop = read_rows(a.no_loop_csv, 11)
    check(len(loop) > 0, f"{len(loop)} keyframes in vins_result_loop.csv")
    t_loop = [r[0] for r in loop]
    check(all(b > a_ for a_, b in zip(t_loop, t_loop[1:])), "loop stamps strictly increase")
    q_err = max(abs(math.sqrt(sum(x * x for x in r[4:8])) - 1.0) for r in loop)
    check(q_err < 1e-6, f"unit quaternions (max |norm - 1| {q_err:.1e})")
    no_loop_by_t = {r[0]: r for r in no_loop}
    missing = [t for t in t_loop if t not in no_loop_by_t]
    check(not missing, f"every keyframe stamp is a processed frame ({len(missing)} missing)")

    counts = dict(re.findall(r"(\w+)=(-?\d+)", a.summary))
    check(int(counts.get("keyframes_added", -1)) == len(loop),
          f"keyframes_added {counts.get('keyframes_added')} == csv rows {len(loop)}")
    loops = int(counts.get("loops", 0))
    check(loops >= a.min_loops, f"{loops} loops (at least {a.min_loops})")

    index = os.path.join(a.map_dir, "pose_graph.txt")
    saved = 0
    if os.path.exists(index):
        with open(index) as f:
            saved = sum(1 for line in f if line.strip() and not line.startswith("#"))
    check(saved == len(loop), f"saved map lists {saved} keyframes")

    t_gt, p_gt = read_groundtruth(
        os.path.join(a.sequence_dir, "mav0", "state_groundtruth_estimate0", "data.csv"))
    common = np.array([t for t in t_loop if t in no_loop_by_t], dtype=np.int64)
    hi = np.clip(np.searchsorted(t_gt, common), 1, len(t_gt) - 1)
    idx = np.where(np.abs(t_gt[hi] - common) < np.abs(t_gt[hi - 1] - common), hi, hi - 1)
    near = np.abs(t_gt[idx] - common) < 3_000_000
    check(bool(near.all()), "ground truth within 3 ms of every keyframe stamp")
    if len(common) >= 3 and near.all():
        p_loop = np.array([r[1:4] for r in loop if r[0] in no_loop_by_t])
        p_no = np.array([no_loop_by_t[int(t)][1:4] for t in common])
        ate_loop = ate_yaw_aligned(p_loop, p_gt[idx])
        ate_no = ate_yaw_aligned(p_no, p_gt[idx])
        print(f"ATE over {len(common)} keyframes: loop {ate_loop:.4f} m, no loop {ate_no:.4f} m")
        check(ate_loop <= 1.1 * ate_no + 0.01, "the loop result is not worse than VIO")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
