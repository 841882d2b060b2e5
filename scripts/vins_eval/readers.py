"""Trajectory file readers (no evo, no matplotlib: importing this module is cheap).

Accepted inputs (the format is recognised from the content, not the file name):

* comma-separated, ``t, px, py, pz, qw, qx, qy, qz [, more columns]``:
  - VINS-Mono's ``vins_result_no_loop.csv`` (``..., vx, vy, vz,``, trailing comma) and
    ``vins_result_loop.csv`` (8 columns), no header;
  - EuRoC ASL ground truth ``state_groundtruth_estimate0/data.csv`` (``#timestamp`` header,
    then p, q_wxyz, v, b_w, b_a);
* whitespace-separated TUM, ``t tx ty tz qx qy qz qw`` with ``#`` comments;
* a folder holding ``mav0/`` (or the ``mav0/`` folder itself): its
  ``state_groundtruth_estimate0/data.csv``.

Time stamps may be integers or doubles, in nanoseconds or seconds. The unit comes from a header
that names it (``[ns]``, ``(ns)``, ``(s)``, ``[s]``), else from the values: nanoseconds when the
largest stamp exceeds 1e11 (3000 years in seconds, 100 s in ns) or the median step exceeds 1e3
(a step of 17 minutes in seconds, 1 us in ns). Output stamps are always seconds (float64).
"""

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from . import EvalError

#: Largest tolerated deviation of a quaternion's norm from 1 before the row counts as garbled.
QUAT_NORM_TOL = 0.1
#: Stamps above this are nanoseconds (see the module doc).
NS_MAGNITUDE_THRESHOLD = 1e11
#: A median stamp step above this means nanoseconds.
NS_STEP_THRESHOLD = 1e3

_INT_RE = re.compile(r"^[+-]?\d+$")
_UNIT_RE = re.compile(r"[\[(]\s*(ns|s)\s*[\])]", re.IGNORECASE)
_GT_RELPATHS = (
    os.path.join("mav0", "state_groundtruth_estimate0", "data.csv"),
    os.path.join("state_groundtruth_estimate0", "data.csv"),
)


@dataclass
class Trajectory:
    """Poses of the body in the world, sorted by time, unique stamps.

    Attributes:
      t_s: (N,) stamps in seconds.
      p_w_b: (N, 3) positions.
      q_w_b_wxyz: (N, 4) unit Hamilton quaternions, w first.
      path: the file read.
      fmt: "vins_csv", "euroc_csv" or "tum".
      time_unit: "ns" or "s" (unit of the file's stamps).
      notes: things the reader fixed on the way (sorting, duplicates), for the report.
    """

    t_s: np.ndarray
    p_w_b: np.ndarray
    q_w_b_wxyz: np.ndarray
    path: str
    fmt: str
    time_unit: str
    notes: list = field(default_factory=list)

    @property
    def num_poses(self) -> int:
        return int(self.t_s.shape[0])


def resolve_path(path: str) -> str:
    """Returns the trajectory file for ``path`` (a file, or a folder holding mav0/)."""
    if not os.path.exists(path):
        raise EvalError(f"{path}: no such file or folder")
    if os.path.isdir(path):
        for rel in _GT_RELPATHS:
            candidate = os.path.join(path, rel)
            if os.path.isfile(candidate):
                return candidate
        raise EvalError(
            f"{path}: folder holds no mav0/state_groundtruth_estimate0/data.csv"
        )
    return path


def _unit_from_header(header: str):
    """'ns' or 's' when the first field of a header line names the stamp unit, else None."""
    first = re.split(r"[,\s]\s*(?=[A-Za-z_])", header.lstrip("#").strip(), maxsplit=1)[0]
    m = _UNIT_RE.search(first)
    return m.group(1).lower() if m else None


def _unit_from_values(t_raw: np.ndarray) -> str:
    if t_raw.size == 0:
        return "s"
    if np.max(np.abs(t_raw)) > NS_MAGNITUDE_THRESHOLD:
        return "ns"
    steps = np.diff(np.sort(t_raw))
    steps = steps[steps > 0]
    if steps.size and float(np.median(steps)) > NS_STEP_THRESHOLD:
        return "ns"
    return "s"


def _parse_number(tok: str, path: str, lineno: int, col: int) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise EvalError(
            f"{path}: line {lineno}: column {col + 1} ({tok!r}) is not a number"
        ) from None
    if not math.isfinite(v):
        raise EvalError(f"{path}: line {lineno}: column {col + 1} is {tok!r}")
    return v


def _looks_like_header(tokens) -> bool:
    """A first row of names (e.g. 'timestamp,x,y,...') rather than a garbled data row."""
    for tok in tokens:
        try:
            float(tok)
            return False
        except ValueError:
            pass
    return True


