#!/usr/bin/env python3
"""Counts the false loops of a run: loop_edges.csv (vins_run, loop_closure 1) against the
ground truth.

Usage: vins_loop_check.py --gt <sequence folder or ground-truth file> --edges <out>/loop_edges.csv
                          [--max-m 0.3] [--max-deg 5] [--max-false 0] [--json FILE] [-v]

An edge whose relative pose is further than --max-m or --max-deg from the ground truth's is
false; the exit code is 3 when there are more than --max-false of them. Run it with the
project's venv (build/venv/bin/python). Exit codes: 0 ok, 1 evaluation error, 2 usage error,
3 too many false loops.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from vins_eval import EvalError  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="vins_loop_check.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gt", required=True, help="ground truth (file or sequence folder)")
    p.add_argument("--edges", required=True, help="loop_edges.csv of the run")
    p.add_argument("--max-m", type=float, default=0.3, help="translation error of a false loop")
    p.add_argument("--max-deg", type=float, default=5.0, help="rotation error of a false loop")
    p.add_argument("--max-false", type=int, default=0, help="false loops allowed (exit 3 above)")
    p.add_argument("--json", metavar="FILE", help="also write the result as JSON")
    p.add_argument("-v", "--verbose", action="store_true", help="list the false loops")
    args = p.parse_args(argv)
    try:
        from vins_eval.loop_check import check_loop_edges, read_loop_edges
        from vins_eval.readers import read_trajectory

        result = check_loop_edges(read_trajectory(args.gt), read_loop_edges(args.edges),
                                  args.max_m, args.max_deg)
    except EvalError as e:
        print(f"vins_loop_check: error: {e}", file=sys.stderr)
        return 1
    t, r = result["translation_error_m"], result["rotation_error_deg"]
    print(f"loop edges {result['edges']} ({result['unmatched']} without ground truth), false "
          f"(> {args.max_m} m or > {args.max_deg} deg) {result['false']}"
          + (f"; error median {t['median']:.3f} m, max {t['max']:.3f} m and {r['max']:.2f} deg"
             if t else ""))
    if args.verbose:
        for e in result["false_edges"]:
            print(f"  false: query {e['query_t_ns']} old {e['old_t_ns']}: {e['error_m']:.3f} m "
                  f"{e['error_deg']:.2f} deg")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 3 if result["false"] > args.max_false else 0


if __name__ == "__main__":
    sys.exit(main())
