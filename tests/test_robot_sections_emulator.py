"""A stop asked from another thread ends the compliant sections on the controller emulator, through
the real ur_rtde client in the driver process: force mode and teach mode end at once (the emulator's
event log shows forceModeStop / endTeachMode) and the arm is at rest."""
import threading
import time

import numpy as np
import pytest

from breathless_kit.robot import connect
from breathless_kit.robot.emulator.process import start_emulator

pytestmark = pytest.mark.emulator
LOG_WAIT = 30.0   # s: the emulator writes its event log behind the 500 Hz loop


def test_request_stop_ends_force_mode_teach_and_the_tap_wait_on_the_emulator():
    with start_emulator("127.0.0.67") as emu:
        r = connect(f"ur:{emu.host}")                 # the driver process, the real client inside it
        try:
            for section, end_command in (("force_hold", "forceModeStop"), ("teach", "endTeachMode"),
                                         ("wait_for_tap", None)):
                threading.Timer(0.3, r.request_stop).start()
                t0 = time.perf_counter()
                out = r.wait_for_tap(timeout=10.0) if section == "wait_for_tap" else getattr(r, section)(10.0)
                took = time.perf_counter() - t0
                assert 0.25 < took < 2.0, f"{section} ended after {took:.2f} s (the stop came at 0.3 s)"
                assert r.hold_latency_s is not None and r.hold_latency_s < 0.1
                if end_command is not None:
                    t, q = out
                    assert 0.15 < t[-1] < 1.5 and len(q) == len(t)      # what was recorded before the stop
                    assert emu.wait_for_event("command", end_command, timeout=LOG_WAIT)
                else:
                    assert out is None
                assert not emu.status()["in_force_mode"]
                time.sleep(0.1)
                assert np.abs(r.state().qd).max() < 1e-3                  # at rest
        finally:
            r.close()
