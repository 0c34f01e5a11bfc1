"""Clean any recording so it can be replayed: ``breathless clean RECORDING -o OUT.csv``.

Inputs come stair-stepped (a 500 Hz teach recording whose reader polled slower than
the controller: each reading repeated 3–4 times), at other rates (250 Hz pose tracks
made of straight lines between 12.5 Hz keyframes, 10 Hz servo targets as a script
streamed them), with gaps and uneven stamps, starting and ending mid-motion.
:func:`clean`:

1. drops the stale repeats, keeping each reading at the time it first appeared;
2. re-times the readings onto a uniform grid at ``rate`` Hz, straight between them (the
   recorded path is the polyline through the readings, whatever their spacing);
3. smooths with the widest Gaussian (σ from 0.12 s down to 5 ms) that keeps every
   sample within ``max_deviation`` rad of the recorded path *at its own time* (joint-space
   distance to the recorded pose at the same instant). That bounds the geometric
   deviation (distance to the nearest point of the recorded polyline, reported by
   :func:`path_deviation`) and also keeps the timing: a wide Gaussian that stayed on the
   path but lagged or rushed along it would move the dancer's accents;
4. retimes (:func:`breathless_kit.safety.retime.retime` with ``rest=True``): slowed only
   where a speed check fails, timing kept elsewhere, both ends brought to rest along the
   path by the time law itself (no ramp leaves the recorded path, and the ramps into a
   fast motion keep the jerk limit).

0. first, a joint the dancer turned past its range is unwound by whole turns when its whole
   range then fits (a revolute joint at q and at q ± 2π points the same way;
   :func:`~breathless_kit.safety.hints.unwind`), and :class:`CleanInfo` says so; one that
   spans more than fits must be re-taught (the lint says where).

The output ``(t, q)`` starts at t = 0 and passes the lint with ``profile``; checks that
slowing cannot fix raise :class:`~breathless_kit.safety.retime.RetimeRefused`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..arm.controller import RATE
from ..core.errors import TrajectoryError
from ..motion.trajectory import resample
from ..arm.profiles import get_profile

SIGMAS = (0.12, 0.09, 0.06, 0.04, 0.03, 0.02, 0.012, 0.008, 0.005)
"""Gaussian widths tried, seconds, widest first."""

WINDOW = 16
"""Recorded segments searched on either side of the time-aligned one for the nearest point."""


@dataclass
class CleanInfo:
    """What :func:`clean` did: readings kept / given, σ (s), the largest geometric deviation
    (rad) of the smoothed path from the recorded one, the rest ramps (s) and the retiming."""

    readings: int
    samples_in: int
    sigma: float
    deviation: float
    ramp_in: float
    ramp_out: float
    retime: object = None
    """The :class:`~breathless_kit.safety.retime.RetimeInfo`: input times on the recording's clock,
    output times on the cleaned file's (from 0)."""
    timing_deviation: float = 0.0
    """The largest distance (rad) from the recorded pose at the same instant, before retiming."""
    turns: tuple = (0, 0, 0, 0, 0, 0)
    """Whole turns each joint was unwound by (step 0), 0 where nothing changed."""

    def lines(self) -> list[str]:
        head = (f"{self.samples_in} samples, {self.readings} distinct readings; smoothed "
                f"(σ {self.sigma * 1000:.0f} ms, within {self.deviation:.4f} rad of the recorded path, "
                f"{self.timing_deviation:.4f} rad of the pose at the same instant)")
        from ..arm.ur5e import JOINT_NAMES

        turned = [f"{j} unwound by {'+' if k > 0 else '−'}{abs(k)}×2π (the dancer turned it past its range; the "
                  "same pose)" for j, k in zip(JOINT_NAMES, self.turns) if k]
        return turned + [head] + (self.retime.lines() if self.retime is not None else [])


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


def path_deviation(tu, qu, tk, qk, window: int = WINDOW, block: int = 65536) -> float:
    """Largest distance (rad, joint-space Euclidean) from the samples ``(tu, qu)`` to the
    polyline through the readings ``qk`` (at times ``tk``).

    For each sample only the ``window`` segments either side of the one at its time are
    searched: the minimum over fewer segments is never below the true nearest distance,
    so this is an upper bound (exact whenever the nearest point lies in the window).
    """
    if qk.shape[0] < 2:
        return float(np.linalg.norm(qu - qk[0], axis=1).max())
    nseg = qk.shape[0] - 1
    worst = 0.0
    a_all, d_all = qk[:-1], np.diff(qk, axis=0)
    dd_all = np.einsum("ij,ij->i", d_all, d_all)
    for c in range(0, tu.size, block):
        p = qu[c:c + block]
        base = np.clip(np.searchsorted(tk, tu[c:c + block]) - 1, 0, nseg - 1)
        best = np.full(p.shape[0], np.inf)
        for o in range(-window, window + 1):
            i = np.clip(base + o, 0, nseg - 1)
            a, d, dd = a_all[i], d_all[i], dd_all[i]
            w = np.einsum("ij,ij->i", p - a, d) / np.where(dd > 0, dd, 1.0)
            w = np.clip(w, 0.0, 1.0)
            r = p - a - w[:, None] * d
            best = np.minimum(best, np.einsum("ij,ij->i", r, r))
        worst = max(worst, float(np.sqrt(best.max())))
    return worst


