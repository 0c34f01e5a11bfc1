"""A lagging arm, through the real ur_rtde client against the emulator: with the pendant's speed
slider down (RTDEIO ``setSpeedSlider``) the controller slows the arm and a servoJ stream falls behind
its timeline. ``move_to`` (and a stream ending at rest) returns only once the measured arm is there,
at rest — as long as the emulator's servo law says that takes, worked out here from the commands
sent; HOLD during the wait stops the arm at once; a protective stop during it is the typed fault; an
arm the slider holds ends in a fault naming the slider, within the stated bound."""
import threading
import time

import numpy as np
import pytest

from breathless_kit.arm import ur5e
from breathless_kit.core.errors import UserError
from breathless_kit.robot import ProtectiveStop, RobotFault, connect
from breathless_kit.robot.base import ARRIVE_TOLERANCE, DT, MIN_SCALING, REST_SPEED, arrival_bound, path_behind
from breathless_kit.robot.emulator.motion import servo_time_constant
from breathless_kit.robot.emulator.process import start_emulator

from emulator_support import receive, wait_until

pytestmark = pytest.mark.emulator
HOME = np.array(ur5e.HOME)
TAU = servo_time_constant(0.1, 600)        # move_to's servoJ lookahead 0.1 s, gain 600: 0.05 s


@pytest.fixture(scope="module")
def emu():
    with start_emulator("127.0.0.191") as handle:
        yield handle


@pytest.fixture(scope="module")
def robot(emu):
    r = connect(f"ur:{emu.host}")          # the backend in its driver process, as a user gets it
    yield r
    r.close()


@pytest.fixture
def slider(emu, robot):
    """``set(f)``: the pendant's speed slider through RTDEIO (read back as RTDE target_speed_fraction);
    afterwards back to 1.0, the robot recovered from any fault left (one test's fault is not the
    next one's), the arm home."""
    import rtde_io

    with receive(emu.host) as r:
        io = rtde_io.RTDEIOInterface(emu.host)

        def set_to(f):
            assert io.setSpeedSlider(f)
            assert wait_until(lambda: r.getTargetSpeedFraction() == f)

        try:
            yield set_to
        finally:
            set_to(1.0)
            io.disconnect()
            try:
                faulted = emu.status()["safety_mode"] != 1
                robot.state()
            except RobotFault:               # the driver reports a fault the test left (a stopped program)
                faulted = True
            if faulted:
                robot.recover()
            robot.move_to(HOME)


def servo_law(q_sent, q0, factor, tol=ARRIVE_TOLERANCE):
    """Controller seconds from the first of ``q_sent`` (N, 6) until the arm is within ``tol`` of the
    last and at rest, by the emulator's servo law as its docs state it, with the speed factor applied:
    per period q̇ = factor · clip(ff + (u_prev − q)/τ, ±π), ff = (u − u_prev)/dt for a new target
    (the pull acts on the error before the target's own step), 0 once the targets stop."""
    q, u_prev, k = np.array(q0, float), np.array(q0, float), 0
    vmax = np.asarray(ur5e.VELOCITY_LIMIT)
    for u in q_sent:
        v = factor * np.clip((u - u_prev) / DT + (u_prev - q) / TAU, -vmax, vmax)
        q, u_prev, k = q + v * DT, u, k + 1
    while True:
        v = factor * np.clip((u_prev - q) / TAU, -vmax, vmax)
        if np.abs(u_prev - q).max() <= tol and np.abs(v).max() <= REST_SPEED:
            return k * DT
        q, k = q + v * DT, k + 1


def first_command_time(emu, n0):
    """Controller time at which the emulator decoded servoJ number ``n0 + 1`` (the stream's first)."""
    end = time.monotonic() + 30
    while time.monotonic() < end:
        got = [e for e in emu.events("command", "servoJ") if e["seq"] == n0 + 1]
        if got:
            return got[0]["t"]
        time.sleep(0.05)
    raise AssertionError("the emulator's log never showed the stream's first servoJ")


def moving_to(robot, target, box):
    """``robot.move_to(target)`` in a thread; its result (or the fault) lands in ``box``."""
    def run():
        try:
            box["stats"] = robot.move_to(target)
        except Exception as e:  # noqa: BLE001 - the test looks at it
            box["fault"] = e

    mover = threading.Thread(target=run, daemon=True)
    mover.start()
    return mover


def wait_for_the_wait(emu, n0, mover):
    """Until the whole transition is sent (the emulator's servoJ count stands still for 50 ms) while
    move_to has not returned: it waits for the arm."""
    last, still = -1, 0
    end = time.monotonic() + 10
    while still < 5 and time.monotonic() < end:
        n = emu.status()["received"].get("servoJ", 0)
        still = still + 1 if n == last and n > n0 else 0
        last = n
        time.sleep(0.01)
    assert still == 5 and mover.is_alive(), "move_to returned before the arm could have arrived"


