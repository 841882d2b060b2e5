"""scripts/vins_nees.py on synthetic covariance files with errors drawn from known covariances."""

import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
from scipy.spatial.transform import Rotation

from evaltest_util import SCRIPTS_DIR  # noqa: F401  (puts scripts/ on sys.path)

import vins_nees  # noqa: E402
from vins_eval.quat import wxyz_from_rotation  # noqa: E402

NEES_PY = os.path.join(SCRIPTS_DIR, "vins_nees.py")
T0 = 1_600_000_000_000_000_000


def write_gt(path, t_ns, p, R):
    q = wxyz_from_rotation(Rotation.from_matrix(R))
    with open(path, "w") as f:
        f.write("#timestamp,p_x,p_y,p_z,q_w,q_x,q_y,q_z,v_x,v_y,v_z,bw_x,bw_y,bw_z,ba_x,ba_y,ba_z\n")
        for i, t in enumerate(t_ns):
            row = [t, *p[i], *q[i]] + [0.0] * 9
            f.write(",".join(str(v) for v in row) + "\n")


def make_case(rng, n, cov_scale_true, cov_scale_reported, yaw_offset=0.7, shift=(3.0, -1.0, 0.5),
              diagonal=False):
    """GT on a curve; the estimate = GT in a world turned by yaw_offset and shifted, plus errors
    drawn from cov_scale_true * P at the newest frame; the file reports cov_scale_reported * P."""
    t = T0 + np.arange(n + 20) * 50_000_000
    s = np.arange(n + 20) * 0.05
    p_gt = np.stack([np.cos(s), np.sin(0.7 * s), 0.2 * s], axis=1)
    R_gt = Rotation.from_euler("zyx", np.stack([0.5 * s, 0.1 * np.sin(s), 0.05 * s], axis=1)).as_matrix()
    Rz = Rotation.from_euler("z", yaw_offset).as_matrix()
    A = rng.normal(size=(6, 6))
    P = 1e-4 * (np.diag(np.diag(A @ A.T)) if diagonal else A @ A.T + 6 * np.eye(6))
    L = np.linalg.cholesky(cov_scale_true * P)
    rows = []
    for k in range(n):
        ref, new = k, k + 10
        p_ref_est = Rz @ p_gt[ref] + shift
        R_ref_est = Rz @ R_gt[ref]
        e = L @ rng.normal(size=6)
        p_new_est = Rz @ p_gt[new] + shift + e[:3]
        R_new_est = Rotation.from_rotvec(e[3:]).as_matrix() @ Rz @ R_gt[new]
        q_ref = wxyz_from_rotation(Rotation.from_matrix(R_ref_est))
        q_new = wxyz_from_rotation(Rotation.from_matrix(R_new_est))
        rows.append([t[new], t[ref], *p_ref_est, *q_ref, *p_new_est, *q_new,
                     *(cov_scale_reported * P).reshape(-1)])
    return t, p_gt, R_gt, np.array(rows)


class NeesTest(unittest.TestCase):
    def run_case(self, true_scale, reported_scale):
        rng = np.random.default_rng(5)
        t, p, R, rows = make_case(rng, 800, true_scale, reported_scale)
        with tempfile.TemporaryDirectory() as d:
            gt_path = os.path.join(d, "gt.csv")
            cov_path = os.path.join(d, "pose_covariance.csv")
            write_gt(gt_path, t, p, R)
            np.savetxt(cov_path, rows, delimiter=",", fmt="%.17g")
            gt = vins_nees.GroundTruth(*vins_nees.load_ground_truth(gt_path))
            res = vins_nees.nees_rows(gt, np.loadtxt(cov_path, delimiter=",", ndmin=2))
        self.assertEqual(len(res), 800)
        return float(np.mean(res[:, 1]))

    def test_consistent_covariance_gives_one(self):
        self.assertAlmostEqual(self.run_case(1.0, 1.0), 1.0, delta=0.08)

    def test_overconfident_covariance_is_seen(self):
        self.assertAlmostEqual(self.run_case(4.0, 1.0), 4.0, delta=0.35)

    def test_pessimistic_covariance_is_seen(self):
        self.assertAlmostEqual(self.run_case(1.0, 4.0), 0.25, delta=0.03)

    def test_tilt_and_yaw_are_split(self):
        # Only the tilt (world x, y) is over-confident: the split says so, the yaw stays at 1.
        rng = np.random.default_rng(7)
        t, p, R, rows = make_case(rng, 800, 1.0, 1.0, diagonal=True)
        cov = rows[:, 16:52].reshape(-1, 6, 6)
        cov[:, 3:5, :] /= 3.0
        cov[:, :, 3:5] /= 3.0  # tilt variances reported 9 times too small
        rows[:, 16:52] = cov.reshape(-1, 36)
        with tempfile.TemporaryDirectory() as d:
            gt_path = os.path.join(d, "gt.csv")
            write_gt(gt_path, t, p, R)
            gt = vins_nees.GroundTruth(*vins_nees.load_ground_truth(gt_path))
            res = vins_nees.nees_rows(gt, rows)
        self.assertAlmostEqual(float(np.mean(res[:, 5])), 9.0, delta=0.9)
        self.assertAlmostEqual(float(np.mean(res[:, 6])), 1.0, delta=0.15)
        self.assertAlmostEqual(float(np.mean(res[:, 2])), 1.0, delta=0.1)

    def test_command_line(self):
        rng = np.random.default_rng(9)
        t, p, R, rows = make_case(rng, 100, 1.0, 1.0)
        with tempfile.TemporaryDirectory() as d:
            seq = os.path.join(d, "seq")
            gt_dir = os.path.join(seq, "mav0", "state_groundtruth_estimate0")
            os.makedirs(gt_dir)
            write_gt(os.path.join(gt_dir, "data.csv"), t, p, R)
            cov_path = os.path.join(d, "pose_covariance.csv")
            np.savetxt(cov_path, rows, delimiter=",", fmt="%.17g")
            out = subprocess.run([sys.executable, NEES_PY, "--gt", seq, "--cov", cov_path,
                                  "--json", os.path.join(d, "nees.json")],
                                 capture_output=True, text=True, check=True)
            self.assertIn("NEES per degree of freedom over 100 frames", out.stdout)
            self.assertIn("roll-pitch", out.stdout)
            self.assertTrue(os.path.isfile(os.path.join(d, "nees.json")))
            bad = os.path.join(d, "bad.csv")
            with open(bad, "w") as f:
                f.write("1,2,3\n")
            res = subprocess.run([sys.executable, NEES_PY, "--gt", seq, "--cov", bad],
                                 capture_output=True, text=True)
            self.assertEqual(res.returncode, 2)
            self.assertIn("52 columns", res.stderr)


if __name__ == "__main__":
    unittest.main()