def smooth_path(t, q, max_deviation: float = 0.02, rate: float = RATE):
    """Steps 1–3: ``(tu, qs, sigma, deviation, timing_deviation, readings)`` — uniform, smoothed,
    on the recorded path (geometric deviation) and on time (the same-instant deviation)."""
    if not 0 < max_deviation <= 0.02:
        raise ValueError("max_deviation must be in (0, 0.02] rad")
    tk, qk = distinct_readings(t, q)
    if tk.size < 4:
        raise TrajectoryError(f"the recording holds only {tk.size} distinct readings; record longer "
                              "(at least a few hundred milliseconds of motion)")
    tu, qu = resample(tk, qk, rate, end="inside")
    if tu.size < 8:
        raise TrajectoryError(f"the recording lasts only {tk[-1] - tk[0]:.3f} s; record longer "
                              "(at least a few hundred milliseconds of motion)")
    for sigma in SIGMAS:
        qs = _smooth(qu, sigma * rate)
        diff = qs - qu
        aligned = float(np.sqrt(np.einsum("ij,ij->i", diff, diff).max()))
        if aligned <= 0.9 * max_deviation:
            return tu, qs, sigma, path_deviation(tu, qs, tk, qk), aligned, tk.size
    return tu, qu, 0.0, path_deviation(tu, qu, tk, qk), 0.0, tk.size  # on the polyline itself


def clean(t, q, max_deviation: float = 0.02, rate: float = RATE, profile="stage", stage=None, source=None,
          hints: bool = True, **safety):
    """:func:`clean_recording` plus a :class:`CleanInfo` describing what was done.

    Raises :class:`~breathless_kit.safety.retime.RetimeRefused` when a check that slowing
    cannot fix fails (position, self-collision, floor, stand, dancer zone). ``hints=False``: its
    lints give the verdict alone (the lint checking its own "run clean" advice). ``safety``:
    the controller's configuration for the retime and its lints (``safety``, ``limit_set``,
    ``limits``; default the kit's stage configuration).
    """
    from .retime import retime

    from .hints import unwind

    p = get_profile(profile)
    t_in = np.asarray(t, dtype=float).reshape(-1)
    q, turns = unwind(q, p.position)
    tu, qs, sigma, dev, aligned, readings = smooth_path(t, q, max_deviation, rate)
    t2, q2, rinfo = retime(tu, qs, p, stage, rest=True, source=source, hints=hints, **safety)
    t0 = float(t2[0])  # the output starts at 0; spans keep the recording's clock for their input times
    rinfo.spans = [dataclasses.replace(s, t_out_start=s.t_out_start - t0, t_out_end=s.t_out_end - t0,
                                       offset_before=s.offset_before - t0, offset_after=s.offset_after - t0)
                   for s in rinfo.spans]
    info = CleanInfo(readings=int(readings), samples_in=int(t_in.size), sigma=sigma, deviation=dev,
                     ramp_in=rinfo.ramp_in, ramp_out=rinfo.ramp_out, retime=rinfo, timing_deviation=aligned,
                     turns=tuple(int(k) for k in turns))
    return (t2 - t0, q2), info


def clean_recording(t, q, max_deviation: float = 0.02, rate: float = RATE, profile="stage", stage=None):
    """A replayable trajectory from a raw recording (see the module docstring).

    Parameters
    ----------
    t : array-like, shape (N,), s — timestamps; repeats and uneven steps allowed
    q : array-like, shape (N, 6), rad
    max_deviation : rad, at most 0.02 — how far the smoothed path may stray from the recorded one
    rate : Hz of the output

    Returns
    -------
    (t, q) : (M,) s from 0, and (M, 6) rad, uniform at ``rate``, at rest at both ends,
    lint-clean with ``profile``.
    """
    return clean(t, q, max_deviation, rate, profile, stage)[0]
