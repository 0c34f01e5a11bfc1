"""The tap cue: a firm push on the arm, told apart from accidental bumps.

After zeroing the force sensor the detector takes a baseline (the mean force vector
of the first ``window`` samples), then watches the magnitude of the force relative to
it, ``m_i = |f_i − f_baseline|`` (N). It fires at the first sample where the moving
average of the last ``window`` magnitudes exceeds ``threshold``. At 500 Hz the default
window of 10 spans 20 ms: a bump of a few milliseconds cannot lift the average over
20 N, a push that builds up over 10 ms does within about 15 ms.

- :func:`tap_signal` / :func:`detect_tap` — pure functions over a force array, for the
  CLI (``breathless detect-tap``), plots and tests;
- :class:`TapDetector` — the same rule one sample at a time, for the robot;
- :class:`ForceTrace` — what a tap wait keeps of the forces it watched (``TapEvent.trace``,
  ``robot.tap_trace``): a ring of the newest :data:`TRACE_S` seconds. The detector itself needs
  only its window; the trace is for the plot of the push and what came before it. A wait without
  a timeout (the show's "tap to begin") may last an hour: kept whole, its trace grew by about
  250 kB/s; the ring holds 15,000 samples (480 kB) however long the wait.
"""
from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np

from ..arm.controller import RATE
from ..core.errors import UserError

WINDOW = 10
THRESHOLD = 20.0
TRACE_S = 30.0
"""Seconds of force a tap wait keeps in its trace (the newest)."""


def _forces(forces) -> np.ndarray:
    f = np.asarray(forces, dtype=float)
    if f.ndim != 2 or f.shape[1] < 3:
        raise ValueError(f"forces must have shape (N, 3) or (N, 6) (fx fy fz first), got {f.shape}")
    return f[:, :3]


def tap_signal(forces, window: int = WINDOW, baseline=None) -> np.ndarray:
    """Moving average of force magnitudes relative to the baseline.

    Parameters
    ----------
    forces : array, shape (N, 3) or (N, 6)
        Force samples in N (fx, fy, fz first), at the sensor rate.
    window : int
        Samples averaged.
    baseline : array (3,), optional
        Rest force; default the mean of the first ``window`` samples.

    Returns
    -------
    avg : array, shape (N,)
        N; NaN for the first ``window − 1`` samples (not enough history).
    """
    f = _forces(forces)
    window = int(window)
    if window < 1:
        raise ValueError("window must be at least 1 sample")
    if baseline is None:
        baseline = f[:window].mean(axis=0) if len(f) else np.zeros(3)
    m = np.linalg.norm(f - np.asarray(baseline, dtype=float), axis=1)
    avg = np.full(m.shape, np.nan)
    if m.size >= window:
        c = np.concatenate([[0.0], np.cumsum(m)])
        avg[window - 1:] = (c[window:] - c[:-window]) / window
    return avg


def detect_tap(forces, window: int = WINDOW, threshold: float = THRESHOLD, baseline=None) -> int | None:
    """Index of the first sample whose moving average (see :func:`tap_signal`) exceeds
    ``threshold`` N, or None. The baseline samples themselves never fire."""
    avg = tap_signal(forces, window, baseline)
    start = int(window) if baseline is None else 0
    above = np.flatnonzero(avg[start:] > threshold)
    return int(above[0]) + start if above.size else None


class TapDetector:
    """Online version of :func:`detect_tap`: feed force samples one at a time.

    The first ``window`` samples after :meth:`reset` (or the ``baseline`` given) set the
    rest force; :meth:`update` returns True at the sample that fires.
    """

    def __init__(self, window: int = WINDOW, threshold: float = THRESHOLD, baseline=None):
        if int(window) < 1:
            raise ValueError("window must be at least 1 sample")
        self.window = int(window)
        self.threshold = float(threshold)
        self.reset(baseline)

    def reset(self, baseline=None):
        self.baseline = None if baseline is None else np.asarray(baseline, dtype=float)[:3]
        self._rest: list[np.ndarray] = []
        self._mags: deque = deque(maxlen=self.window)
        self._sum = 0.0
        self.average = float("nan")

    def update(self, force) -> bool:
        f = np.asarray(force, dtype=float)[:3]
        if self.baseline is None:
            self._rest.append(f)
            if len(self._rest) == self.window:
                self.baseline = np.mean(self._rest, axis=0)
            return False
        m = float(np.linalg.norm(f - self.baseline))
        if len(self._mags) == self.window:
            self._sum -= self._mags[0]
        self._mags.append(m)
        self._sum += m
        if len(self._mags) < self.window:
            return False
        self.average = self._sum / self.window
        return self.average > self.threshold


