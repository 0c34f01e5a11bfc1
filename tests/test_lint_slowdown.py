"""The lint predicts the controller's slow-down before its geometric limits (issue 22): a joint
heading for its configured range and a straight tool line heading for a plane against the braking
model's closed form; the emulator's own per-period verdict on the same samples (the margin the lint
keeps); through the real ur_rtde client, a motion the lint passes does not lag, one it flags is
slowed by the emulated controller, and its retime passes and does not lag; the CLI's words and fix."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from breathless_kit.arm import ur5e
from breathless_kit.arm.controller import DT, PROTECTIVE_DECELERATION as ALPHA
from breathless_kit.arm.safety_config import parse_safety_config
from breathless_kit.safety import lint
from breathless_kit.safety.approach import MARGIN
from breathless_kit.safety.retime import retime

GENERAL = {"power": 300, "momentum": 25, "stopping_time": 400, "stopping_distance": 500,
           "tool_speed": 1500, "tool_force": 150, "elbow_speed": 1500, "elbow_force": 150}
RANGE_END = 60.0                                 # wrist_3's upper end in the configurations below, °


def config(**extra):
    return parse_safety_config({"safety": {"name": "slow-down", "normal": GENERAL, **extra}}, "slowdown.yaml")


def wrist_range(lo=-360.0, hi=RANGE_END):
    return config(joint_position=[[-360, 360]] * 5 + [[lo, hi]])


def _found(report, kind):
    return [f for f in report.findings if f.kind == kind]


def _flagged_times(f):
    """Every sample time of the finding's spans (samples 2 ms apart)."""
    return np.concatenate([np.arange(a, b + 1e-9, DT) for a, b, _ in f.spans])


# ----- (a) against the closed form -------------------------------------------------------------------
@pytest.mark.parametrize("omega", [1.0, 2.0, 3.0])
def test_a_joint_heading_for_its_range_is_flagged_where_its_braking_distance_exceeds_the_room(omega):
    """wrist_3 at a constant ω toward the upper end of its range (60°), ending 6° short (the tolerance
    is 5°). A protective stop takes ω·DT + ω²/(2α) (one period, then α = 20 rad/s² on the one joint
    that moves); the lint keeps 5 % of speed: every sample whose room is below
    1.05ω·DT + (1.05ω)²/(2α) is flagged, and the most the room allows there is the root of
    ω·DT + ω²/(2α) = room, less 5 %."""
    hi = math.radians(RANGE_END)
    t = np.arange(0.0, 0.3 + 1e-9, DT)
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 5] = hi - math.radians(6) - omega * (t[-1] - t)
    room = hi - q[:, 5]
    fast = (1 + MARGIN) * omega
    threshold = fast * DT + fast ** 2 / (2 * ALPHA)                    # the room the kit wants
    expected = t[room < threshold]
    found = _found(lint(t, q, "ur5e", safety=wrist_range()), "joint_range_slowdown")
    if expected.size == 0:
        assert not found                                               # 1 rad/s: it brakes within 1.7°
        return
    f, = found
    assert (f.joint, f.links, f.unit) == ("wrist_3", ("above",), "rad/s")
    got = _flagged_times(f)
    assert abs(got.size - expected.size) <= 1 and got[0] == pytest.approx(expected[0], abs=DT * 1.01)
    worst = room.min()                                                 # the last sample: least room, same speed
    allowed = ALPHA * (-DT + math.sqrt(DT ** 2 + 2 * worst / ALPHA))  # ω·DT + ω²/(2α) = room, solved for ω
    assert f.value == pytest.approx(omega, rel=1e-9)
    assert f.limit == pytest.approx(allowed / (1 + MARGIN), rel=1e-9)
    speed, ctrl, kit, room_d, braking, w = f.detail
    assert ctrl == pytest.approx(allowed, rel=1e-9) and room_d == pytest.approx(worst, rel=1e-9)
    assert braking == pytest.approx(omega * DT + omega ** 2 / (2 * ALPHA), rel=1e-9) and w == pytest.approx(omega)
    assert f"{math.degrees(omega):.1f} °/s" in f.what and "upper end" in f.what and "slows the arm" in f.what


