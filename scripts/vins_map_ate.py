#!/usr/bin/env python3
"""ATE of a second session in the first session's frame (map save / load / merge).

Usage: vins_map_ate.py --ref-gt <A> --ref-est <A's result> --gt <B> --est <B's result>
                       [--skip N] [--align se3|posyaw] [--max-diff 0.01] [--json FILE]

The alignment is estimated on the reference session (--ref-est against --ref-gt) and applied
unchanged to --est, whose ATE against --gt is reported ("in A's frame"), next to --est's ATE with
its own alignment and the reference's. Both ground truths must share one frame (sequences
generated in the same world: vins_sim_generate --scene-seed). --skip drops the first N rows of
--est: the loaded map's keyframes, which come first in vins_result_loop.csv
(summary.json: map_keyframes_loaded). Run it with the project's venv (build/venv/bin/python).
Exit codes: 0 ok, 1 evaluation error, 2 usage error.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from vins_eval import EvalError  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="vins_map_ate.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ref-gt", required=True, help="reference ground truth (file or folder)")
    p.add_argument("--ref-est", required=True, help="reference estimate (defines the frame)")
    p.add_argument("--gt", required=True, help="second session's ground truth")
    p.add_argument("--est", required=True, help="second session's estimate")
    p.add_argument("--skip", type=int, default=0, metavar="N", help="drop --est's first N rows")
    p.add_argument("--align", choices=("se3", "posyaw"), default="se3",
                   help="alignment estimated on the reference (default: se3)")
    p.add_argument("--max-diff", type=float, default=0.01, metavar="SECONDS",
                   help="largest stamp difference for association (default: 0.01)")
    p.add_argument("--json", metavar="FILE", help="also write the result as JSON")
    args = p.parse_args(argv)
    try:
        from vins_eval.map_ate import ate_in_reference_frame, read_without_first_rows
        from vins_eval.readers import read_trajectory

        est = read_without_first_rows(args.est, args.skip)
        result = ate_in_reference_frame(read_trajectory(args.ref_gt),
                                        read_trajectory(args.ref_est),
                                        read_trajectory(args.gt), est, args.align, args.max_diff)
    except EvalError as e:
        print(f"vins_map_ate: error: {e}", file=sys.stderr)
        return 1
    print(f"ATE ({args.align}), position RMSE / max [m], poses:")
    for key, title in (("reference", "reference, its own alignment"),
                       ("transferred", "second, in the reference's frame"),
                       ("own", "second, its own alignment")):
        e = result[key]
        print(f"  {title:34s} {e['position_m']['rmse']:9.4f} {e['position_m']['max']:9.4f} "
              f"{e['matched_poses']:6d}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
