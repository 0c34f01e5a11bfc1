"""The ur_rtde driver against the controller emulator (a subprocess per fixture)."""
import threading
import time

import numpy as np
import pytest

from breathless_kit.core.errors import UserError
from breathless_kit.robot import ConnectionLost, ProtectiveStop, RobotTimeout, connect
from breathless_kit.robot.base import DT
from breathless_kit.robot.emulator.process import start_emulator
from breathless_kit.robot.teach import prepare_replay, replay, save_recording, load_recording

from robot_support import sway as _sway

# Slow motions keep these tests' tracking figures steady on two busy cores. A late emulator
# step that reads several servoJ packages at once no longer sees a false speed (it counts the
# packages: tests/test_emulator_units.py); test_cli_play_on_the_emulator… plays a motif at its own speed.


def sway(duration):
    return _sway(duration, amp=0.04)

pytestmark = pytest.mark.emulator
LOG_WAIT = 30.0   # s: the emulator writes its event log behind the 500 Hz loop, later when busy


@pytest.fixture(scope="module")
def emu():
    with start_emulator("127.0.0.51") as handle:
        yield handle


@pytest.fixture(scope="module")
def robot(emu):
    r = connect(f"ur:{emu.host}")    # what a user gets: the backend in its real-time driver process
    yield r
    r.close()


@pytest.fixture
def fresh():
    """A robot on its own emulator, for tests that inject faults."""
    with start_emulator("127.0.0.52") as handle:
        r = connect(f"ur:{handle.host}")
        yield handle, r
        r.close()


def test_the_in_process_backend_arms_and_feeds_the_watchdog_too(emu):
    """``connect("ur:HOST", process=False)``: the same backend in this process, the same watchdog and
    feeder (idle for half a second — ten watchdog periods — nothing stops its program)."""
    from breathless_kit.arm.controller import WATCHDOG_HZ
    from breathless_kit.robot.ur import URRobot

    r = connect(f"ur:{emu.host}", process=False)
    try:
        assert isinstance(r, URRobot)
        assert emu.status()["watchdog_hz"] == WATCHDOG_HZ
        time.sleep(0.5)
        status = emu.status()
        assert status["runtime_state"] == 2 and status["watchdog_gap_max_s"] < 1.0 / WATCHDOG_HZ
        assert r.state().safety_mode == 1
    finally:
        r.close()


def received(emu, name="servoJ"):
    """How many ``name`` commands the emulator has decoded so far (live, not the log)."""
    return emu.status()["received"].get(name, 0)


def commands_after(emu, n0, count, name="servoJ"):
    """The ``name`` commands decoded after the first ``n0`` (their ``seq`` counts per name),
    waiting until ``count`` of them are in the event log."""
    got = []
    end = time.monotonic() + LOG_WAIT
    while time.monotonic() < end:
        got = [e for e in emu.events("command", name) if e["seq"] > n0]
        if len(got) >= count:
            break
        time.sleep(0.05)
    return got


def later(delay, fn, *args, **kw):
    th = threading.Timer(delay, fn, args, kw)
    th.start()
    return th


def after_received(emu, count, fn, *args, name="servoJ", **kw):
    """Call ``fn`` once the emulator has decoded ``count`` more ``name`` commands than now: a
    fault placed by the stream's own progress, not by a clock a busy machine can outrun."""
    n0 = received(emu, name)

    def wait():
        end = time.monotonic() + 60.0
        while received(emu, name) < n0 + count and time.monotonic() < end:
            time.sleep(0.005)
        fn(*args, **kw)

    th = threading.Thread(target=wait, daemon=True)
    th.start()
    return th


def test_a_10_s_servoj_stream_is_decoded_sample_by_sample(emu, robot):
    t, q = sway(10.0).sample(500)
    robot.move_to_start(t, q)
    time.sleep(0.05)
    n0 = received(emu)
    stats = robot.play(t, q)
    assert stats.samples_sent == t.size == 5001
    got = commands_after(emu, n0, t.size)
    assert len(got) == t.size
    decoded = np.array([e["args"]["q"] for e in got])
    np.testing.assert_allclose(decoded, stats.q_sent, atol=1e-12)
    args = got[0]["args"]
    assert args["lookahead_time"] == pytest.approx(0.2) and args["gain"] == pytest.approx(1000)
    assert args["time"] == pytest.approx(DT)
    assert stats.max_tracking_error_rad < 0.05
    robot.stop()
    assert emu.wait_for_event("command", "servoStop", timeout=LOG_WAIT)