def test_move_to_returns_when_the_slowed_arm_has_arrived_and_play_starts_from_there(emu, robot, slider):
    """Slider at 0.3: a 0.6 rad transition (0.96 s at full speed) of shoulder_pan and elbow. move_to
    returns with the measured arm at the target, at rest, after as long as the servo law takes at 0.3
    (well beyond the transition's own time); the play that follows starts there, and its end at rest
    waits for the arm too."""
    robot.move_to(HOME)
    slider(0.3)
    target = HOME + np.array([0.6, 0.0, -0.5, 0.0, 0.0, 0.0])
    n0 = emu.status()["received"].get("servoJ", 0)
    q0 = np.array(emu.status()["q"])
    stats = robot.move_to(target)
    now = emu.status()                                        # the arm, measured right after the return
    assert np.abs(np.array(now["q"]) - target).max() <= ARRIVE_TOLERANCE
    assert np.abs(now["qd"]).max() <= REST_SPEED
    transition = stats.samples_sent * DT
    model = servo_law(stats.q_sent, q0, 0.3)
    took = now["time"] - first_command_time(emu, n0)
    assert model > 1.4 * transition                            # the slider really makes the arm lag
    late = max(0.0, stats.duration_s - transition)             # a busy machine sent the stream late by this
    assert model - 0.01 <= took <= model + late + 0.25, (took, model, transition, late)   # as long as it needed
    assert 0.2 < stats.arrival_s < took and stats.lag_rad > ARRIVE_TOLERANCE   # it waited, the arm behind
    print(f"transition {transition:.3f} s; arrived after {took:.3f} s (servo law at 0.3: {model:.3f} s, "
          f"{took / transition:.2f} × the transition)")

    # a motif from there, ending at rest: play starts at the arm (no gap to close) and waits at its end
    t = np.arange(0, 1.5 + DT / 2, DT)
    q = np.tile(target, (t.size, 1))
    q[:, 5] += 0.4 * (1 - np.cos(np.pi * t / t[-1])) / 2
    out = robot.play(t, q)
    now = emu.status()
    assert np.abs(np.array(now["q"]) - q[-1]).max() <= ARRIVE_TOLERANCE and np.abs(now["qd"]).max() <= REST_SPEED
    assert out.arrival_s > 0.05 and out.samples_sent == t.size


def waiting_move_to(emu, robot, slider, joint):
    """From HOME with the slider at 0.2, ``move_to`` 1.5 rad further on ``joint`` in a thread, returned
    once its commands are all sent and it waits for the arm: (target, its result box, the thread)."""
    robot.move_to(HOME)
    slider(0.2)
    target = HOME.copy()
    target[joint] += 1.5
    n0 = emu.status()["received"].get("servoJ", 0)
    box = {}
    mover = moving_to(robot, target, box)
    wait_for_the_wait(emu, n0, mover)
    return target, box, mover


def test_hold_while_move_to_waits_stops_the_arm_at_once(emu, robot, slider):
    """Slider at 0.2: the transition's commands are all sent and move_to waits for the arm; HOLD
    (request_stop, from another thread) brakes it where it is: move_to returns stopped early, the
    arm at rest well short of the target, having gone no further than braking from its speed allows."""
    target, box, mover = waiting_move_to(emu, robot, slider, joint=0)
    before = emu.status()
    v = float(np.abs(before["qd"]).max())
    assert v > 0.05 and abs(target[0] - before["q"][0]) > 0.2          # moving, far from the target
    asked = time.perf_counter()
    robot.request_stop()
    mover.join(5.0)
    returned = time.perf_counter() - asked
    assert not mover.is_alive()
    stats = box["stats"]
    assert stats.stopped_early
    assert robot.hold_latency_s is not None and robot.hold_latency_s < 0.1
    after = emu.status()
    assert np.abs(after["qd"]).max() == 0.0                             # at rest (servoStop brakes to rest)
    gone = abs(after["q"][0] - before["q"][0])
    # braking at servoStop's 4 rad/s² from at most v, after at most the latency seen
    assert gone <= v * (robot.hold_latency_s + 0.02) + v ** 2 / (2 * 4.0) + 1e-3, (gone, v)
    assert abs(target[0] - after["q"][0]) > 0.1 and returned < 2.0
    assert any("arrival: stopped (stop requested)" in line for line in robot.log)


def test_a_protective_stop_while_waiting_is_the_typed_fault(emu, robot, slider):
    """A protective stop while move_to waits for the slowed arm: move_to raises ProtectiveStop (with
    what was streamed), not a timeout; recover() brings the controller back."""
    target, box, mover = waiting_move_to(emu, robot, slider, joint=5)
    emu.inject("protective_stop")
    mover.join(5.0)
    assert not mover.is_alive() and "stats" not in box
    fault = box["fault"]
    assert isinstance(fault, ProtectiveStop), repr(fault)
    assert fault.stats is not None and fault.stats.samples_sent > 0
    assert abs(emu.status()["q"][5] - target[5]) > 0.05           # it had not arrived
    robot.recover()


