"""Clean a teach recording so it can be replayed: ``breathless clean RECORDING -o OUT.csv``.

Raw recordings are stair-stepped (each reading repeated 3–4 times at 500 Hz when
the reader polled slower than the controller) and start and end mid-motion.
:func:`clean_recording`:

1. drops the stale repeats, keeping each reading at the time it first appeared;
2. re-times the readings onto a uniform grid at ``rate`` Hz (linear between them);
3. smooths with the widest Gaussian (σ from 0.12 s down to 5 ms) that keeps the
   path within ``max_deviation`` rad of every kept reading;
4. brings both ends to rest with jerk-limited ramps (a stop ramp after the end, and
   a time-reversed stop ramp before the start), so the replay starts and ends still.

The output ``(t, q)`` starts at t = 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TrajectoryError
from .profiles import get_profile
from .transitions import stop_ramp

SIGMAS = (0.12, 0.09, 0.06, 0.04, 0.03, 0.02, 0.012, 0.008, 0.005)
"""Gaussian widths tried, seconds, widest first."""


@dataclass
class CleanInfo:
    """What :func:`clean` did: readings kept / given, σ (s), the largest deviation (rad)."""

    readings: int
    samples_in: int
    sigma: float
    deviation: float
    ramp_in: float
    ramp_out: float


def distinct_readings(t, q):
    """``(t, q)`` with each run of identical readings reduced to its first sample."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = np.any(q[1:] != q[:-1], axis=1) & (t[1:] > t[:-1])
    return t[keep], q[keep]


def _smooth(q: np.ndarray, sigma_samples: float) -> np.ndarray:
    from scipy.ndimage import gaussian_filter1d

    pad = min(int(4 * sigma_samples) + 1, q.shape[0] - 1)
    # odd reflection about the end samples keeps the end velocity, so ends do not bend
    qp = np.pad(q, ((pad, pad), (0, 0)), mode="reflect", reflect_type="odd")
    return gaussian_filter1d(qp, sigma_samples, axis=0, mode="nearest")[pad:pad + q.shape[0]]


def clean(t, q, max_deviation: float = 0.02, rate: float = 500.0, profile="stage"):
    """:func:`clean_recording` plus a :class:`CleanInfo` describing what was done."""
    if not 0 < max_deviation <= 0.02:
        raise ValueError("max_deviation must be in (0, 0.02] rad")
    t_in = np.asarray(t, dtype=float).reshape(-1)
    tk, qk = distinct_readings(t, q)
    if tk.size < 4:
        raise TrajectoryError(f"the recording holds only {tk.size} distinct readings; record longer "
                              "(at least a few hundred milliseconds of motion)")
    dt = 1.0 / rate
    n = int(np.floor((tk[-1] - tk[0]) / dt + 1e-9)) + 1
    tu = tk[0] + np.arange(n) * dt
    qu = np.column_stack([np.interp(tu, tk, qk[:, j]) for j in range(6)])
    chosen = None
    for sigma in SIGMAS:
        qs = _smooth(qu, sigma * rate)
        at = np.column_stack([np.interp(tk, tu, qs[:, j]) for j in range(6)])
        dev = float(np.abs(at - qk).max())
        if dev <= 0.9 * max_deviation:
            chosen = (sigma, qs, dev)
            break
    if chosen is None:  # even the narrowest smoothing deviates: keep the re-timed readings
        qs = qu
        at = np.column_stack([np.interp(tk, tu, qs[:, j]) for j in range(6)])
        chosen = (0.0, qu, float(np.abs(at - qk).max()))
    sigma, qs, dev = chosen
    p = get_profile(profile)
    v0 = (qs[1] - qs[0]) / dt
    a0 = (qs[2] - 2 * qs[1] + qs[0]) / dt**2
    v1 = (qs[-1] - qs[-2]) / dt
    a1 = (qs[-1] - 2 * qs[-2] + qs[-3]) / dt**2
    lim = p.acceleration * 0.9
    _, r_in = stop_ramp(qs[0], -v0, np.clip(a0, -lim, lim), p, dt)
    _, r_out = stop_ramp(qs[-1], v1, np.clip(a1, -lim, lim), p, dt)
    out = np.concatenate([r_in[::-1], qs[1:], r_out[1:]])
    t_out = np.arange(out.shape[0]) * dt
    info = CleanInfo(readings=int(tk.size), samples_in=int(t_in.size), sigma=sigma, deviation=dev,
                     ramp_in=(r_in.shape[0] - 1) * dt, ramp_out=(r_out.shape[0] - 1) * dt)
    return (t_out, out), info


def clean_recording(t, q, max_deviation: float = 0.02, rate: float = 500.0, profile="stage"):
    """A replayable trajectory from a raw teach recording.

    Parameters
    ----------
    t : array-like, shape (N,), s — controller timestamps; repeats allowed
    q : array-like, shape (N, 6), rad
    max_deviation : rad, at most 0.02 — how far the smoothed path may stray from a reading
    rate : Hz of the output

    Returns
    -------
    (t, q) : (M,) s from 0, and (M, 6) rad, uniform at ``rate``, at rest at both ends.
    """
    return clean(t, q, max_deviation, rate, profile)[0]
