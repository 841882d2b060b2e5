"""vins_evaluate.py end to end, through a subprocess like a user runs it."""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

import evaltest_util as U

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
REPORT_KEYS = {"tool", "format_version", "inputs", "options", "association", "path_length_m",
               "ate", "rpe", "plots"}
ASSOCIATION_KEYS = {"max_diff_s", "matched_poses", "start_s", "end_s", "duration_s",
                    "stamp_diff_max_s", "stamp_diff_mean_s", "est", "gt"}
SIDE_KEYS = {"poses", "matched_poses", "unmatched_poses", "unmatched_fraction", "start_s",
             "end_s", "duration_s", "time_before_overlap_s", "time_after_overlap_s"}
INPUT_KEYS = {"path", "format", "time_unit", "poses", "start_s", "end_s", "duration_s", "notes"}
STATS_KEYS = {"rmse", "mean", "median", "std", "min", "max"}
ALIGNMENT_KEYS = {"rotation_matrix", "rotation_rpy_deg", "translation_m", "scale"}
KNOWN_ATE_M = 0.05


def run_cli(*args):
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, U.EVALUATE_PY, *args], capture_output=True, text=True,
                          env=env, timeout=120)


class EndToEndTest(unittest.TestCase):
    """Synthetic 60 s flight: ASL folder as ground truth, a VINS csv as the estimate, moved rigidly
    and carrying a position error of RMS 0.05 m that no alignment removes (SE(3) ATE = 0.05)."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="vins_eval_cli_")
        gt = U.synthetic_gt(num_poses=1200)
        e = U.alignment_orthogonal_error(gt.p_w_b, np.random.default_rng(11), KNOWN_ATE_M)
        est = U.transformed(U.with_positions(gt, gt.p_w_b + e), U.rotation(5.0, -3.0, 120.0),
                            (2.0, -1.0, 0.5))
        cls.gt_dir = os.path.join(cls.tmp, "seq")
        d = os.path.join(cls.gt_dir, "mav0", "state_groundtruth_estimate0")
        os.makedirs(d)
        U.write_euroc_csv(os.path.join(d, "data.csv"), gt)
        cls.est_csv = os.path.join(cls.tmp, "vins_result_no_loop.csv")
        U.write_vins_csv(cls.est_csv, est)
        cls.out = os.path.join(cls.tmp, "out")
        cls.proc = run_cli("--gt", cls.gt_dir, "--est", cls.est_csv, "--out", cls.out,
                           "--rpe-deltas", "1,5,10,1000")
        cls.report = None
        if cls.proc.returncode == 0:
            with open(os.path.join(cls.out, "report.json")) as f:
                cls.report = json.load(f)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_exit_code_and_table(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        self.assertEqual(self.proc.stderr, "")
        for text in ("time overlap", "ATE after alignment", "SE(3)", "Sim(3)", "pos+yaw",
                     "alignment used", "RPE over path length", "skipped delta 1000 m"):
            self.assertIn(text, self.proc.stdout)

    def test_files_written(self):
        for name in ("report.json", "trajectory_top.png", "ate_over_time.png"):
            path = os.path.join(self.out, name)
            self.assertTrue(os.path.isfile(path), path)
        for name in ("trajectory_top.png", "ate_over_time.png"):
            with open(os.path.join(self.out, name), "rb") as f:
                self.assertEqual(f.read(8), PNG_MAGIC)
        self.assertEqual(self.report["plots"],
                         {"trajectory_top": "trajectory_top.png",
                          "ate_over_time": "ate_over_time.png"})

    def test_report_keys(self):
        r = self.report
        self.assertEqual(set(r), REPORT_KEYS)
        self.assertEqual(r["tool"], "vins_evaluate")
        self.assertEqual(set(r["association"]), ASSOCIATION_KEYS)
        self.assertEqual(set(r["association"]["est"]), SIDE_KEYS)
        self.assertEqual(set(r["association"]["gt"]), SIDE_KEYS)
        self.assertEqual(set(r["inputs"]), {"gt", "est"})
        self.assertEqual(set(r["inputs"]["gt"]), INPUT_KEYS)
        self.assertEqual(r["inputs"]["gt"]["format"], "euroc_csv")
        self.assertEqual(r["inputs"]["est"]["format"], "vins_csv")
        self.assertEqual(set(r["ate"]), {"se3", "sim3", "posyaw"})
        for entry in r["ate"].values():
            self.assertEqual(set(entry) - {"notes"}, {"alignment", "position_m", "rotation_deg"})
            self.assertEqual(set(entry["alignment"]), ALIGNMENT_KEYS)
            self.assertEqual(set(entry["position_m"]), STATS_KEYS)
        self.assertEqual(set(r["rpe"]), {"delta_unit", "pairs", "rel_delta_tol", "deltas",
                                         "skipped"})
        for d in r["rpe"]["deltas"]:
            self.assertEqual(set(d), {"delta_m", "pairs", "translation_m", "rotation_deg"})

    def test_report_numbers(self):
        r = self.report
        a = r["association"]
        self.assertEqual(a["matched_poses"], 1200)
        self.assertEqual(a["est"]["unmatched_poses"], 0)
        self.assertAlmostEqual(a["duration_s"], 1199 / U.SYNTH_RATE_HZ, places=5)
        self.assertAlmostEqual(r["ate"]["se3"]["position_m"]["rmse"], KNOWN_ATE_M, delta=1e-6)
        rpy = r["ate"]["se3"]["alignment"]["rotation_rpy_deg"]
        np.testing.assert_allclose(
            rpy, U.rotation(5.0, -3.0, 120.0).inv().as_euler("ZYX", degrees=True)[::-1],
            atol=1e-5)
        self.assertGreater(r["ate"]["posyaw"]["position_m"]["rmse"], 0.1)  # 5 deg of roll left
        self.assertLess(abs(r["ate"]["sim3"]["alignment"]["scale"] - 1.0), 0.01)
        self.assertEqual([d["delta_m"] for d in r["rpe"]["deltas"]], [1.0, 5.0, 10.0])
        self.assertEqual([s["delta_m"] for s in r["rpe"]["skipped"]], [1000.0])
        self.assertEqual(r["options"]["rpe_deltas_m"], [1.0, 5.0, 10.0, 1000.0])

    def test_single_alignment_without_plots(self):
        out = os.path.join(self.tmp, "out_posyaw")
        proc = run_cli("--gt", self.gt_dir, "--est", self.est_csv, "--out", out,
                       "--align", "posyaw", "--no-plots", "--rpe-deltas", "2")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertEqual(sorted(os.listdir(out)), ["report.json"])
        with open(os.path.join(out, "report.json")) as f:
            r = json.load(f)
        self.assertEqual(list(r["ate"]), ["posyaw"])
        self.assertEqual(r["plots"], {})

    def test_lazy_imports(self):
        # Reading files and --no-plots never import matplotlib; --help imports neither it nor evo.
        code = (
            "import sys; sys.path.insert(0, sys.argv[1]); import contextlib, io\n"
            "from vins_eval import cli, readers\n"
            "assert 'evo' not in sys.modules and 'matplotlib' not in sys.modules, 'eager import'\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    rc = cli.main(['--gt', sys.argv[2], '--est', sys.argv[3], '--no-plots',\n"
            "                   '--align', 'se3', '--rpe-deltas', '5'])\n"
            "assert rc == 0, rc\n"
            "assert 'matplotlib' not in sys.modules, 'matplotlib imported without plots'\n"
        )
        proc = subprocess.run([sys.executable, "-c", code, U.SCRIPTS_DIR, self.gt_dir,
                               self.est_csv], capture_output=True, text=True, timeout=120)
        self.assertEqual(proc.returncode, 0, proc.stderr)


class ErrorTest(unittest.TestCase):
    """Bad input: exit code 1 and one line on stderr naming the file and the problem."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="vins_eval_cli_err_")
        cls.gt = os.path.join(cls.tmp, "gt.txt")
        cls.traj = U.synthetic_gt(num_poses=200)
        U.write_tum(cls.gt, cls.traj)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def assertFailsWith(self, est, pattern):
        proc = run_cli("--gt", self.gt, "--est", est, "--no-plots")
        self.assertEqual(proc.returncode, 1, proc.stdout + proc.stderr)
        self.assertEqual(proc.stdout, "")
        lines = proc.stderr.splitlines()
        self.assertEqual(len(lines), 1, proc.stderr)
        self.assertTrue(lines[0].startswith(f"vins_evaluate: error: {est}: "), lines[0])
        self.assertRegex(lines[0], pattern)

    def test_missing_file(self):
        self.assertFailsWith(os.path.join(self.tmp, "missing.csv"), r"no such file")

    def test_garbled_row(self):
        est = os.path.join(self.tmp, "garbled.csv")
        U.write_vins_csv(est, self.traj)
        with open(est) as f:
            lines = f.read().splitlines()
        lines[41] = "\x00\x01garbage,,,"
        with open(est, "w") as f:
            f.write("\n".join(lines) + "\n")
        self.assertFailsWith(est, r"line 42: ")

    def test_no_overlap(self):
        est = os.path.join(self.tmp, "late.csv")
        late = U.make_traj(self.traj.t_s + 3600.0, self.traj.p_w_b, self.traj.q_w_b_wxyz)
        U.write_vins_csv(est, late)
        self.assertFailsWith(est, r"no time overlap with .*gt\.txt")

    def test_fewer_than_three_matches(self):
        est = os.path.join(self.tmp, "two.csv")
        short = U.make_traj(self.traj.t_s[:2], self.traj.p_w_b[:2], self.traj.q_w_b_wxyz[:2])
        U.write_vins_csv(est, short)
        self.assertFailsWith(est, r"only 2 poses matched")

    def test_bad_option_is_a_usage_error(self):
        proc = run_cli("--gt", self.gt, "--est", self.gt, "--rpe-deltas", "1,-5")
        self.assertEqual(proc.returncode, 2)
        self.assertIn("--rpe-deltas", proc.stderr)


