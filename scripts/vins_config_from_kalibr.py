#!/usr/bin/env python3
"""Turns a Kalibr camera-IMU calibration into a complete vins config.

    vins_config_from_kalibr --camchain camchain-imucam.yaml [--imu imu.yaml] --out config.yaml

Reads the camchain-imucam file of kalibr_calibrate_imu_camera (one camera of it: vins is
monocular) and the imu.yaml given to Kalibr, and writes a config with every key of
config/euroc/euroc_config.yaml (VINS-Mono's key names) that vins_run and the nodes read as it is.
Check the result with `vins_config_check CONFIG.yaml`. See docs/own_sensor.md.

What is converted (Kalibr's formats: its wiki pages "YAML formats" and "IMU Noise Model"):
  camera     camera_model + distortion_model: pinhole + radtan -> PINHOLE, pinhole + equidistant
             -> KANNALA_BRANDT, omni + radtan -> MEI (omni + none and pinhole + none: the same
             models with zero distortion); any other model is an error naming it.
  extrinsic  T_cam_imu (takes IMU coordinates to camera coordinates) inverted:
             extrinsicRotation = R_b_c = R_cam_imu^T, extrinsicTranslation = p_b_c =
             -R_cam_imu^T t_cam_imu (the camera's pose in the IMU = body frame).
  td         timeshift_cam_imu as it is: Kalibr's t_imu = t_cam + shift is vins' "image stamp +
             td = time on the IMU clock".
  topics     image_topic = the camera's rostopic, imu_topic = imu.yaml's rostopic.
  IMU noise  see noise_from_kalibr().
"""
import argparse
import math
import os
import sys

import numpy as np
import yaml

#: Default of --noise-factor; the reason is in the --help text (NOISE_FACTOR_HELP).
DEFAULT_NOISE_FACTOR = 2.0

NOISE_FACTOR_HELP = (
    "safety factor on all four IMU noise values (default %(default)s). Kalibr's densities come "
    "from a still sensor (Allan variance or datasheet); in motion the IMU also has errors the "
    "model has no term for (scale factor, axis misalignment, vibration, temperature drift, "
    "timestamp jitter), which the white noise and the bias walk have to absorb. 2 is what "
    "VINS-Mono's own EuRoC config allows over the accelerometer noise of EuRoC's sensor.yaml "
    "for its ADIS16448 (acc_n 0.08 against the consistent 0.04); on generated sequences it leaves the covariance "
    "cautious (NEES per degree of freedom 0.44; 0.94 with 1) at the same ATE "
    "(docs/own_sensor.md). Use 1 for a simulated sensor whose noise is exactly the model's, 3-5 "
    "for a consumer-grade MEMS IMU whose Allan values are optimistic.")

#: Kalibr (camera_model, distortion_model) -> vins model_type.
MODELS = {
    ("pinhole", "radtan"): "PINHOLE",
    ("pinhole", "none"): "PINHOLE",
    ("pinhole", "equidistant"): "KANNALA_BRANDT",
    ("omni", "radtan"): "MEI",
    ("omni", "none"): "MEI",
}
#: Kalibr writes these names; its command line calls the models pinhole-equi etc.
DISTORTION_ALIASES = {"equi": "equidistant", "radial-tangential": "radtan"}

IMU_KEYS = ("accelerometer_noise_density", "accelerometer_random_walk",
            "gyroscope_noise_density", "gyroscope_random_walk", "update_rate")


class KalibrError(Exception):
    """A problem with the input files or the options: the message names the file and the key."""