def read_trajectory(path: str, time_unit: str = "auto") -> Trajectory:
    """Reads a trajectory file or ASL folder; raises EvalError naming the file and line.

    Args:
      path: file or folder (see the module doc).
      time_unit: "auto" (header, then magnitude), "s" or "ns" to force the unit of the stamps.
    """
    fpath = resolve_path(path)
    try:
        with open(fpath, "r", encoding="utf-8") as f:
            text = f.read()
    except UnicodeDecodeError:
        raise EvalError(f"{fpath}: not a text file") from None
    except OSError as e:
        raise EvalError(f"{fpath}: cannot read ({e.strerror})") from None

    header = None
    delimiter = None  # "," or None (whitespace), decided by the first data row
    ncols = None
    t_raw, t_is_int, poses, linenos = [], [], [], []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#") or s.startswith("%"):
            if header is None and not poses:
                header = s
            continue
        if delimiter is None:
            delimiter = "," if "," in s else None
        if delimiter == ",":
            tokens = [tok.strip() for tok in s.split(",")]
            while tokens and tokens[-1] == "":  # VINS-Mono ends each row with ','
                tokens.pop()
        else:
            if "," in s:
                raise EvalError(
                    f"{fpath}: line {lineno}: comma in a whitespace-separated (TUM) file"
                )
            tokens = s.split()
        if ncols is None:
            if not poses and header is None and _looks_like_header(tokens):
                header = s
                delimiter = None
                continue
            ncols = len(tokens)
            if delimiter == "," and ncols < 8:
                raise EvalError(
                    f"{fpath}: line {lineno}: {ncols} columns, need at least 8 "
                    "(t, px, py, pz, qw, qx, qy, qz)"
                )
            if delimiter is None and ncols != 8:
                raise EvalError(
                    f"{fpath}: line {lineno}: {ncols} columns, a TUM row has 8 "
                    "(t tx ty tz qx qy qz qw)"
                )
        if len(tokens) != ncols:
            raise EvalError(
                f"{fpath}: line {lineno}: {len(tokens)} columns, expected {ncols} "
                "like the first row (truncated or garbled row?)"
            )
        for col, tok in enumerate(tokens):
            if tok == "":
                raise EvalError(f"{fpath}: line {lineno}: column {col + 1} is empty")
        vals = [_parse_number(tok, fpath, lineno, c) for c, tok in enumerate(tokens[:8])]
        for c, tok in enumerate(tokens[8:], start=8):
            _parse_number(tok, fpath, lineno, c)
        if delimiter == ",":
            q = vals[4:8]  # w x y z
        else:
            q = [vals[7], vals[4], vals[5], vals[6]]  # TUM: x y z w -> w x y z
        qn = math.sqrt(sum(c * c for c in q))
        if abs(qn - 1.0) > QUAT_NORM_TOL:
            raise EvalError(
                f"{fpath}: line {lineno}: quaternion norm {qn:.6g} is not 1 "
                "(wrong column order or garbled row?)"
            )
        t_is_int.append(bool(_INT_RE.match(tokens[0])))
        t_raw.append(int(tokens[0]) if t_is_int[-1] else vals[0])
        poses.append(vals[1:4] + [c / qn for c in q])
        linenos.append(lineno)

    if not poses:
        raise EvalError(f"{fpath}: no pose rows")

    if delimiter == ",":
        fmt = "euroc_csv" if header is not None else "vins_csv"
    else:
        fmt = "tum"

    t_float = np.array([float(v) for v in t_raw], dtype=np.float64)
    if time_unit == "auto":
        unit = (_unit_from_header(header) if header else None) or _unit_from_values(t_float)
    elif time_unit in ("s", "ns"):
        unit = time_unit
    else:
        raise ValueError(f"time_unit must be auto, s or ns, not {time_unit!r}")

    if unit == "ns":
        # Integers are divided exactly by Python before rounding to a double.
        t_s = np.array(
            [v / 1_000_000_000 if is_int else v * 1e-9 for v, is_int in zip(t_raw, t_is_int)],
            dtype=np.float64,
        )
    else:
        t_s = t_float

    arr = np.array(poses, dtype=np.float64)
    notes = []
    order = np.argsort(t_s, kind="stable")
    if np.any(np.diff(t_s) < 0):
        notes.append("rows were not in time order; sorted by time")
    t_s, arr = t_s[order], arr[order]
    keep = np.concatenate(([True], np.diff(t_s) > 0))
    if not np.all(keep):
        dup_lines = [linenos[i] for i in order[~keep]][:5]
        n_dup = int(np.sum(~keep))
        where = ", ".join(map(str, dup_lines)) + (", ..." if n_dup > len(dup_lines) else "")
        notes.append(
            f"dropped {n_dup} row(s) repeating an earlier stamp (line {where})"
        )
        t_s, arr = t_s[keep], arr[keep]

    return Trajectory(
        t_s=t_s,
        p_w_b=arr[:, 0:3].copy(),
        q_w_b_wxyz=arr[:, 3:7].copy(),
        path=fpath,
        fmt=fmt,
        time_unit=unit,
        notes=notes,
    )