def test_the_lower_end_is_watched_the_same_way():
    """The same joint heading down for the lower end (−60°) at 3 rad/s: flagged on its ``below`` side."""
    t = np.arange(0.0, 0.3 + 1e-9, DT)
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 5] = -math.radians(RANGE_END - 6) + 3.0 * (t[-1] - t)
    f, = _found(lint(t, q, "ur5e", safety=wrist_range(lo=-RANGE_END)), "joint_range_slowdown")
    assert f.links == ("below",) and f.value == pytest.approx(3.0) and "lower end" in f.what


def test_the_verdict_is_the_same_in_any_chunking():
    """Chunks of 1, 2 and 37 samples and the whole: the same spans and numbers (a chunk's last
    sample waits for the next chunk's first, the trajectory's last for the end)."""
    from breathless_kit.safety.lint import lint_chunks

    t = np.arange(0.0, 0.3 + 1e-9, DT)
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 5] = math.radians(RANGE_END - 6) - 3.0 * (t[-1] - t) + 0.2 * (t[-1] - t) ** 2
    whole = _found(lint(t, q, "ur5e", safety=wrist_range(), hints=False), "joint_range_slowdown")
    assert whole
    for cuts in ([1, 2, 150], [37, 74, 111, 148], [149, 150]):
        edges = [0, *cuts, t.size]
        chunks = [(t[a:b], q[a:b]) for a, b in zip(edges[:-1], edges[1:])]
        got = _found(lint_chunks(chunks, "ur5e", safety=wrist_range(), hints=False), "joint_range_slowdown")
        assert [(f.spans, f.value, f.limit, f.detail) for f in got] == [(f.spans, f.value, f.limit, f.detail) for f in whole]


def _jacobian6(q, h=1e-6):
    """The tool0 Jacobian (6, 6): linear velocity and angular velocity per joint speed, by central
    differences of ``ur5e.fk`` (the angular part from Ṙ·Rᵀ)."""
    J = np.zeros((6, 6))
    R = ur5e.fk(q)[:3, :3]
    for i in range(6):
        a, b = q.copy(), q.copy()
        a[i] += h
        b[i] -= h
        Ta, Tb = ur5e.fk(a), ur5e.fk(b)
        J[:3, i] = (Ta[:3, 3] - Tb[:3, 3]) / (2 * h)
        W = (Ta[:3, :3] - Tb[:3, :3]) / (2 * h) @ R.T
        J[3:, i] = (W[2, 1], W[0, 2], W[1, 0])
    return J


def _tool_line(speed, length=0.30, rate=500.0):
    """tool0 from its HOME pose straight along +y at ``speed`` m/s for ``length`` m, orientation kept
    (IK per sample, the branch nearest the last)."""
    from breathless_kit.arm.ik import ik_nearest

    T0 = ur5e.fk(np.array(ur5e.HOME))
    t = np.arange(0.0, length / speed + 1e-9, 1.0 / rate)
    q, prev = np.zeros((t.size, 6)), np.array(ur5e.HOME, float)
    for i, ti in enumerate(t):
        T = T0.copy()
        T[1, 3] += speed * ti
        q[i], valid, _, _ = ik_nearest(T, prev)
        assert valid
        prev = q[i]
    return t, q, T0[1, 3] + speed * t


@pytest.mark.parametrize("speed", [0.5, 0.9, 1.1])
def test_a_straight_tool_line_toward_a_plane_meets_the_closed_form_threshold(speed):
    """tool0 moves straight at ``v`` toward a tool plane 45 mm beyond the line's end. The joint speeds
    of the line are J⁻¹·(v, 0) (the Jacobian by differences of ``fk``), their fastest ``w = c·v``; a
    stop travels v·DT + v·w/(2α), so the most the room ``g`` allows is the root of
    v·DT + c·v²/(2α) = g. The lint flags exactly where 1.05·v exceeds it (samples within 0.3 % of the
    threshold left out: there the finite differences decide) and names that speed, less 5 %."""
    t, q, y = _tool_line(speed)
    wall = y[-1] + 0.045
    cfg = config(planes=[{"name": "wall", "point": [0, wall, 0], "normal": [0, 1, 0], "restrict": "tool"}])
    room = wall - y
    c = np.array([np.abs(np.linalg.solve(_jacobian6(qi), [0, speed, 0, 0, 0, 0])).max() / speed for qi in q])
    allowed = (-DT + np.sqrt(DT ** 2 + 2 * c * room / ALPHA)) / (c / ALPHA)
    ratio = (1 + MARGIN) * speed / allowed
    found = _found(lint(t, q, "ur5e", safety=cfg), "plane_slowdown")
    flagged = np.zeros(t.size, dtype=bool)
    for f in found:
        for a, b, _ in f.spans:
            flagged |= (t >= a - 1e-9) & (t <= b + 1e-9)
    clear = np.abs(ratio - 1) > 0.003
    assert np.array_equal(flagged[clear], (ratio > 1)[clear])
    if not (ratio > 1).any():
        assert not found
        return
    f, = found
    assert (f.links, f.unit) == (("wall", "tool"), "m/s")
    k = int(np.argmax(ratio))
    assert f.value == pytest.approx(speed, rel=1e-3)
    assert f.limit == pytest.approx(allowed[k] / (1 + MARGIN), rel=2e-3)
    assert f.detail[3] == pytest.approx(room[k], abs=1e-6)
    assert "safety plane 'wall'" in f.what and "mm to go" in f.what and "m/s" in f.what


