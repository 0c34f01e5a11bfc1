"""The unmodified ur-rtde 1.6.5 client against the emulator (one emulator process for the module)."""
import math
import time

import numpy as np
import pytest

from breathless_kit.arm import ur5e
from breathless_kit.robot.emulator import motion
from breathless_kit.robot.emulator.process import start_emulator
from emulator_support import control, dashboard, receive, wait_until

HOST = "127.0.0.21"


@pytest.fixture(scope="module")
def emu(tmp_path_factory):
    log = tmp_path_factory.mktemp("emulator") / "events.jsonl"
    with start_emulator(HOST, log=log) as handle:
        yield handle


@pytest.fixture
def ready(emu):
    """A controller in a normal state before each test."""
    emu.clear()
    yield emu


def test_receive_getters(ready):
    with receive(HOST) as r:
        q = np.array(r.getActualQ())
        np.testing.assert_allclose(q, ready.status()["q"], atol=1e-9)
        assert r.getActualQd() == [0.0] * 6
        assert r.getRobotMode() == 7 and r.getSafetyMode() == 1
        assert not r.isProtectiveStopped() and not r.isEmergencyStopped()
        # the TCP pose is the UR5e's forward kinematics, rotation as an axis-angle vector
        pose = np.array(r.getActualTCPPose())
        T = ur5e.fk(q)
        np.testing.assert_allclose(pose[:3], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(pose[3:], motion.rotvec_from_matrix(T[:3, :3]), atol=1e-9)
        assert len(r.getActualTCPForce()) == 6 and len(r.getFtRawWrench()) == 6
        w0, t0 = time.monotonic(), r.getTimestamp()
        time.sleep(0.2)
        t1, w1 = r.getTimestamp(), time.monotonic()
        assert t1 - t0 == pytest.approx(w1 - w0, abs=0.02)  # controller time keeps wall-clock pace
        assert r.getJointMode() == [253] * 6


def test_receive_at_500_hz_stamps_every_sample(ready):
    with receive(HOST, 500.0) as r:
        stamps = []
        for _ in range(250):
            start = r.initPeriod()
            stamps.append(r.getTimestamp())
            r.waitPeriod(start)
    assert np.all(np.diff(stamps) >= 0)  # controller time never goes back
    ticks = np.round(np.array(stamps) / 0.002)
    np.testing.assert_allclose(ticks, np.array(stamps) / 0.002, atol=1e-6)  # whole 2 ms steps
    assert len(np.unique(stamps)) > 150  # mostly a fresh package each period (2 busy cores)


def test_control_moves_blocking_and_async(ready):
    with receive(HOST) as r, control(HOST) as c:
        assert c.isProgramRunning()
        q0 = np.array(r.getActualQ())
        target = q0 + np.array([0.3, -0.1, 0.1, 0, 0, 0.2])
        expected = motion.MoveJ(q0, target, 1.0, 2.0).duration
        start = time.monotonic()
        assert c.moveJ(target.tolist(), 1.0, 2.0)
        elapsed = time.monotonic() - start
        assert expected - 0.01 <= elapsed < expected + 0.5  # blocking: returns on arrival, not before
        # exactly there, as this second RTDE session reports it (its packages may trail the control
        # interface's "done" by a few under load: the arm's arrival shows within them)
        assert wait_until(lambda: np.abs(np.array(r.getActualQ()) - target).max() <= 1e-9, timeout=1.0), \
            np.array(r.getActualQ()) - target

        assert c.moveJ(q0.tolist(), 1.0, 2.0, True)  # async: returns at once
        assert c.getAsyncOperationProgress() >= 0  # running
        assert wait_until(lambda: c.getAsyncOperationProgress() < 0, timeout=2.0)
        assert wait_until(lambda: np.abs(np.array(r.getActualQ()) - q0).max() <= 1e-9, timeout=1.0), \
            np.array(r.getActualQ()) - q0
    moves = ready.events("command", "moveJ")[-2:]
    np.testing.assert_allclose(moves[0]["args"]["q"], target)
    assert [m["args"]["async"] for m in moves] == [0, 1] and moves[0]["args"]["speed"] == 1.0


def test_servoj_stream_every_sample_decoded(ready):
    n, seq0 = 1000, len(ready.events("command", "servoJ"))
    with receive(HOST) as r, control(HOST) as c:
        q0 = np.array(r.getActualQ())
        sent = []
        for i in range(n):
            start = c.initPeriod()
            q = q0 + np.array([0.2 * math.sin(math.pi * i / n), 0, 0, 1e-6 * i, 0, 0])
            c.servoJ(q.tolist(), 0.5, 0.5, 0.002, 0.2, 1000)
            sent.append(q)
            c.waitPeriod(start)
        end_q = np.array(r.getActualQ())
        assert c.servoStop(4.0)
    got = ready.wait_for_event("command", "servoJ", count=seq0 + n)[seq0:]
    assert len(got) == n  # nothing lost, nothing doubled
    assert [e["seq"] for e in got] == list(range(seq0 + 1, seq0 + n + 1))
    np.testing.assert_allclose([e["args"]["q"] for e in got], sent, atol=1e-12)  # in order, exact
    assert {(e["args"]["lookahead_time"], e["args"]["gain"]) for e in got} == {(0.2, 1000.0)}
    np.testing.assert_allclose(end_q, sent[-1], atol=0.01)  # the arm followed the stream


def test_speedj_and_speed_stop(ready):
    with receive(HOST) as r, control(HOST) as c:
        q0 = r.getActualQ()[0]
        assert c.speedJ([0.2, 0, 0, 0, 0, 0], 2.0, 0.002)
        time.sleep(0.3)
        assert r.getActualQd()[0] == pytest.approx(0.2, abs=1e-9)
        assert c.speedStop(4.0)
        assert wait_until(lambda: r.getActualQd() == [0.0] * 6)
        moved = r.getActualQ()[0] - q0
    start = ready.events("command", "speedJ")[-1]
    stop = ready.events("command", "speedStop")[-1]
    assert stop["args"]["deceleration"] == 4.0
    # 0.2 rad/s reached at 2 rad/s² (losing v²/2a = 0.01 rad), then braked at 4 rad/s² (v²/2a)
    expected = 0.2 * (stop["t"] - start["t"]) - 0.01 + 0.2 ** 2 / (2 * 4.0)
    assert moved == pytest.approx(expected, abs=0.002)


def test_teach_and_force_mode_decoded(ready):
    with receive(HOST) as r, control(HOST) as c:
        assert c.teachMode()
        q0 = r.getActualQ()[0]
        ready.inject("guide", qd=[0.1, 0, 0, 0, 0, 0], seconds=0.2)  # the dancer moves the arm
        time.sleep(0.3)
        assert r.getActualQ()[0] - q0 == pytest.approx(0.1 * 0.2, abs=0.001)
        assert c.endTeachMode()
        assert c.zeroFtSensor()
        assert wait_until(lambda: np.linalg.norm(r.getActualTCPForce()[:3]) < 2.0)  # bias removed
        assert c.forceModeSetDamping(0.2)
        assert c.forceMode([0] * 6, [0, 0, 1, 0, 0, 0], [0, 0, -5, 0, 0, 0], 2, [2, 2, 1.5, 1, 1, 1])
        ready.inject("push", wrench=[0, 0, -30, 0, 0, 0], seconds=0.3)
        assert wait_until(lambda: r.getActualTCPForce()[2] < -25)
        assert c.forceModeStop()
    assert ready.status()["damping"] == 0.2
    (damping,) = [e["args"]["damping"] for e in ready.events("command", "forceModeSetDamping")][-1:]
    assert damping == 0.2
    force = ready.events("command", "forceMode")[-1]["args"]
    assert force["selection_vector"] == [0, 0, 1, 0, 0, 0] and force["wrench"][2] == -5.0
    assert force["type"] == 2 and force["limits"] == [2, 2, 1.5, 1, 1, 1]
    names = [e["name"] for e in ready.events("command")]
    assert {"teachMode", "endTeachMode", "zeroFtSensor", "forceModeStop"} <= set(names)


def test_protective_stop_unlock_and_resume(ready):
    with receive(HOST) as r:
        with control(HOST) as c:
            assert c.isProgramRunning()
            ready.inject("protective_stop")
            assert wait_until(r.isProtectiveStopped)
            assert r.getSafetyMode() == 3
            assert wait_until(lambda: not c.isProgramRunning())
            with dashboard(HOST) as d:
                assert "PROTECTIVE_STOP" in d.safetystatus()
                d.unlockProtectiveStop()
                d.closeSafetyPopup()
                assert wait_until(lambda: not r.isProtectiveStopped())
                assert "NORMAL" in d.safetystatus()
        with control(HOST) as c:  # a fresh interface re-uploads the script
            assert c.isProgramRunning()
            q = r.getActualQ()
            assert c.moveJ([q[0] + 0.05, *q[1:]], 1.0, 2.0)
    names = [e["name"] for e in ready.events("dashboard")]
    assert "unlock protective stop" in names and "close safety popup" in names


def test_emergency_stop_needs_the_side_channel(ready):
    with receive(HOST) as r:
        ready.inject("emergency_stop")
        assert wait_until(r.isEmergencyStopped)
        assert r.getSafetyMode() == 7 and r.getRobotMode() == 3
        ready.clear()
        assert wait_until(lambda: r.getSafetyMode() == 1 and r.getRobotMode() == 7)


def test_dashboard_commands(ready):
    with dashboard(HOST) as d, control(HOST) as c:
        assert d.polyscopeVersion().startswith("5.15")
        assert "RUNNING" in d.robotmode()
        assert "NORMAL" in d.safetystatus()
        d.powerOn()
        d.brakeRelease()
        d.stop()
        assert wait_until(lambda: not c.isProgramRunning())
        d.play()  # restarts the uploaded control script
        assert wait_until(c.isProgramRunning)
        assert d.running()
        assert d.getSerialNumber().isdigit()
    logged = {e["name"]: e["args"]["reply"] for e in ready.events("dashboard")}
    assert logged["power on"] == "Powering on" and logged["brake release"] == "Brake releasing"
    assert logged["stop"] == "Stopped" and logged["play"] == "Starting program"


def test_stop_script_and_upper_range_registers(ready):
    import rtde_control

    flags = rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT | \
        rtde_control.RTDEControlInterface.FLAG_UPPER_RANGE_REGISTERS
    with dashboard(HOST) as d:
        d.stop()  # no control script running: the client uploads its own at once
    with receive(HOST) as r, control(HOST, 500.0, flags) as c:
        assert ready.status()["int_offset"] == 24
        q = r.getActualQ()
        assert c.moveJ([q[0], q[1] + 0.05, *q[2:]], 1.0, 2.0)
        assert r.getActualQ()[1] == pytest.approx(q[1] + 0.05, abs=1e-9)
        c.stopScript()
        assert wait_until(lambda: not c.isProgramRunning())
        assert ready.status()["runtime_state"] == 1
    script = ready.events("script", "rtde_control")[-1]["args"]
    assert script["upper_range"] and script["port"] == 30003


def test_io_interface_writes_registers(ready):
    import rtde_io

    io = rtde_io.RTDEIOInterface(HOST)
    try:
        assert io.setInputDoubleRegister(20, 1.25)
        assert io.setStandardDigitalOut(1, True)
    finally:
        io.disconnect()
    assert wait_until(lambda: ready.status()["input_double"][20] == 1.25)
    setups = [e["args"]["names"] for e in ready.events("rtde", "setup_inputs")]
    assert any("input_double_register_20" in names for names in setups)


def test_local_mode_refuses_control(ready):
    import rtde_control

    ready.inject("local_mode")  # the pendant switched to local control
    with pytest.raises(RuntimeError, match="remote control"):
        rtde_control.RTDEControlInterface(HOST)
    ready.clear()
    with control(HOST) as c:
        assert c.isProgramRunning()