def load_yaml(path):
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except OSError as e:
        raise KalibrError(f"{path}: cannot read: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise KalibrError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise KalibrError(f"{path}: expected a map at the top level (cam0: ..., or imu0: ...)")
    return data


def number(section, key, where, positive=False):
    """A finite real number (an integer is accepted) from the map @p section."""
    if key not in section:
        raise KalibrError(f"{where}: key '{key}' is missing")
    v = section[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise KalibrError(f"{where}: key '{key}': expected a number, got {v!r}")
    if positive and not v > 0:
        raise KalibrError(f"{where}: key '{key}': expected a positive number, got {v!r}")
    return float(v)


def numbers(section, key, count, where):
    if key not in section:
        raise KalibrError(f"{where}: key '{key}' is missing")
    v = section[key]
    if not isinstance(v, list) or len(v) != count:
        raise KalibrError(f"{where}: key '{key}': expected a list of {count} numbers, got {v!r}")
    return [number({key: x}, key, where) for x in v]


def camera_model(cam, where):
    """(vins model_type, [(section, [(key, value)])]) for one camchain camera."""
    kalibr_model = str(cam.get("camera_model", "")).strip().lower()
    distortion = str(cam.get("distortion_model", "none")).strip().lower()
    distortion = DISTORTION_ALIASES.get(distortion, distortion)
    model = MODELS.get((kalibr_model, distortion))
    if model is None:
        accepted = ", ".join(f"{c}-{d}" for c, d in MODELS)
        raise KalibrError(
            f"{where}: camera model '{kalibr_model}-{distortion}' has no vins equivalent; "
            f"accepted: {accepted} (pinhole-radtan -> PINHOLE, pinhole-equi -> KANNALA_BRANDT, "
            f"omni-radtan -> MEI): calibrate again with kalibr's --models set to one of them")
    if distortion == "none":
        coeffs = [0.0, 0.0, 0.0, 0.0]
    else:
        coeffs = numbers(cam, "distortion_coeffs", 4, where)
    if kalibr_model == "pinhole":
        fu, fv, pu, pv = numbers(cam, "intrinsics", 4, where)
    else:
        xi, fu, fv, pu, pv = numbers(cam, "intrinsics", 5, where)
    if not (fu > 0 and fv > 0):
        raise KalibrError(f"{where}: key 'intrinsics': focal lengths must be positive, "
                          f"got fu {fu}, fv {fv}")
    if model == "PINHOLE":  # radtan [k1, k2, r1, r2] = OpenCV's (k1, k2, p1, p2)
        k1, k2, p1, p2 = coeffs
        return model, [
            ("distortion_parameters", [("k1", k1), ("k2", k2), ("p1", p1), ("p2", p2)]),
            ("projection_parameters", [("fx", fu), ("fy", fv), ("cx", pu), ("cy", pv)]),
        ]
    if model == "KANNALA_BRANDT":
        # Kalibr: theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8);
        # camodocal's layout numbers the same coefficients k2..k5 (theta^3 .. theta^9).
        k1, k2, k3, k4 = coeffs
        return model, [
            ("projection_parameters", [("k2", k1), ("k3", k2), ("k4", k3), ("k5", k4),
                                       ("mu", fu), ("mv", fv), ("u0", pu), ("v0", pv)]),
        ]
    if xi < 0:
        raise KalibrError(f"{where}: key 'intrinsics': the mirror parameter xi must be >= 0, "
                          f"got {xi}")
    k1, k2, p1, p2 = coeffs
    return model, [
        ("mirror_parameters", [("xi", xi)]),
        ("distortion_parameters", [("k1", k1), ("k2", k2), ("p1", p1), ("p2", p2)]),
        ("projection_parameters", [("gamma1", fu), ("gamma2", fv), ("u0", pu), ("v0", pv)]),
    ]


def body_from_camera(T_cam_imu, where):
    """(R_b_c, p_b_c) from Kalibr's T_cam_imu (IMU -> camera coordinates): its inverse."""
    T = np.asarray(T_cam_imu, dtype=float) if isinstance(T_cam_imu, list) else None
    if T is None or T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise KalibrError(f"{where}: key 'T_cam_imu': expected a 4x4 matrix (four rows of four "
                          f"numbers), got {T_cam_imu!r}")
    if np.abs(T[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-9:
        raise KalibrError(f"{where}: key 'T_cam_imu': last row must be [0, 0, 0, 1], "
                          f"got {T[3].tolist()}")
    R_c_b, t_c_b = T[:3, :3], T[:3, 3]
    orth_err = np.abs(R_c_b.T @ R_c_b - np.eye(3)).max()
    if orth_err > 1e-6 or np.linalg.det(R_c_b) < 0:
        raise KalibrError(f"{where}: key 'T_cam_imu': the rotation is not a rotation "
                          f"(|R^T R - I| = {orth_err:.3g}, det = {np.linalg.det(R_c_b):.6f})")
    R_b_c = R_c_b.T
    return R_b_c, -R_b_c @ t_c_b


def noise_from_kalibr(imu, factor, where="imu.yaml"):
    """vins acc_n, gyr_n, acc_w, gyr_w from Kalibr's continuous-time densities.

    The estimator's discretization (vins_estimator/include/vins/estimator/preintegration.h, as the
    original's): each midpoint step of dt = 1 / update_rate draws white noise of standard
    deviation acc_n on each of its two samples and a bias increment of dt times a draw of standard
    deviation acc_w. A continuous white noise of density sigma_c [unit/sqrt(Hz)] gives a velocity
    variance sigma_c^2 dt per step, the step's model dt^2 acc_n^2 / 2 (two halves); a bias random
    walk of density sigma_w [unit/s/sqrt(Hz)] gives sigma_w^2 dt, the model acc_w^2 dt^2. So
        acc_n = sigma_c sqrt(2 / dt) = sigma_c sqrt(2 update_rate)
        acc_w = sigma_w / sqrt(dt)   = sigma_w sqrt(update_rate)
    (gyroscope alike), each times @p factor. Returns {key: (value, expression for a comment)}.
    """
    values = {k: number(imu, k, where, positive=True) for k in IMU_KEYS}
    rate = values["update_rate"]
    out = {}
    for key, density, white in (("acc_n", "accelerometer_noise_density", True),
                                ("gyr_n", "gyroscope_noise_density", True),
                                ("acc_w", "accelerometer_random_walk", False),
                                ("gyr_w", "gyroscope_random_walk", False)):
        scale = math.sqrt(2.0 * rate) if white else math.sqrt(rate)
        formula = (f"{fmt(factor)} x {fmt(values[density])} x sqrt("
                   f"{'2 x ' if white else ''}{fmt(rate)} Hz)")
        out[key] = (factor * values[density] * scale, f"{density} {formula}")
    return out


def fmt(x):
    """A float the OpenCV YAML reader takes as a real number, shortest round trip."""
    s = repr(float(x))
    if "inf" in s or "nan" in s:
        raise KalibrError(f"cannot write the non-finite number {s}")
    mantissa, _, exponent = s.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + ("e" + exponent if exponent else "")


def opencv_matrix(name, M, comment):
    rows, cols = M.shape
    values = [fmt(v) for v in M.reshape(-1)]
    lines = [", ".join(values[r * cols:(r + 1) * cols]) for r in range(rows)]
    data = (",\n          ").join(lines)
    return (f"# {comment}\n{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n"
            f"   data: [{data}]\n")


def quoted(s):
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def build_config(camchain, camchain_path, imu, imu_path, args):
    """The config text."""
    cam_names = sorted(k for k in camchain if str(k).startswith("cam"))
    if args.camera not in camchain:
        raise KalibrError(f"{camchain_path}: no camera '{args.camera}' (has: "
                          f"{', '.join(cam_names) or 'none'})")
    cam = camchain[args.camera]
    where = f"{camchain_path}: {args.camera}"
    if not isinstance(cam, dict):
        raise KalibrError(f"{where}: expected a map of the camera's keys")
    model, sections = camera_model(cam, where)
    width, height = numbers(cam, "resolution", 2, where)
    if width != int(width) or height != int(height) or width < 1 or height < 1:
        raise KalibrError(f"{where}: key 'resolution': expected [width, height] in pixels, "
                          f"got {cam['resolution']!r}")
    image_topic = args.image_topic or cam.get("rostopic")
    if not image_topic:
        raise KalibrError(f"{where}: key 'rostopic' is missing (or give --image-topic)")

    if "T_cam_imu" in cam:
        R_b_c, p_b_c = body_from_camera(cam["T_cam_imu"], where)
    elif args.estimate_extrinsic == 2:
        R_b_c, p_b_c = None, None
    else:
        raise KalibrError(f"{where}: key 'T_cam_imu' is missing: this looks like the camchain.yaml "
                          f"of kalibr_calibrate_cameras; give the camchain-imucam.yaml of "
                          f"kalibr_calibrate_imu_camera (or --estimate-extrinsic 2 to calibrate "
                          f"the rotation online)")
    td_s = number(cam, "timeshift_cam_imu", where) if "timeshift_cam_imu" in cam else 0.0
    if abs(td_s) > 1.0:
        raise KalibrError(f"{where}: key 'timeshift_cam_imu': {td_s} s is beyond vins' +-1 s")

    if imu is not None:
        imu_where = imu_path
        imu_section = imu
        if "imu0" in imu and isinstance(imu["imu0"], dict):  # imu-*.yaml of kalibr's output
            imu_section, imu_where = imu["imu0"], f"{imu_path}: imu0"
        noise = noise_from_kalibr(imu_section, args.noise_factor, imu_where)
        imu_topic = args.imu_topic or imu_section.get("rostopic")
        if not imu_topic:
            raise KalibrError(f"{imu_where}: key 'rostopic' is missing (or give --imu-topic)")
        noise_note = (f"# IMU noise from {os.path.basename(imu_path)} (Kalibr's continuous-time "
                      f"densities) in the estimator's discretization\n# (docs/own_sensor.md): "
                      f"white noise x sqrt(2 rate), random walk x sqrt(rate), times the safety "
                      f"factor {fmt(args.noise_factor)}.\n")
    else:
        noise = {"acc_n": (0.08, "VINS-Mono's EuRoC value: no --imu given, set your own"),
                 "gyr_n": (0.004, "VINS-Mono's EuRoC value: no --imu given, set your own"),
                 "acc_w": (0.042, "EuRoC's ADIS16448: no --imu given, set your own"),
                 "gyr_w": (2.7e-4, "EuRoC's ADIS16448: no --imu given, set your own")}
        imu_topic = args.imu_topic or "/imu0"
        noise_note = ("# IMU noise: no imu.yaml was given, these are config/euroc/euroc_config."
                      "yaml's values (an ADIS16448):\n# measure your IMU's (docs/own_sensor.md).\n")

    out = []
    out.append("%YAML:1.0\n")
    sources = f"{os.path.basename(camchain_path)} ({args.camera})"
    if imu is not None:
        sources += f" and {os.path.basename(imu_path)}"
    out.append(f"# vins config made by vins_config_from_kalibr from {sources}"
               ".\n# The keys of config/euroc/euroc_config.yaml; the values not taken from the "
               "calibration are that file's.\n# Check it with: vins_config_check <this file>\n\n")
    out.append("#common parameters\n")
    out.append(f"imu_topic: {quoted(imu_topic)}\nimage_topic: {quoted(image_topic)}\n"
               f"output_path: {quoted(args.output_path)}\n\n")
    out.append(f"#camera calibration: Kalibr {cam.get('camera_model')}-"
               f"{cam.get('distortion_model', 'none')}\n")
    out.append(f"model_type: {model}\ncamera_name: {quoted(args.camera)}\n"
               f"image_width: {int(width)}\nimage_height: {int(height)}\n")
    for section, values in sections:
        out.append(f"{section}:\n")
        for key, value in values:
            out.append(f"   {key}: {fmt(value)}\n")
    out.append("\n# Extrinsic between IMU (body) and camera: 0 fixed, 1 refined online from this "
               "guess, 2 calibrated online.\n")
    out.append(f"estimate_extrinsic: {args.estimate_extrinsic}\n")
    if R_b_c is not None:
        out.append(opencv_matrix("extrinsicRotation", R_b_c,
                                 "Rotation from camera frame to IMU frame, imu^R_cam "
                                 "(the transpose of T_cam_imu's)"))
        out.append(opencv_matrix("extrinsicTranslation", p_b_c.reshape(3, 1),
                                 "Translation from camera frame to IMU frame, imu^T_cam [m] "
                                 "(-R^T t of T_cam_imu)"))
    out.append("\n#feature tracker parameters\n"
               "max_cnt: 150            # max number of features per image\n"
               "min_dist: 30            # min distance between two features [px]\n"
               "freq: 10                # publishing rate of tracking results [Hz]; 0 publishes "
               "every image\n"
               "F_threshold: 1.0        # fundamental-matrix RANSAC threshold [px]\n"
               "show_track: 1           # publish the tracking image\n"
               "equalize: 1             # CLAHE equalization, for too dark or too bright images\n"
               "fisheye: 0              # 1: apply the circular mask of the key fisheye_mask "
               "(a png beside this file)\n\n")
    out.append("#optimization parameters\n"
               "max_solver_time: 0.04   # max solver time per window [s]\n"
               "max_num_iterations: 8   # max solver iterations per window\n"
               "keyframe_parallax: 10.0 # keyframe selection threshold [px at a focal length of "
               "460]\n\n")
    out.append("#imu parameters\n" + noise_note)
    for key in ("acc_n", "gyr_n", "acc_w", "gyr_w"):
        value, why = noise[key]
        out.append(f"{key}: {fmt(float(f'{value:.6g}'))}   # {why}\n")
    out.append(f"g_norm: {fmt(args.g_norm)}   # gravity magnitude [m/s^2]\n\n")
    out.append("#loop closure parameters\n"
               "loop_closure: 1                  # detect loops and optimize the pose graph\n"
               "load_previous_pose_graph: 0      # load the pose graph saved in "
               "pose_graph_save_path at start\n"
               "fast_relocalization: 0           # relocalize the live window against the "
               "loaded map\n"
               f"pose_graph_save_path: {quoted(os.path.join(args.output_path, 'pose_graph', ''))}"
               "\n\n")
    out.append("#unsynchronization parameters\n")
    out.append(f"estimate_td: {1 if args.estimate_td else 0}          # estimate the camera-IMU "
               "time offset online\n")
    shift = ("timeshift_cam_imu (t_imu = t_cam + shift)" if "timeshift_cam_imu" in cam
             else "no timeshift_cam_imu in the camchain")
    out.append(f"td: {fmt(td_s)}   # [s], {shift}: image stamp + td = image time on the IMU "
               "clock\n\n")
    out.append("#rolling shutter parameters\n")
    out.append(f"rolling_shutter: {1 if args.rolling_shutter_tr > 0 else 0}      # 0: global "
               "shutter, 1: rolling shutter\n")
    out.append(f"rolling_shutter_tr: {fmt(args.rolling_shutter_tr)}   # readout time per frame "
               "[s], from the sensor's data sheet\n\n")
    out.append("#visualization parameters\n"
               "save_image: 1           # keep keyframe images in the pose graph for the match "
               "image\n"
               "visualize_imu_forward: 0  # publish the IMU-propagated pose for low latency\n"
               "visualize_camera_size: 0.4  # size of the camera marker in rviz [m]\n")
    return "".join(out), cam_names


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="vins_config_from_kalibr",
        description="Writes a vins config (VINS-Mono's keys) from a Kalibr camera-IMU "
                    "calibration: camera model, intrinsics, resolution, the extrinsic (T_cam_imu "
                    "inverted into the camera's pose in the IMU frame), td (timeshift_cam_imu), "
                    "the topics and the IMU noise. Check the result with vins_config_check.",
        epilog="IMU noise: acc_n = F sigma_a sqrt(2 rate), gyr_n = F sigma_g sqrt(2 rate), "
               "acc_w = F sigma_ba sqrt(rate), gyr_w = F sigma_bg sqrt(rate), with Kalibr's "
               "accelerometer_noise_density sigma_a, gyroscope_noise_density sigma_g, "
               "accelerometer_random_walk sigma_ba, gyroscope_random_walk sigma_bg, update_rate "
               "and F = --noise-factor: the estimator takes acc_n as the white noise of each "
               "sample of the two in a midpoint step and acc_w as each step's bias increment "
               "over dt (docs/own_sensor.md). Camera models: pinhole-radtan -> PINHOLE, "
               "pinhole-equi -> KANNALA_BRANDT, omni-radtan -> MEI.")
    p.add_argument("--camchain", required=True,
                   help="camchain-imucam-*.yaml of kalibr_calibrate_imu_camera")
    p.add_argument("--imu", help="the imu.yaml given to Kalibr (or its imu-*.yaml output); "
                                 "without it the noise values are EuRoC's, with a note")
    p.add_argument("--out", required=True, help="the vins config to write")
    p.add_argument("--camera", default="cam0", help="which camera of the chain (default cam0)")
    p.add_argument("--noise-factor", type=float, default=DEFAULT_NOISE_FACTOR,
                   help=NOISE_FACTOR_HELP)
    p.add_argument("--image-topic", help="instead of the camera's rostopic")
    p.add_argument("--imu-topic", help="instead of imu.yaml's rostopic (default without --imu: "
                                       "/imu0)")
    p.add_argument("--output-path", default="/tmp/vins_output/",
                   help="output_path of the config (default %(default)s; relative: to the "
                        "config's folder)")
    p.add_argument("--estimate-extrinsic", type=int, choices=(0, 1, 2), default=0,
                   help="estimate_extrinsic (default 0: Kalibr's extrinsic is trusted)")
    p.add_argument("--estimate-td", action="store_true",
                   help="estimate_td 1 (refine Kalibr's time offset online)")
    p.add_argument("--rolling-shutter-tr", type=float, default=0.0,
                   help="readout time of a rolling-shutter camera [s] (default 0: global "
                        "shutter); Kalibr's camera-IMU calibration assumes a global shutter")
    p.add_argument("--g-norm", type=float, default=9.81007,
                   help="gravity magnitude [m/s^2] (default %(default)s, EuRoC's)")
    p.add_argument("--force", action="store_true", help="overwrite --out when it exists")
    args = p.parse_args(argv)
    if not (math.isfinite(args.noise_factor) and args.noise_factor > 0):
        p.error(f"--noise-factor must be a positive number, got {args.noise_factor}")
    if not (0.0 <= args.rolling_shutter_tr <= 1.0):
        p.error(f"--rolling-shutter-tr must be in [0, 1] s, got {args.rolling_shutter_tr}")
    if not (9.0 <= args.g_norm <= 10.5):
        p.error(f"--g-norm must be in [9, 10.5] m/s^2, got {args.g_norm}")
    return args


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if os.path.exists(args.out) and not args.force:
            raise KalibrError(f"{args.out} exists (--force to overwrite)")
        camchain = load_yaml(args.camchain)
        imu = load_yaml(args.imu) if args.imu else None
        text, cam_names = build_config(camchain, args.camchain, imu, args.imu, args)
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)
    except KalibrError as e:
        print(f"vins_config_from_kalibr: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"vins_config_from_kalibr: error: {args.out}: cannot write: {e.strerror}",
              file=sys.stderr)
        return 1
    others = [c for c in cam_names if c != args.camera]
    if others:
        print(f"vins_config_from_kalibr: note: used {args.camera}; vins is monocular, "
              f"{', '.join(others)} ignored")
    if imu is None:
        print("vins_config_from_kalibr: note: no --imu: the IMU noise values are EuRoC's")
    print(f"vins_config_from_kalibr: wrote {args.out}; check it with: vins_config_check "
          f"{args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
