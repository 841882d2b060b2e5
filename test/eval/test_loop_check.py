"""vins_eval.loop_check: loop edges made from the ground truth are all true; edges moved by more
than the bounds are counted false; stamps without ground truth are unmatched."""

import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
from scipy.spatial.transform import Rotation

import evaltest_util as U
from vins_eval import EvalError
from vins_eval.loop_check import check_loop_edges, read_loop_edges
from vins_eval.quat import rotation_from_wxyz, wxyz_from_rotation

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts",
                      "vins_loop_check.py")


def true_edges(gt, pairs):
    """Edges T_old_query from the ground truth for index pairs (query, old)."""
    rows = []
    for qi, oi in pairs:
        R = [rotation_from_wxyz(gt.q_w_b_wxyz[i]) for i in (qi, oi)]
        p = R[1].inv().apply(gt.p_w_b[qi] - gt.p_w_b[oi])
        q_wxyz = wxyz_from_rotation(R[1].inv() * R[0])
        rows.append([int(round(gt.t_s[qi] * 1e9)), int(round(gt.t_s[oi] * 1e9)), *p, *q_wxyz])
    return rows


def write(path, rows):
    with open(path, "w") as f:
        f.write("#query_t_ns,old_t_ns,px,py,pz,qw,qx,qy,qz\n")
        for r in rows:
            f.write(f"{r[0]},{r[1]}," + ",".join(f"{v:.12f}" for v in r[2:]) + "\n")


class LoopCheck(unittest.TestCase):
    def setUp(self):
        self.gt = U.synthetic_gt(num_poses=3000)
        self.dir = tempfile.TemporaryDirectory()
        self.rows = true_edges(self.gt, [(2000, 100), (2500, 300), (2900, 1200), (1500, 20)])

    def tearDown(self):
        self.dir.cleanup()

    def check(self, rows, **kw):
        path = os.path.join(self.dir.name, "loop_edges.csv")
        write(path, rows)
        return check_loop_edges(self.gt, read_loop_edges(path), **kw)

    def test_true_edges_are_true(self):
        r = self.check(self.rows)
        self.assertEqual((r["edges"], r["matched"], r["false"]), (4, 4, 0))
        self.assertLess(r["translation_error_m"]["max"], 1e-6)
        self.assertLess(r["rotation_error_deg"]["max"], 1e-6)

    def test_moved_edges_are_false(self):
        rows = [list(r) for r in self.rows]
        rows[1][2] += 0.5  # 0.5 m off
        turned = rotation_from_wxyz(rows[3][5:9]) * Rotation.from_euler("z", 10, degrees=True)
        rows[3][5:9] = list(wxyz_from_rotation(turned))  # 10 deg off
        rows[0][3] += 0.1  # 0.1 m: within the bound
        r = self.check(rows)
        self.assertEqual(r["false"], 2)
        self.assertAlmostEqual(r["translation_error_m"]["max"], 0.5, places=6)
        self.assertEqual({e["query_t_ns"] for e in r["false_edges"]}, {rows[1][0], rows[3][0]})
        self.assertEqual(self.check(rows, max_m=0.05)["false"], 3)

    def test_stamps_without_ground_truth(self):
        rows = [list(r) for r in self.rows]
        rows[0][0] += 1_000_000_000_000  # 1000 s after the ground truth ends
        r = self.check(rows)
        self.assertEqual((r["matched"], r["unmatched"]), (3, 1))
        with self.assertRaises(EvalError):
            self.check([rows[0]])

    def test_malformed_file(self):
        path = os.path.join(self.dir.name, "bad.csv")
        with open(path, "w") as f:
            f.write("1,2,3\n")
        with self.assertRaises(EvalError):
            read_loop_edges(path)

    def test_command_exit_codes(self):
        gt_path = os.path.join(self.dir.name, "gt.csv")
        U.write_euroc_csv(gt_path, self.gt)
        edges = os.path.join(self.dir.name, "loop_edges.csv")
        write(edges, self.rows)
        run = lambda *a: subprocess.run([sys.executable, SCRIPT, "--gt", gt_path, "--edges", edges, *a],
                                        capture_output=True, text=True)
        self.assertEqual(run().returncode, 0)
        rows = [list(r) for r in self.rows]
        rows[1][2] += 0.5
        write(edges, rows)
        r = run()
        self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
        self.assertIn("false (> 0.3 m or > 5.0 deg) 1", r.stdout)
        self.assertEqual(run("--max-false", "1").returncode, 0)


if __name__ == "__main__":
    unittest.main()
