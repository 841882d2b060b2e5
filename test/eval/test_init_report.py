"""scripts/vins_init_report.py: initialization metrics with injected, known errors."""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

import evaltest_util as U

INIT_REPORT_PY = os.path.join(U.SCRIPTS_DIR, "vins_init_report.py")
import vins_init_report as V  # noqa: E402  (evaltest_util puts scripts/ on sys.path)

T0_NS = U.T0_NS
GT_STEP_NS = 5_000_000          # 200 Hz ground truth
MOTION_START_S = 2.0            # stationary before, moving from this sample on
WINDOW = 11
FRAME_STEP_NS = 100_000_000     # 10 Hz window


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_to_quat(R):
    """3x3 rotation -> wxyz (the branch on the largest diagonal term)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def synthetic_gt(duration_s=12.0):
    """Stationary until MOTION_START_S, then moving (speed >= 0.3 m/s) and turning; a slowly
    drifting gyroscope bias. v is the gt's own column (the metrics never differentiate p)."""
    n = int(duration_s * 1e9 / GT_STEP_NS) + 1
    t_ns = T0_NS + np.arange(n, dtype=np.int64) * GT_STEP_NS
    tau = (t_ns - T0_NS) * 1e-9
    moving = tau >= MOTION_START_S
    tm = np.where(moving, tau - MOTION_START_S, 0.0)
    v = np.zeros((n, 3))
    v[moving] = np.stack([0.5 + 0.2 * np.sin(tm[moving]), 0.3 * np.cos(0.7 * tm[moving]),
                          0.1 * np.sin(1.3 * tm[moving])], axis=1)
    p = np.cumsum(v, axis=0) * GT_STEP_NS * 1e-9 + np.array([1.0, -2.0, 1.5])
    yaw = 0.4 * tm
    pitch = 0.15 * np.sin(0.9 * tm)
    roll = 0.1 * np.sin(1.7 * tm) + 0.05
    q = np.array([rot_to_quat(V.rot_z(y) @ ry(pt) @ rx(r))
                  for y, pt, r in zip(yaw, pitch, roll)])
    bg = np.stack([0.002 + 0.0005 * np.sin(0.1 * tau), -0.001 + 0.0 * tau,
                   0.0015 * np.cos(0.05 * tau)], axis=1)
    ba = np.tile([0.02, -0.01, 0.03], (n, 1))
    return {"path": "synthetic", "t_ns": t_ns, "p": p, "q": q, "v": v, "bg": bg, "ba": ba}


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def write_gt_csv(path, gt):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
                "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
                "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n")
        for i in range(len(gt["t_ns"])):
            vals = np.concatenate([gt["p"][i], gt["q"][i], gt["v"][i], gt["bg"][i], gt["ba"][i]])
            f.write(str(int(gt["t_ns"][i])) + "," + ",".join(repr(float(x)) for x in vals) + "\n")