def test_force_mode_damping_arrives(emu, robot):
    robot.force_hold(0.5, damping=0.2)
    damp = emu.wait_for_event("command", "forceModeSetDamping", timeout=LOG_WAIT)
    assert damp[-1]["args"]["damping"] == pytest.approx(0.2)
    assert emu.events("command", "forceMode")
    robot.tug_of_war(0.6, dampings=(0.2, 0.1, 0.05))
    damp = emu.wait_for_event("command", "forceModeSetDamping", count=4, timeout=LOG_WAIT)
    assert [round(e["args"]["damping"], 6) for e in damp[-3:]] == [0.2, 0.1, 0.05]
    assert emu.wait_for_event("command", "forceModeStop", count=2, timeout=LOG_WAIT)
    n0 = received(emu, "forceModeSetDamping")
    with pytest.raises(UserError, match="damping 1.5 is outside 0–1"):
        robot.force_hold(0.5, damping=1.5)
    assert received(emu, "forceModeSetDamping") == n0 and not emu.status()["in_force_mode"]  # nothing sent


def test_teach_clean_replay(emu, robot, tmp_path):
    q_start = robot.state().q
    qd = [0.15, -0.1, 0.0, 0.1, 0.0, 0.2]
    later(0.3, emu.inject, "guide", qd=qd, seconds=1.0)
    t, q = robot.teach(2.0)
    assert emu.wait_for_event("command", "endTeachMode", timeout=LOG_WAIT)
    assert emu.events("command", "teachMode")
    # every controller sample of 2 s of controller time, once each, none lost (the emulator steps
    # its clock by one period per package, so a gap would be a package the recording lost)
    assert t.size == round(2.0 / DT) + 1
    np.testing.assert_allclose(np.diff(t), DT, atol=1e-9)
    moved = q[-1] - q_start
    np.testing.assert_allclose(moved, np.array(qd) * 1.0, atol=0.02)  # 1 s of guiding at qd
    speed = np.diff(q[:, 5]) / np.diff(t)
    guided = np.flatnonzero(speed > 0.1)
    middle = speed[guided[0] + 5:guided[-1] - 5]
    assert middle.size > 300
    np.testing.assert_allclose(middle, qd[5], rtol=1e-6)  # each q belongs to its own stamp
    rec = save_recording(tmp_path / "rec.txt", t, q)
    t2, q2 = load_recording(rec)
    tc, qc, report = prepare_replay(t2, q2)
    assert report.ok and np.allclose(np.diff(tc), DT)
    robot.move_to(q_start)
    n0 = received(emu)
    stats = replay(robot, t2, q2)
    assert stats.samples_sent == tc.size
    after = commands_after(emu, n0, received(emu) - n0)
    played = [e for e in after if e["args"]["gain"] == pytest.approx(400)]
    assert len(played) == tc.size                   # the recording went out at the replay gain
    np.testing.assert_allclose([e["args"]["q"] for e in played], qc, atol=1e-9)   # the cleaned take, as is
    np.testing.assert_allclose(robot.state().q, qc[-1], atol=2e-3)   # play returned once the arm was there


def test_the_recording_connection_keeps_every_sample_while_its_reader_is_away(emu):
    """What a teach take reads: its own RTDE subscription. A reader off its core for 0.3 s (a busy
    laptop) still gets every package, in order, each q the emulator's pose."""
    from breathless_kit.robot.samples import SampleReader

    with SampleReader(emu.host) as reader:
        time.sleep(0.3)
        stamps, q, f = reader.read(0.0)
        more = reader.read(0.1)[0]
        while more.size:                     # the packages of the last moment, then nothing left over
            stamps = np.concatenate([stamps, more])
            more = reader.read(0.0)[0]
    assert stamps.size >= 0.3 / DT
    np.testing.assert_allclose(np.diff(stamps), DT, atol=1e-9)       # none lost, none repeated
    np.testing.assert_allclose(q, np.tile(emu.status()["q"], (len(q), 1)), atol=1e-9)   # the arm at rest
    assert f.shape == (len(q), 6)


def test_protective_stop_mid_motif_recover_and_resume_without_a_jump(fresh):
    emu, robot = fresh
    t, q = sway(4.0).sample(500)
    robot.move_to_start(t, q)
    after_received(emu, 500, emu.inject, "protective_stop")     # one second into the motif
    with pytest.raises(ProtectiveStop) as err:
        robot.play(t, q)
    done = err.value.stats.samples_sent
    assert 300 < done < t.size
    time.sleep(0.1)
    stopped_at = np.array(emu.status()["q"])
    steps = robot.recover()
    assert "dashboard: unlock protective stop" in steps and "dashboard: close safety popup" in steps
    assert any("control script" in s for s in steps)
    logged = [line for line in robot.log if line.startswith("recover: ")]
    assert logged[-len(steps):] == [f"recover: {s}" for s in steps]   # every step logged, in order
    log_before = len(robot.log)
    n0 = received(emu)
    stats = robot.resume(t, q, done)
    assert any("move_to" in line for line in robot.log[log_before:])  # resumed through a transition
    assert stats.samples_sent == t.size - done
    after = np.array([e["args"]["q"] for e in commands_after(emu, n0, t.size - done)])
    from breathless_kit.safety import get_profile

    vmax = np.asarray(get_profile("stage").velocity)
    assert np.abs(after[0] - stopped_at).max() <= vmax.max() * DT * 1.01   # starts where the arm stopped
    assert np.all(np.abs(np.diff(after, axis=0)) <= vmax * DT * 1.001)      # and never jumps
    robot.stop()


