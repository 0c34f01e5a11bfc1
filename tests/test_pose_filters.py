"""The blur and both filters against second implementations."""
import numpy as np
import pytest

from breathless_kit.pose.filters import KERNEL, blur, fft_threshold, lowpass


def dft_threshold(x, threshold):
    """A second implementation of the published filter: an explicit DFT matrix, no numpy.fft."""
    n = x.size
    k = np.arange(n)
    W = np.exp(-2j * np.pi * np.outer(k, k) / n)
    c = W @ x
    # a real signal's bin k and its mirror n−k share a magnitude, so both are kept or zeroed
    c = np.where(np.abs(c) >= threshold, c, 0)
    return np.real(np.conj(W) @ c) / n


@pytest.mark.parametrize("n", [64, 101, 300])
def test_fft_threshold_matches_an_explicit_dft(n):
    rng = np.random.default_rng(n)
    t = np.arange(n) / 30
    x = 0.8 + 0.5 * np.cos(2 * np.pi * 0.5 * t) + 0.03 * np.cos(2 * np.pi * 4 * t) + rng.normal(0, 0.05, n)
    got = fft_threshold(x, 5.0)
    assert np.allclose(got, dft_threshold(x, 5.0), atol=1e-9)
    # and the strong part survives while the weak one is removed
    assert np.corrcoef(got, 0.5 * np.cos(2 * np.pi * 0.5 * t))[0, 1] > 0.95


def test_fft_threshold_filters_every_column():
    x = np.random.default_rng(0).normal(0, 1, (90, 3)) * 3
    got = fft_threshold(x, 20)
    for c in range(3):
        assert np.allclose(got[:, c], dft_threshold(x[:, c], 20), atol=1e-9)


def test_blur_is_the_normalised_kernel_with_edges_held():
    x = np.random.default_rng(2).normal(0, 1, 40)
    k = KERNEL / KERNEL.sum()
    expected = []
    for i in range(40):
        expected.append(sum(k[j] * x[min(max(i + j - 7, 0), 39)] for j in range(15)))
    assert np.allclose(blur(x), expected)
    assert np.allclose(blur(np.full((30, 2), 1.7)), 1.7)        # a constant stays put, ends included
    assert KERNEL.sum() == 127 and KERNEL.size == 15


def test_lowpass_keeps_slow_motion_and_removes_fast():
    fps = 30.0
    t = np.arange(900) / fps
    slow, fast = np.sin(2 * np.pi * 0.3 * t), 0.3 * np.sin(2 * np.pi * 6 * t)
    got = lowpass(slow + fast, cutoff=1.5, fps=fps)
    inner = slice(60, -60)
    assert np.abs(got[inner] - slow[inner]).max() < 0.01
    assert np.std(lowpass(fast, 1.5, fps)[inner]) < 0.001 * np.std(fast)
    with pytest.raises(ValueError, match="half the frame rate"):
        lowpass(slow, cutoff=20, fps=fps)
