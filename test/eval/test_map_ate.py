"""vins_eval.map_ate: a second session evaluated with the first session's alignment.

Two synthetic sessions share one ground-truth frame. Estimates expressed in one common (wrong)
frame must score 0 in the reference's frame; a second estimate in another frame must score its
offset there and 0 with its own alignment.
"""

import os
import tempfile
import unittest

import numpy as np

import evaltest_util as U
from vins_eval import EvalError
from vins_eval.map_ate import ate_in_reference_frame, read_without_first_rows

EXACT_M = 1e-6


def sessions():
    gt = U.synthetic_gt(num_poses=3000)
    ref_gt = U.make_traj(gt.t_s[:1500], gt.p_w_b[:1500], gt.q_w_b_wxyz[:1500], "ref")
    second_gt = U.make_traj(gt.t_s[1500:], gt.p_w_b[1500:], gt.q_w_b_wxyz[1500:], "second")
    return ref_gt, second_gt


class MapAteChecks(unittest.TestCase):
    def setUp(self):
        self.ref_gt, self.gt = sessions()
        self.map_rot = U.rotation(yaw_deg=50.0)
        self.map_t = np.array([1.0, -2.0, 0.3])

    def test_second_session_in_the_map_frame_scores_zero(self):
        for method in ("se3", "posyaw"):
            ref_est = U.transformed(self.ref_gt, self.map_rot, self.map_t)
            est = U.transformed(self.gt, self.map_rot, self.map_t)
            r = ate_in_reference_frame(self.ref_gt, ref_est, self.gt, est, method, 0.01)
            self.assertLess(r["reference"]["position_m"]["rmse"], EXACT_M, method)
            self.assertLess(r["transferred"]["position_m"]["rmse"], EXACT_M, method)
            self.assertLess(r["own"]["position_m"]["rmse"], EXACT_M, method)
            self.assertEqual(r["transferred"]["matched_poses"], self.gt.num_poses)

    def test_second_session_in_another_frame_scores_its_offset(self):
        ref_est = U.transformed(self.ref_gt, self.map_rot, self.map_t)
        # Its own frame: the map frame moved 2 m along x more.
        est = U.transformed(self.gt, self.map_rot, self.map_t + self.map_rot.apply([2.0, 0, 0]))
        r = ate_in_reference_frame(self.ref_gt, ref_est, self.gt, est, "se3", 0.01)
        self.assertAlmostEqual(r["transferred"]["position_m"]["rmse"], 2.0, places=6)
        self.assertAlmostEqual(r["transferred"]["position_m"]["min"], 2.0, places=6)
        self.assertLess(r["own"]["position_m"]["rmse"], EXACT_M)

    def test_dropping_the_loaded_rows_before_sorting(self):
        # A map's rows first, with stamps inside the session's: dropped before the reader sorts.
        est = U.transformed(self.gt, self.map_rot, self.map_t)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "loop.csv")
            U.write_vins_csv(path, U.transformed(self.gt, self.map_rot, [9.0, 9.0, 9.0]),
                             stamps="ns_int")
            with open(path) as f:
                map_rows = f.readlines()[::10]
            U.write_vins_csv(path, est, stamps="ns_int")
            with open(path) as f:
                rows = f.readlines()
            with open(path, "w") as f:
                f.writelines(map_rows + rows)
            got = read_without_first_rows(path, len(map_rows))
            self.assertEqual(got.num_poses, est.num_poses)
            np.testing.assert_allclose(got.p_w_b, est.p_w_b, atol=1e-8)
            with self.assertRaises(EvalError):
                read_without_first_rows(path, len(map_rows) + len(rows))

    def test_command_line(self):
        import vins_map_ate

        ref_est = U.transformed(self.ref_gt, self.map_rot, self.map_t)
        est = U.transformed(self.gt, self.map_rot, self.map_t)
        with tempfile.TemporaryDirectory() as d:
            paths = {k: os.path.join(d, k + ".csv") for k in ("ref_gt", "ref_est", "gt", "est")}
            U.write_euroc_csv(paths["ref_gt"], self.ref_gt)
            U.write_euroc_csv(paths["gt"], self.gt)
            U.write_vins_csv(paths["ref_est"], ref_est, stamps="ns_int")
            # Rows of a loaded map first: the reference's first 50 poses.
            with open(paths["est"], "w") as f:
                with open(paths["ref_est"]) as ref:
                    f.writelines(ref.readlines()[:50])
            tail = os.path.join(d, "tail.csv")
            U.write_vins_csv(tail, est, stamps="ns_int")
            with open(paths["est"], "a") as f, open(tail) as t:
                f.write(t.read())
            out = os.path.join(d, "r.json")
            rc = vins_map_ate.main(["--ref-gt", paths["ref_gt"], "--ref-est", paths["ref_est"],
                                    "--gt", paths["gt"], "--est", paths["est"], "--skip", "50",
                                    "--json", out])
            self.assertEqual(rc, 0)
            import json

            with open(out) as f:
                r = json.load(f)
            self.assertLess(r["transferred"]["position_m"]["rmse"], 1e-5)
            self.assertEqual(r["transferred"]["matched_poses"], self.gt.num_poses)


if __name__ == "__main__":
    unittest.main()