def test_dropped_link_and_stalled_stream_are_recovered(fresh):
    emu, robot = fresh
    t, q = sway(3.0).sample(500)
    robot.move_to_start(t, q)
    # The link drops between motions (refused for 1 s). A drop in the middle of a servoJ
    # call can abort the process inside ur_rtde 1.6.5 itself (seen once in CI: SIGABRT in
    # servoJ); the show survives that by its crash-resume, a test run would not.
    emu.inject("drop", seconds=1.0)
    end = time.monotonic() + 2.0
    while time.monotonic() < end:            # until the driver's client has seen the drop
        try:
            robot.state()
        except ConnectionLost:
            break
        time.sleep(0.01)
    with pytest.raises(ConnectionLost):
        robot.play(t, q)
    steps = robot.recover()
    assert "disconnect()" in steps and steps[-1] == "ready"
    robot.move_to(q[0])
    later(0.4, emu.inject, "stall")
    later(1.5, emu.clear)
    t0 = time.monotonic()
    with pytest.raises(RobotTimeout, match="no fresh controller state"):
        robot.play(t, q)
    assert time.monotonic() - t0 < 1.2
    assert robot.recover()[-1] == "ready"
    assert robot.state().safety_mode == 1


def test_tap_on_the_emulated_arm(emu, robot):
    later(0.3, emu.inject, "push", wrench=[0, 60, 0, 0, 0, 0], seconds=0.004)    # a bump
    later(0.8, emu.inject, "push", wrench=[0, 0, -40, 0, 0, 0], seconds=0.5)     # the push
    event = robot.wait_for_tap(timeout=3.0)
    assert event is not None
    onset = [e for e in emu.events("inject", "push")][-1]["t"]
    assert 0 <= event.t - onset <= 0.025


def test_sim_and_emulator_agree_on_the_same_commands(emu, robot):
    t, q = sway(3.0).sample(500)
    robot.move_to(np.array(robot.state().q))     # settle the controller target
    sim = connect("sim", q0=robot.state().q)
    results = []
    for r in (sim, robot):
        r.move_to_start(t, q)
        stats = r.play(t, q)
        r.stop()
        time.sleep(0.2 if r is robot else 0)
        results.append((stats, r.state().q))
    (s_sim, q_sim), (s_ur, q_ur) = results
    np.testing.assert_allclose(s_sim.q_sent, s_ur.q_sent, atol=1e-9)     # the same governed commands
    np.testing.assert_allclose(q_sim, q_ur, atol=2e-3)                   # the same final pose
    # the same servo law; the emulator adds the timing jitter of two processes on a busy machine
    assert s_sim.max_tracking_error_rad < 1e-3
    assert s_ur.max_tracking_error_rad < 0.02


def test_emergency_stop_waits_for_a_person(fresh):
    from breathless_kit.robot import EmergencyStop

    emu, robot = fresh
    emu.inject("emergency_stop")
    time.sleep(0.1)
    with pytest.raises(EmergencyStop):
        robot.state()
    with pytest.raises(EmergencyStop, match="release it on the pendant"):
        robot.recover()
    emu.clear()                       # the button is released
    assert robot.recover()[-1] == "ready"
    assert robot.state().safety_mode == 1


def test_cli_play_on_the_emulator_writes_measured_stats(tmp_path, capsys):
    """``breathless play --robot ur:HOST --stats`` through the real client, a library motif at
    its own speed: no false protective stop, and the stats JSON has exactly its fields."""
    import json

    from breathless_kit.cli import main

    stats = tmp_path / "stats.json"
    with start_emulator("127.0.0.53") as emu:
        n0 = received(emu)
        assert main(["play", "motifs/waving.yaml", "--robot", f"ur:{emu.host}", "--seconds", "2",
                     "--stats", str(stats)]) == 0
        status = emu.status()
    figures = json.loads(stats.read_text())
    assert set(figures) == {"samples_sent", "duration_s", "period_ms", "deadline_misses", "max_tracking_error_rad"}
    assert set(figures["period_ms"]) == {"p50", "p99", "max"}
    assert figures["samples_sent"] == 1001 and status["received"]["servoJ"] - n0 >= 1001
    assert 1.9 < figures["duration_s"] < 4.0 and isinstance(figures["deadline_misses"], int)
    p = figures["period_ms"]
    assert 1.5 < p["p50"] < 3.0 and p["p50"] <= p["p99"] <= p["max"] and p["max"] != 2.0  # measured, not nominal
    # the emulator's servoJ (feed-forward, motion.servo_velocity) tracks exactly while each period's
    # command lands in its own tick: 0.0 is a measurement too (seen in CI); a late or bunched command
    # leaves about one period's step (~2 mrad here)
    assert 0.0 <= figures["max_tracking_error_rad"] < 0.05
    assert status["safety_mode"] == 1
    assert "1001 samples" in capsys.readouterr().out
