"""HOLD reaches the robot's own sections too: ``request_stop`` (from another thread) ends a teach,
force-mode or tap section within a period or so, in process and through the driver process; a
driver that dies while idle is replaced by its watcher before anyone asks."""
import signal
import threading
import time

import numpy as np
import pytest

from breathless_kit.robot import connect
from breathless_kit.robot.sim import SimRobot, hand_guiding

AFTER = 0.3          # s of controller time before the stop is asked
HOLD_WALL_S = 0.5    # wall-clock bound of a simulated robot's HOLD latency, as in test_robot_driver


def _robot(where):
    return SimRobot(realtime=True) if where == "in process" else connect("sim", realtime=True)


def _stop_at(robot, controller_time):
    """Ask a stop from another thread once the controller clock passes ``controller_time``; returns
    the controller times (s) it saw then (the request's show time)."""
    asked = []

    def watch():
        while robot.state().timestamp < controller_time:
            time.sleep(0.002)
        asked.append(robot.state().timestamp)
        robot.request_stop()

    threading.Thread(target=watch, daemon=True).start()
    return asked


@pytest.mark.parametrize("where", ["in process", "driver"])
def test_a_stop_ends_a_tap_wait_teach_and_force_hold_at_once(where):
    r = _robot(where)
    try:
        # wait_for_tap: no push scripted before 20 s; the stop ends it with "no tap"
        r.push(at=20.0)
        start = r.state().timestamp
        asked = _stop_at(r, start + AFTER)
        ev = r.wait_for_tap(timeout=20.0)
        end = r.state().timestamp
        assert ev is None and asked
        assert 0 <= end - asked[0] < 0.1, f"the tap wait ended {(end - asked[0]) * 1e3:.0f} ms after the stop"
        # the wall-clock latency (request → the section's stop), as recorded: the simulation runs at
        # ordinary priority, so a busy machine may leave it unscheduled for a while; the promise at
        # the robot's own clock is the line above, and the UR backend's driver (real-time priority)
        # is held to 0.1 s of wall clock in test_robot_sections_emulator
        assert r.hold_latency_s is not None and 0 <= r.hold_latency_s < HOLD_WALL_S, r.hold_latency_s
        assert r.tap_trace[0][-1] <= end + 1e-9 and r.tap_trace[0][-1] - r.tap_trace[0][0] >= AFTER - 0.05

        # teach: the dancer guides the arm; the stop ends teach mode and keeps the recording so far
        r.guide(*hand_guiding(10.0, seed=3))
        start = r.state().timestamp
        asked = _stop_at(r, start + AFTER)
        t, q = r.teach(10.0)
        end = r.state().timestamp
        assert 0 <= end - asked[0] < 0.1
        assert AFTER - 0.05 <= t[-1] <= end - start + 1e-9 and len(q) == len(t)
        np.testing.assert_allclose(q[-1], r.state().q, atol=1e-12)    # recorded up to where the arm stopped
        assert any("teach: ended early" in line for line in r.log) and "end teach mode" in r.log[-1]

        # force hold: force mode ends, the arm at rest
        start = r.state().timestamp
        asked = _stop_at(r, start + AFTER)
        t, q = r.force_hold(10.0)
        end = r.state().timestamp
        assert 0 <= end - asked[0] < 0.1 and t[-1] < 1.0
        assert r.log[-1] == "force mode stop" and np.abs(r.state().qd).max() == 0.0
        # a stop asked while idle does not cut the next section short
        r.request_stop()
        t, q = r.force_hold(0.3)
        assert t[-1] == pytest.approx(0.3, abs=0.003)
    finally:
        r.close()


def test_an_idle_driver_killed_is_seen_at_once_and_replaced_before_the_next_call():
    r = connect("sim", realtime=True)
    try:
        target = r.state().q + np.array([0.2, -0.1, 0.15, 0.0, 0.1, 0.0])
        r.move_to(target)
        here = r.state().q
        first = r.pid
        lines = len(r.log)
        killed = time.perf_counter()
        r.kill(signal.SIGKILL)
        seen = None
        while time.perf_counter() - killed < 2.0:
            if any(f"driver process {first} died (SIGKILL)" in line for line in r.log[lines:]):
                seen = time.perf_counter() - killed
                break
            time.sleep(0.001)
        assert seen is not None and seen < 0.1, f"the idle driver's death was noted after {seen} s"
        started = None
        while time.perf_counter() - killed < 5.0:            # the watcher starts a new driver, unasked
            if any(line.startswith("recover: driver process died (SIGKILL)") for line in r.log[lines:]):
                started = time.perf_counter() - killed
                break
            time.sleep(0.01)
        assert started is not None and started < 3.0, "no new driver within 3 s"
        assert r.restarts == 1 and r.pid != first
        now = r.state()                                          # no exception: a live driver answers
        np.testing.assert_allclose(now.q, here, atol=1e-9)       # the arm where it was
        r.move_to(here + 0.05)                                   # and it moves
        np.testing.assert_allclose(r.state().q, here + 0.05, atol=2e-3)
    finally:
        r.close()
