"""Trajectory files: ``(t, q)`` with ``t`` shape (N,) in seconds and ``q`` shape (N, 6) in radians.

Formats (chosen by the file ending):

- ``.csv`` — header ``t,shoulder_pan,shoulder_lift,elbow,wrist_1,wrist_2,wrist_3``;
- ``.txt`` — whitespace-separated, no header, t then six joints (the performance's
  own teach recordings);
- ``.npy`` — an N×7 float array, t in column 0.

Reading validates: a clear :class:`TrajectoryError` names the file, the row and the
fix for NaN, too few columns, fewer than two samples or time that goes backwards.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import TrajectoryError
from .ur5e import JOINT_NAMES

CSV_HEADER = ",".join(("t",) + JOINT_NAMES)
TRAJECTORY_SUFFIXES = (".csv", ".txt", ".npy")


def load_trajectory(path, allow_repeated_times: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Read a trajectory file; returns ``(t, q)``. See the module docstring for formats.

    ``allow_repeated_times`` admits equal consecutive stamps (raw teach recordings);
    time must never go backwards.
    """
    path = Path(path)
    if not path.exists():
        raise TrajectoryError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            data = np.load(path, allow_pickle=False)
        except Exception as e:  # numpy raises several kinds for a bad file
            raise TrajectoryError(f"{path}: not a readable .npy array ({e})") from None
        data = np.asarray(data)
        if data.ndim != 2 or data.shape[1] != 7:
            raise TrajectoryError(f"{path}: expected an N×7 array (t and six joints), got shape {data.shape}")
        first_row = 0
    elif suffix in (".csv", ".txt"):
        data, first_row = _read_text(path, suffix)
    else:
        raise TrajectoryError(f"{path}: unknown trajectory format {suffix!r}; use .csv, .txt or .npy")
    try:
        data = data.astype(float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"{path}: values must be numbers") from None
    _validate(path, data, first_row, allow_repeated_times)
    return data[:, 0].copy(), data[:, 1:].copy()


def _read_text(path: Path, suffix: str):
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise TrajectoryError(f"{path}: cannot be read ({e})") from None
    rows, first_row = [], 1
    sep = "," if suffix == ".csv" else None
    start = 0
    if suffix == ".csv":
        if not lines:
            raise TrajectoryError(f"{path}: empty file; expected the header {CSV_HEADER}")
        header = [h.strip() for h in lines[0].split(",")]
        if header != CSV_HEADER.split(","):
            raise TrajectoryError(f"{path}: row 1: expected the header {CSV_HEADER}, got {lines[0].strip()!r}")
        start, first_row = 1, 2
    for i, line in enumerate(lines[start:], start=start + 1):
        if not line.strip():
            continue
        parts = line.split(sep)
        if len(parts) != 7:
            raise TrajectoryError(f"{path}: row {i}: expected 7 values (t and six joints), got {len(parts)}")
        try:
            rows.append([float(x) for x in parts])
        except ValueError:
            raise TrajectoryError(f"{path}: row {i}: values must be numbers, got {line.strip()!r}") from None
    if not rows:
        return np.zeros((0, 7)), first_row
    return np.array(rows), first_row


def _validate(path, data, first_row, allow_repeated_times):
    if len(data) < 2:
        raise TrajectoryError(f"{path}: needs at least two samples, got {len(data)}")
    bad = ~np.isfinite(data)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        col = ("t",) + JOINT_NAMES
        raise TrajectoryError(
            f"{path}: row {r + first_row}, column {col[c]}: {data[r, c]} is not a number; "
            f"{int(bad.any(axis=1).sum())} row(s) affected: remove or re-record them")
    dt = np.diff(data[:, 0])
    back = np.flatnonzero(dt < 0 if allow_repeated_times else dt <= 0)
    if back.size:
        r = back[0] + 1
        raise TrajectoryError(
            f"{path}: row {r + first_row}: time {data[r, 0]:g} s does not increase after {data[r - 1, 0]:g} s; "
            "times must increase (use `breathless clean` on raw recordings)")


def save_trajectory(path, t, q) -> Path:
    """Write ``(t, q)`` as .csv (with header), .txt (no header) or .npy (N×7)."""
    path = Path(path)
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    if q.shape != (t.size, 6):
        raise ValueError(f"q must have shape ({t.size}, 6), got {q.shape}")
    data = np.column_stack([t, q])
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        np.save(path, data)
    elif suffix == ".csv":
        np.savetxt(path, data, delimiter=",", header=CSV_HEADER, comments="", fmt="%.12g")
    elif suffix == ".txt":
        np.savetxt(path, data, fmt="%.12g")
    else:
        raise TrajectoryError(f"{path}: unknown trajectory format {suffix!r}; use .csv, .txt or .npy")
    return path


def uniform_rate(t: np.ndarray) -> float:
    """The sample rate of uniformly spaced times (Hz); NaN when the spacing varies."""
    dt = np.diff(t)
    if dt.size == 0:
        return math.nan
    return 1.0 / dt.mean() if np.ptp(dt) < 1e-6 * max(dt.mean(), 1e-12) + 1e-9 else math.nan
