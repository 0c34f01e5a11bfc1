"""Where a streamed period goes (``StreamStats.profile_ms``) and the stream's scheduling.

The figures themselves (jitter) are the watchdog bench's (``python -m benchmarks watchdog``); here:
the profile's arithmetic on known periods, and that the driver's 500 Hz loop runs above ur_rtde's
receive threads only while it streams."""
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from breathless_kit.robot.base import DT
from breathless_kit.robot.realtime import DRIVER_PRIORITY, RECEIVE_PRIORITY, STREAM_PRIORITY
from breathless_kit.robot.ur import _GOVERNOR, _STATE, period_profile


def test_the_period_profile_of_known_periods():
    """Ten periods: servoJ 0.1 ms, hook 0.05 ms, a governor's 0.4 ms in period 4, a state check's 0.2 ms in
    period 7, each next period starting 0.03 ms after its deadline except after period 5 (1 ms late)."""
    n = 10
    late = np.full(n - 1, 0.03e-3)
    late[5] = 1e-3
    stamps = np.concatenate([[0.0], np.cumsum(DT + late)])
    marks = np.empty((n, 3))
    marks[:, 0] = stamps + 0.1e-3
    marks[:, 1] = marks[:, 0] + 0.05e-3
    extra = np.zeros(n, dtype=np.int8)
    extra[4], extra[7] = _GOVERNOR, _STATE
    work = np.zeros(n)
    work[4], work[7] = 0.4e-3, 0.2e-3
    marks[:, 2] = marks[:, 1] + work
    fed = np.zeros(n)
    fed[4] = 0.1e-3                               # of the governor's 0.4 ms, 0.1 ms waiting for its samples
    p = period_profile(stamps, marks, extra, fed=fed)
    assert p["feed"]["max"] == pytest.approx(0.1, abs=1e-9)
    assert p["servoJ"]["n"] == n and p["servoJ"]["p50"] == pytest.approx(0.1, abs=1e-9)
    assert p["hook"]["max"] == pytest.approx(0.05, abs=1e-9)
    assert p["governor"] == pytest.approx({"p50": 0.3, "p99": 0.3, "max": 0.3, "n": 1}, abs=1e-9)
    assert p["state"]["n"] == 1 and p["state"]["max"] == pytest.approx(0.2, abs=1e-9)
    assert p["wake"]["n"] == n - 1
    assert p["wake"]["p50"] == pytest.approx(0.03, abs=1e-9) and p["wake"]["max"] == pytest.approx(1.0, abs=1e-9)


def test_a_period_whose_work_overruns_is_late_only_by_what_came_after_the_work():
    stamps = np.array([0.0, 3.0e-3, 5.0e-3])      # the first period's work ended at 2.9 ms
    marks = np.array([[0.1e-3, 0.2e-3, 2.9e-3], [3.1e-3, 3.2e-3, 3.3e-3], [5.1e-3, 5.2e-3, 5.3e-3]])
    p = period_profile(stamps, marks, np.zeros(3, dtype=np.int8))
    assert p["wake"]["max"] == pytest.approx(0.1, abs=1e-9)      # 3.0 − 2.9 ms, not 3.0 − 2.0


_SCHED = """
import os, threading, time
from breathless_kit.robot.realtime import DRIVER_PRIORITY, make_realtime, streaming
print(make_realtime(DRIVER_PRIORITY))
go, back, other = threading.Event(), threading.Event(), []
def run():
    go.wait()
    other.append(os.sched_getparam(0).sched_priority)
    back.wait()
    other.append(os.sched_getparam(0).sched_priority)
bystander = threading.Thread(target=run)     # threads of the process started before the block
feeder = threading.Thread(target=run)
bystander.start(); feeder.start()
with streaming(feeder.native_id, None):
    inside = os.sched_getparam(0).sched_priority
    go.set()
    while len(other) < 2:
        time.sleep(0.001)
back.set(); bystander.join(); feeder.join()
print(inside, *sorted(other[:2]), *other[2:], os.sched_getparam(0).sched_priority)
"""


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="Linux scheduling")
def test_streaming_raises_the_calling_thread_and_its_companions_only_for_the_block():
    out = subprocess.run([sys.executable, "-c", _SCHED], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "BREATHLESS_NO_REALTIME": ""})
    assert out.returncode == 0, out.stderr
    how, figures = out.stdout.strip().splitlines()
    if "SCHED_FIFO" not in how:
        pytest.skip(f"no real-time scheduling here: {how}")
    # inside: the caller and the feeder up, the bystander not; after: all three back
    assert figures.split() == [str(p) for p in (STREAM_PRIORITY, DRIVER_PRIORITY, STREAM_PRIORITY,
                                                DRIVER_PRIORITY, DRIVER_PRIORITY, DRIVER_PRIORITY)]
    assert STREAM_PRIORITY > RECEIVE_PRIORITY > DRIVER_PRIORITY


def _fifo_priorities(pid: int) -> list[int]:
    out = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            if os.sched_getscheduler(int(tid)) == os.SCHED_FIFO:
                out.append(os.sched_getparam(int(tid)).sched_priority)
        except OSError:
            continue
    return out


@pytest.mark.emulator
def test_the_drivers_stream_runs_above_ur_rtdes_threads_and_reports_its_profile():
    """Against the emulator through the real client: while a 1.5 s stream plays, two threads of the driver
    (the stream, the watchdog's feeder) are at STREAM_PRIORITY, above ur_rtde's at RECEIVE_PRIORITY;
    before and after, none is; the stream's profile counts every period and the governor's and state
    checks' periods."""
    from breathless_kit.robot import connect
    from breathless_kit.robot.emulator.process import start_emulator
    from robot_support import sway

    t, q = sway(1.5, amp=0.04).sample(500)
    with start_emulator("127.0.0.181") as emu:
        r = connect(f"ur:{emu.host}")
        try:
            if "SCHED_FIFO" not in "".join(r.log):
                pytest.skip("the driver has no real-time scheduling here")
            r.move_to_start(t, q)
            before = _fifo_priorities(r.pid)
            seen, done = [], threading.Event()

            def watch():
                while not done.is_set():
                    seen.append(_fifo_priorities(r.pid))
                    time.sleep(0.05)

            watcher = threading.Thread(target=watch)
            watcher.start()
            try:
                stats = r.play(t, q)
            finally:
                done.set()
                watcher.join()
            after = _fifo_priorities(r.pid)
            r.stop()
        finally:
            r.close()
    assert STREAM_PRIORITY not in before and STREAM_PRIORITY not in after
    # the stream and the watchdog's feeder up, ur_rtde's threads below them
    assert any(p.count(STREAM_PRIORITY) == 2 and RECEIVE_PRIORITY in p for p in seen), seen[:3]
    n = stats.samples_sent
    assert n == len(t)
    p = stats.profile_ms
    assert p["servoJ"]["n"] == n and p["wake"]["n"] == n - 1
    assert p["governor"]["n"] == p["feed"]["n"] == (n - 1) // 50    # each block of 50 after the first, ahead
    assert abs(p["state"]["n"] - n / 10) <= 6
    assert "profile_ms" not in stats.to_dict()         # play --stats keeps its figures
