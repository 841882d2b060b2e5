#!/usr/bin/env python3
"""Consistency of the published pose covariance: NEES against the ground truth.

    vins_nees.py --gt <sequence folder with mav0/ or groundtruth csv> --cov pose_covariance.csv

pose_covariance.csv (vins_run --covariance) holds per solved frame: the newest stamp, the stamp of
the window's oldest frame (the covariance's reference: its position and yaw are held), that
frame's estimated pose, the newest estimated pose and the 6x6 covariance [p_w, theta_w]
(R_true = Exp(theta_w) R_est). The ground truth is aligned to the estimate at the reference frame
(position and yaw, the covariance's gauge); the error of the newest pose is
e = [p_est - p_true, Log(R_est R_true^T)] and NEES = e^T P^-1 e. A consistent covariance gives a
mean NEES per degree of freedom near 1.
"""
import argparse
import json
import os
import sys

import numpy as np


def quat_to_rot(w, x, y, z):
    q = np.array([w, x, y, z], dtype=float)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rot_log(R):
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(c)
    if angle < 1e-12:
        return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(angle))
    return angle * axis


def yaw_only(D):
    yaw = np.arctan2(D[1, 0] - D[0, 1], D[0, 0] + D[1, 1])
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def load_ground_truth(path):
    """EuRoC state_groundtruth_estimate0/data.csv: t_ns, p, q (w x y z), ..."""
    if os.path.isdir(path):
        path = os.path.join(path, "mav0", "state_groundtruth_estimate0", "data.csv")
    gt = np.loadtxt(path, delimiter=",", comments="#")
    return gt[:, 0].astype(np.int64), gt[:, 1:4], gt[:, 4:8]


class GroundTruth:
    def __init__(self, t_ns, p, q):
        self.t = t_ns
        self.p = p
        self.q = q

    def pose(self, t_ns):
        """Linear position and nearest-neighbour-interpolated (slerp-free) rotation at t_ns."""
        if t_ns < self.t[0] or t_ns > self.t[-1]:
            return None
        i = int(np.searchsorted(self.t, t_ns))
        i = min(max(i, 1), len(self.t) - 1)
        t0, t1 = self.t[i - 1], self.t[i]
        a = 0.0 if t1 == t0 else (t_ns - t0) / (t1 - t0)
        p = (1 - a) * self.p[i - 1] + a * self.p[i]
        q0, q1 = self.q[i - 1], self.q[i]
        if np.dot(q0, q1) < 0:
            q1 = -q1
        q = (1 - a) * q0 + a * q1  # normalized lerp: exact enough at 200 Hz
        return quat_to_rot(*q), p


def nees_rows(gt, rows):
    out = []
    for r in rows:
        t_new, t_ref = int(r[0]), int(r[1])
        p_ref, R_ref = r[2:5], quat_to_rot(*r[5:9])
        p_new, R_new = r[9:12], quat_to_rot(*r[12:16])
        P = r[16:52].reshape(6, 6)
        g_ref, g_new = gt.pose(t_ref), gt.pose(t_new)
        if g_ref is None or g_new is None:
            continue
        Rz = yaw_only(R_ref @ g_ref[0].T)
        p_true = Rz @ (g_new[1] - g_ref[1]) + p_ref
        R_true = Rz @ g_new[0]
        e = np.concatenate([p_new - p_true, rot_log(R_new @ R_true.T)])
        try:
            n = float(e @ np.linalg.solve(P, e))
            n_pos = float(e[:3] @ np.linalg.solve(P[:3, :3], e[:3]))
            n_rot = float(e[3:] @ np.linalg.solve(P[3:, 3:], e[3:]))
            # The rotation error is in the world frame: its x, y part is the tilt (what the
            # accelerometer bias and gravity share), its z part the yaw.
            n_tilt = float(e[3:5] @ np.linalg.solve(P[3:5, 3:5], e[3:5]))
        except np.linalg.LinAlgError:
            continue
        n_yaw = float(e[5] * e[5] / P[5, 5])
        out.append((t_new, n / 6.0, n_pos / 3.0, n_rot / 3.0, np.sqrt(np.trace(P[:3, :3])),
                    n_tilt / 2.0, n_yaw))
    return np.array(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gt", required=True, help="sequence folder holding mav0/, or the csv")
    ap.add_argument("--cov", required=True, help="pose_covariance.csv from vins_run --covariance")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    gt = GroundTruth(*load_ground_truth(args.gt))
    rows = np.loadtxt(args.cov, delimiter=",", ndmin=2)
    if rows.size == 0 or rows.shape[1] != 52:
        print(f"vins_nees: {args.cov}: expected 52 columns per row", file=sys.stderr)
        return 2
    res = nees_rows(gt, rows)
    if len(res) == 0:
        print("vins_nees: no row overlaps the ground truth", file=sys.stderr)
        return 2
    fig = {
        "frames": int(len(res)),
        "nees_per_dof": float(np.mean(res[:, 1])),
        "nees_per_dof_median": float(np.median(res[:, 1])),
        "nees_position_per_dof": float(np.mean(res[:, 2])),
        "nees_rotation_per_dof": float(np.mean(res[:, 3])),
        "mean_position_sigma_m": float(np.mean(res[:, 4])),
        "nees_roll_pitch_per_dof": float(np.mean(res[:, 5])),
        "nees_yaw": float(np.mean(res[:, 6])),
    }
    print(f"NEES per degree of freedom over {fig['frames']} frames: mean {fig['nees_per_dof']:.2f} "
          f"(median {fig['nees_per_dof_median']:.2f}; position {fig['nees_position_per_dof']:.2f}, "
          f"rotation {fig['nees_rotation_per_dof']:.2f}: roll-pitch "
          f"{fig['nees_roll_pitch_per_dof']:.2f}, yaw {fig['nees_yaw']:.2f}); mean position sigma "
          f"{fig['mean_position_sigma_m']:.4f} m")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(fig, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
