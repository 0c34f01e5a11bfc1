"""The emulator enforces a controller safety configuration, through the real ur_rtde client:
what the kit's check passes streams with no protective stop; what it finds over a limit makes
the emulated controller stop; stopping-distance limits make it slow the arm (speed_scaling)."""
import threading
import time

import numpy as np
import pytest

from breathless_kit.arm import ur5e
from breathless_kit.arm.safety_config import load_safety_config
from breathless_kit.robot import ProtectiveStop, connect
from breathless_kit.robot.base import ARRIVE_TOLERANCE, REST_SPEED
from breathless_kit.robot.emulator.process import start_emulator
from breathless_kit.safety.controller_limits import check_controller_limits

pytestmark = pytest.mark.emulator

CONFIG = """safety:
  name: tight tool speed
  normal:  {power: 300, momentum: 25, stopping_time: 400, stopping_distance: 500,
            tool_speed: %(tool)s, tool_force: 150, elbow_speed: 1500, elbow_force: 150}
  reduced: {power: 200, momentum: 10, stopping_time: 300, stopping_distance: %(stop)s,
            tool_speed: %(tool)s, tool_force: 120, elbow_speed: 750, elbow_force: 120}
"""


def _swing(peak, seconds=3.0, rate=500.0, pan0=ur5e.HOME[0]):
    """shoulder_pan from ``pan0`` (the rest at HOME), rest to rest, its speed a raised cosine
    peaking at ``peak`` rad/s."""
    t = np.arange(int(seconds * rate) + 1) / rate
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 0] = pan0
    q[:, 0] += peak * (t - seconds / (2 * np.pi) * np.sin(2 * np.pi * t / seconds)) / 2
    return t, q


@pytest.fixture
def tight(tmp_path):
    path = tmp_path / "tight.yaml"
    path.write_text(CONFIG % {"tool": 60, "stop": 300})
    return path


def test_what_the_check_passes_streams_and_what_it_refuses_protective_stops(tight):
    """A tool speed limit of 60 mm/s leaves the kit 10 mm/s (the controller's tolerance is 50):
    a swing peaking at 7.6 mm/s passes; one at 420 mm/s exceeds it even if a busy machine
    streams it at a fifth of its speed."""
    config = load_safety_config(tight)
    slow = _swing(0.02)
    fast = _swing(1.1, pan0=float(slow[1][-1, 0]))   # from where the slow one ends: no transition between
    assert not check_controller_limits(*slow, config)                 # 7.6 mm/s at the tool: inside
    over = check_controller_limits(*fast, config)
    assert {s.kind for s in over} == {"tool_speed"}                    # 0.42 m/s against 0.01 (0.06 − 0.05)
    with start_emulator("127.0.0.151", safety=tight) as emu:
        robot = connect(f"ur:{emu.host}")
        try:
            robot.move_to_start(*slow)
            robot.play(*slow)
            assert not emu.events("fault", "protective_stop")
            robot.move_to_start(*fast)
            with pytest.raises(ProtectiveStop):
                robot.play(*fast)
            stops = emu.events("fault", "protective_stop")
            assert stops and "tool speed" in stops[-1]["args"]["reason"]
        finally:
            robot.close()


def test_a_stopping_distance_limit_makes_the_controller_slow_the_arm(tmp_path):
    """The emulated controller keeps a protective stop within 8 mm by
    scaling the speed down (RTDE speed_scaling < 1), so the stream lags its timeline."""
    import rtde_receive

    path = tmp_path / "short_stops.yaml"
    path.write_text(CONFIG.replace("stopping_distance: 500", "stopping_distance: 8") % {"tool": 1500, "stop": 8})
    t, q = _swing(3.0, pan0=-2.0)      # 3 rad/s at its peak: still above 0.877 if a busy machine streams it at a third
    with start_emulator("127.0.0.152", safety=path) as emu:
        robot = connect(f"ur:{emu.host}", profile="ur5e")
        receive = rtde_receive.RTDEReceiveInterface(emu.host)
        try:
            robot.move_to_start(t, q)
            seen = []
            import threading

            done = threading.Event()

            def watch():
                while not done.is_set():
                    seen.append((receive.getSpeedScaling(), abs(receive.getActualQd()[0])))
                    time.sleep(0.01)

            watcher = threading.Thread(target=watch, daemon=True)
            watcher.start()
            try:
                stats = robot.play(t, q)
            except ProtectiveStop:
                pytest.fail(f"protective stop: {[e['args']['reason'] for e in emu.events('fault', 'protective_stop')]}")
            done.set()
            watcher.join()
            arm = emu.status()                       # play returned once the slowed arm had caught up
            assert np.abs(np.array(arm["q"]) - q[-1]).max() <= ARRIVE_TOLERANCE and stats.lag_rad > ARRIVE_TOLERANCE
        finally:
            receive.disconnect()
            robot.close()
    scaling = np.array([s for s, _ in seen])
    speed = np.array([w for _, w in seen])
    assert scaling.min() < 0.9                       # the controller slowed the arm itself
    # 8 mm from shoulder_pan alone at HOME: 0.381 m/s per rad/s · (2 ms + w / (2 · 20 rad/s²)) → w ≤ 0.877 rad/s
    assert speed.max() <= 0.877 * 1.01                # it never went faster than the limit allows
    assert not emu.events("fault", "protective_stop")


