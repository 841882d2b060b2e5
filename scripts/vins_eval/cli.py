"""Command line of vins_evaluate.py. Exit codes: 0 ok, 1 evaluation error, 2 usage error."""

import argparse
import os
import sys

from . import EvalError

_ALIGN_CHOICES = ("se3", "sim3", "posyaw", "all")

DESCRIPTION = """\
Evaluates an estimated trajectory against ground truth: associates poses by time stamp, reports
the time overlap, the ATE (position RMSE/mean/median/max) after SE(3), Sim(3) and position+yaw
(4-DOF) alignment, and the RPE over path-length deltas. Prints a table; with --out also writes
report.json, trajectory_top.png and ate_over_time.png.

Inputs: VINS-Mono csv (t,px,py,pz,qw,qx,qy,qz[,vx,vy,vz][,]), EuRoC ASL ground-truth csv,
TUM (t tx ty tz qx qy qz qw), or a folder holding mav0/. Stamps in ns or s (auto-detected)."""


def _deltas(text: str):
    try:
        vals = [float(tok) for tok in text.split(",") if tok.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}")
    if not vals or any(not (v > 0) for v in vals):
        raise argparse.ArgumentTypeError(f"deltas must be positive: {text!r}")
    return vals


def _positive(text: str):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return v


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="vins_evaluate.py",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--gt", required=True, help="ground truth file or folder holding mav0/")
    p.add_argument("--est", required=True, help="estimated trajectory file")
    p.add_argument("--out", help="output folder for report.json and plots (created)")
    p.add_argument("--align", choices=_ALIGN_CHOICES, default="all",
                   help="alignment(s) for the ATE (default: all)")
    p.add_argument("--rpe-deltas", type=_deltas, default=[1.0, 5.0, 10.0], metavar="D1,D2,...",
                   help="RPE path-length deltas in meters (default: 1,5,10)")
    p.add_argument("--max-diff", type=_positive, default=0.01, metavar="SECONDS",
                   help="largest stamp difference for association (default: 0.01)")
    p.add_argument("--time-unit", choices=("auto", "s", "ns"), default="auto",
                   help="unit of the stamps in both files (default: auto-detect)")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    return p


def run(args) -> dict:
    """Evaluates; returns the report dict. Raises EvalError."""
    from .readers import read_trajectory

    gt = read_trajectory(args.gt, args.time_unit)
    est = read_trajectory(args.est, args.time_unit)

    from . import evaluate, report as report_mod

    alignments = list(evaluate.ALIGNMENTS) if args.align == "all" else [args.align]
    result, plot = evaluate.evaluate(gt, est, alignments, args.rpe_deltas, args.max_diff)
    options = {
        "align": alignments,
        "rpe_deltas_m": list(args.rpe_deltas),
        "max_diff_s": args.max_diff,
        "time_unit": args.time_unit,
    }
    report = report_mod.build_report(gt, est, options, result, {})
    if all("error" in e for e in result["ate"].values()):
        raise EvalError(f"{est.path}: " + "; ".join(e["error"] for e in result["ate"].values()))
    if args.out:
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as e:
            raise EvalError(f"{args.out}: cannot create folder ({e.strerror})") from None
        if not args.no_plots:
            from . import plots

            report["plots"] = plots.write_plots(plot, report, args.out)
        report_mod.write_json(report, args.out)
    print(report_mod.format_table(report))
    if args.out:
        print(f"report: {os.path.join(args.out, 'report.json')}")
    return report


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    try:
        run(args)
    except EvalError as e:
        print(f"vins_evaluate: error: {e}", file=sys.stderr)
        return 1
    return 0
