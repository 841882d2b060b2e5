"""scripts/vins_config_from_kalibr.py: Kalibr files in, a vins config out, read back by the C++.

Every case writes its Kalibr files in the layout of Kalibr's documentation (wiki "YAML formats":
camchain-imucam cam0: {T_cam_imu, cam_overlaps, camera_model, distortion_coeffs, distortion_model,
intrinsics, resolution, rostopic, timeshift_cam_imu}; imu.yaml: {accelerometer_noise_density,
accelerometer_random_walk, gyroscope_noise_density, gyroscope_random_walk, rostopic,
update_rate}), converts them with the script, and checks the values that vins_config_check
(the project's config reader, as the nodes and vins_run read a config) prints.

Environment: VINS_CONFIG_CHECK (required), VINS_RUN and VINS_SIM_GENERATE (the sequence case).
"""

import json
import math
import os
import re
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import yaml

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPTS_DIR = os.path.join(REPO_ROOT, "scripts")
CONVERTER = os.path.join(SCRIPTS_DIR, "vins_config_from_kalibr.py")
EVALUATE = os.path.join(SCRIPTS_DIR, "vins_evaluate.py")
sys.path.insert(0, SCRIPTS_DIR)

import vins_config_from_kalibr as converter  # noqa: E402

#: EuRoC's ADIS16448 (mav0/imu0/sensor.yaml), which vins_sim_generate simulates by default.
ADIS16448 = {
    "accelerometer_noise_density": 2.0e-3,
    "accelerometer_random_walk": 3.0e-3,
    "gyroscope_noise_density": 1.6968e-04,
    "gyroscope_random_walk": 1.9393e-05,
    "update_rate": 200.0,
}


def tool(env_name):
    path = os.environ.get(env_name)
    if not path or not os.access(path, os.X_OK):
        raise unittest.SkipTest(f"{env_name} is not set to an executable (ctest sets it)")
    return path