# ----- the geometric limits: planes, the tool cone, joint ranges; the switch into reduced mode --------
LIMITS = """safety:
  name: %(name)s
  normal:  {power: 300, momentum: 25, stopping_time: 400, stopping_distance: 500,
            tool_speed: 1500, tool_force: 150, elbow_speed: 1500, elbow_force: 150}
  reduced: {power: 300, momentum: 25, stopping_time: 400, stopping_distance: %(reduced_stop)s,
            tool_speed: 1500, tool_force: 150, elbow_speed: 1500, elbow_force: 150}
%(extra)s
"""
R_TOOL = float(np.hypot(*ur5e.fk(ur5e.HOME)[:2, 3]))            # the TCP's distance from the pan axis at HOME
PHI_TOOL = float(np.arctan2(ur5e.fk(ur5e.HOME)[1, 3], ur5e.fk(ur5e.HOME)[0, 3]))


def _pan_for_y(y):
    """The shoulder_pan (from HOME) that puts the TCP at ``y`` (m): the pan turns the TCP about the
    base's z axis on a circle of radius R_TOOL, from the angle PHI_TOOL (by hand from ``ur5e.fk``)."""
    return ur5e.HOME[0] + np.arcsin(y / R_TOOL) - PHI_TOOL


def _between(pan0, pan1, seconds=2.0, rate=500.0):
    """shoulder_pan from pan0 to pan1, rest to rest (a raised-cosine speed)."""
    return _swing(2 * (pan1 - pan0) / seconds, seconds, rate, pan0)


def _config(tmp_path, name, extra="", reduced_stop=500):
    path = tmp_path / f"{name}.yaml"
    path.write_text(LIMITS % {"name": name, "extra": extra, "reduced_stop": reduced_stop})
    return path


def _clients(host):
    """The kit's robot, a raw RTDE receiver and a connected dashboard client on one emulator."""
    import dashboard_client
    import rtde_receive

    robot = connect(f"ur:{host}", profile="ur5e")
    receive = rtde_receive.RTDEReceiveInterface(host)
    dashboard = dashboard_client.DashboardClient(host)
    dashboard.connect()
    return robot, receive, dashboard


def _status(receive, dashboard):
    """What the controller shows: (RTDE safety_mode, safety_status_bits, the dashboard's safetystatus)."""
    time.sleep(0.05)
    return receive.getSafetyMode(), int(receive.getSafetyStatusBits()), dashboard.safetystatus()


def _protective(receive, dashboard):
    mode, bits, text = _status(receive, dashboard)
    assert mode == 3 and bits & 4 and not bits & 1 and text == "Safetystatus: PROTECTIVE_STOP", (mode, bits, text)


def _normal(receive, dashboard):
    mode, bits, text = _status(receive, dashboard)
    assert mode == 1 and bits & 1 and not bits & 4 and text == "Safetystatus: NORMAL", (mode, bits, text)


def _settled(emu, timeout=5.0):
    """The emulator's status once the arm has come to rest (it lags a stream the controller slowed)."""
    deadline, still = time.monotonic() + timeout, 0
    while True:
        status = emu.status()
        still = still + 1 if max(map(abs, status["qd"])) < 1e-4 else 0
        if still == 5 or time.monotonic() > deadline:
            return status
        time.sleep(0.02)


