"""Association, alignment, ATE and RPE on top of evo.

Conventions (written into report.json too):

* Every alignment maps the estimate onto the ground truth: ``p_gt ~= s * R @ p_est + t``
  (s = 1 except for Sim(3)); rotations are reported as a matrix and as roll/pitch/yaw in degrees
  with ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
* SE(3) and Sim(3) use evo's Umeyama (``PosePath3D.align``). Position+yaw (4-DOF: rotation about
  the gravity axis z, and translation) is the closed form below, because evo has none: with
  centred positions a_i (estimate) and b_i (ground truth), the yaw minimising
  ``sum |Rz(yaw) a_i - b_i|^2`` maximises ``sum b_xy,i . Rz(yaw) a_xy,i``, i.e.
  ``yaw = atan2(sum(a_x b_y - a_y b_x), sum(a_x b_x + a_y b_y))`` (the 2-D Kabsch solution read
  off the 2x2 cross-covariance), then ``t = mean(b) - Rz(yaw) mean(a)``.
* ATE is evo's APE on positions (``PoseRelation.translation_part``) after the alignment, plus
  the orientation error angle (``rotation_angle_deg``) for reference.
* RPE is evo's RPE with ``delta_unit=meters``, ``all_pairs=True``, pairs picked on the ground-truth
  path (``pairs_from_reference=True``, tolerance 10 % of delta), on the unaligned estimate (RPE is
  invariant to the rigid alignments; the scale is not corrected: VINS is metric).
"""

import copy
import math

import numpy as np

from evo.core import geometry, lie_algebra, metrics, sync
from evo.core import filters as evo_filters
from evo.core import transformations as evo_tf
from evo.core.trajectory import PoseTrajectory3D
from evo.core.units import Unit

from . import EvalError

ALIGNMENTS = ("se3", "sim3", "posyaw")
ALIGNMENT_TITLES = {
    "se3": "SE(3)",
    "sim3": "Sim(3)",
    "posyaw": "pos+yaw (4-DOF)",
}
MIN_MATCHED_POSES = 3
RPE_REL_DELTA_TOL = 0.1


def to_evo(traj, name=None) -> PoseTrajectory3D:
    """readers.Trajectory -> evo PoseTrajectory3D (stamps in seconds)."""
    return PoseTrajectory3D(
        positions_xyz=traj.p_w_b,
        orientations_quat_wxyz=traj.q_w_b_wxyz,
        timestamps=traj.t_s,
        name=name or traj.path,
    )


def _span(t):
    return float(t[0]), float(t[-1])


def associate(gt, est, max_diff_s: float):
    """Matches stamps (evo's nearest-time association). Returns (gt_sync, est_sync, info).

    Raises EvalError for no time overlap, no stamp pair within max_diff_s, or fewer than
    MIN_MATCHED_POSES pairs.
    """
    g0, g1 = _span(gt.t_s)
    e0, e1 = _span(est.t_s)
    start, end = max(g0, e0), min(g1, e1)
    if end < start - max_diff_s:
        raise EvalError(
            f"{est.path}: no time overlap with {gt.path} "
            f"(estimate {e0:.3f}..{e1:.3f} s, ground truth {g0:.3f}..{g1:.3f} s)"
        )
    gt_evo, est_evo = to_evo(gt), to_evo(est)
    try:
        gt_sync, est_sync = sync.associate_trajectories(
            gt_evo, est_evo, max_diff=max_diff_s
        )
    except sync.SyncException:
        raise EvalError(
            f"{est.path}: no stamp within {max_diff_s} s of a stamp of {gt.path} "
            f"(overlap {start:.3f}..{end:.3f} s; try a larger --max-diff)"
        ) from None
    n = est_sync.num_poses
    if n < MIN_MATCHED_POSES:
        raise EvalError(
            f"{est.path}: only {n} poses matched {gt.path} within {max_diff_s} s, "
            f"need at least {MIN_MATCHED_POSES}"
        )

    def side(traj, synced):
        t0, t1 = _span(traj.t_s)
        matched = int(np.unique(synced.timestamps).size)
        return {
            "poses": traj.num_poses,
            "matched_poses": matched,
            "unmatched_poses": traj.num_poses - matched,
            "unmatched_fraction": (traj.num_poses - matched) / traj.num_poses,
            "start_s": t0,
            "end_s": t1,
            "duration_s": t1 - t0,
            "time_before_overlap_s": max(0.0, start - t0),
            "time_after_overlap_s": max(0.0, t1 - end),
        }

    dt = np.abs(gt_sync.timestamps - est_sync.timestamps)
    info = {
        "max_diff_s": max_diff_s,
        "matched_poses": n,
        "start_s": float(start),
        "end_s": float(end),
        "duration_s": float(end - start),
        "stamp_diff_max_s": float(np.max(dt)),
        "stamp_diff_mean_s": float(np.mean(dt)),
        "est": side(est, est_sync),
        "gt": side(gt, gt_sync),
    }
    return gt_sync, est_sync, info


