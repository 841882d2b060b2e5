#!/usr/bin/python3
"""Checks the node's vins_result_no_loop.csv against the ground truth of a generated sequence.

    check_result.py RESULT_CSV SEQUENCE_DIR COUNTS_JSON [--max-ate M] [--min-rows N]

- every row `t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz,` parses, stamps strictly increase;
- every quaternion is of unit norm (within 1e-6);
- ATE (RMSE of positions) after a yaw + translation alignment (4 DoF, the unobservable ones of
  VIO) to mav0/state_groundtruth_estimate0/data.csv is below --max-ate;
- from COUNTS_JSON (count_topics.py): odometry seen, imu_propagate finite and of unit norm, and
  published for (nearly) every IMU sample after the first one.
Prints the numbers, exits 1 on a failed check.
"""
import argparse
import json
import math
import sys

import numpy as np


def read_result(path):
    rows = []
    with open(path) as f:
        for lineno, line in enumerate(f, 1):
            fields = line.strip().split(",")
            if fields and fields[-1] == "":
                fields = fields[:-1]
            if len(fields) != 11:
                raise ValueError(f"{path}:{lineno}: {len(fields)} fields, expected 11")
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
    """RMSE after the yaw rotation and translation that best map p_est onto p_gt."""
    me, mg = p_est.mean(axis=0), p_gt.mean(axis=0)
    e, g = p_est - me, p_gt - mg
    yaw = math.atan2(np.sum(e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0]),
                     np.sum(e[:, 0] * g[:, 0] + e[:, 1] * g[:, 1]))
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    aligned = e @ R.T + mg
    err = np.linalg.norm(aligned - p_gt, axis=1)
    return math.sqrt(np.mean(err ** 2)), math.degrees(yaw)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("result")
    ap.add_argument("sequence")
    ap.add_argument("counts")
    ap.add_argument("--max-ate", type=float, default=0.1)
    ap.add_argument("--min-rows", type=int, default=20)
    a = ap.parse_args()
    failures = []

    rows = read_result(a.result)
    print(f"result: {len(rows)} rows")
    if len(rows) < a.min_rows:
        failures.append(f"only {len(rows)} rows (< {a.min_rows})")
    if rows:
        r = np.array([row[1:] for row in rows])
        t = np.array([row[0] for row in rows], dtype=np.int64)
        if np.any(np.diff(t) <= 0):
            failures.append("result stamps do not strictly increase")
        qerr = np.max(np.abs(np.linalg.norm(r[:, 3:7], axis=1) - 1.0))
        print(f"max | |q| - 1 | in the result: {qerr:.3g}")
        if not np.all(np.isfinite(r)) or qerr > 1e-6:
            failures.append(f"non-finite value or non-unit quaternion (max err {qerr:.3g})")
        gt_t, gt_p = read_groundtruth(f"{a.sequence}/mav0/state_groundtruth_estimate0/data.csv")
        idx = np.searchsorted(gt_t, t)
        idx = np.clip(idx, 1, len(gt_t) - 1)
        nearer = np.where(np.abs(gt_t[idx - 1] - t) <= np.abs(gt_t[idx] - t), idx - 1, idx)
        ok = np.abs(gt_t[nearer] - t) <= 2_500_000  # within 2.5 ms
        if np.count_nonzero(ok) < len(t):
            failures.append(f"{len(t) - np.count_nonzero(ok)} result stamps have no ground truth")
        if np.count_nonzero(ok) >= 3:
            ate, yaw = ate_yaw_aligned(r[ok, 0:3], gt_p[nearer[ok]])
            print(f"ATE (yaw + position aligned): {ate:.4f} m over {np.count_nonzero(ok)} poses "
                  f"(alignment yaw {yaw:.2f} deg)")
            if not ate < a.max_ate:
                failures.append(f"ATE {ate:.4f} m >= {a.max_ate} m")

    with open(a.counts) as f:
        counts = json.load(f)
    odom = counts["/vins_estimator/odometry"]
    prop = counts["/vins_estimator/imu_propagate"]
    imu = counts["/imu0"]
    print(f"messages seen: odometry {odom['count']}, imu_propagate {prop['count']}, "
          f"/imu0 {imu['count']}, path {counts['/vins_estimator/path']['count']}, "
          f"camera_pose {counts['/vins_estimator/camera_pose']['count']}, "
          f"point_cloud {counts['/vins_estimator/point_cloud']['count']} "
          f"({counts['/vins_estimator/point_cloud']['points']} points), "
          f"keyframe_pose {counts['/vins_estimator/keyframe_pose']['count']}, "
          f"keyframe_point {counts['/vins_estimator/keyframe_point']['count']}, "
          f"extrinsic {counts['/vins_estimator/extrinsic']['count']}")
    if odom["count"] == 0:
        failures.append("no /vins_estimator/odometry message seen")
    if abs(odom["count"] - len(rows)) > 2:
        failures.append(f"{odom['count']} odometry messages but {len(rows)} result rows")
    for name in ("camera_pose", "point_cloud", "history_cloud", "path", "extrinsic",
                 "keyframe_pose", "keyframe_point", "relocalization_path", "key_poses",
                 "camera_pose_visual"):
        if counts["/vins_estimator/" + name]["count"] == 0:
            failures.append(f"no /vins_estimator/{name} message seen")
    if prop["count"] == 0:
        failures.append("no imu_propagate message seen")
    else:
        if not prop["finite"] or prop["max_q_err"] > 1e-6 or not prop["increasing"]:
            failures.append(f"imu_propagate: finite {prop['finite']}, max |q| error "
                            f"{prop['max_q_err']:.3g}, increasing stamps {prop['increasing']}")
        if rows and prop["first_ns"] < rows[0][0]:
            failures.append("imu_propagate published before the first tracked frame")
        # IMU samples of the sequence from the first propagated one to the last one seen.
        imu_t = []
        with open(f"{a.sequence}/mav0/imu0/data.csv") as f:
            for line in f:
                if not line.startswith("#") and line.strip():
                    imu_t.append(int(line.split(",")[0]))
        imu_t = np.array(imu_t, dtype=np.int64)
        expected = np.count_nonzero((imu_t >= prop["first_ns"]) & (imu_t <= prop["last_ns"]))
        ratio = prop["count"] / max(expected, 1)
        span = 1e-9 * (prop["last_ns"] - prop["first_ns"])
        print(f"imu_propagate: {prop['count']} messages over {span:.2f} s of data "
              f"({prop['count'] / max(span, 1e-9):.1f} Hz), {ratio:.3f} of the IMU samples in that "
              f"span (IMU {expected / max(span, 1e-9):.1f} Hz)")
        if ratio < 0.95:
            failures.append(f"imu_propagate covers only {ratio:.3f} of the IMU samples")
        lat = counts.get("imu_propagate_latency", {"count": 0})
        if lat["count"]:
            # Reported, not asserted (wall time on a shared machine): vins_propagate_bench
            # measures the node's own cost.
            print(f"imu_propagate latency after /imu0 (this process's receive times): median "
                  f"{lat['median_ms']:.3f} ms, 95th {lat['p95_ms']:.3f} ms over {lat['count']}")
    print(f"odometry with a pose covariance: {odom.get('with_covariance', 0)} of {odom['count']}")
    if odom["count"] and odom.get("with_covariance", 0) < 0.9 * odom["count"]:
        failures.append(f"only {odom.get('with_covariance', 0)} of {odom['count']} odometry "
                        "messages carry a pose covariance")

    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