def _stop_event(emu, count):
    """The new protective stop's event (exactly one more than ``count``)."""
    emu.wait_for_event("fault", "protective_stop", count=count + 1, timeout=5.0)
    stops = emu.events("fault", "protective_stop")
    assert len(stops) == count + 1, [s["args"]["reason"] for s in stops]
    return stops[-1]["args"]


def test_a_servoj_stream_that_crosses_a_tool_plane_is_slowed_then_protective_stopped(tmp_path):
    """A tool plane y = 0.25 m (restricted side y > 0.25): a swing of shoulder_pan whose TCP ends 5 cm
    short of it plays; one that would end 5 cm beyond, heading across it at about 0.4 m/s (1.4 rad/s), is
    slowed by the controller before the plane (the slider, target_speed_fraction, stays 1.0) and
    stopped with the plane named; the arm, measured, stands just short of the plane — unslowed, a
    stop at the plane would have carried it 0.4 m/s · (2 ms + 1.4/(2 · 20) s) ≈ 15 mm past. robot.recover() clears the stop and the arm moves back out."""

    y_wall = 0.25
    path = _config(tmp_path, "wall", "  planes:\n    - {name: wall, point: [0, %g, 0], normal: [0, 1, 0], restrict: tool}"
                   % y_wall)
    short = _between(ur5e.HOME[0], _pan_for_y(y_wall - 0.05), seconds=1.2)
    cross = _between(short[1][-1, 0], _pan_for_y(y_wall + 0.05), seconds=0.5)
    assert ur5e.fk(short[1][-1])[1, 3] == pytest.approx(y_wall - 0.05, abs=1e-9)   # the hand geometry holds
    with start_emulator("127.0.0.174", safety=path) as emu:
        robot, receive, dashboard = _clients(emu.host)
        try:
            robot.move_to_start(*short)
            robot.play(*short)
            assert not emu.events("fault", "protective_stop")
            seen, done = [], threading.Event()

            def watch():
                while not done.is_set():
                    seen.append(receive.getTargetSpeedFraction())
                    time.sleep(0.005)

            watcher = threading.Thread(target=watch, daemon=True)
            watcher.start()
            try:
                with pytest.raises(ProtectiveStop):
                    robot.play(*cross)
            finally:
                done.set()
                watcher.join()
            stop = _stop_event(emu, 0)
            assert (stop["limit"], stop["name"], stop["point"], stop["unit"]) == ("plane", "wall", "tool", "m")
            assert "'wall'" in stop["reason"] and stop["limit_set"] == "normal"
            _protective(receive, dashboard)
            y = ur5e.fk(np.array(_settled(emu)["q"]))[1, 3]
            assert y_wall - 0.005 < y <= y_wall                        # slowed to the plane, never past it
            assert -stop["value"] == pytest.approx(y_wall - y, abs=0.002)
            assert stop["speed_scaling"] < 1.0                         # the controller had slowed the arm itself
            assert seen and set(seen) == {1.0}                         # the speed slider was never touched
            robot.recover()
            _normal(receive, dashboard)
            robot.move_to_start(*short)                                # back out, away from the plane: allowed
            assert len(emu.events("fault", "protective_stop")) == 1
        finally:
            dashboard.disconnect()
            receive.disconnect()
            robot.close()


A2, D1 = -0.425, 0.1625          # UR5e DH: upper arm length, shoulder height (m)


def _elbow_x(q):
    """The elbow joint's x (m), by hand: the shoulder at height D1 on the pan axis, the upper arm A2
    long, turned by the pan q1 and lifted by q2."""
    return A2 * np.cos(q[1]) * np.cos(q[0])


def _tool_angle(q):
    """The tool axis' angle (rad) from straight down, from ``ur5e.fk``."""
    return float(np.arccos(np.clip(-ur5e.fk(q)[2, 2], -1.0, 1.0)))


