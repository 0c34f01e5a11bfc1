"""A tap wait's trace is a ring of the newest TRACE_S seconds: bounded however long the wait.

The simulated waits are driven by sample count (the fast simulation runs far faster than the
clock), so a wait of minutes of controller time takes a second or two here."""
import tracemalloc

import numpy as np
import pytest

from breathless_kit.robot import connect
from breathless_kit.robot.base import DT
from breathless_kit.robot.tap import TRACE_S, ForceTrace


def test_the_ring_keeps_the_newest_samples_in_order_whatever_the_chunks():
    rng = np.random.default_rng(7)
    ring = ForceTrace(seconds=0.1, rate=500)          # 50 samples
    size = ring.nbytes
    t_all, f_all = [], []
    stamp = 0.0
    for m in rng.integers(0, 140, 60):                # chunks shorter and longer than the ring
        t = stamp + DT * np.arange(m)
        f = rng.normal(size=(m, 6))
        stamp += DT * m
        ring.extend(t, f)
        t_all.append(t)
        f_all.append(f[:, :3])
        t_ref, f_ref = np.concatenate(t_all)[-50:], np.vstack(f_all)[-50:]   # the second implementation
        t_got, f_got = ring.arrays()
        np.testing.assert_array_equal(t_got, t_ref)
        np.testing.assert_array_equal(f_got, f_ref)
        assert ring.nbytes == size
    assert ring.total == sum(len(t) for t in t_all)
    assert ring.first_t == 0.0 and ring.last_t == pytest.approx(stamp - DT)


def _peak_of_a_wait(seconds: float) -> tuple[int, object, object]:
    """tracemalloc's peak (bytes) while the fast simulation waits ``seconds`` of controller time for a push."""
    robot = connect("sim")
    start = robot.state().timestamp
    robot.push(at=start + seconds)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        ev = robot.wait_for_tap(timeout=None)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    return peak, ev, robot


def test_a_wait_without_a_timeout_keeps_its_memory_bounded(monkeypatch):
    """A wait four times longer (3,000 → 12,000 force samples, with a ring of 2 s: 1,000) takes no more
    memory; the trace is the newest seconds ending at the tap, contiguous, and the wait's own length
    is still known."""
    from breathless_kit.robot import sim

    assert TRACE_S >= 10.0                  # the kit's own ring: the plot of a push and what came before
    monkeypatch.setattr(sim, "TRACE_S", 2.0)
    short_s, long_s = 6.0, 24.0
    peak_short, ev_short, _ = _peak_of_a_wait(short_s)
    peak_long, ev_long, robot = _peak_of_a_wait(long_s)
    assert ev_short is not None and ev_long is not None
    kept = int(round(2.0 / DT))
    t, f = robot.tap_trace
    assert t.shape == (kept,) and f.shape == (kept, 3)
    assert t[-1] == pytest.approx(ev_long.t)
    np.testing.assert_allclose(np.diff(t), DT, atol=1e-9)
    assert robot.tap_waited_s == pytest.approx(ev_long.waited_s) and ev_long.waited_s > long_s
    # kept whole, the long wait's trace alone would be 9,000 × 32 B = 288 kB more than the short one's
    grown = peak_long - peak_short
    assert grown < 0.25 * (long_s - short_s) / DT * 32, (peak_short, peak_long)


@pytest.mark.emulator
def test_the_tap_wait_on_the_emulated_arm_keeps_only_the_newest_seconds(monkeypatch):
    """The real client against the emulator (in this process, so the ring can be made small): a 1.5 s
    wait without a push keeps the newest 0.4 s of controller samples, contiguous, the last at the end."""
    from breathless_kit.robot import ur
    from breathless_kit.robot.emulator.process import start_emulator

    monkeypatch.setattr(ur, "TRACE_S", 0.4)
    with start_emulator("127.0.0.180") as emu:
        r = connect(f"ur:{emu.host}", process=False)
        try:
            assert r.wait_for_tap(timeout=1.5) is None
            t, f = r.tap_trace
            end = r.state().timestamp
        finally:
            r.close()
    assert t.shape == (200,) and f.shape == (200, 3)
    np.testing.assert_allclose(np.diff(t), DT, atol=1e-6)
    assert -0.01 <= end - t[-1] < 0.2        # the state read and the samples' connection: 2 ms apart
    assert r.tap_waited_s == pytest.approx(1.5, abs=2 * DT)     # 751 controller samples: 0 to 1.5 s inclusive