class RealDataEndToEndTest(unittest.TestCase):
    """The real V1_01 EuRoC csv against a VINS csv holding it moved rigidly: ATE 0."""

    def test_real_ground_truth(self):
        gt_path = U.require_real_gt()
        gt = U.real_gt()
        with tempfile.TemporaryDirectory(prefix="vins_eval_real_") as tmp:
            est_csv = os.path.join(tmp, "vins_result_loop.csv")
            U.write_vins_csv(est_csv, U.transformed(gt, U.rotation(0, 0, -65.0), (1, 2, 0)),
                             velocity=False, trailing_comma=False)
            out = os.path.join(tmp, "out")
            proc = run_cli("--gt", gt_path, "--est", est_csv, "--out", out, "--align", "se3")
            self.assertEqual(proc.returncode, 0, proc.stderr)
            with open(os.path.join(out, "report.json")) as f:
                r = json.load(f)
            self.assertEqual(r["association"]["matched_poses"], gt.num_poses)
            self.assertLess(r["ate"]["se3"]["position_m"]["rmse"], 1e-6)
            self.assertAlmostEqual(r["ate"]["se3"]["alignment"]["rotation_rpy_deg"][2], 65.0,
                                   places=5)
            for d in r["rpe"]["deltas"]:
                self.assertLess(d["translation_m"]["max"], 1e-6)
            self.assertTrue(os.path.isfile(os.path.join(out, "ate_over_time.png")))


if __name__ == "__main__":
    unittest.main()
