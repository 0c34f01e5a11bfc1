"""Force plots for the tap cue (matplotlib, imported when called)."""
from __future__ import annotations

import numpy as np

from .tap import WINDOW, THRESHOLD, detect_tap, tap_signal


def plot_tap(t, forces, window: int = WINDOW, threshold: float = THRESHOLD, bumps=(), push=None, ax=None):
    """Force magnitude, the detector's moving average and its threshold; the tap marked.

    t : (N,) s; forces : (N, 3) or (N, 6) N; bumps / push : times (s) of scripted events,
    drawn as markers. Returns the matplotlib Axes.
    """
    import matplotlib.pyplot as plt

    t = np.asarray(t, dtype=float)
    f = np.asarray(forces, dtype=float)[:, :3]
    base = f[:window].mean(axis=0)
    avg = tap_signal(f, window)
    i = detect_tap(f, window, threshold)
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 3.2))
    ax.plot(t, np.linalg.norm(f - base, axis=1), lw=0.7, color="0.6", label="|f − baseline|")
    ax.plot(t, avg, lw=1.6, color="C0", label=f"moving average ({window} samples)")
    ax.axhline(threshold, ls="--", color="C3", label=f"threshold {threshold:g} N")
    for k, b in enumerate(bumps):
        ax.axvline(b, color="C1", lw=0.8, ls=":", label="bump" if k == 0 else None)
    if push is not None:
        ax.axvline(push, color="C2", lw=0.8, ls=":", label="push onset")
    if i is not None:
        ax.plot([t[i]], [avg[i]], "o", color="C3", label=f"tap at {t[i]:.3f} s")
    ax.set_xlabel("controller time (s)")
    ax.set_ylabel("force (N)")
    ax.legend(loc="upper left", fontsize=8)
    return ax