def test_moveJ_into_the_elbow_plane_the_tool_cone_and_a_joint_range_protective_stops_naming_each(tmp_path):
    """One configuration, through the real ur_rtde client's own moveJ: a tool_and_elbow plane behind
    the base (x < −0.20 m) and a tool-only plane in front of it (x < −0.17 m, which the elbow may
    pass), a 20° cone about straight down, wrist_3 within ±30°. Each move ending 5 cm / 5° short
    plays; each one ending as far beyond is stopped at the limit with the limit named — the elbow
    for the plane — and the arm stands just short of it; the dashboard's unlock protective stop and
    close safety popup, and a fresh script, clear it."""
    import dashboard_client
    import rtde_control
    import rtde_receive

    path = _config(tmp_path, "box", """  planes:
    - {name: front, point: [-0.17, 0, 0], normal: [-1, 0, 0], restrict: tool}
    - {name: back, point: [-0.20, 0, 0], normal: [-1, 0, 0], restrict: tool_and_elbow}
  tool_orientation: {axis: [0, 0, -1], angle: 20}
  joint_position: [[-360, 360], [-360, 360], [-360, 360], [-360, 360], [-360, 360], [-30, 30]]""")
    home = np.array(ur5e.HOME)

    def lift_to(x):
        """HOME with the shoulder lifted so that the elbow is at ``x``."""
        q = home.copy()
        q[1] = -np.arccos(x / (A2 * np.cos(q[0])))
        return q

    def wrist1_to(angle):
        q = home.copy()
        q[3] += np.radians(angle) + _tool_angle(home)     # wrist_1 tilts the tool axis in the x–z plane
        return q

    def wrist3_to(deg):
        q = home.copy()
        q[5] = np.radians(deg)
        return q

    cases = [("back", "elbow", lift_to(-0.15), lift_to(-0.25), lambda q: _elbow_x(q) + 0.20, 0.005),
             ("cone", "tool", wrist1_to(15), wrist1_to(25), lambda q: np.radians(20) - _tool_angle(q), np.radians(0.5)),
             ("wrist_3", "wrist_3", wrist3_to(25), wrist3_to(35), lambda q: np.radians(30) - q[5], np.radians(0.5))]
    assert _elbow_x(lift_to(-0.25)) == pytest.approx(ur5e.dh_frames(lift_to(-0.25)[None])[1][0, 0, 3])
    assert _tool_angle(wrist1_to(25)) == pytest.approx(np.radians(25))
    with start_emulator("127.0.0.175", safety=path) as emu:
        receive = rtde_receive.RTDEReceiveInterface(emu.host)
        control = rtde_control.RTDEControlInterface(emu.host)
        dashboard = dashboard_client.DashboardClient(emu.host)
        dashboard.connect()
        try:
            for n, (name, point, short, beyond, margin, near) in enumerate(cases):
                assert control.moveJ(short.tolist(), 1.2, 2.5)
                assert not emu.events("fault", "protective_stop")[n:], name        # 5 short: no stop
                assert margin(np.array(receive.getActualQ())) > 0
                control.moveJ(beyond.tolist(), 1.2, 2.5)
                stop = _stop_event(emu, n)
                assert (stop["name"], stop["point"]) == (name, point), stop
                assert stop["limit"] == {"back": "plane", "cone": "tool_orientation"}.get(name, "joint_position")
                assert stop["unit"] == ("m" if name == "back" else "rad") and stop["limit_set"] == "normal"
                _protective(receive, dashboard)
                assert not control.moveJ(home.tolist(), 1.2, 2.5)                  # refused while stopped
                time.sleep(0.2)
                left = margin(np.array(receive.getActualQ()))
                assert 0 <= left < near, (name, left)                              # at the limit, not past it
                dashboard.unlockProtectiveStop()                                   # throws unless "Protective stop releasing"
                dashboard.closeSafetyPopup()
                _normal(receive, dashboard)
                control.reuploadScript()
                deadline = time.monotonic() + 5
                while not control.isProgramRunning() and time.monotonic() < deadline:
                    time.sleep(0.01)
                assert control.moveJ(home.tolist(), 1.2, 2.5)                      # back out: allowed
                assert len(emu.events("fault", "protective_stop")) == n + 1
        finally:
            dashboard.disconnect()
            control.stopScript()
            control.disconnect()
            receive.disconnect()