# ----- (b) the emulator's verdict on the same samples: the margin the lint keeps ----------------------
def _cone_turn(omega=2.0, rate=500.0):
    """wrist_2 at ``omega`` rad/s from HOME for 0.25 s: the tool axis swings away from straight down."""
    t = np.arange(0.0, 0.25 + 1e-9, 1.0 / rate)
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 4] += omega * t
    return t, q


def _tilt(q):
    return float(np.arccos(np.clip(-ur5e.fk(q)[2, 2], -1, 1)))


def _cases():
    t, q = np.arange(0.0, 0.3 + 1e-9, DT), np.tile(ur5e.HOME, (151, 1))
    q[:, 5] = math.radians(RANGE_END - 6) - 2.0 * (t[-1] - t)
    yield "joint range", t, q, wrist_range(), "joint_range_slowdown"
    t, q, y = _tool_line(0.6)
    yield "plane", t, q, config(planes=[{"name": "wall", "point": [0, y[-1] + 0.05, 0], "normal": [0, 1, 0],
                                         "restrict": "tool"}]), "plane_slowdown"
    t, q = _cone_turn()
    edge = math.degrees(_tilt(q[-1])) + 4.0                      # the cone's edge 4° past where the turn ends
    yield "cone", t, q, config(tool_orientation={"axis": [0, 0, -1], "angle": edge}), "orientation_slowdown"


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_the_emulator_slows_the_same_samples_only_five_percent_faster(case):
    """The same poses played ×f faster (time ÷ f): the factor at which the lint first flags the new
    kind, and the factor at which the emulated controller's own per-period scaling
    (``Controller._approach_scale`` at each sample's pose and speed) first drops below 1, by
    bisection. The lint flags first, and the emulator only 5 % faster: the margin the lint keeps."""
    from breathless_kit.robot.emulator.state import Controller

    _, t, q, cfg, kind = case
    emulator = Controller(q0=q[0], safety=cfg)

    def lint_flags(f):
        return bool(_found(lint(t / f, q, "ur5e", safety=cfg, hints=False), kind))

    def emulator_slows(f):
        qd = np.gradient(q, t / f, axis=0, edge_order=2)
        for qi, qdi in zip(q, qd):
            emulator.q = qi
            if emulator._approach_scale(qdi) < 1.0:
                return True
        return False

    def threshold(flags, lo=0.2, hi=5.0):
        assert not flags(lo) and flags(hi)
        while hi / lo > 1.0005:
            mid = math.sqrt(lo * hi)
            lo, hi = (lo, mid) if flags(mid) else (mid, hi)
        return hi

    f_lint, f_emu = threshold(lint_flags), threshold(emulator_slows)
    assert f_emu / f_lint == pytest.approx(1 + MARGIN, abs=0.002)