def rot(axis, angle_rad):
    """Rotation matrix about a unit axis (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1 - math.cos(angle_rad)) * K @ K


def flow(values):
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def camchain_text(cam):
    """One camera of a camchain-imucam file, keys in the order and layout Kalibr writes them."""
    lines = ["cam0:"]
    if "T_cam_imu" in cam:
        lines.append("  T_cam_imu:")
        lines += [f"  - {flow(row)}" for row in np.asarray(cam["T_cam_imu"])]
    lines.append("  cam_overlaps: []")
    lines.append(f"  camera_model: {cam['camera_model']}")
    if "distortion_coeffs" in cam:
        lines.append(f"  distortion_coeffs: {flow(cam['distortion_coeffs'])}")
    lines.append(f"  distortion_model: {cam['distortion_model']}")
    lines.append(f"  intrinsics: {flow(cam['intrinsics'])}")
    lines.append(f"  resolution: [{cam['resolution'][0]}, {cam['resolution'][1]}]")
    lines.append(f"  rostopic: {cam.get('rostopic', '/cam0/image_raw')}")
    if "timeshift_cam_imu" in cam:
        lines.append(f"  timeshift_cam_imu: {cam['timeshift_cam_imu']!r}")
    return "\n".join(lines) + "\n"


def imu_text(noise, topic="/imu0"):
    return (
        f"#Accelerometers\naccelerometer_noise_density: {noise['accelerometer_noise_density']!r}"
        f"   #Noise density (continuous-time)\n"
        f"accelerometer_random_walk:   {noise['accelerometer_random_walk']!r}"
        f"   #Bias random walk\n\n#Gyroscopes\n"
        f"gyroscope_noise_density:     {noise['gyroscope_noise_density']!r}"
        f"   #Noise density (continuous-time)\n"
        f"gyroscope_random_walk:       {noise['gyroscope_random_walk']!r}"
        f"   #Bias random walk\n\n"
        f"rostopic:                    {topic}      #the IMU ROS topic\n"
        f"update_rate:                 {noise['update_rate']!r}      #Hz (for discretization "
        f"of the values above)\n")


def pinhole_cam(**extra):
    cam = {
        "camera_model": "pinhole",
        "distortion_model": "radtan",
        "intrinsics": [458.654, 457.296, 367.215, 248.375],
        "distortion_coeffs": [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
        "resolution": [752, 480],
        "T_cam_imu": np.eye(4),
        "timeshift_cam_imu": 0.0,
    }
    cam.update(extra)
    return cam


def parse_config_check(text):
    """vins_config_check's printout: {'camera': {key: str}, 'tracker': ..., 'estimator': {key:
    [tokens]}} (a continued row, e.g. of extrinsicRotation, adds to the key before it)."""
    out = {"camera": {}, "tracker": {}, "estimator": {}, "pose_graph": {}}
    section, last_key = None, None
    for line in text.splitlines():
        if line.startswith("camera ("):
            section = "camera"
            continue
        for name, head in (("tracker", "feature_tracker parameters"),
                           ("estimator", "vins_estimator parameters"),
                           ("pose_graph", "pose_graph parameters")):
            if line.startswith(head):
                section = name
                break
        else:
            if section == "camera" and ": " in line:
                key, value = line.split(": ", 1)
                out["camera"][key.strip()] = value.strip()
            elif section in ("tracker", "estimator", "pose_graph") and line.startswith("  "):
                m = re.match(r"^  (\S+)\s+(.*)$", line)
                if m and not line.startswith("   "):
                    last_key = m.group(1)
                    out[section][last_key] = m.group(2).replace(",", " ").split()
                elif last_key is not None:
                    out[section][last_key] += line.replace(",", " ").split()
    return out


class ConverterCase(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="vins_kalibr_")
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def convert(self, cam, imu=ADIS16448, extra_args=(), expect_ok=True, imu_topic="/imu0"):
        camchain = os.path.join(self.dir, "camchain-imucam.yaml")
        with open(camchain, "w") as f:
            f.write(camchain_text(cam))
        args = [sys.executable, CONVERTER, "--camchain", camchain, "--force"]
        if imu is not None:
            imu_path = os.path.join(self.dir, "imu.yaml")
            with open(imu_path, "w") as f:
                f.write(imu_text(imu, imu_topic))
            args += ["--imu", imu_path]
        out = os.path.join(self.dir, "vins_config.yaml")
        if os.path.exists(out):
            os.remove(out)
        r = subprocess.run(args + ["--out", out] + list(extra_args), capture_output=True,
                           text=True)
        if expect_ok:
            self.assertEqual(r.returncode, 0, r.stderr)
        return r, out

    def check(self, config):
        r = subprocess.run([tool("VINS_CONFIG_CHECK"), config], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        return parse_config_check(r.stdout)

    def estimator_values(self, printed, key):
        return [float(v) for v in printed["estimator"][key] if v not in ("m", "s")]


class NoiseConversion(unittest.TestCase):
    """acc_n = F sigma_c sqrt(2 rate), acc_w = F sigma_w sqrt(rate): the numbers."""

    def test_adis16448_at_200hz_gives_the_readmes_consistent_values(self):
        n = converter.noise_from_kalibr(ADIS16448, 1.0)
        # sqrt(2 x 200) = 20, sqrt(200) = 14.142...
        self.assertAlmostEqual(n["acc_n"][0], 0.040, places=12)
        self.assertAlmostEqual(n["gyr_n"][0], 0.0033936, places=12)
        self.assertAlmostEqual(n["acc_w"][0], 3.0e-3 * math.sqrt(200.0), places=12)
        self.assertAlmostEqual(n["acc_w"][0], 0.0424264, places=6)
        self.assertAlmostEqual(n["gyr_w"][0], 2.74260e-4, places=8)

    def test_the_factor_scales_all_four_and_the_rate_enters_as_its_root(self):
        base = converter.noise_from_kalibr(ADIS16448, 1.0)
        tripled = converter.noise_from_kalibr(ADIS16448, 3.0)
        faster = converter.noise_from_kalibr(dict(ADIS16448, update_rate=800.0), 1.0)
        for key in ("acc_n", "gyr_n", "acc_w", "gyr_w"):
            self.assertAlmostEqual(tripled[key][0] / base[key][0], 3.0, places=12)
            self.assertAlmostEqual(faster[key][0] / base[key][0], 2.0, places=12)

    def test_default_factor_is_two(self):
        args = converter.parse_args(["--camchain", "c.yaml", "--out", "o.yaml"])
        self.assertEqual(args.noise_factor, 2.0)
        self.assertEqual(converter.DEFAULT_NOISE_FACTOR, 2.0)

    def test_missing_or_bad_noise_values_are_errors_naming_the_key(self):
        for key in converter.IMU_KEYS:
            bad = dict(ADIS16448)
            del bad[key]
            with self.assertRaisesRegex(converter.KalibrError, key):
                converter.noise_from_kalibr(bad, 1.0)
            with self.assertRaisesRegex(converter.KalibrError, key):
                converter.noise_from_kalibr(dict(ADIS16448, **{key: -1.0}), 1.0)


class RoundTrip(ConverterCase):
    def test_noise_values_reach_the_estimator(self):
        _, config = self.convert(pinhole_cam(), extra_args=["--noise-factor", "1.5"])
        est = self.check(config)["estimator"]
        expected = converter.noise_from_kalibr(ADIS16448, 1.5)
        for key in ("acc_n", "gyr_n", "acc_w", "gyr_w"):
            self.assertAlmostEqual(float(est[key][0]) / expected[key][0], 1.0, delta=1e-5, msg=key)
        self.assertAlmostEqual(float(est["acc_n"][0]), 0.06, places=9)

    def test_extrinsic_is_the_inverse_of_t_cam_imu(self):
        # A hand-made camera pose in the body: looking along body x (camera z = body x, camera
        # x = -body y, camera y = -body z), then tilted by 10 deg about an oblique axis.
        R_b_c = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]) @ rot(
            [0.3, -0.5, 0.8], math.radians(10.0))
        p_b_c = np.array([0.05, -0.021, 0.013])
        T_b_c = np.eye(4)
        T_b_c[:3, :3], T_b_c[:3, 3] = R_b_c, p_b_c
        T_cam_imu = np.linalg.inv(T_b_c)  # Kalibr: IMU coordinates -> camera coordinates
        self.assertGreater(np.abs(R_b_c - R_b_c.T).max(), 0.5)  # a transpose would show
        _, config = self.convert(pinhole_cam(T_cam_imu=T_cam_imu))
        est = self.check(config)["estimator"]
        R = np.array(self.estimator_values({"estimator": est}, "extrinsicRotation")).reshape(3, 3)
        p = np.array(self.estimator_values({"estimator": est}, "extrinsicTranslation"))
        np.testing.assert_allclose(R, R_b_c, atol=1e-12)
        np.testing.assert_allclose(p, p_b_c, atol=1e-12)
        # The meaning: a point 2 m in front of the camera is at p_b_c + 2 m along body x-ish.
        X_c = np.array([0.0, 0.0, 2.0])
        X_b = R @ X_c + p
        np.testing.assert_allclose(T_cam_imu[:3, :3] @ X_b + T_cam_imu[:3, 3], X_c, atol=1e-12)
        self.assertEqual(est["estimate_extrinsic"][0], "0")

    def test_not_a_rotation_is_an_error(self):
        T = np.eye(4)
        T[0, 0] = 1.01
        r, config = self.convert(pinhole_cam(T_cam_imu=T), expect_ok=False)
        self.assertEqual(r.returncode, 1)
        self.assertIn("T_cam_imu", r.stderr)
        self.assertFalse(os.path.exists(config))

    def test_missing_t_cam_imu_asks_for_the_imucam_file(self):
        cam = pinhole_cam()
        del cam["T_cam_imu"]
        r, _ = self.convert(cam, expect_ok=False)
        self.assertEqual(r.returncode, 1)
        self.assertIn("camchain-imucam", r.stderr)

    def test_td_and_topics(self):
        cam = pinhole_cam(timeshift_cam_imu=-0.0123, rostopic="/camera/infra1/image_rect_raw")
        _, config = self.convert(cam, imu_topic="/camera/imu")
        printed = self.check(config)
        est = printed["estimator"]
        self.assertEqual(float(est["td"][0]), -0.0123)
        self.assertEqual(est["estimate_td"][0], "0")
        self.assertEqual(est["imu_topic"][0], "/camera/imu")
        self.assertEqual(printed["tracker"]["image_topic"][0], "/camera/infra1/image_rect_raw")
        _, config = self.convert(cam, extra_args=["--estimate-td"])
        self.assertEqual(self.check(config)["estimator"]["estimate_td"][0], "1")

    def test_pinhole_radtan_is_pinhole(self):
        _, config = self.convert(pinhole_cam(resolution=[640, 400]))
        cam = self.check(config)["camera"]
        expected = {"model_type": "PINHOLE", "image_width": "640", "image_height": "400",
                    "k1": -0.28340811, "k2": 0.07395907, "p1": 0.00019359, "p2": 1.76187114e-05,
                    "fx": 458.654, "fy": 457.296, "cx": 367.215, "cy": 248.375}
        self.assert_camera(cam, expected)

    def test_pinhole_equi_is_kannala_brandt(self):
        c = pinhole_cam(distortion_model="equidistant",
                        intrinsics=[230.5, 229.5, 376.25, 240.75],
                        distortion_coeffs=[-0.0113, 0.0021, -0.0006, 0.0001])
        _, config = self.convert(c)
        cam = self.check(config)["camera"]
        # Kalibr's k1..k4 (theta^3 .. theta^9) are camodocal's k2..k5.
        expected = {"model_type": "KANNALA_BRANDT", "image_width": "752", "image_height": "480",
                    "k2": -0.0113, "k3": 0.0021, "k4": -0.0006, "k5": 0.0001, "mu": 230.5,
                    "mv": 229.5, "u0": 376.25, "v0": 240.75}
        self.assert_camera(cam, expected)

    def test_omni_radtan_is_mei(self):
        c = pinhole_cam(camera_model="omni", intrinsics=[1.35, 540.5, 539.5, 376.25, 240.75],
                        distortion_coeffs=[-0.1, 0.02, 0.0002, -0.0001])
        _, config = self.convert(c)
        cam = self.check(config)["camera"]
        expected = {"model_type": "MEI", "xi": 1.35, "k1": -0.1, "k2": 0.02, "p1": 0.0002,
                    "p2": -0.0001, "gamma1": 540.5, "gamma2": 539.5, "u0": 376.25, "v0": 240.75}
        self.assert_camera(cam, expected)

    def test_models_without_distortion_get_zero_coefficients(self):
        c = pinhole_cam(camera_model="omni", distortion_model="none",
                        intrinsics=[0.9, 400.0, 401.0, 320.0, 240.0])
        del c["distortion_coeffs"]
        _, config = self.convert(c)
        self.assert_camera(self.check(config)["camera"],
                           {"model_type": "MEI", "xi": 0.9, "k1": 0.0, "p2": 0.0})

    def test_unknown_models_are_errors_naming_the_model(self):
        for camera_model, distortion, intrinsics in (
                ("pinhole", "fov", [400.0, 400.0, 320.0, 240.0]),
                ("eucm", "none", [0.6, 1.1, 400.0, 400.0, 320.0, 240.0]),
                ("ds", "none", [-0.2, 0.6, 400.0, 400.0, 320.0, 240.0]),
                ("omni", "equidistant", [1.0, 400.0, 400.0, 320.0, 240.0])):
            c = pinhole_cam(camera_model=camera_model, distortion_model=distortion,
                            intrinsics=intrinsics, distortion_coeffs=[0.1])
            r, config = self.convert(c, expect_ok=False)
            self.assertEqual(r.returncode, 1, camera_model)
            self.assertIn(f"camera model '{camera_model}-{distortion}'", r.stderr)
            self.assertIn("pinhole-radtan", r.stderr)  # names what is accepted
            self.assertFalse(os.path.exists(config))

    def test_without_imu_yaml_the_config_is_still_complete(self):
        _, config = self.convert(pinhole_cam(), imu=None)
        est = self.check(config)["estimator"]
        self.assertEqual(est["imu_topic"][0], "/imu0")
        self.assertEqual(float(est["acc_n"][0]), 0.08)

    def assert_camera(self, printed, expected):
        for key, value in expected.items():
            self.assertIn(key, printed)
            if isinstance(value, str):
                self.assertEqual(printed[key], value, key)
            else:
                self.assertEqual(float(printed[key]), value, key)


class Templates(ConverterCase):
    """config/realsense_d435i and config/global_shutter_imu pass the check; the latter's IMU
    values are what the converter makes of EuRoC's ADIS16448 with its default factor."""

    TEMPLATES = ("config/realsense_d435i/realsense_d435i_config.yaml",
                 "config/global_shutter_imu/global_shutter_imu_config.yaml")

    def test_templates_are_valid_configs(self):
        for rel in self.TEMPLATES:
            self.check(os.path.join(REPO_ROOT, rel))

    def test_global_shutter_template_noise_is_the_converters(self):
        est = self.check(os.path.join(REPO_ROOT, self.TEMPLATES[1]))["estimator"]
        expected = converter.noise_from_kalibr(ADIS16448, converter.DEFAULT_NOISE_FACTOR)
        for key in ("acc_n", "gyr_n", "acc_w", "gyr_w"):
            self.assertAlmostEqual(float(est[key][0]) / expected[key][0], 1.0, delta=1e-5, msg=key)

    def test_help_states_the_noise_formula_and_the_default_factor(self):
        r = subprocess.run([sys.executable, CONVERTER, "--help"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0)
        text = " ".join(r.stdout.split())
        self.assertIn("--noise-factor", text)
        self.assertIn("default 2.0", text)
        self.assertIn("acc_n = F sigma_a sqrt(2 rate)", text)
        self.assertIn("acc_w = F sigma_ba sqrt(rate)", text)


def read_opencv_yaml(path):
    """An OpenCV FileStorage YAML file (the generator's sensor.yaml) as a dict."""
    with open(path) as f:
        text = f.read()
    return yaml.safe_load(re.sub(r"^%YAML:1\.0\n", "", text))


class GeneratedSequence(ConverterCase):
    """The generator's sensor.yaml written as Kalibr would, converted, run through vins_run.

    The sequence (`short` seed 1, its first 8 s, one sample per pixel) has a camera-IMU offset:
    image stamp + 15 ms = IMU time, which the camchain carries as timeshift_cam_imu = +0.015 s.
    Measured: VIO ATE SE(3) 0.0148 m with the converted config (the bound, 0.04 m, leaves a
    factor 2.7); with the converted rotation transposed (R_c_b where R_b_c belongs) the
    estimator never initializes (no pose, ATE infinite; over the full 20 s neither); started
    from td = 0 with estimate_td 1 it ends at 0.0141 s, the converted +0.015 s within 1 ms
    (the bound: 4 ms; the flipped sign is 30 ms away).
    """

    TD_S = 0.015
    DURATION_S = 8.0

    @classmethod
    def setUpClass(cls):
        cls.generate = tool("VINS_SIM_GENERATE")
        cls.run_tool = tool("VINS_RUN")
        cls.seq_tmp = tempfile.TemporaryDirectory(prefix="vins_kalibr_seq_")
        cls.seq = os.path.join(cls.seq_tmp.name, "seq")
        r = subprocess.run([cls.generate, "--preset", "short", "--seed", "1", "--duration",
                            repr(cls.DURATION_S), "--supersampling", "1", "--td", repr(cls.TD_S),
                            "--out", cls.seq], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError("vins_sim_generate failed: " + r.stderr)

    @classmethod
    def tearDownClass(cls):
        cls.seq_tmp.cleanup()

    def kalibr_cam_from_sensor_yaml(self):
        s = read_opencv_yaml(os.path.join(self.seq, "mav0", "cam0", "sensor.yaml"))
        T_b_c = np.array(s["T_BS"]["data"], dtype=float).reshape(4, 4)
        self.assertEqual(s["distortion_model"], "radial-tangential")
        return pinhole_cam(intrinsics=s["intrinsics"],
                           distortion_coeffs=s["distortion_coefficients"],
                           resolution=s["resolution"], T_cam_imu=np.linalg.inv(T_b_c),
                           timeshift_cam_imu=self.TD_S)

    def run_and_score(self, config, name):
        out = os.path.join(self.dir, name)
        r = subprocess.run([self.run_tool, "--config", config, "--dataset", self.seq, "--out", out,
                            "--no-progress"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        result = os.path.join(out, "vins_result_no_loop.csv")
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        if not os.path.exists(result) or os.path.getsize(result) == 0:
            return math.inf, summary  # never initialized
        # The result is stamped with the image stamps (as the original's), the ground truth on
        # the IMU clock: a pose belongs to the ground truth at stamp + the true offset.
        est = os.path.join(out, "on_imu_clock.csv")
        shift_ns = round(self.TD_S * 1e9)
        with open(result) as f, open(est, "w") as g:
            for line in f:
                t_ns, rest = line.split(",", 1)
                g.write(f"{int(t_ns) + shift_ns},{rest}")
        r = subprocess.run([sys.executable, EVALUATE, "--gt", self.seq, "--est", est, "--out",
                            os.path.join(out, "eval"), "--align", "se3", "--no-plots"],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        with open(os.path.join(out, "eval", "report.json")) as f:
            report = json.load(f)
        return report["ate"]["se3"]["position_m"]["rmse"], summary

    def edited(self, config, name, pattern, replacement):
        with open(config) as f:
            text = f.read()
        new_text, n = re.subn(pattern, replacement, text, count=1, flags=re.S)
        self.assertEqual(n, 1, pattern)
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(new_text)
        return path

    def test_converted_config_tracks_a_transposed_one_does_not_and_td_is_found(self):
        cam = self.kalibr_cam_from_sensor_yaml()
        _, config = self.convert(cam, extra_args=["--noise-factor", "2",
                                                  "--output-path", "output/"])
        est = self.check(config)["estimator"]
        self.assertEqual(float(est["td"][0]), self.TD_S)

        ate, summary = self.run_and_score(config, "converted")
        print(f"\nconverted: ATE SE(3) {ate:.4f} m, resets {summary['failure_resets']}")
        self.assertLess(ate, 0.04)
        self.assertEqual(summary["failure_resets"], 0)

        R = np.array(self.estimator_values({"estimator": est}, "extrinsicRotation")).reshape(3, 3)
        rows = ",\n          ".join(", ".join(repr(float(v)) for v in row) for row in R.T)
        transposed = self.edited(config, "transposed.yaml",
                                 r"(extrinsicRotation: !!opencv-matrix.*?data: \[)[^\]]*\]",
                                 r"\g<1>" + rows + "]")
        ate_t, _ = self.run_and_score(transposed, "transposed")
        print(f"transposed rotation: ATE SE(3) {ate_t:.4f} m")
        self.assertGreater(ate_t, 0.2)

        # The estimator, started from td = 0, finds the offset the converter wrote (sign included).
        from_zero = self.edited(config, "td_from_zero.yaml", r"\ntd: [^ ]+ ", "\ntd: 0.0 ")
        from_zero = self.edited(from_zero, "td_from_zero.yaml", r"\nestimate_td: 0",
                                "\nestimate_td: 1")
        _, summary = self.run_and_score(from_zero, "td_from_zero")
        print(f"estimate_td from 0: td {summary['td_s']:.5f} s")
        self.assertAlmostEqual(summary["td_s"], self.TD_S, delta=0.004)


if __name__ == "__main__":
    unittest.main()
