"""The driver process against the controller emulator: the controller's watchdog stops the arm of a
dead driver, and a show outlives its driver killed at random instants.

The emulator is the real ur_rtde client's counterpart in another process; the driver is a
third. The 20-kill run is ``make driver-kills`` (``BREATHLESS_KILLS=20``); ``make test``
runs the same test with 4 kills.
"""
import os
import signal
import threading
import time

import numpy as np
import pytest

from breathless_kit.robot import DriverCrash, connect
from breathless_kit.robot.base import DT
from breathless_kit.arm.controller import WATCHDOG_HZ
from breathless_kit.robot.emulator.process import start_emulator
from breathless_kit.robot.emulator.state import PROGRAM_STOP_DECELERATION
from breathless_kit.show.compile import compile_show
from breathless_kit.show.runner import Phase, Runner
from breathless_kit.show.samples import write_csv_sheet
from breathless_kit.show.state import read_log

from robot_support import sway

pytestmark = pytest.mark.emulator
LOG_WAIT = 30.0


def test_sigkill_mid_motif_the_controller_stops_the_arm_within_the_watchdog(tmp_path):
    with start_emulator("127.0.0.61") as emu:
        robot = connect(f"ur:{emu.host}")
        try:
            assert emu.status()["watchdog_hz"] == WATCHDOG_HZ            # the driver armed it
            t, q = sway(4.0, amp=0.15).sample(500)
            robot.move_to_start(t, q)
            time.sleep(0.3)                                            # idle: the driver feeds the watchdog
            assert emu.status()["runtime_state"] == 2
            killed = []
            n0 = emu.status()["received"].get("servoJ", 0)

            def kill():      # 1.2 s into the motif by the stream's own progress, not a busy machine's clock
                end = time.monotonic() + 60.0
                while emu.status()["received"].get("servoJ", 0) < n0 + 600 and time.monotonic() < end:
                    time.sleep(0.005)
                killed.append(time.perf_counter())
                robot.kill(signal.SIGKILL)

            threading.Thread(target=kill, daemon=True).start()
            with pytest.raises(DriverCrash, match="SIGKILL"):
                robot.play(t, q)
            seen = time.perf_counter() - killed[0]
            assert seen < 0.5, f"seen after {seen * 1e3:.0f} ms"
            stop = emu.wait_for_event("watchdog", "stop", timeout=LOG_WAIT)[0]
            rest = emu.wait_for_event("watchdog", "at_rest", timeout=LOG_WAIT)[0]
            servo = emu.events("command", "servoJ")
            last = servo[-1]
            speed = np.abs(np.subtract(servo[-1]["args"]["q"], servo[-2]["args"]["q"])).max() / DT
            assert speed > 0.05                                          # killed while the arm moved
            # controller time: silent for one watchdog period (plus a step) since the last input of any
            # kind (the driver's feeder kicks between servoJ commands), then the program stop
            assert 1.0 / WATCHDOG_HZ - 1e-6 <= stop["args"]["silence_s"] <= 1.0 / WATCHDOG_HZ + 3 * DT
            assert stop["t"] - last["t"] >= 1.0 / WATCHDOG_HZ - 1e-6           # the stream was silent too
            assert stop["args"]["mode"] == "servo"
            braking = stop["args"]["qd_max"] / PROGRAM_STOP_DECELERATION
            assert rest["t"] - stop["t"] <= braking + 3 * DT             # then braked to rest and holds
            status = emu.status()
            assert status["runtime_state"] == 1 and max(map(abs, status["qd"])) == 0.0
            np.testing.assert_allclose(status["q"], rest["args"]["q"], atol=1e-12)   # and holds there
            steps = robot.recover()
            assert steps[0].startswith("driver process died (SIGKILL)") and steps[-1] == "ready"
            assert any(s.startswith("watchdog") for s in steps) or emu.status()["watchdog_hz"] == WATCHDOG_HZ
            n0 = emu.status()["received"].get("servoJ", 0)
            back = robot.move_to(q[0])                                 # from the measured pose, safely
            assert back.samples_sent > 0
            first = next(e for e in emu.wait_for_event("command", "servoJ", count=n0 + 1, timeout=LOG_WAIT)
                         if e["seq"] == n0 + 1)
            assert np.abs(np.subtract(first["args"]["q"], rest["args"]["q"])).max() <= 1.2 * DT + 1e-6
        finally:
            robot.close()


def _show(tmp_path, seconds):
    write_csv_sheet(tmp_path, None,
                    [("Sway", "waving", "speed:0.6"), ("Pour", "bartender_pour", "speed:1"),
                     ("Rest", "break", "None")],
                    [("Sway", seconds, "", "", ""), ("Pour", seconds, "", "", ""), ("Sway", seconds, "", "", ""),
                     ("Rest", 2, "", "", "")])
    return compile_show(tmp_path)


def test_the_show_outlives_its_driver_killed_at_random_instants(tmp_path):
    kills = int(os.environ.get("BREATHLESS_KILLS", "4"))
    seed = int.from_bytes(os.urandom(4), "little")
    rng = np.random.default_rng(seed)
    show = _show(tmp_path / "sheet", max(8, 2 * kills))     # long enough for every kill and its recovery
    with start_emulator("127.0.0.93") as emu:
        r = Runner(show, lambda: connect(f"ur:{emu.host}"), tmp_path / "s.json", tmp_path / "l.jsonl", auto=True,
                   durable=False)
        done, errors, killed = threading.Event(), [], []

        def run():
            try:
                r.run()
            except BaseException as e:  # noqa: BLE001 - the test reports it
                errors.append(e)
            finally:
                done.set()

        def killer():
            while len(killed) < kills and not done.is_set():
                # a random instant of motion: the runner in a cue's body, the driver up
                time.sleep(float(rng.uniform(0.3, 1.5)))
                # (in a request: a driver killed between requests is the watcher's to replace, no fault)
                if r.robot is None or r.phase != Phase.BODY or r.robot._dead() or not r.robot._busy:
                    continue
                sig = signal.SIGABRT if len(killed) % 2 == 0 else signal.SIGKILL
                try:
                    r.robot.kill(sig)
                except (ProcessLookupError, AttributeError):
                    continue
                killed.append(sig)

        threads = [threading.Thread(target=run), threading.Thread(target=killer, daemon=True)]
        for th in threads:
            th.start()
        # the show may need to run through again if it ended before every kill landed
        threads[0].join(600)
        try:
            assert not errors, f"seed {seed}: the runner failed: {errors[0]!r}"
            assert r.state.phase == "done"
        finally:
            if r.robot is not None:
                r.robot.close()
    log = read_log(tmp_path / "l.jsonl")
    why = f"seed {seed}, {len(killed)} kills"
    crashes = [e for e in log if e["event"] == "fault"]
    assert [e["kind"] for e in crashes] == ["driver_crash"] * len(killed), why
    assert len(killed) >= min(kills, 3), why                   # the kills landed (the show is long enough)
    names = {signal.Signals(s).name for s in killed}
    assert all(any(n in e["message"] for n in names) for e in crashes), why
    assert [e["kind"] for e in log if e["event"] == "recovered"] == ["driver_crash"] * len(killed), why
    resumes = [e for e in log if e["event"] == "resume"]
    assert len(resumes) == len(killed) and max(e["jump_rad"] for e in resumes) <= 0.01, why
    completed = {e["cue"] for e in log if e["event"] == "cue_end" and e["completed"]}
    assert completed == set(range(len(show.plans))), why        # every cue completed
    assert sum(1 for e in log if e["event"] == "show_end" and e["phase"] == "done") == 1, why
