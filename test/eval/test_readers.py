"""Trajectory readers: VINS csv variants, EuRoC ASL csv and folder, TUM, and bad files."""

import os
import shutil
import sys
import tempfile
import unittest

import numpy as np

import evaltest_util as U
from vins_eval import EvalError
from vins_eval.readers import read_trajectory

STAMP_TOL_S = 1e-6
POS_TOL = 1e-8


class ReaderTestBase(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vins_eval_readers_")
        self.addCleanup(shutil.rmtree, self.tmp)
        self.traj = U.synthetic_gt(num_poses=50)

    def path(self, name):
        return os.path.join(self.tmp, name)

    def write(self, name, text):
        with open(self.path(name), "w") as f:
            f.write(text)
        return self.path(name)

    def assertSameTrajectory(self, got, want):
        self.assertEqual(got.num_poses, want.num_poses)
        np.testing.assert_allclose(got.t_s, want.t_s, rtol=0, atol=STAMP_TOL_S)
        np.testing.assert_allclose(got.p_w_b, want.p_w_b, rtol=0, atol=POS_TOL)
        np.testing.assert_allclose(got.q_w_b_wxyz, want.q_w_b_wxyz, rtol=0, atol=POS_TOL)


class VinsCsvTest(ReaderTestBase):
    def test_ns_double_with_velocity_and_trailing_comma(self):
        path = self.path("vins_result_no_loop.csv")
        U.write_vins_csv(path, self.traj, stamps="ns_double")
        with open(path) as f:
            first = f.readline()
        self.assertRegex(first, r"^\d{19}\.000000000,.*,$")
        got = read_trajectory(path)
        self.assertEqual((got.fmt, got.time_unit), ("vins_csv", "ns"))
        self.assertSameTrajectory(got, self.traj)

    def test_ns_int(self):
        path = self.path("a.csv")
        U.write_vins_csv(path, self.traj, stamps="ns_int")
        got = read_trajectory(path)
        self.assertEqual(got.time_unit, "ns")
        self.assertSameTrajectory(got, self.traj)

    def test_ns_int_is_exact(self):
        # 1403715273262142976 ns must become 1403715273.262142976 s to double precision.
        path = self.write("exact.csv", "1403715273262142976,0,0,0,1,0,0,0\n"
                                       "1403715273312143104,0,0,0,1,0,0,0\n")
        got = read_trajectory(path)
        self.assertEqual(got.t_s[0], 1403715273262142976 / 1_000_000_000)
        self.assertEqual(got.t_s[1], 1403715273312143104 / 1_000_000_000)

    def test_seconds(self):
        path = self.path("s.csv")
        U.write_vins_csv(path, self.traj, stamps="s")
        got = read_trajectory(path)
        self.assertEqual(got.time_unit, "s")
        self.assertSameTrajectory(got, self.traj)

    def test_loop_file_has_eight_columns_no_trailing_comma(self):
        path = self.path("vins_result_loop.csv")
        U.write_vins_csv(path, self.traj, velocity=False, trailing_comma=False)
        got = read_trajectory(path)
        self.assertEqual(got.fmt, "vins_csv")
        self.assertSameTrajectory(got, self.traj)

    def test_small_ns_stamps_are_detected_by_their_step(self):
        # A simulation starting at 0: 0, 50 ms, ... in ns never exceed the magnitude threshold.
        rows = "".join(f"{i * 50_000_000},{i},0,0,1,0,0,0\n" for i in range(40))
        got = read_trajectory(self.write("sim.csv", rows))
        self.assertEqual(got.time_unit, "ns")
        self.assertAlmostEqual(got.t_s[-1], 39 * 0.05)

    def test_time_unit_can_be_forced(self):
        rows = "".join(f"{i * 50_000_000},{i},0,0,1,0,0,0\n" for i in range(5))
        got = read_trajectory(self.write("sim.csv", rows), time_unit="s")
        self.assertEqual(got.time_unit, "s")
        self.assertEqual(got.t_s[1], 50_000_000.0)

    def test_unsorted_and_duplicate_rows_are_fixed_with_notes(self):
        rows = ("3000000000,3,0,0,1,0,0,0\n1000000000,1,0,0,1,0,0,0\n"
                "2000000000,2,0,0,1,0,0,0\n2000000000,9,0,0,1,0,0,0\n")
        got = read_trajectory(self.write("u.csv", rows))
        np.testing.assert_allclose(got.t_s, [1.0, 2.0, 3.0])
        np.testing.assert_allclose(got.p_w_b[:, 0], [1.0, 2.0, 3.0])  # the first row of a stamp
        self.assertEqual(len(got.notes), 2)
        self.assertIn("sorted", got.notes[0])
        self.assertIn("line 4", got.notes[1])

    def test_quaternion_is_normalised(self):
        got = read_trajectory(self.write("q.csv", "1,0,0,0,1.01,0,0,0\n2,0,0,0,0,0,0,0.99\n"
                                                  "3,0,0,0,1,0,0,0\n"))
        np.testing.assert_allclose(np.linalg.norm(got.q_w_b_wxyz, axis=1), 1.0)


class EurocAndTumTest(ReaderTestBase):
    def test_euroc_csv(self):
        path = self.path("data.csv")
        U.write_euroc_csv(path, self.traj)
        got = read_trajectory(path)
        self.assertEqual((got.fmt, got.time_unit), ("euroc_csv", "ns"))
        self.assertSameTrajectory(got, self.traj)

    def test_asl_folder(self):
        d = os.path.join(self.tmp, "V1_01_easy", "mav0", "state_groundtruth_estimate0")
        os.makedirs(d)
        U.write_euroc_csv(os.path.join(d, "data.csv"), self.traj)
        for folder in (os.path.join(self.tmp, "V1_01_easy"),
                       os.path.join(self.tmp, "V1_01_easy", "mav0")):
            got = read_trajectory(folder)
            self.assertEqual(got.path, os.path.join(d, "data.csv"))
            self.assertSameTrajectory(got, self.traj)

    def test_folder_without_ground_truth(self):
        with self.assertRaisesRegex(EvalError, r"holds no mav0/state_groundtruth_estimate0"):
            read_trajectory(self.tmp)

    def test_tum(self):
        path = self.path("traj.txt")
        U.write_tum(path, self.traj)
        got = read_trajectory(path)
        self.assertEqual((got.fmt, got.time_unit), ("tum", "s"))
        self.assertSameTrajectory(got, self.traj)

    def test_real_euroc_csv_and_tum_agree(self):
        csv = read_trajectory(U.require_real_gt(U.V1_01_CSV))
        tum = read_trajectory(U.require_real_gt(U.V1_01_TUM))
        self.assertEqual((csv.fmt, csv.time_unit, csv.num_poses), ("euroc_csv", "ns", 2895))
        self.assertEqual((tum.fmt, tum.time_unit), ("tum", "s"))
        self.assertEqual(tum.num_poses, csv.num_poses)
        self.assertAlmostEqual(csv.t_s[0], 1403715273.262142976, places=6)
        np.testing.assert_allclose(tum.t_s, csv.t_s, atol=2e-5)  # TUM rounds to 10 us
        np.testing.assert_allclose(tum.p_w_b, csv.p_w_b, atol=2e-6)
        # The csv's first row: p = (0.878895, 2.1834, 0.948427), q_wxyz = (0.069433, -0.824237, ..)
        np.testing.assert_allclose(csv.p_w_b[0], [0.878895, 2.1834, 0.948427])
        self.assertAlmostEqual(csv.q_w_b_wxyz[0, 0], 0.069433, places=5)


class BadFileTest(ReaderTestBase):
    def assertFails(self, path, pattern):
        with self.assertRaises(EvalError) as cm:
            read_trajectory(path)
        msg = str(cm.exception)
        self.assertTrue(msg.startswith(path + ": "), msg)
        self.assertNotIn("\n", msg)
        self.assertRegex(msg, pattern)
        return msg

    def test_missing_file(self):
        self.assertFails(self.path("nope.csv"), r"no such file")

    def test_non_numeric_field_names_line(self):
        path = self.path("g.csv")
        U.write_vins_csv(path, self.traj)
        with open(path) as f:
            lines = f.read().splitlines()
        lines[6] = lines[6].replace(",", ",abc", 1)  # line 7
        self.write("g.csv", "\n".join(lines) + "\n")
        self.assertFails(path, r"line 7: column 2 \('abc[-0-9.]*'\) is not a number")

    def test_truncated_last_row(self):
        path = self.path("t.csv")
        U.write_vins_csv(path, self.traj)
        with open(path) as f:
            text = f.read()
        self.write("t.csv", text + "1403715299000000000.000000000,0.1,0.2\n")
        self.assertFails(path, rf"line {self.traj.num_poses + 1}: 3 columns, expected 11")

    def test_too_few_columns(self):
        path = self.write("few.csv", "1,2,3,4\n")
        self.assertFails(path, r"line 1: 4 columns, need at least 8")

    def test_tum_with_wrong_column_count(self):
        path = self.write("few.txt", "# t x y z qx qy qz qw\n1 2 3 4 0 0 0\n")
        self.assertFails(path, r"line 2: 7 columns, a TUM row has 8")

    def test_bad_quaternion(self):
        path = self.write("q.csv", "1,0,0,0,1,0,0,0\n2,0,0,0,3,0,0,0\n")
        self.assertFails(path, r"line 2: quaternion norm 3 is not 1")

    def test_nan(self):
        path = self.write("n.csv", "1,0,0,0,1,0,0,0\n\n2,nan,0,0,1,0,0,0\n")
        self.assertFails(path, r"line 3: column 2 is 'nan'")

    def test_empty_field(self):
        path = self.write("e.csv", "1,0,0,0,1,0,0,0\n2,0,,0,1,0,0,0\n")
        self.assertFails(path, r"line 2: column 3 is empty")

    def test_empty_file(self):
        self.assertFails(self.write("empty.csv", "# only a header\n"), r"no pose rows")

    def test_binary_file(self):
        path = self.path("b.bin")
        with open(path, "wb") as f:
            f.write(bytes(range(256)))
        self.assertFails(path, r"not a text file")

    @unittest.skipIf(sys.platform == "win32" or os.geteuid() == 0, "root can read anything")
    def test_unreadable_file(self):
        path = self.write("locked.csv", "1,0,0,0,1,0,0,0\n")
        os.chmod(path, 0)
        self.assertFails(path, r"cannot read")


if __name__ == "__main__":
    unittest.main()
