"""ATE of a second session in the frame of a first one (a saved map loaded and merged into).

Both sessions fly in the same world, so their ground truths share one frame. The alignment is
estimated once, on the reference session (its estimate against its ground truth, as
evaluate.align does it), and applied unchanged to the second session's estimate: a trajectory
merged into the reference's map lands on its ground truth, one in an unrelated frame does not.
The second session's own alignment is reported next to it for comparison.
"""

import copy
import os
import tempfile

import numpy as np

from evo.core import lie_algebra

from . import EvalError
from . import evaluate as E


def read_without_first_rows(path: str, n: int, time_unit: str = "auto"):
    """The trajectory in @p path without its first @p n data rows (a loaded map's keyframes in a
    vins_result_loop.csv), dropped before the reader sorts the poses by time: the map's stamps
    may overlap the session's. Raises EvalError."""
    from .readers import read_trajectory, resolve_path

    if n < 0:
        raise EvalError(f"{path}: cannot drop {n} rows")
    if n == 0:
        return read_trajectory(path, time_unit)
    path = resolve_path(path)
    try:
        with open(path) as f:
            lines = f.readlines()
    except OSError as e:
        raise EvalError(f"{path}: cannot be read ({e.strerror})") from None
    data = [i for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]
    if n >= len(data):
        raise EvalError(f"{path}: {len(data)} rows, none left after dropping {n}")
    dropped = set(data[:n])
    with tempfile.TemporaryDirectory() as d:
        tmp = os.path.join(d, os.path.basename(path))
        with open(tmp, "w") as f:
            f.writelines(line for i, line in enumerate(lines) if i not in dropped)
        traj = read_trajectory(tmp, time_unit)
    traj.path = path
    traj.notes = list(traj.notes) + [f"first {n} rows dropped"]
    return traj


def ate_in_reference_frame(ref_gt, ref_est, gt, est, method: str, max_diff_s: float) -> dict:
    """Returns {"reference": ATE of ref_est with its alignment, "transferred": ATE of est with
    the reference's alignment, "own": ATE of est with its own alignment}; each entry holds
    "alignment", "position_m", "rotation_deg" and "matched_poses". Raises EvalError."""
    ref_gt_sync, ref_est_sync, ref_info = E.associate(ref_gt, ref_est, max_diff_s)
    ref_aligned, ref_alignment, _ = E.align(ref_gt_sync, ref_est_sync, method)
    gt_sync, est_sync, info = E.associate(gt, est, max_diff_s)

    r = np.asarray(ref_alignment["rotation_matrix"])
    t = np.asarray(ref_alignment["translation_m"])
    s = ref_alignment["scale"]
    transferred = copy.deepcopy(est_sync)
    transferred.scale(s)
    transferred.transform(lie_algebra.se3(r, t))
    own_aligned, own_alignment, _ = E.align(gt_sync, est_sync, method)

    def entry(gt_s, est_s, alignment, matched):
        pos, rot, _ = E.ate(gt_s, est_s)
        return {"alignment": alignment, "position_m": pos, "rotation_deg": rot,
                "matched_poses": matched}

    return {
        "method": method,
        "reference": entry(ref_gt_sync, ref_aligned, ref_alignment, ref_info["matched_poses"]),
        "transferred": entry(gt_sync, transferred, ref_alignment, info["matched_poses"]),
        "own": entry(gt_sync, own_aligned, own_alignment, info["matched_poses"]),
    }
