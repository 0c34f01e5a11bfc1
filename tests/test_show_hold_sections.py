"""HOLD and STOP from another thread during a cue the robot plays by itself (a tap wait, teach mode):
the section ends within 100 ms of show time and the runner applies the command as for a stream."""
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from breathless_kit.robot import connect
from breathless_kit.robot.sim import SimDancer, SimRobot
from breathless_kit.show.compile import compile_show
from breathless_kit.show.runner import Phase, Runner
from breathless_kit.show.state import read_log

SHORT = Path(__file__).resolve().parents[1] / "media" / "show" / "short"


@pytest.fixture(scope="module")
def short():
    return compile_show(SHORT)


def _cue(show, kind):
    return next(p.cue.index for p in show.plans if p.cue.kind == kind)


def _until(predicate, seconds):
    end = time.monotonic() + seconds
    while not predicate() and time.monotonic() < end:
        time.sleep(0.002)
    return predicate()


def _start(short, tmp_path, kind, where, seed):
    robot = (lambda: SimRobot(realtime=True, dancer=SimDancer(seed))) if where == "in process" else \
        (lambda: connect("sim", realtime=True, dancer=SimDancer(seed)))
    r = Runner(short, robot, tmp_path / "s.json", tmp_path / "l.jsonl", durable=False)
    player = threading.Thread(target=r.play_cue, args=(_cue(short, kind),), daemon=True)
    player.start()
    assert _until(lambda: r.phase == Phase.BODY, 30)
    t_body = r.robot.state().timestamp
    assert _until(lambda: r.robot.state().timestamp > t_body + 0.4, 5)    # inside the section
    return r, player


def _command(r, name, phase):
    """Send ``name`` from this thread; the controller time it was sent at, and the time it ended at."""
    asked = r.robot.state().timestamp
    r.command(name)
    assert _until(lambda: r.phase == phase, 3), f"phase {r.phase.value} after {name}"
    ended = r.robot.state().timestamp     # the idle sim's clock stands still once the section ended
    assert 0 <= ended - asked < 0.1, f"{name} took {(ended - asked) * 1e3:.0f} ms of show time"
    assert np.abs(r.robot.state().qd).max() < 1e-9        # at rest
    return asked, ended


@pytest.mark.parametrize("where", ["in process", "driver"])
def test_hold_during_a_tap_wait_holds_and_go_resumes_the_wait(short, tmp_path, where):
    r, player = _start(short, tmp_path, "wait_for_tap", where, seed=3)   # her push 1.43 s in
    try:
        _command(r, "hold", Phase.HELD)
        assert r.status()["phase"] == "held"
        held = [e for e in r.log.events if e["event"] == "command" and e["command"] == "hold"]
        assert len(held) == 1 and 0 <= held[0]["hold_latency_ms"] < 100
        position = r.state.position
        assert 0.4 < position < 2.0                          # the part waited is kept
        r.command("go")                                      # GO resumes the wait; the dancer's push ends it
        player.join(30)
        assert not player.is_alive()
    finally:
        if player.is_alive():
            r.command("stop")
            player.join(10)
        r.robot.close()
    taps = [e for e in read_log(tmp_path / "l.jsonl") if e["event"] == "tap"]
    assert [t["tapped"] for t in taps] == [False, True] and taps[0]["stopped"]
    ends = [e for e in read_log(tmp_path / "l.jsonl") if e["event"] == "cue_end"]
    assert ends[-1]["completed"] and ends[-1]["reason"] == "done"


@pytest.mark.parametrize("where", ["in process", "driver"])
def test_stop_during_teach_stops_the_show_and_keeps_the_recording(short, tmp_path, where):
    r, player = _start(short, tmp_path, "teach", where, seed=5)
    try:
        asked, ended = _command(r, "stop", Phase.STOPPED)
        player.join(10)
        assert not player.is_alive() and r.state.phase == "stopped" and r.status()["phase"] == "stopped"
    finally:
        r.robot.close()
    cue = _cue(short, "teach")
    raw = np.loadtxt(tmp_path / f"s.teach{cue:03d}.raw.txt")
    assert 0.4 <= raw[-1, 0] <= 0.4 + (ended - asked) + 0.5       # what was taught before STOP, kept
    log = read_log(tmp_path / "l.jsonl")
    assert [e for e in log if e["event"] == "teach_recorded"]
    assert [e["command"] for e in log if e["event"] == "command"] == ["stop"]


def test_hold_during_teach_holds_and_go_replays_what_was_taught(short, tmp_path):
    r, player = _start(short, tmp_path, "teach", "driver", seed=6)
    try:
        _command(r, "hold", Phase.HELD)
        seconds = short.plans[_cue(short, "teach")].cue.material.args["seconds"]
        assert r.state.position == pytest.approx(seconds)      # the teach part is done: GO replays it
        r.command("go")
        assert _until(lambda: r.phase == Phase.BODY, 10)
        r.command("stop")
        player.join(10)
        assert not player.is_alive()
    finally:
        r.robot.close()
    log = read_log(tmp_path / "l.jsonl")
    assert len([e for e in log if e["event"] == "teach_recorded"]) == 1     # taught once, not again
    assert [e["command"] for e in log if e["event"] == "command"] == ["hold", "go", "stop"]
