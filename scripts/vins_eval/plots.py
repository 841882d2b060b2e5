"""PNG plots; matplotlib is imported here only, with the Agg backend (no display needed)."""

import os

import numpy as np

from . import EvalError
from .evaluate import ALIGNMENT_TITLES

TRAJECTORY_TOP = "trajectory_top.png"
ATE_OVER_TIME = "ate_over_time.png"
_STYLES = {"se3": ("tab:blue", "-"), "sim3": ("tab:orange", "--"), "posyaw": ("tab:green", ":")}
#: Order of preference for the single-alignment error plot.
_ERROR_PLOT_ORDER = ("se3", "posyaw", "sim3")


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure

    return Figure(figsize=(8, 6), dpi=100, layout="constrained")


def _save(fig, path):
    try:
        fig.savefig(path)
    except OSError as e:
        raise EvalError(f"{path}: cannot write ({e.strerror})") from None


def write_plots(plot: dict, report: dict, out_dir: str) -> dict:
    """Writes both PNGs into out_dir; returns {"trajectory_top": name, "ate_over_time": name}."""
    written = {}
    fig = _figure()
    ax = fig.add_subplot()
    gt = plot["gt_xyz"]
    ax.plot(gt[:, 0], gt[:, 1], color="black", lw=1.5, label="ground truth")
    for method, xyz in plot["aligned"].items():
        color, ls = _STYLES[method]
        rmse = report["ate"][method]["position_m"]["rmse"]
        ax.plot(xyz[:, 0], xyz[:, 1], color=color, ls=ls, lw=1.0,
                label=f"estimate, {ALIGNMENT_TITLES[method]} aligned (ATE {rmse:.3f} m)")
    ax.plot(gt[0, 0], gt[0, 1], "ko", ms=5, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("top view (x-y) of the matched poses")
    path = os.path.join(out_dir, TRAJECTORY_TOP)
    _save(fig, path)
    written["trajectory_top"] = TRAJECTORY_TOP

    fig = _figure()
    ax = fig.add_subplot()
    method = next((m for m in _ERROR_PLOT_ORDER if m in plot["errors"]), None)
    t = plot["t_s"] - plot["t_s"][0]
    if method is not None:
        err = plot["errors"][method]
        stats = report["ate"][method]["position_m"]
        color, _ = _STYLES[method]
        ax.plot(t, err, color=color, lw=1.0, label="position error")
        ax.axhline(stats["rmse"], color="red", ls="--", lw=1.0,
                   label=f"rmse {stats['rmse']:.4f} m")
        ax.axhline(stats["median"], color="gray", ls=":", lw=1.0,
                   label=f"median {stats['median']:.4f} m")
        ax.set_ylim(bottom=0.0, top=max(1e-6, float(np.max(err)) * 1.05))
        ax.legend(fontsize="small")
        ax.set_title(f"ATE over time after {ALIGNMENT_TITLES[method]} alignment")
    else:
        ax.set_title("ATE over time: no alignment succeeded")
    ax.set_xlabel(f"time since {plot['t_s'][0]:.3f} s [s]")
    ax.set_ylabel("position error [m]")
    ax.grid(True, alpha=0.3)
    path = os.path.join(out_dir, ATE_OVER_TIME)
    _save(fig, path)
    written["ate_over_time"] = ATE_OVER_TIME
    return written