# ----- (b) through the real ur_rtde client: the stream lags only where the lint said -----------------
def _stop_hard(scale=1.0, rate=500.0, q_end=math.radians(34.9)):
    """shoulder_pan swings up to 2.9 rad/s and holds it while wrist_3, at 2.9 rad/s toward the upper end
    of its range (40° here), stops hard (39.5 rad/s², its rise and fall over 35 ms) 5.1° short of it, then
    the pan comes to rest; ``scale`` > 1 plays the same poses that much slower. The pan is the fastest
    joint during the stop, so a protective stop from there would carry wrist_3 past the end."""
    fine = 20
    h = 1.0 / (rate * fine)

    def velocity(tt, peak, start, up, hold, accel, rise):
        """0, a raised-cosine rise to ``peak`` over ``up`` s, ``hold`` s at it, a stop at ``accel``."""
        t_dec = peak / accel + rise
        u = tt - start - up - hold
        edge = np.clip(np.minimum(u, t_dec - u) / rise, 0, 1)
        a = np.where((tt > start) & (tt < start + up), peak * np.pi / up / 2 * np.sin(np.pi * (tt - start) / up), 0.0)
        a = np.where((u > 0) & (u < t_dec), -accel * (1 - np.cos(np.pi * edge)) / 2, a)
        return np.concatenate([[0.0], np.cumsum((a[1:] + a[:-1]) / 2) * h])

    T = 1.1
    tt = np.arange(int(round(T * rate * fine)) + 1) * h
    wrist = velocity(tt, 2.9, 0.15, 0.3, 0.1, 39.5, 0.035)
    pan = velocity(tt, 2.9, 0.25, 0.25, 0.25, 12.0, 0.1)
    q = np.tile(ur5e.HOME, (tt.size, 1))
    for j, v in ((0, pan), (5, wrist)):
        q[:, j] += np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2) * h])
    q[:, 5] += q_end - q[-1, 5]
    t = np.arange(int(T * scale * rate) + 1) / rate
    qs = np.stack([np.interp(t / scale, tt, q[:, j]) for j in range(6)], axis=1)
    return t, qs


def _stream(emu, robot, receive, t, q):
    """Play ``(t, q)``: ``(periods the emulated controller slowed the arm, the timeline that cost it
    (s), RTDE speed_scaling polled every 2 ms or so)`` — the first two the controller's own, every
    period; the polling is what a client sees (it may miss a short dip on a busy machine)."""
    seen, done = [], threading.Event()

    def watch():
        while not done.is_set():
            seen.append(receive.getSpeedScaling())
            time.sleep(0.002)

    robot.move_to_start(t, q)
    before = emu.status()
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        robot.play(t, q)
    finally:
        done.set()
        watcher.join()
    after = emu.status()
    return (after["slowed_periods"] - before["slowed_periods"], after["slowed_s"] - before["slowed_s"],
            np.array(seen))


@pytest.mark.emulator
def test_what_the_lint_passes_streams_on_time_what_it_flags_lags_and_its_retime_does_not(tmp_path):
    """wrist_3 within ±360°/[−360°, 40°] on the emulator and in the lint, the same file. The hard stop
    (above) is flagged — the new kind alone — and the emulated controller slows the stream (its own
    count of slowed periods; RTDE speed_scaling below 1); the same poses 1.4× slower pass and stream unslowed; the retime of the fast one
    (what `play --fit` plays) passes the lint and streams unslowed too."""
    import rtde_receive

    from breathless_kit.robot import connect
    from breathless_kit.robot.emulator.process import start_emulator

    path = tmp_path / "range.yaml"
    path.write_text("safety:\n  name: wrist range\n  normal: " + json.dumps(GENERAL)
                    + "\n  joint_position: " + json.dumps([[-360, 360]] * 5 + [[-360, 40]]) + "\n")
    cfg = str(path)
    fast, slow = _stop_hard(), _stop_hard(scale=1.4)
    flagged = lint(*fast, "ur5e", safety=cfg, hints=False)
    assert flagged.kinds() == {"joint_range_slowdown"}, flagged.summary()
    over = flagged.findings[0].value / flagged.findings[0].limit
    assert over > 1.08                             # 1.05·1.03: past where the emulator slows it (the profile's
                                                   # speed and acceleration allow little more)
    assert lint(*slow, "ur5e", safety=cfg, hints=False).ok
    t2, q2, info = retime(*fast, "ur5e", safety=cfg, hints=False)
    assert info.report.ok and any("slow-down before" in s.limit for s in info.spans)
    with start_emulator("127.0.0.223", safety=path) as emu:
        robot = connect(f"ur:{emu.host}", profile="ur5e")
        receive = rtde_receive.RTDEReceiveInterface(emu.host)
        try:
            lagged, lagged_lost, lagged_seen = _stream(emu, robot, receive, *fast)
            on_time, on_time_lost, on_time_seen = _stream(emu, robot, receive, *slow)
            fitted, fitted_lost, fitted_seen = _stream(emu, robot, receive, t2, q2)
        finally:
            receive.disconnect()
            robot.close()
        assert not emu.events("fault", "protective_stop")
    # the controller slowed the flagged stream itself: 10 ms or more, about 1 ms of its timeline lost
    # (speed_scaling about 1.05/1.10; lower when late packets add the servo's pull on a busy machine)
    assert lagged >= 5 and lagged_lost > 3e-4 and lagged_seen.min() > 0.8, (lagged, lagged_lost)
    assert on_time == 0 and set(on_time_seen) == {1.0}, on_time_lost     # never slowed
    # the retime keeps 5 % of speed from the emulator where it binds (on_time keeps 30 %): packets late by
    # a few periods (a busy machine) add the servo's pull and may cost it a period or two at 0.99 —
    # a tenth of the flagged stream's loss at most; on an idle machine it is never slowed
    assert fitted_lost <= 0.1 * lagged_lost, (fitted, fitted_lost, lagged_lost)


