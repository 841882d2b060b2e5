"""ATE / RPE / association of vins_eval against errors known in advance.

Each check runs twice: on the real V1_01 ground truth (skipped, with the reason, when
../shared/data is absent) and on a synthetic flight (always).
"""

import math
import unittest

import numpy as np

import evaltest_util as U
from vins_eval import EvalError
from vins_eval import evaluate as E

EXACT_M = 1e-6  # "ATE = 0" for exact transforms of the ground truth
EXACT_DEG = 1e-6


def ate_of(gt, est, method, max_diff=0.01):
    """(position stats, rotation stats, alignment dict, association info) for one alignment."""
    gt_sync, est_sync, info = E.associate(gt, est, max_diff)
    aligned, alignment, _ = E.align(gt_sync, est_sync, method)
    pos, rot, _ = E.ate(gt_sync, aligned)
    return pos, rot, alignment, info


class MetricChecks:
    """Mixed into a TestCase that provides self.gt (a readers.Trajectory)."""

    gt = None

    def test_rigid_offset_se3_ate_is_zero(self):
        rot = U.rotation(roll_deg=10.0, pitch_deg=-20.0, yaw_deg=70.0)
        t = np.array([3.0, -2.0, 1.5])
        est = U.transformed(self.gt, rot, t)
        pos, rot_err, al, info = ate_of(self.gt, est, "se3")
        self.assertEqual(info["matched_poses"], self.gt.num_poses)
        self.assertLess(pos["rmse"], EXACT_M)
        self.assertLess(pos["max"], EXACT_M)
        self.assertLess(rot_err["max"], EXACT_DEG)
        # The alignment is the inverse of the injected offset: R_a = R^T, t_a = -R^T t.
        r_inv = rot.inv()
        np.testing.assert_allclose(al["rotation_matrix"], r_inv.as_matrix(), atol=1e-9)
        np.testing.assert_allclose(al["translation_m"], -r_inv.apply(t), atol=1e-8)
        self.assertEqual(al["scale"], 1.0)
        # Sim(3) finds the same transform with scale 1.
        pos, _, al, _ = ate_of(self.gt, est, "sim3")
        self.assertLess(pos["rmse"], EXACT_M)
        self.assertAlmostEqual(al["scale"], 1.0, places=9)

    def test_scale_sim3_recovers_it_se3_does_not(self):
        rot = U.rotation(roll_deg=-5.0, pitch_deg=3.0, yaw_deg=-120.0)
        est = U.transformed(self.gt, rot, (0.5, 1.0, -0.3), scale=0.9)
        pos, rot_err, al, _ = ate_of(self.gt, est, "sim3")
        self.assertLess(pos["rmse"], EXACT_M)
        self.assertLess(rot_err["max"], EXACT_DEG)
        self.assertAlmostEqual(al["scale"], 1.0 / 0.9, places=9)
        np.testing.assert_allclose(al["rotation_rpy_deg"],
                                   rot.inv().as_euler("ZYX", degrees=True)[::-1], atol=1e-7)
        pos_se3, _, al_se3, _ = ate_of(self.gt, est, "se3")
        self.assertEqual(al_se3["scale"], 1.0)
        self.assertGreater(pos_se3["rmse"], 0.05)

    def test_yaw_offset_posyaw_ate_is_zero(self):
        yaw_deg = 37.0
        t = np.array([-1.0, 4.0, 0.7])
        est = U.transformed(self.gt, U.rotation(yaw_deg=yaw_deg), t)
        pos, rot_err, al, _ = ate_of(self.gt, est, "posyaw")
        self.assertLess(pos["rmse"], EXACT_M)
        self.assertLess(rot_err["max"], EXACT_DEG)
        roll, pitch, yaw = al["rotation_rpy_deg"]
        self.assertAlmostEqual(yaw, -yaw_deg, places=7)
        self.assertEqual((roll, pitch), (0.0, 0.0))
        self.assertEqual(al["scale"], 1.0)

    def test_roll_offset_is_not_removed_by_posyaw(self):
        # Roll about the centroid, so only the tilt (not a translation) is left for posyaw.
        c = self.gt.p_w_b.mean(axis=0)
        rot = U.rotation(roll_deg=5.0, yaw_deg=20.0)
        est = U.transformed(self.gt, rot, c - rot.apply(c))
        pos, rot_err, _, _ = ate_of(self.gt, est, "posyaw")
        self.assertGreater(pos["rmse"], 0.02)
        self.assertGreater(rot_err["min"], 4.0)  # the 5 deg tilt stays in every orientation
        pos_se3, _, _, _ = ate_of(self.gt, est, "se3")
        self.assertLess(pos_se3["rmse"], EXACT_M)

    def test_gaussian_noise_ate_is_sigma_sqrt3(self):
        sigma = 0.05
        rng = np.random.default_rng(20240601)
        est = U.with_positions(self.gt, self.gt.p_w_b + rng.normal(0.0, sigma, self.gt.p_w_b.shape))
        expected = sigma * math.sqrt(3.0)
        for method in ("se3", "posyaw", "sim3"):
            pos, _, _, _ = ate_of(self.gt, est, method)
            self.assertAlmostEqual(pos["rmse"] / expected, 1.0, delta=0.04, msg=method)

    def test_alignment_orthogonal_error_ate_is_known(self):
        rms = 0.08
        e = U.alignment_orthogonal_error(self.gt.p_w_b, np.random.default_rng(7), rms)
        est = U.with_positions(self.gt, self.gt.p_w_b + e)
        for method in ("se3", "posyaw"):
            pos, _, al, _ = ate_of(self.gt, est, method)
            self.assertAlmostEqual(pos["rmse"], rms, delta=1e-9, msg=method)
            self.assertAlmostEqual(pos["max"], float(np.max(np.linalg.norm(e, axis=1))),
                                   delta=1e-9, msg=method)
            np.testing.assert_allclose(al["rotation_matrix"], np.eye(3), atol=1e-9)
            np.testing.assert_allclose(al["translation_m"], np.zeros(3), atol=1e-9)

    def test_constant_offset_is_removed_by_every_alignment(self):
        d = np.array([0.3, -0.2, 0.1])
        est = U.with_positions(self.gt, self.gt.p_w_b + d)
        for method in E.ALIGNMENTS:
            pos, _, al, _ = ate_of(self.gt, est, method)
            self.assertLess(pos["rmse"], EXACT_M, msg=method)
            np.testing.assert_allclose(al["translation_m"], -d, atol=1e-7, err_msg=method)

    def test_rpe_rigid_offset_is_zero_and_long_delta_skipped(self):
        est = U.transformed(self.gt, U.rotation(3.0, -4.0, 50.0), (1.0, 2.0, 3.0))
        gt_sync, est_sync, _ = E.associate(self.gt, est, 0.01)
        too_long = 10.0 * float(gt_sync.path_length)
        res, skipped = E.rpe(gt_sync, est_sync, [1.0, 5.0, too_long])
        self.assertEqual([r["delta_m"] for r in res], [1.0, 5.0])
        for r in res:
            self.assertGreater(r["pairs"], 100)
            self.assertLess(r["translation_m"]["max"], EXACT_M)
            self.assertLess(r["rotation_deg"]["max"], EXACT_DEG)
        self.assertEqual(len(skipped), 1)
        self.assertEqual(skipped[0]["delta_m"], too_long)
        self.assertIn("longer than", skipped[0]["reason"])

    def test_rpe_position_noise_is_sigma_sqrt6(self):
        # Exact orientations, iid position noise n: the relative translation error of a pair is
        # |n_j - n_i| (rotated), whose RMS is sigma * sqrt(6); rotation error is zero.
        sigma = 0.02
        rng = np.random.default_rng(99)
        est = U.with_positions(self.gt, self.gt.p_w_b + rng.normal(0.0, sigma, self.gt.p_w_b.shape))
        gt_sync, est_sync, _ = E.associate(self.gt, est, 0.01)
        res, skipped = E.rpe(gt_sync, est_sync, [1.0])
        self.assertEqual(skipped, [])
        self.assertAlmostEqual(res[0]["translation_m"]["rmse"] / (sigma * math.sqrt(6.0)), 1.0,
                               delta=0.06)
        self.assertLess(res[0]["rotation_deg"]["max"], EXACT_DEG)

    def test_rpe_scale_error_is_bounded_by_delta(self):
        # Scale 0.9, exact orientations: each pair's error is 0.1 * its chord <= 0.1 * 1.1 delta.
        est = U.transformed(self.gt, U.rotation(), (0.0, 0.0, 0.0), scale=0.9)
        gt_sync, est_sync, _ = E.associate(self.gt, est, 0.01)
        res, _ = E.rpe(gt_sync, est_sync, [2.0])
        t = res[0]["translation_m"]
        self.assertGreater(t["mean"], 0.05 * 2.0)  # chords are not much shorter than the path
        self.assertLessEqual(t["max"], 0.1 * 2.0 * (1.0 + E.RPE_REL_DELTA_TOL) + 1e-9)
        self.assertLess(res[0]["rotation_deg"]["max"], EXACT_DEG)

    def test_association_reports_unmatched_and_overlap(self):
        n_cut = 100
        gt = U.make_traj(self.gt.t_s[n_cut:], self.gt.p_w_b[n_cut:], self.gt.q_w_b_wxyz[n_cut:])
        est = self.gt  # starts n_cut poses before the ground truth
        _, _, info = E.associate(gt, est, 0.01)
        self.assertEqual(info["matched_poses"], self.gt.num_poses - n_cut)
        self.assertEqual(info["est"]["unmatched_poses"], n_cut)
        self.assertAlmostEqual(info["est"]["unmatched_fraction"], n_cut / self.gt.num_poses)
        self.assertAlmostEqual(info["est"]["time_before_overlap_s"],
                               self.gt.t_s[n_cut] - self.gt.t_s[0], places=6)
        self.assertEqual(info["gt"]["unmatched_poses"], 0)
        self.assertAlmostEqual(info["start_s"], self.gt.t_s[n_cut])
        self.assertAlmostEqual(info["end_s"], self.gt.t_s[-1])

    def test_small_stamp_offset_still_matches(self):
        est = U.make_traj(self.gt.t_s + 0.003, self.gt.p_w_b, self.gt.q_w_b_wxyz)
        _, _, info = E.associate(self.gt, est, 0.01)
        self.assertEqual(info["matched_poses"], self.gt.num_poses)
        self.assertAlmostEqual(info["stamp_diff_max_s"], 0.003, places=5)

    def test_stamps_between_poses_give_a_clear_error(self):
        # 20 Hz stamps shifted by half a period: overlap, but nothing within 10 ms.
        step = float(np.median(np.diff(self.gt.t_s)))
        est = U.make_traj(self.gt.t_s + 0.5 * step, self.gt.p_w_b, self.gt.q_w_b_wxyz)
        with self.assertRaisesRegex(EvalError, r"no stamp within 0\.01 s"):
            E.associate(self.gt, est, 0.01)

    def test_no_overlap_is_a_clear_error(self):
        est = U.make_traj(self.gt.t_s + 1000.0, self.gt.p_w_b, self.gt.q_w_b_wxyz, "late.csv")
        with self.assertRaisesRegex(EvalError, r"^late\.csv: no time overlap"):
            E.associate(self.gt, est, 0.01)

    def test_fewer_than_three_matches_is_a_clear_error(self):
        est = U.make_traj(self.gt.t_s[:2], self.gt.p_w_b[:2], self.gt.q_w_b_wxyz[:2], "two.csv")
        with self.assertRaisesRegex(EvalError, r"^two\.csv: only 2 poses matched"):
            E.associate(self.gt, est, 0.01)