def test_an_arm_the_slider_holds_ends_in_a_fault_within_the_bound(emu, robot, slider):
    """Slider at 0: the arm does not move; the wait ends after the bound for the lowest factor it
    assumes (5 %) in a RobotFault that names the slider, the arm braked — not a hang, no traceback."""
    robot.move_to(HOME)
    slider(0.0)
    target = HOME + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.002])
    t0 = time.monotonic()
    with pytest.raises(RobotFault, match="did not arrive within .* slider") as err:
        robot.move_to(target)
    waited = time.monotonic() - t0
    stats = err.value.stats
    assert stats.lag_rad == pytest.approx(0.002, abs=1e-6)          # the arm still at HOME
    bound = arrival_bound(path_behind(stats.q_sent, HOME), stats.lag_rad, TAU, MIN_SCALING)
    assert f"within {bound:.2f} s" in str(err.value)
    assert type(err.value) is RobotFault and bound < waited < bound + 3.0, (waited, bound)
    assert np.abs(np.array(emu.status()["q"]) - HOME).max() < 1e-9       # it never moved


def test_the_bound_and_the_path_left_by_hand():
    """arrival_bound: 2·(path left / factor + (τ/factor)·(1 + ln(lag/tol))) + 10 dt; path_behind: the
    seconds from the sent sample nearest the arm (the later of two passes) to the end."""
    assert arrival_bound(1.0, 0.1, 0.05, 0.5) == pytest.approx(2 * (2.0 + 0.1 * (1 + np.log(100))) + 10 * DT)
    assert arrival_bound(0.0, 1e-4, 0.05, 1.0) == pytest.approx(2 * 0.05 + 10 * DT)    # already there
    t = np.arange(0, 2.0 + DT / 2, DT)                  # 1001 samples
    q = np.zeros((t.size, 6))
    q[:, 0] = np.sin(np.pi * t)                       # out to 1 rad at 0.5 s, back through 0 at 1 s, to −1 at 1.5 s
    assert path_behind(q, q[700]) == pytest.approx(200 * DT)     # −0.95 rad at 1.4 s and 1.6 s: the later, 0.4 s left
    assert path_behind(q, q[100]) == pytest.approx(600 * DT)     # 0.59 rad at 0.2 s and 0.8 s: the later, 1.2 s left
    assert path_behind(q, q[100], block=7) == path_behind(q, q[100])
    assert path_behind(q, q[-1] + 0.5) == 0.0                     # beyond the end: nothing left
    assert path_behind(None, q[0]) == 0.0



# ----- the same on the simulated robot: its slider runs the same servo law -------------------------
def test_the_simulated_arm_lags_and_is_waited_for_the_same_way():
    """connect("sim", speed_slider=0.3): the same transition lags the same way; move_to returns when the
    simulated arm is there, at rest, after the periods the servo law (worked out here) needs."""
    robot = connect("sim", speed_slider=0.3)
    before = robot.state()
    target = HOME + np.array([0.6, 0.0, -0.5, 0.0, 0.0, 0.0])
    stats = robot.move_to(target)
    now = robot.state()
    assert np.abs(now.q - target).max() <= ARRIVE_TOLERANCE and np.abs(now.qd).max() <= REST_SPEED
    model = servo_law(stats.q_sent, before.q, 0.3)
    assert now.timestamp - before.timestamp == pytest.approx(model, abs=2 * DT)
    assert model > 1.4 * stats.samples_sent * DT and stats.arrival_s > 0.2
    robot.set_speed_slider(1.0)
    back = robot.move_to(HOME)
    assert back.arrival_s < 10 * DT                        # at full speed the arm keeps up: no wait
    for bad in (1.5, -0.1, float("nan"), "fast"):
        with pytest.raises(UserError, match="speed_slider: give a fraction from 0 to 1"):
            robot.set_speed_slider(bad)


def test_hold_while_the_simulated_arm_is_waited_for_brakes_it_there():
    """The real-time sim in its driver process, slider 0.2: HOLD during move_to's wait brakes the arm
    where it is (servoStop's way), at rest, short of the target."""
    from breathless_kit.safety import transition

    robot = connect("sim", realtime=True, speed_slider=0.2)
    try:
        target = HOME + np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])
        t_plan, _ = transition(HOME, target, profile="stage")
        start = robot.state().timestamp
        box = {}
        mover = moving_to(robot, target, box)
        assert wait_until(lambda: robot.state().timestamp > start + t_plan[-1] + 0.2, timeout=20, step=0.005)
        assert mover.is_alive(), "move_to returned before the arm could have arrived"
        before = robot.state()
        assert np.abs(before.qd).max() > 0.05 and abs(target[0] - before.q[0]) > 0.2
        robot.request_stop()
        mover.join(5.0)
        assert not mover.is_alive() and box["stats"].stopped_early
        after = robot.state()
        assert np.abs(after.qd).max() == 0.0 and abs(target[0] - after.q[0]) > 0.1
        assert robot.hold_latency_s is not None and robot.hold_latency_s < 0.1
    finally:
        robot.close()