def test_crossing_a_trigger_plane_faster_than_the_reduced_set_allows_protective_stops(tmp_path):
    """A trigger_reduced plane at y = 0.25 m and a reduced stopping distance of 4 mm: the reduced set
    applies the moment the TCP crosses. A slow swing across it (0.35 rad/s there: a stop takes
    1.4 mm) plays on in reduced mode; a fast one (about 0.9 rad/s there: 8 mm) cannot be braked
    within the reduced limit in time — the controller stops it, naming the stopping distance and
    the reduced set, just past the plane. In reduced mode RTDE and the dashboard show REDUCED."""

    from breathless_kit.arm.controller import DT, PROTECTIVE_DECELERATION

    path = _config(tmp_path, "trigger", "  planes:\n    - {name: dancer, point: [0, 0.25, 0], normal: [0, 1, 0], "
                   "restrict: trigger_reduced}", reduced_stop=4)
    slow = _between(ur5e.HOME[0], _pan_for_y(0.30), seconds=2.5)
    fast = _between(ur5e.HOME[0], _pan_for_y(0.30), seconds=1.0)
    pan = fast[1][:, 0]
    crossing = float(np.gradient(pan, DT)[np.argmax(pan > _pan_for_y(0.25))])    # the swing's speed at the plane
    with start_emulator("127.0.0.176", safety=path) as emu:
        robot, receive, dashboard = _clients(emu.host)
        try:
            robot.move_to_start(*slow)
            assert emu.status()["limit_set"] == "normal"
            robot.play(*slow)
            assert emu.status()["limit_set"] == "reduced" and not emu.events("fault", "protective_stop")
            assert _status(receive, dashboard) == (2, 2, "Safetystatus: REDUCED")      # as the controller shows it
            robot.move_to_start(*fast)                       # back to HOME, out of reduced mode (20 mm on):
            status = emu.status()                            # it returns once the lagging arm is there, at rest
            assert status["limit_set"] == "normal" and status["q"][0] == pytest.approx(ur5e.HOME[0], abs=1e-3)
            assert max(map(abs, status["qd"])) <= REST_SPEED
            _normal(receive, dashboard)
            with pytest.raises(ProtectiveStop):
                robot.play(*fast)
            stop = _stop_event(emu, 0)
            assert (stop["limit"], stop["limit_set"], stop["unit"]) == ("stopping_distance", "reduced", "m")
            assert stop["value"] > stop["limit_value"] == pytest.approx(0.004)
            # by hand: only the pan moves, the TCP at R_TOOL from its axis is the fastest point:
            # D = R·w·(DT + w/(2a)) for the arm's speed w when it stopped, above the reduced set's own
            # w (D = 4 mm: 0.61 rad/s) — and no slower than the swing where it crossed (0.9 rad/s; the
            # servo's pull can add to it when a busy machine bunches the packets)
            a, w = PROTECTIVE_DECELERATION, stop["joint_speed"]
            assert stop["joint"] == "shoulder_pan"
            assert stop["value"] == pytest.approx(R_TOOL * w * (DT + w / (2 * a)), rel=1e-9)
            assert R_TOOL * 0.60 * (DT + 0.60 / (2 * a)) < 0.004 < R_TOOL * 0.62 * (DT + 0.62 / (2 * a))
            assert 0.61 < 0.8 * crossing < w
            y = ur5e.fk(np.array(_settled(emu)["q"]))[1, 3]
            assert 0.25 < y < 0.25 + 0.03                    # stopped just past the plane
            _protective(receive, dashboard)
        finally:
            dashboard.disconnect()
            receive.disconnect()
            robot.close()


def test_joint_ranges_are_read_in_degrees_and_a_wrong_one_is_named(tmp_path):
    """``joint_position`` in the pendant's degrees becomes radians; a wrong block names the field and
    what to give; without one every joint keeps ±2π (and the emulator watches no range)."""
    from breathless_kit.arm.safety_config import parse_safety_config
    from breathless_kit.arm.safety_geometry import margins
    from breathless_kit.core.errors import UserError

    base = {"normal": {"power": 300, "momentum": 25, "stopping_time": 400, "stopping_distance": 500,
                       "tool_speed": 1500, "tool_force": 150, "elbow_speed": 1500, "elbow_force": 150}}
    ranges = [[-360, 360]] * 5 + [[-30, 45]]
    config = parse_safety_config({**base, "joint_position": ranges})
    assert config.joint_position[5] == pytest.approx((-np.pi / 6, np.pi / 4))
    q = np.array(ur5e.HOME)
    (limit, margin), = margins(q[None], config)
    assert (limit.kind, limit.name, limit.unit) == ("joint_position", "wrist_3", "rad")
    assert margin[0] == pytest.approx(np.pi / 6)                  # wrist_3 at 0: 30° from the lower end
    assert margins(q[None], parse_safety_config(base)) == []
    for bad in ([[-30, 45]], [[-360, 360]] * 5 + [[45, -30]], [[-360, 360]] * 5 + [[-400, 0]], "wide"):
        with pytest.raises(UserError, match=r"safety\.joint_position: expected six \[min, max\] ranges in °"):
            parse_safety_config({**base, "joint_position": bad})


