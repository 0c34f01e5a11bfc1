"""The show runner on the UR driver (ur_rtde) against the controller emulator: a protective stop mid-cue."""
import numpy as np
import pytest

from breathless_kit.robot import connect
from breathless_kit.robot.emulator.process import start_emulator
from breathless_kit.show.compile import compile_show
from breathless_kit.show.runner import Runner
from breathless_kit.show.samples import write_csv_sheet
from breathless_kit.show.state import read_log

pytestmark = pytest.mark.emulator
HOST = "127.0.0.81"


def test_show_on_the_ur_driver_recovers_a_protective_stop(tmp_path):
    write_csv_sheet(tmp_path, None, [("Pour", "bartender_pour", "speed:2"), ("Rest", "break", "None")],
                    [("Pour", 6, "", "", ""), ("Rest", 2, "", "", "")])
    show = compile_show(tmp_path)
    with start_emulator(HOST) as emu:
        r = Runner(show, lambda: connect(f"ur:{HOST}"), tmp_path / "s.json", tmp_path / "l.jsonl", auto=True,
                   durable=False)
        emu.inject("protective_stop", after=5.0)
        try:
            assert r.run().phase == "done"
            q_end = r.robot.state().q
        finally:
            r.robot.close()
        servo = emu.events(kind="command", name="servoJ")
    log = read_log(tmp_path / "l.jsonl")
    faults = [e for e in log if e["event"] == "fault"]
    assert [e["kind"] for e in faults] == ["protective_stop"] and faults[0]["cue"] == 0
    assert [e["kind"] for e in log if e["event"] == "recovered"] == ["protective_stop"]
    resume = next(e for e in log if e["event"] == "resume")
    assert resume["cue"] == 0 and resume["position"] == pytest.approx(faults[0]["position"])
    assert resume["jump_rad"] < 0.01
    assert {e["cue"] for e in log if e["event"] == "cue_end" and e["completed"]} == {0, 1}
    assert len(servo) > 1000                                   # the cues went out as servoJ streams
    assert np.abs(q_end - show.plans[-1].q_end).max() < 0.01   # parked where the break parks