class RealGroundTruthTest(MetricChecks, unittest.TestCase):
    """On EuRoC V1_01_easy ground truth (2895 poses at 20 Hz, 58 m)."""

    @classmethod
    def setUpClass(cls):
        cls.gt = U.real_gt()


class SyntheticTest(MetricChecks, unittest.TestCase):
    """On a synthetic 150 s flight (3000 poses at 20 Hz)."""

    @classmethod
    def setUpClass(cls):
        cls.gt = U.synthetic_gt()


class PosYawClosedFormTest(unittest.TestCase):
    def test_matches_brute_force_yaw_search(self):
        rng = np.random.default_rng(3)
        p_gt = rng.normal(0.0, 2.0, (200, 3))
        p_est = U.rotation(roll_deg=2.0, yaw_deg=-140.0).apply(p_gt) + rng.normal(0, 0.1, (200, 3))
        r, t, degenerate = E.posyaw_alignment(p_est, p_gt)
        self.assertFalse(degenerate)

        def cost(yaw):
            c, s = math.cos(yaw), math.sin(yaw)
            rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
            a = p_est @ rz.T
            tt = p_gt.mean(axis=0) - a.mean(axis=0)
            return float(np.sum((a + tt - p_gt) ** 2))

        yaws = np.linspace(-math.pi, math.pi, 20001)
        best = yaws[int(np.argmin([cost(y) for y in yaws]))]
        yaw = math.atan2(r[1, 0], r[0, 0])
        self.assertAlmostEqual(yaw, best, delta=2 * math.pi / 20000)
        self.assertLessEqual(cost(yaw), cost(best) + 1e-9)
        np.testing.assert_allclose(r[2], [0, 0, 1])

    def test_vertical_only_motion_is_flagged(self):
        p = np.zeros((10, 3))
        p[:, 2] = np.arange(10.0)
        _, _, degenerate = E.posyaw_alignment(p, p + 1.0)
        self.assertTrue(degenerate)


class DegenerateMotionTest(unittest.TestCase):
    def test_straight_line_fails_umeyama_but_not_posyaw(self):
        n = 200
        t = U.T0_NS * 1e-9 + 0.05 * np.arange(n)
        p = np.zeros((n, 3))
        p[:, 0] = 0.02 * np.arange(n)
        q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        gt = U.make_traj(t, p, q, "line_gt.csv")
        est = U.transformed(gt, U.rotation(yaw_deg=30.0), (1.0, 0.0, 0.0))
        result, _ = E.evaluate(gt, est, list(E.ALIGNMENTS), [1.0], 0.01)
        for method in ("se3", "sim3"):
            self.assertIn("alignment impossible", result["ate"][method]["error"])
        self.assertLess(result["ate"]["posyaw"]["position_m"]["rmse"], EXACT_M)


if __name__ == "__main__":
    unittest.main()