class ForceTrace:
    """A ring of the newest ``seconds`` of force samples at ``rate``: stamps (s) and (fx, fy, fz) (N),
    in preallocated arrays (its memory is fixed when it is made). :meth:`extend` adds samples in
    order; :meth:`arrays` gives the kept ones, oldest first; ``first_t`` / ``last_t`` are the stamps
    of the first and the newest sample ever added, ``total`` how many were."""

    def __init__(self, seconds: float = TRACE_S, rate: float = RATE):
        self.capacity = max(int(WINDOW), int(round(float(seconds) * float(rate))))
        self._t = np.empty(self.capacity)
        self._f = np.empty((self.capacity, 3))
        self.total = 0
        self.first_t = self.last_t = None

    def __len__(self) -> int:
        return min(self.total, self.capacity)

    @property
    def nbytes(self) -> int:
        return self._t.nbytes + self._f.nbytes

    def extend(self, t, f):
        """Add samples ``t`` (M,) s, ``f`` (M, 3) or (M, 6) N (fx fy fz first), newest last."""
        t = np.asarray(t, dtype=float).reshape(-1)
        m = t.size
        if m == 0:
            return
        f = np.asarray(f, dtype=float).reshape(m, -1)[:, :3]
        if self.first_t is None:
            self.first_t = float(t[0])
        self.last_t = float(t[-1])
        cap = self.capacity
        if m > cap:                      # only the newest capacity samples can stay
            self.total += m - cap
            t, f, m = t[-cap:], f[-cap:], cap
        i = self.total % cap
        head = min(m, cap - i)
        self._t[i:i + head], self._f[i:i + head] = t[:head], f[:head]
        if m > head:
            self._t[:m - head], self._f[:m - head] = t[head:], f[head:]
        self.total += m

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The kept samples, oldest first: (t (K,) s, f (K, 3) N), copies."""
        k = len(self)
        if self.total <= self.capacity:
            return self._t[:k].copy(), self._f[:k].copy()
        i = self.total % self.capacity
        return np.concatenate([self._t[i:], self._t[:i]]), np.vstack([self._f[i:], self._f[:i]])


def load_forces(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a force CSV with header ``t,fx,fy,fz`` (s, N); returns ``(t (N,), f (N, 3))``."""
    from ..core.files import read_text_bounded
    from ..core.limits import MAX_TAKE_SECONDS, MAX_TEXT_BYTES, shown

    path = Path(path)
    # a force log of one take (an hour at 500 Hz is ≈ 60 MB of text)
    lines = read_text_bounded(path, 32 * MAX_TEXT_BYTES, "force log").splitlines()
    if len(lines) > MAX_TAKE_SECONDS * RATE + 1:
        raise UserError(f"{path}: {len(lines)} rows, more than one take (an hour at 500 Hz); cut the log")
    if not lines:
        raise UserError(f"{path}: empty file; expected the header t,fx,fy,fz")
    header = [h.strip().lower() for h in lines[0].split(",")]
    if header[:4] != ["t", "fx", "fy", "fz"]:
        raise UserError(f"{path}: row 1: expected the header t,fx,fy,fz, got {shown(lines[0].strip())}")
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split(",")
        if len(parts) < 4:
            raise UserError(f"{path}: row {i}: expected 4 values (t,fx,fy,fz), got {len(parts)}")
        try:
            row = [float(x) for x in parts[:4]]
        except ValueError:
            raise UserError(f"{path}: row {i}: values must be numbers, got {shown(line.strip())}") from None
        if not np.isfinite(row).all():
            raise UserError(f"{path}: row {i}: {shown(line.strip())} is not a finite number; remove the row")
        rows.append(row)
    if not rows:
        raise UserError(f"{path}: no samples after the header")
    data = np.array(rows)
    if np.any(np.diff(data[:, 0]) <= 0):
        r = int(np.flatnonzero(np.diff(data[:, 0]) <= 0)[0]) + 3
        raise UserError(f"{path}: row {r}: time does not increase; sort the samples by t")
    return data[:, 0], data[:, 1:4]


def push_profile(t, onset: float, peak: float = 40.0, rise: float = 0.01, hold: float = 0.4) -> np.ndarray:
    """A firm push (N, along one axis): ramps to ``peak`` over ``rise`` s, holds, releases."""
    t = np.asarray(t, dtype=float)
    up = np.clip((t - onset) / rise, 0.0, 1.0)
    down = np.clip((onset + rise + hold + rise - t) / rise, 0.0, 1.0)
    return peak * np.minimum(up, down)


def bump_profile(t, at: float, peak: float = 60.0, duration: float = 0.006) -> np.ndarray:
    """An accidental bump (N): a half-sine impulse of ``duration`` s."""
    t = np.asarray(t, dtype=float)
    x = (t - at) / duration
    return np.where((x >= 0) & (x <= 1), peak * np.sin(np.pi * np.clip(x, 0, 1)), 0.0)