def make_report(gt, init_s=4.5, first_frame_s=1.0, scale=1.0, tilt_deg=0.0, yaw_deg=0.0,
                offset=(0.0, 0.0, 0.0), bg_err=(0.0, 0.0, 0.0), v_err=(0.0, 0.0, 0.0), td_s=0.0,
                optimized=None):
    """A report whose window is the ground truth at 10 Hz ending at init_s, carried into an
    estimated world R_z(yaw) R_x(tilt) (+ offset), its positions scaled by @p scale about the
    first one, its velocities R_z(yaw) (v + v_err) (yaw only: after the yaw alignment the
    velocity error is exactly |v_err|), its gyroscope bias + bg_err. States are stamped td_s
    early (image stamp + td = IMU time, on the gt grid)."""
    t_end = T0_NS + int(round(init_s * 1e9))
    stamps = t_end - FRAME_STEP_NS * np.arange(WINDOW - 1, -1, -1, dtype=np.int64)
    idx = np.searchsorted(gt["t_ns"], stamps)
    assert np.all(gt["t_ns"][idx] == stamps)
    Rz = V.rot_z(math.radians(yaw_deg))
    Rw = Rz @ rx(math.radians(tilt_deg))
    p0 = gt["p"][idx[0]]
    td_ns = int(round(td_s * 1e9))

    def window(scale, Rw, bg_err, v_err):
        states = []
        for i in idx:
            R = Rw @ V.quat_to_rot(gt["q"][i])
            states.append({
                "t_ns": int(gt["t_ns"][i]) - td_ns,
                "p": list(Rw @ (scale * (gt["p"][i] - p0)) + np.asarray(offset)),
                "q_wxyz": list(rot_to_quat(R)),
                "v": list(Rz @ (gt["v"][i] + np.asarray(v_err))),
                "ba": [0.0, 0.0, 0.0],
                "bg": list(gt["bg"][i] + np.asarray(bg_err)),
            })
        return states

    rep = {
        "index": 1, "t_ns": int(stamps[-1]) - td_ns,
        "initializing_since_ns": T0_NS + int(round(first_frame_s * 1e9)) - td_ns,
        "first_frame_ns": T0_NS + int(round(first_frame_s * 1e9)) - td_ns,
        "external": False, "tries": 3, "rejection_counts": {"no_parallax": 2},
        "rejections": [], "scale": 2.5, "td_s": td_s,
        "aligned": window(scale, Rw, bg_err, v_err),
    }
    rep["optimized"] = rep["aligned"] if optimized is None else window(*optimized)
    return rep


def write_report(path, reports):
    with open(path, "w") as f:
        json.dump({"format": V.FORMAT, "initializations": reports}, f)


class MetricsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.gt = synthetic_gt()

    def evaluate(self, **kw):
        return V.evaluate(make_report(self.gt, **kw), self.gt)

    def test_exact_window_has_no_error(self):
        r = self.evaluate()
        w = r["windows"]["aligned"]
        self.assertAlmostEqual(w["scale_error_pct"], 0.0, places=8)
        self.assertLess(w["gravity_deg_max"], 1e-5)
        self.assertLess(w["gyro_bias_err_max"], 1e-12)
        self.assertLess(w["velocity_rms"], 1e-10)
        self.assertLess(w["position_rmse_sim3_m"], 1e-9)

    def test_injected_errors_are_measured(self):
        r = self.evaluate(scale=1.05, tilt_deg=2.0, yaw_deg=70.0, offset=(3.0, -1.0, 0.2),
                          bg_err=(0.003, 0.0, -0.004), v_err=(0.06, 0.0, 0.08))
        w = r["windows"]["aligned"]
        self.assertAlmostEqual(w["scale_error_pct"], 5.0, places=6)
        self.assertAlmostEqual(w["gravity_deg_mean"], 2.0, places=6)
        self.assertAlmostEqual(w["gravity_deg_max"], 2.0, places=6)
        self.assertAlmostEqual(w["gyro_bias_err_max"], 0.005, places=10)
        self.assertAlmostEqual(w["velocity_rms"], 0.1, places=9)
        self.assertAlmostEqual(w["yaw_offset_deg"], -70.0, places=6)

    def test_a_too_small_estimate_is_negative(self):
        w = self.evaluate(scale=0.9)["windows"]["aligned"]
        self.assertAlmostEqual(w["scale_error_pct"], -10.0, places=6)

    def test_errors_do_not_leak_into_other_metrics(self):
        # Scale and world yaw/offset: gravity, bias and velocity stay exact.
        w = self.evaluate(scale=1.3, yaw_deg=-120.0, offset=(5, 5, 5))["windows"]["aligned"]
        self.assertLess(w["gravity_deg_max"], 1e-5)
        self.assertLess(w["velocity_rms"], 1e-9)
        # A world tilt: the Sim(3) absorbs it, the scale stays exact.
        w = self.evaluate(tilt_deg=5.0)["windows"]["aligned"]
        self.assertAlmostEqual(w["scale_error_pct"], 0.0, places=6)
        self.assertAlmostEqual(w["gravity_deg_max"], 5.0, places=6)
        self.assertLess(w["velocity_rms"], 1e-9)

    def test_time_offset_is_applied(self):
        # States stamped 12.5 ms early with td = 12.5 ms: evaluated at the right IMU time.
        w = self.evaluate(td_s=0.0125, bg_err=(0.001, 0, 0))["windows"]["aligned"]
        self.assertLess(w["velocity_rms"], 1e-10)
        self.assertAlmostEqual(w["gyro_bias_err_max"], 0.001, places=10)
        # Ignoring td (claiming 0) evaluates 12.5 ms off: a visible velocity error (negative
        # control: the metric does depend on the stamps).
        rep = make_report(self.gt, td_s=0.0125)
        rep["td_s"] = 0.0
        w = V.evaluate(rep, self.gt)["windows"]["aligned"]
        self.assertGreater(w["velocity_rms"], 1e-4)

    def test_delay_counts_from_motion_or_first_frame(self):
        r = self.evaluate(init_s=4.5, first_frame_s=1.0)
        self.assertEqual(r["motion_start_ns"], T0_NS + int(MOTION_START_S * 1e9))
        self.assertAlmostEqual(r["after_motion_start_s"], 2.5, places=9)
        self.assertAlmostEqual(r["delay_s"], 2.5, places=9)
        self.assertAlmostEqual(r["after_first_frame_s"], 3.5, places=9)
        # Images start after the motion: the delay counts from the first frame.
        r = self.evaluate(init_s=4.5, first_frame_s=3.0)
        self.assertAlmostEqual(r["delay_s"], 1.5, places=9)
        self.assertAlmostEqual(r["after_motion_start_s"], 2.5, places=9)

    def test_umeyama_recovers_a_known_similarity(self):
        rng = np.random.default_rng(3)
        src = rng.normal(size=(20, 3))
        R = U.rotation(10.0, -20.0, 130.0).as_matrix()
        dst = 0.7 * (R @ src.T).T + np.array([1.0, 2.0, 3.0])
        s, R_est, t = V.umeyama_sim3(src, dst)
        self.assertAlmostEqual(s, 0.7, places=10)
        np.testing.assert_allclose(R_est, R, atol=1e-10)
        np.testing.assert_allclose(t, [1.0, 2.0, 3.0], atol=1e-10)

    def test_interpolation_between_samples(self):
        # Linear in p/v/bg, slerp in q: exact on a constant-rate rotation and linear motion.
        t = T0_NS + np.arange(3, dtype=np.int64) * 1_000_000_000
        gt = {"path": "x", "t_ns": t, "p": np.array([[0, 0, 0], [1, 2, 3], [2, 4, 6.0]]),
              "v": np.ones((3, 3)), "bg": np.zeros((3, 3)), "ba": np.zeros((3, 3)),
              "q": np.array([rot_to_quat(V.rot_z(a)) for a in (0.0, 0.8, 1.6)])}
        out = V.interpolate_gt(gt, np.array([t[0] + 250_000_000, t[2]], dtype=np.int64))
        np.testing.assert_allclose(out["p"][0], [0.25, 0.5, 0.75], atol=1e-12)
        np.testing.assert_allclose(V.quat_to_rot(out["q"][0]), V.rot_z(0.2), atol=1e-12)
        np.testing.assert_allclose(out["p"][1], [2, 4, 6], atol=1e-12)
        with self.assertRaises(V.InputError):
            V.interpolate_gt(gt, np.array([t[2] + 1], dtype=np.int64))

    def test_targets(self):
        r = self.evaluate(scale=1.02, tilt_deg=0.5, bg_err=(0.004, 0, 0), v_err=(0.05, 0, 0))
        self.assertEqual(V.check_targets(r, "aligned", V.DEFAULT_TARGETS), [])
        r = self.evaluate(scale=1.04, tilt_deg=1.5)
        missed = [m for m, _, _ in V.check_targets(r, "aligned", V.DEFAULT_TARGETS)]
        self.assertEqual(missed, ["scale_error_pct", "gravity_deg_max"])
        r = self.evaluate(init_s=5.5)  # 3.5 s after the motion start
        missed = [m for m, _, _ in V.check_targets(r, "aligned", V.DEFAULT_TARGETS)]
        self.assertEqual(missed, ["delay_s"])


class CommandLineTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="vins_init_report_")
        cls.gt = synthetic_gt()
        cls.seq = os.path.join(cls.tmp, "seq")
        write_gt_csv(os.path.join(cls.seq, "mav0", "state_groundtruth_estimate0", "data.csv"),
                     cls.gt)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def run_cli(self, *args):
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        return subprocess.run([sys.executable, INIT_REPORT_PY, *args], capture_output=True,
                              text=True, env=env, timeout=60)

    def out_dir(self, name, reports):
        d = os.path.join(self.tmp, name)
        os.makedirs(d, exist_ok=True)
        write_report(os.path.join(d, "initialization.json"), reports)
        return d

    def test_pass_and_fail_with_check(self):
        good = self.out_dir("good", [make_report(self.gt, scale=1.01)])
        res = self.run_cli(good, self.seq, "--check", "--json", os.path.join(good, "r.json"))
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        self.assertIn("aligned", res.stdout)
        with open(os.path.join(good, "r.json")) as f:
            doc = json.load(f)
        self.assertAlmostEqual(doc["windows"]["aligned"]["scale_error_pct"], 1.0, places=6)
        self.assertEqual(doc["missed"], [])

        bad = self.out_dir("bad", [make_report(self.gt, v_err=(0.3, 0, 0))])
        res = self.run_cli(os.path.join(bad, "initialization.json"), self.seq, "--check")
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn("MISSED velocity_rms", res.stdout)
        # Without --check the same input only reports.
        self.assertEqual(self.run_cli(bad, self.seq).returncode, 0)

    def test_window_and_index_selection(self):
        # aligned off by 6 %, optimized exact; a second initialization with a bias error.
        first = make_report(self.gt, scale=1.06, optimized=(1.0, np.eye(3), (0, 0, 0), (0, 0, 0)))
        second = make_report(self.gt, init_s=8.0, bg_err=(0.01, 0, 0))
        second["index"] = 2
        d = self.out_dir("two", [first, second])
        self.assertEqual(self.run_cli(d, self.seq, "--check").returncode, 1)
        self.assertEqual(self.run_cli(d, self.seq, "--check", "--window", "optimized").returncode,
                         0)
        res = self.run_cli(d, self.seq, "--index", "2", "--json", os.path.join(d, "r2.json"))
        self.assertEqual(res.returncode, 0, res.stderr)
        with open(os.path.join(d, "r2.json")) as f:
            doc = json.load(f)
        self.assertAlmostEqual(doc["windows"]["aligned"]["gyro_bias_err_max"], 0.01, places=9)
        self.assertEqual(doc["initializations_in_file"], 2)

    def test_bad_inputs(self):
        never = self.out_dir("never", [])
        res = self.run_cli(never, self.seq)
        self.assertEqual(res.returncode, 2)
        self.assertIn("never initialized", res.stderr)
        res = self.run_cli(os.path.join(self.tmp, "absent.json"), self.seq)
        self.assertEqual(res.returncode, 2)
        self.assertIn("no such file", res.stderr)
        late = self.out_dir("late", [make_report(self.gt, init_s=11.99)])
        res = self.run_cli(late, os.path.join(self.tmp, "nothing_here"))
        self.assertEqual(res.returncode, 2)
        # Window stamps past the ground truth: a clear message, not a crash.
        rep = make_report(self.gt, init_s=11.0)
        for s in rep["aligned"]:
            s["t_ns"] += 5_000_000_000
        d = self.out_dir("outside", [rep])
        res = self.run_cli(d, self.seq)
        self.assertEqual(res.returncode, 2)
        self.assertIn("outside the ground truth", res.stderr)


if __name__ == "__main__":
    unittest.main()