def posyaw_alignment(p_est: np.ndarray, p_gt: np.ndarray):
    """Closed-form 4-DOF alignment (see the module doc). Returns (R (3x3), t (3,), degenerate)."""
    mu_e, mu_g = p_est.mean(axis=0), p_gt.mean(axis=0)
    a, b = p_est - mu_e, p_gt - mu_g
    s_sin = float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    s_cos = float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    degenerate = math.hypot(s_sin, s_cos) <= 1e-12 * max(1.0, float(np.sum(a[:, :2] ** 2)))
    yaw = math.atan2(s_sin, s_cos) if not degenerate else 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t = mu_g - r @ mu_e
    return r, t, degenerate


def _alignment_dict(r, t, s):
    roll, pitch, yaw = evo_tf.euler_from_matrix(r, "sxyz")
    return {
        "rotation_matrix": np.asarray(r).tolist(),
        "rotation_rpy_deg": [math.degrees(roll), math.degrees(pitch), math.degrees(yaw)],
        "translation_m": np.asarray(t, dtype=float).tolist(),
        "scale": float(s),
    }


def align(gt_sync, est_sync, method: str):
    """Returns (aligned copy of est_sync, alignment dict, notes). Raises EvalError if degenerate."""
    est = copy.deepcopy(est_sync)
    notes = []
    if method in ("se3", "sim3"):
        try:
            r, t, s = est.align(gt_sync, correct_scale=(method == "sim3"))
        except geometry.GeometryException as e:
            raise EvalError(
                f"{ALIGNMENT_TITLES[method]} alignment impossible: {e} "
                "(matched positions collinear or static?)"
            ) from None
    elif method == "posyaw":
        r, t, degenerate = posyaw_alignment(est.positions_xyz, gt_sync.positions_xyz)
        if degenerate:
            notes.append("no horizontal motion: yaw undetermined, 0 used")
        s = 1.0
        est.transform(lie_algebra.se3(r, t))
    else:
        raise ValueError(f"unknown alignment {method!r}")
    return est, _alignment_dict(r, t, s), notes


def _stats(metric) -> dict:
    st = metric.get_all_statistics()
    return {k: float(st[k]) for k in ("rmse", "mean", "median", "std", "min", "max")}


def ate(gt_sync, est_aligned):
    """Returns (position stats in m, rotation stats in deg, per-pose position errors)."""
    ape_t = metrics.APE(metrics.PoseRelation.translation_part)
    ape_t.process_data((gt_sync, est_aligned))
    ape_r = metrics.APE(metrics.PoseRelation.rotation_angle_deg)
    ape_r.process_data((gt_sync, est_aligned))
    return _stats(ape_t), _stats(ape_r), np.asarray(ape_t.error)


def rpe(gt_sync, est_sync, deltas_m):
    """RPE per path-length delta. Returns (results list, skipped list)."""
    gt_length = float(gt_sync.path_length)
    results, skipped = [], []
    for delta in deltas_m:
        if delta > gt_length:
            skipped.append(
                {
                    "delta_m": delta,
                    "reason": f"longer than the matched ground-truth path ({gt_length:.2f} m)",
                }
            )
            continue
        entry = {"delta_m": delta}
        try:
            for key, relation in (
                ("translation_m", metrics.PoseRelation.translation_part),
                ("rotation_deg", metrics.PoseRelation.rotation_angle_deg),
            ):
                m = metrics.RPE(
                    relation,
                    delta=delta,
                    delta_unit=Unit.meters,
                    rel_delta_tol=RPE_REL_DELTA_TOL,
                    all_pairs=True,
                    pairs_from_reference=True,
                )
                m.process_data((gt_sync, est_sync))
                entry[key] = _stats(m)
                entry["pairs"] = int(len(m.error))
        except evo_filters.FilterException:
            skipped.append(
                {
                    "delta_m": delta,
                    "reason": "no pose pair this far apart along the ground truth "
                    f"(within {RPE_REL_DELTA_TOL:.0%})",
                }
            )
            continue
        results.append(entry)
    return results, skipped


def evaluate(gt, est, alignments, rpe_deltas_m, max_diff_s):
    """Runs everything. Returns (result dict for report.json, plot data dict)."""
    gt_sync, est_sync, assoc = associate(gt, est, max_diff_s)
    result = {
        "association": assoc,
        "path_length_m": {
            "gt": float(gt_sync.path_length),
            "est": float(est_sync.path_length),
        },
        "ate": {},
    }
    plot = {"t_s": gt_sync.timestamps.copy(), "gt_xyz": gt_sync.positions_xyz.copy(),
            "aligned": {}, "errors": {}}
    for method in alignments:
        try:
            est_aligned, alignment, notes = align(gt_sync, est_sync, method)
        except EvalError as e:
            result["ate"][method] = {"error": str(e)}
            continue
        pos, rot, err = ate(gt_sync, est_aligned)
        entry = {"alignment": alignment, "position_m": pos, "rotation_deg": rot}
        if notes:
            entry["notes"] = notes
        result["ate"][method] = entry
        plot["aligned"][method] = est_aligned.positions_xyz.copy()
        plot["errors"][method] = err
    results, skipped = rpe(gt_sync, est_sync, rpe_deltas_m)
    result["rpe"] = {
        "delta_unit": "m",
        "pairs": "all pairs, picked on the ground-truth path",
        "rel_delta_tol": RPE_REL_DELTA_TOL,
        "deltas": results,
        "skipped": skipped,
    }
    return result, plot
