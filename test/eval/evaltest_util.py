"""Shared helpers of the vins_evaluate tests: paths, trajectories, known errors, file writers."""

import math
import os
import sys
import unittest

import numpy as np
from scipy.spatial.transform import Rotation

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPTS_DIR = os.path.join(REPO_ROOT, "scripts")
EVALUATE_PY = os.path.join(SCRIPTS_DIR, "vins_evaluate.py")
#: Real EuRoC pieces live next to the repository, never inside it (see ../shared/data/README.md).
#: VINS_SHARED_DATA overrides the folder (e.g. to check that the real-data tests skip cleanly).
SHARED_DATA = os.path.normpath(
    os.environ.get("VINS_SHARED_DATA") or os.path.join(REPO_ROOT, "..", "shared", "data")
)
V1_01_CSV = os.path.join(SHARED_DATA, "euroc_gt", "V1_01_easy.csv")
V1_01_TUM = os.path.join(SHARED_DATA, "euroc_gt", "V1_01_easy.txt")

if SCRIPTS_DIR not in sys.path:
    sys.path.insert(0, SCRIPTS_DIR)

from vins_eval.quat import rotation_from_wxyz, wxyz_from_rotation  # noqa: E402
from vins_eval.readers import Trajectory, read_trajectory  # noqa: E402

T0_NS = 1403715273000000000  # EuRoC-like epoch of the synthetic trajectories
SYNTH_RATE_HZ = 20.0


def require_real_gt(path=V1_01_CSV):
    """Returns the path, or raises SkipTest naming what is missing."""
    if not os.path.isdir(SHARED_DATA):
        raise unittest.SkipTest(f"shared data folder {SHARED_DATA} is absent")
    if not os.path.isfile(path):
        raise unittest.SkipTest(f"real ground truth {path} is absent")
    return path


def real_gt() -> Trajectory:
    return read_trajectory(require_real_gt())


def synthetic_gt(num_poses=3000, rate_hz=SYNTH_RATE_HZ) -> Trajectory:
    """A smooth 3-D Lissajous flight (about 0.5 m/s) with heading along the motion and small
    roll/pitch oscillations, stamped on an EuRoC-like ns epoch."""
    t_ns = T0_NS + np.round(np.arange(num_poses) * (1e9 / rate_hz)).astype(np.int64)
    tau = (t_ns - T0_NS) * 1e-9
    p = np.stack(
        [
            3.0 * np.sin(0.11 * tau),
            2.0 * np.sin(0.17 * tau + 0.5),
            1.2 + 0.5 * np.sin(0.23 * tau + 1.0),
        ],
        axis=1,
    )
    v = np.gradient(p, tau, axis=0)
    yaw = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    roll = 0.1 * np.sin(0.7 * tau)
    pitch = 0.08 * np.cos(0.5 * tau)
    q = wxyz_from_rotation(Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], axis=1)))
    return make_traj(t_ns.astype(np.float64) * 1e-9, p, q, "synthetic")


def make_traj(t_s, p, q_wxyz, path="memory") -> Trajectory:
    q = np.asarray(q_wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return Trajectory(
        t_s=np.asarray(t_s, dtype=float).copy(),
        p_w_b=np.asarray(p, dtype=float).copy(),
        q_w_b_wxyz=q,
        path=path,
        fmt="memory",
        time_unit="s",
    )


def rotation(roll_deg=0.0, pitch_deg=0.0, yaw_deg=0.0) -> Rotation:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True)


def transformed(traj: Trajectory, rot: Rotation, t=(0.0, 0.0, 0.0), scale=1.0) -> Trajectory:
    """The whole trajectory moved by the world-frame similarity p -> scale * R p + t, q -> R q."""
    p = scale * rot.apply(traj.p_w_b) + np.asarray(t, dtype=float)
    q = wxyz_from_rotation(rot * rotation_from_wxyz(traj.q_w_b_wxyz))
    return make_traj(traj.t_s, p, q, "transformed")


def with_positions(traj: Trajectory, p) -> Trajectory:
    return make_traj(traj.t_s, p, traj.q_w_b_wxyz, "positions")


def alignment_orthogonal_error(p_gt: np.ndarray, rng: np.random.Generator, rms: float):
    """A per-pose position error no rigid / 4-DOF alignment can remove.

    Random vectors with the regression on [1, x, y, z] removed from each axis: the error has zero
    mean and zero cross-covariance with the ground-truth positions, so the Umeyama cross-covariance
    of the estimate stays symmetric positive definite (optimal rotation = identity, translation =
    0) and the yaw cross terms vanish. The ATE RMSE after SE(3) or pos+yaw alignment therefore
    equals the RMS error norm, which is scaled to `rms` exactly.
    """
    b = np.hstack([np.ones((p_gt.shape[0], 1)), p_gt])
    e = rng.standard_normal(p_gt.shape)
    coef, *_ = np.linalg.lstsq(b, e, rcond=None)
    e = e - b @ coef
    e *= rms / math.sqrt(np.mean(np.sum(e * e, axis=1)))
    return e


# ---- writers (the formats vins_evaluate reads) ----


def _q(traj):
    return traj.q_w_b_wxyz


def write_vins_csv(path, traj: Trajectory, stamps="ns_double", velocity=True, trailing_comma=True):
    """VINS-Mono's result csv. stamps: 'ns_double' (1403715273262142976.000000000), 'ns_int',
    or 's' (seconds as a double)."""
    with open(path, "w") as f:
        for i in range(traj.num_poses):
            t_ns = int(round(traj.t_s[i] * 1e9))
            if stamps == "ns_double":
                ts = f"{t_ns}.000000000"
            elif stamps == "ns_int":
                ts = str(t_ns)
            elif stamps == "s":
                ts = f"{traj.t_s[i]:.9f}"
            else:
                raise ValueError(stamps)
            p, q = traj.p_w_b[i], _q(traj)[i]
            fields = [ts] + [f"{v:.9f}" for v in (*p, *q)]
            if velocity:
                fields += ["0.1", "0.2", "0.3"]
            f.write(",".join(fields) + ("," if trailing_comma else "") + "\n")


def write_euroc_csv(path, traj: Trajectory):
    with open(path, "w") as f:
        f.write(
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
            "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
            "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
            "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n"
        )
        for i in range(traj.num_poses):
            t_ns = int(round(traj.t_s[i] * 1e9))
            vals = (*traj.p_w_b[i], *_q(traj)[i]) + (0.0,) * 9
            f.write(str(t_ns) + "," + ",".join(f"{v:.9f}" for v in vals) + "\n")


def write_tum(path, traj: Trajectory):
    with open(path, "w") as f:
        f.write("# timestamp(s) tx ty tz qx qy qz qw\n")
        for i in range(traj.num_poses):
            w, x, y, z = _q(traj)[i]
            vals = (*traj.p_w_b[i], x, y, z, w)
            f.write(f"{traj.t_s[i]:.9f} " + " ".join(f"{v:.9f}" for v in vals) + "\n")