# ----- the CLI: the words, the fix it checked, and `breathless clean --safety` ------------------------
def test_the_cli_names_the_limit_and_the_fit_and_clean_writes_a_file_that_passes(tmp_path):
    """`breathless lint take.csv --safety …`: exit 1, the new kind with its numbers in --json, the fix
    (`play … --fit`) checked on the take; `breathless clean --safety …` writes a file that, read back,
    lints clean under that configuration."""
    from breathless_kit.motion.trajectory import load_trajectory, save_trajectory

    path = tmp_path / "range.yaml"
    path.write_text("safety:\n  name: wrist range\n  normal: " + json.dumps(GENERAL)
                    + "\n  joint_position: " + json.dumps([[-360, 360]] * 5 + [[-360, 40]]) + "\n")
    take = tmp_path / "take.csv"
    save_trajectory(take, *_stop_hard())
    run = [sys.executable, "-m", "breathless_kit.cli", "lint", str(take), "--profile", "ur5e", "--safety", str(path)]
    out = subprocess.run(run, capture_output=True, text=True)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "joint_range_slowdown: wrist_3 heads for the upper end" in out.stdout
    assert "--fit` slows it only where needed (checked:" in out.stdout
    got = json.loads(subprocess.run(run + ["--json"], capture_output=True, text=True).stdout)
    v, = [v for f in got["files"] for v in f["violations"]] if "files" in got else got["violations"]
    assert v["kind"] == "joint_range_slowdown" and v["unit"] == "rad/s" and v["value"] > v["limit"]
    assert v["detail"]["braking_distance"] > v["detail"]["room"]
    cleaned = tmp_path / "clean.csv"
    done = subprocess.run([sys.executable, "-m", "breathless_kit.cli", "clean", str(take), "-o", str(cleaned),
                           "--profile", "ur5e", "--safety", str(path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert lint(*load_trajectory(cleaned), "ur5e", safety=str(path)).ok     # the file as written, read back


FLICK_W = 2 * math.pi * 2.0
FLICK_AMP = 2.95 / FLICK_W


def _flick(folder):
    """A 2 Hz flick (see below) and a configuration whose wrist_3 range ends 5.5° past its turning point."""
    path = folder / "range.yaml"
    path.write_text("safety:\n  name: wrist range\n  normal: " + json.dumps(GENERAL) + "\n  joint_position: "
                    + json.dumps([[-360, 360]] * 5 + [[-360, round(math.degrees(FLICK_AMP) + 5.5, 3)]]) + "\n")
    motif = folder / "flick.yaml"
    motif.write_text(f"""name: flick
duration: 2
joints:
  shoulder_pan: {{terms: [{{amp: {3.0 / FLICK_W:.4f}, freq: 2, phase: -0.8}}]}}
  shoulder_lift: {{offset: -1.9}}
  elbow: {{offset: 1.0}}
  wrist_1: {{offset: -0.9}}
  wrist_2: {{offset: -1.5708}}
  wrist_3: {{terms: [{{amp: {FLICK_AMP:.4f}, freq: 2}}]}}
""")
    return path, motif


def test_lint_fix_slows_a_motif_for_it_and_the_file_read_back_passes(tmp_path):
    """A 2 Hz flick: wrist_3 swings 0.235 rad, its turning point 5.5° short of the end of its range,
    while shoulder_pan (3 rad/s at its fastest) is the fastest joint: a stop from there would carry
    wrist_3 past the end. `breathless lint --fix` slows the motif (a uniform stretch, the new kind
    named as the reason) and the file it writes, read back, lints clean under that configuration."""
    from breathless_kit.motion.motif import load_motif
    from breathless_kit.safety.lint import lint_motif

    path, motif = _flick(tmp_path)
    run = [sys.executable, "-m", "breathless_kit.cli", "lint", str(motif), "--profile", "ur5e", "--safety", str(path)]
    before = subprocess.run(run, capture_output=True, text=True)
    assert before.returncode == 1 and "joint_range_slowdown" in before.stdout, before.stdout + before.stderr
    assert "slow the motif down" in before.stdout                       # the advice, checked on a copy
    out = tmp_path / "fixed.yaml"
    fixed = subprocess.run(run + ["--fix", "-o", str(out)], capture_output=True, text=True)
    assert fixed.returncode == 0, fixed.stdout + fixed.stderr
    assert "uniform time stretch" in fixed.stdout and "slowed because of joint_range_slowdown" in fixed.stdout
    back = lint_motif(load_motif(out), "ur5e", safety=str(path))
    assert back.ok, back.summary()                                       # the file as written passes


def test_the_shows_advice_gives_the_cue_a_speed_that_clears_it(tmp_path):
    """The flick as a cue of a show linted under the same configuration: the finding names the cue
    and a `speed:` for its Args, checked as the show would play it; with that speed it is gone."""
    import csv

    from breathless_kit.show.compile import compile_show, lint_show
    from breathless_kit.show.sheet import load_sheet

    (tmp_path / "motifs").mkdir()
    path, _ = _flick(tmp_path / "motifs")
    folder = tmp_path / "sheet"
    folder.mkdir()

    def show_lint(args):
        with (folder / "Material.csv").open("w", newline="") as f:
            csv.writer(f).writerows([("Name", "Motif", "Args"), ("Flick", "flick", args)])
        with (folder / "Sequence.csv").open("w", newline="") as f:
            csv.writer(f).writerows([("Material", "Duration", "Music", "Lighting", "Notes"), ("Flick", 4, "", "", "")])
        show = compile_show(load_sheet(folder), profile="ur5e", safety=str(path))
        return lint_show(show, profile="ur5e", safety=str(path))

    f, = [f for f in show_lint("None").findings if f.kind == "joint_range_slowdown"]
    assert f.cue == 0 and "speed:" in f.fix and set(f.change) == {"Args.speed"}
    speed = f.change["Args.speed"]
    assert 0.5 < speed < 1.0
    assert "joint_range_slowdown" not in show_lint(f"speed:{speed:g}").kinds()


def test_the_screen_never_clears_a_sample_the_exact_rates_flag():
    """Random poses and joint speeds (up to π rad/s), planes through random points near the arm, a cone
    and a joint range: every sample the exact rates flag (:func:`approach`) the screen kept."""
    from breathless_kit.safety.approach import approach, screen

    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (4000, 6))
    qd = rng.uniform(-np.pi, np.pi, (4000, 6))
    kept = flagged = 0
    for k in range(4):
        normal = rng.normal(size=3)
        cfg = config(tcp=[0.0, 0.02, 0.12], planes=[
            {"name": "a", "point": rng.uniform(-0.6, 0.6, 3).tolist(), "normal": normal.tolist(), "restrict": "tool_and_elbow"},
            {"name": "b", "point": rng.uniform(-0.6, 0.6, 3).tolist(), "normal": (-normal).tolist(), "restrict": "tool"}],
            tool_orientation={"axis": rng.normal(size=3).tolist(), "angle": float(rng.uniform(30, 150))},
            joint_position=[[-360, 360]] * 3 + [[-120, 150]] + [[-360, 360]] * 2)
        need = screen(q, qd, cfg)
        hit = np.zeros(q.shape[0], dtype=bool)
        for _, g, _, share in approach(q, qd, cfg):
            hit |= share < 1.0 + MARGIN
        assert not (hit & ~need).any()
        kept, flagged = kept + need.sum(), flagged + hit.sum()
    assert flagged > 1000 and kept < 4 * q.shape[0]          # the check means something both ways
