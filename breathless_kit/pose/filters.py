"""Smoothing and filtering of angle tracks (steps 6–7), over time = axis 0.

- :func:`blur` — the performance's 15-tap blur, kernel
  ``[1, 2, 4, 6, 10, 14, 17, 19, 17, 14, 10, 6, 4, 2, 1] / 127``; the ends are padded
  with the first/last value so a track does not sag towards 0 at its edges.
- :func:`fft_threshold` — the published filter: ``rfft``, zero every coefficient whose
  magnitude is below ``threshold`` (default 20), ``irfft``. The coefficients are
  unnormalised sums over the frames, so the threshold's meaning grows with the clip's
  length and depends on the units (radians here): 20 on a 30 fps clip of 20 s keeps a
  sinusoid of amplitude a only when ``a · 600 / 2 ≥ 20``, i.e. a ≳ 0.07 rad, and drops
  weaker harmonics whatever their frequency. Like any FFT filter it treats the clip as
  a loop, so the ends of the filtered track bend towards each other. It stays the
  default because it reproduces the paper.
- :func:`lowpass` — a true low-pass with a cutoff in Hz: a 4th-order Butterworth run
  forwards and backwards (zero phase, −6 dB at the cutoff), independent of clip length.
"""
from __future__ import annotations

import numpy as np

KERNEL = np.array([1, 2, 4, 6, 10, 14, 17, 19, 17, 14, 10, 6, 4, 2, 1], dtype=float)
"""The performance's blur kernel (un-normalised; :func:`blur` divides by its sum)."""
THRESHOLD = 20.0
"""The published FFT threshold (|rfft coefficient|, radians × frames)."""


def blur(x, kernel=KERNEL) -> np.ndarray:
    """Step 6: convolve every column with the normalised ``kernel`` (edges held).

    x : shape (F,) or (F, k). Returns the same shape.
    """
    x = np.asarray(x, dtype=float)
    k = np.asarray(kernel, dtype=float)
    k = k / k.sum()
    half = k.size // 2
    cols = x.reshape(x.shape[0], -1)
    out = np.empty_like(cols)
    for c in range(cols.shape[1]):
        padded = np.pad(cols[:, c], (half, k.size - 1 - half), mode="edge")
        out[:, c] = np.convolve(padded, k[::-1], mode="valid")
    return out.reshape(x.shape)


def fft_threshold(x, threshold: float = THRESHOLD) -> np.ndarray:
    """Step 7 as published: zero rfft coefficients with ``|c| < threshold``, invert.

    x : shape (F,) or (F, k). Returns the same shape.
    """
    x = np.asarray(x, dtype=float)
    c = np.fft.rfft(x, axis=0)
    c[np.abs(c) < threshold] = 0.0
    return np.fft.irfft(c, n=x.shape[0], axis=0)


def lowpass(x, cutoff: float, fps: float, order: int = 4) -> np.ndarray:
    """A zero-phase Butterworth low-pass at ``cutoff`` Hz for a track sampled at ``fps``.

    x : shape (F,) or (F, k). Returns the same shape.
    """
    from scipy.signal import butter, sosfiltfilt

    x = np.asarray(x, dtype=float)
    nyquist = fps / 2
    if not 0 < cutoff < nyquist:
        raise ValueError(f"cutoff must be between 0 and {nyquist:g} Hz (half the frame rate), got {cutoff:g}")
    sos = butter(order, cutoff / nyquist, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), x.shape[0] - 1)
    return sosfiltfilt(sos, x, axis=0, padlen=padlen)