def test_the_speed_slider_slows_a_movej_and_shows_as_target_speed_fraction():
    """RTDEIO's setSpeedSlider(0.5): RTDE target_speed_fraction reads 0.5, speed_scaling (the
    controller's own limiter) stays 1.0, and a moveJ of wrist_3 at 1 rad/s cruises at 0.5 rad/s."""
    import rtde_control
    import rtde_io
    import rtde_receive

    with start_emulator("127.0.0.177") as emu:
        receive = rtde_receive.RTDEReceiveInterface(emu.host)
        control = rtde_control.RTDEControlInterface(emu.host)
        io = rtde_io.RTDEIOInterface(emu.host)
        try:
            assert receive.getTargetSpeedFraction() == 1.0
            assert io.setSpeedSlider(0.5)
            deadline = time.monotonic() + 2
            while receive.getTargetSpeedFraction() != 0.5 and time.monotonic() < deadline:
                time.sleep(0.01)
            assert receive.getTargetSpeedFraction() == 0.5
            q = np.array(ur5e.HOME)
            q[5] += 0.6
            control.moveJ(q.tolist(), 1.0, 4.0, True)               # asynchronous: watch it move
            speeds, scalings = [], []
            deadline = time.monotonic() + 6
            while time.monotonic() < deadline:
                speeds.append(abs(receive.getActualQd()[5]))
                scalings.append(receive.getSpeedScaling())
                if abs(receive.getActualQ()[5] - q[5]) < 1e-6:
                    break
                time.sleep(0.01)
            assert abs(receive.getActualQ()[5] - q[5]) < 1e-6     # it arrived
            assert 0.45 < max(speeds) <= 0.5 + 1e-9                 # cruising at half the asked 1 rad/s
            assert set(scalings) == {1.0}
        finally:
            io.setSpeedSlider(1.0)
            io.disconnect()
            control.stopScript()
            control.disconnect()
            receive.disconnect()


def test_the_emulators_jacobian_rates_agree_with_the_margins_and_dynamics_speeds():
    """The emulator's per-period shortcut (Jacobians at one pose) against the vectorised margins
    differenced along qd and against the Newton–Euler outward pass's point speeds, on random states."""
    from breathless_kit.arm import dynamics
    from breathless_kit.arm.safety_config import Plane, parse_safety_config
    from breathless_kit.arm.safety_geometry import margins, point_speed, rates, watch

    base = {"normal": {"power": 300, "momentum": 25, "stopping_time": 400, "stopping_distance": 500,
                       "tool_speed": 1500, "tool_force": 150, "elbow_speed": 1500, "elbow_force": 150},
            "tcp": [0.01, -0.02, 0.15], "tool_orientation": {"axis": [0.2, 0.1, -1], "angle": 40},
            "joint_position": [[-360, 360]] * 2 + [[-150, 150]] + [[-360, 360]] * 3,
            "planes": [{"name": "a", "point": [0.1, 0.2, 0.3], "normal": [1, -2, 0.5], "restrict": "tool_and_elbow"},
                       {"name": "b", "point": [0, 0, 0.1], "normal": [0, 0, -1], "restrict": "tool"}]}
    config = parse_safety_config(base)
    assert isinstance(config.planes[0], Plane) and len(margins(np.zeros((1, 6)), config)) == 5
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1, 1, 6)
        w = watch(q, config.tcp)
        h = 1e-7
        ahead = margins(np.stack([q - qd * h, q + qd * h]), config)
        for (limit, g, rate), (same, g2) in zip(rates(w, config, qd), margins(q[None], config)):
            assert limit == same and g == pytest.approx(float(g2[0]), abs=1e-12)
        for (limit, _, rate), (_, pair) in zip(rates(w, config, qd), ahead):
            assert rate == pytest.approx((pair[1] - pair[0]) / (2 * h), rel=1e-5, abs=1e-6), limit
        speeds = dynamics.point_speeds(q[None], qd[None], config.tcp)
        assert point_speed(w, qd) == pytest.approx(max(float(v[0]) for v in speeds.values()), rel=1e-12)
