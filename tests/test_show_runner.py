"""The runner on the simulated robot: faults, operator commands, atomic state, killed processes."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from breathless_kit.robot import connect
from breathless_kit.robot.sim import SimDancer, SimRobot
from breathless_kit.show.compile import compile_show
from breathless_kit.show.rehearse import fault_times, parse_faults, rehearse
from breathless_kit.show.runner import Runner, reentry
from breathless_kit.show.state import ShowState, load_state, read_log, save_state

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "media" / "show" / "short"


@pytest.fixture(scope="module")
def short():
    return compile_show(SHORT)


def events(log, name):
    return [e for e in log if e["event"] == name]


def test_faults_recovered_in_process(short, tmp_path):
    faults = [(12.0, "protective_stop"), (35.0, "disconnect"), (60.0, "timeout"), (75.0, "protective_stop")]
    r = Runner(short, lambda: connect("sim", seed=4, dancer=SimDancer(4), faults=faults), tmp_path / "state.json",
               tmp_path / "log.jsonl", auto=True, durable=False)
    state = r.run()
    log = read_log(tmp_path / "log.jsonl")
    assert state.phase == "done"
    done = {e["cue"] for e in events(log, "cue_end") if e["completed"]}
    assert done == set(range(len(short.plans)))
    got = events(log, "fault")
    # every fault is one we injected (a jump on resume would trip the sim's speed limit: a fault we did not inject)
    assert [e["kind"] for e in got] == [k for _, k in faults] and all(e["injected"] for e in got)
    for e, (t, _) in zip(got, faults):
        assert e["show_time"] == pytest.approx(t, abs=0.05)
    assert [e["kind"] for e in events(log, "recovered")] == [k for _, k in faults]
    assert max(e["jump_rad"] for e in events(log, "resume")) < 0.01
    assert events(log, "tap")[0]["tapped"] and events(log, "teach_recorded")[0]["ok"]


class Decelerating(SimRobot):
    """A protective stop that is not instant: the arm coasts on at its speed, decelerating over
    ``STOP_S`` (as a real UR5e does), so where it comes to rest is not the last command."""

    STOP_S = 0.6

    def _trigger(self, kind, fault_id=None):
        self.hit_q = self.q.copy()
        if kind == "protective_stop":
            self.q = self.q + self.qd * self.STOP_S / 2      # v²/2a with a = v / STOP_S
        super()._trigger(kind, fault_id)


class StaleCommand(Decelerating):
    """A controller that forgets where the arm went: after recovery its command is the pose the fault hit."""

    def recover(self):
        steps = super().recover()
        self.cmd = self.hit_q.copy()
        self.cmd_hist = np.tile(self.hit_q, (3, 1))
        return steps


def _stop_mid_motion(short, tmp_path, cls):
    robots = []

    def factory():
        # the fault lands inside the first motif cue's body ("Alarm"), while the arm is moving
        robots.append(cls(seed=5, dancer=SimDancer(5), faults=[(14.0, "protective_stop")]))
        return robots[-1]

    r = Runner(short, factory, tmp_path / "s.json", tmp_path / "l.jsonl", auto=True, durable=False)
    r.run()
    log = read_log(tmp_path / "l.jsonl")
    return robots[0], events(log, "fault"), events(log, "resume")


def test_resume_after_a_decelerating_protective_stop_starts_where_the_arm_stopped(short, tmp_path):
    robot, faults, resumes = _stop_mid_motion(short, tmp_path, Decelerating)
    assert [f["kind"] for f in faults] == ["protective_stop"] and faults[0]["injected"]
    assert short.plans[faults[0]["cue"]].cue.kind == "motif"
    coast = float(np.abs(np.subtract(faults[0]["q_rest"], robot.hit_q)).max())
    assert coast > 0.01                    # the arm really moved on after the fault hit
    assert len(resumes) == 1 and resumes[0]["jump_rad"] < 0.01
    assert np.abs(np.subtract(resumes[0]["first_q"], faults[0]["q_rest"])).max() < 0.01


def test_resume_jump_is_measured_not_constructed(short, tmp_path):
    """The jump measure catches a resume that starts from the pose the fault hit, not where the arm is."""
    robot, faults, resumes = _stop_mid_motion(short, tmp_path, StaleCommand)
    coast = float(np.abs(np.subtract(faults[0]["q_rest"], robot.hit_q)).max())
    assert resumes[0]["jump_rad"] == pytest.approx(coast, rel=0.2) and resumes[0]["jump_rad"] > 0.01


def test_reentry_starts_at_rest_on_the_body(short):
    plan = next(p for p in short.plans if p.cue.kind == "motif")
    t, q = reentry(plan, 7.3)
    assert t[0] == pytest.approx(7.3) and np.allclose(q[0], plan.body([7.3])[0])
    v = np.diff(q, axis=0) * 500
    assert np.abs(v[0]).max() < 1e-4                        # leaves from rest
    k = int(2.5 * 500)                                       # after the blend: the planned body itself
    assert np.allclose(q[k:], plan.body(t[k:]))


def test_operator_commands(short, tmp_path):
    state, log_path = tmp_path / "state.json", tmp_path / "log.jsonl"
    r = Runner(short, lambda: connect("sim", seed=1, dancer=SimDancer(1)), state, log_path, auto=False, durable=False)
    for c in [("go", None), ("skip", 2), ("hold", None), ("go", None), ("goto", 5), ("stop", None)]:
        r.command(*c)
    final = r.run()
    log = read_log(log_path)
    assert [(e["command"], e["arg"]) for e in events(log, "command")] == \
           [("go", None), ("skip", 2), ("hold", None), ("go", None), ("goto", 5), ("stop", None)]
    assert final.phase == "stopped" and final.cue == 5
    assert [e["cue"] for e in events(log, "cue_end")] == [0, 2]       # skipped away from 0, jumped away from 2
    assert load_state(state).cue == 5
    # run again: it resumes at cue 6 (index 5), not from the top
    r2 = Runner(short, lambda: connect("sim", q0=load_state(state).robot_q, seed=2, dancer=SimDancer(2)), state,
                log_path, auto=True, durable=False)
    assert r2.run().phase == "done"
    log = read_log(log_path)
    assert events(log, "runner_start")[-1]["cue"] == 5
    assert {e["cue"] for e in events(log, "cue_start")} >= {5, 6}
    with pytest.raises(Exception, match="unknown command"):
        r2.command("jump")


def test_too_fast_teach_recording_is_slowed_and_replayed(short, tmp_path):
    class Rushed(SimDancer):            # she yanks the shoulder at 2 rad/s: beyond the stage profile's 1.2
        def before(self, kind, robot, seconds):
            if kind == "teach":
                t = np.arange(0, seconds, 0.002)
                dq = np.zeros((t.size, 6))
                dq[:, 0] = 0.5 * (1 - np.cos(2 * np.pi * t / 1.5)) * (t < 1.5)
                robot.guide(t, dq)
            else:
                super().before(kind, robot, seconds)

    r = Runner(short, lambda: connect("sim", seed=3, dancer=Rushed(3)), tmp_path / "s.json", tmp_path / "l.jsonl",
               auto=True, durable=False)
    assert r.run().phase == "done"
    log = read_log(tmp_path / "l.jsonl")
    rec = events(log, "teach_recorded")[0]
    assert rec["ok"] and rec["stretch"] > 1.05
    assert rec["spans"] and any("velocity shoulder_pan" in s for s in rec["spans"])
    saved = np.load(tmp_path / "s.teach002.npy")
    assert np.ptp(saved[:, 1], axis=0) > 0.9                 # the replay moves the whole gesture
    v = np.abs(np.diff(saved[:, 1:], axis=0)).max(axis=0) / 0.002
    assert v[0] <= 1.2                                      # … at the speed the stage profile allows
    # what the cue streams: the replay of the saved recording, moving, ending at rest
    plan = short.plans[2]
    from breathless_kit.show.sections import replay

    tr, qr = replay(saved[:, 1:], plan.body_duration - plan.cue.material.args.get("seconds", 10.0))
    assert np.ptp(qr[:, 0]) > 0.9 and np.abs(np.diff(qr[-3:], axis=0)).max() < 1e-9  # moves, ends at rest


def test_state_file_survives_kill_at_any_instant(tmp_path):
    path = tmp_path / "state.json"
    writer = ("import sys; from breathless_kit.show.state import ShowState, save_state\n"
              "s = ShowState(extra={'pad': 'x' * 20000})\n"
              "while True:\n    s.position += 0.5\n    save_state(sys.argv[1], s, durable=False)\n")
    rng = np.random.default_rng(0)
    last = -1.0
    for _ in range(4):
        p = subprocess.Popen([sys.executable, "-c", writer, str(path)])
        deadline = time.monotonic() + 60                      # the writer writing (its start is slow on a busy machine)
        while time.monotonic() < deadline and (not path.exists() or load_state(path).position == last):
            time.sleep(0.01)
        time.sleep(rng.uniform(0, 0.3))                       # then killed at a random instant of its writing
        p.send_signal(signal.SIGKILL)
        p.wait()
        s = load_state(path)                                 # always a whole state, never half of one
        assert isinstance(s, ShowState) and s.position > 0 and len(s.extra["pad"]) == 20000
        assert s.position != last
        last = s.position
    save_state(path, load_state(path), durable=False)       # the next runner's first save tidies up
    assert not [p for p in tmp_path.iterdir() if p.name != "state.json"]


def test_resume_after_killed_process_at_random_points(tmp_path):
    seed = int.from_bytes(os.urandom(4), "little")    # new kill points every run; the seed reproduces them
    rep = rehearse(SHORT, fast=True, faults="crash:4,protective_stop:1,timeout:1", seed=seed, workdir=tmp_path,
                   report=tmp_path / "r.json")
    why = f"seed {seed}: {rep['faults_by_kind']}"
    assert json.loads((tmp_path / "r.json").read_text()) == rep
    assert rep["cues_completed"] == rep["cues_total"] == 7 and rep["finished"], why
    assert rep["faults_injected"] == 6 and rep["faults_recovered"] == 6, why
    assert rep["faults_by_kind"] == {"crash": {"injected": 4, "recovered": 4},
                                     "protective_stop": {"injected": 1, "recovered": 1},
                                     "timeout": {"injected": 1, "recovered": 1}}, why
    assert rep["max_resume_jump_rad"] < 0.01 and rep["lint_violations"] == 0, why
    log = read_log(rep["log"])
    crashes = [e for e in log if e["event"] == "fault" and e["kind"] == "crash"]
    assert len(crashes) == 4 and rep["runner_runs"] >= 4, why
    for crash in crashes:    # the restarted runner continued at the cue and position the state held
        assert len(crash["arm_q"]) == 6                      # where the dead runner's arm was left
        start = next((e for e in log if e["event"] == "runner_start" and e["t_wall"] > crash["t_wall"]), None)
        if start is not None:                                # (none when it died closing the finished show)
            assert start["cue"] == crash["cue"] and start["position"] == pytest.approx(crash["position"]), why
    ends = [e["cue"] for e in log if e["event"] == "cue_end"]
    assert ends == sorted(ends) and set(ends) == set(range(7)), why   # every cue completed, in order: none skipped
    # the log is written at least once: a runner killed between logging a cue's end and saving
    # that it moved on logs that end again when its successor finishes the cue's last second
    twice = {c for c in ends if ends.count(c) > 1}
    assert twice <= {e["cue"] for e in crashes}, why
    starts = [e["cue"] for e in log if e["event"] == "cue_start"]
    assert starts == sorted(set(starts)), why                # none started twice (replayed)
    # a cue_start is missing only where a runner died as it began that cue, and the next resumed it
    resumed = {e["cue"] for e in log if e["event"] == "runner_start"}
    assert set(range(7)) - set(starts) <= resumed, why


def test_crash_jump_compares_with_the_dead_runners_arm(short, tmp_path):
    from breathless_kit.show.rehearse import build_report

    log = tmp_path / "l.jsonl"
    entries = [{"event": "fault", "kind": "crash", "injected": True, "cue": 1, "arm_q": [0.0] * 6},
               {"event": "runner_start", "cue": 1},
               {"event": "resume", "kind": "crash", "cue": 1, "jump_rad": 0.0, "first_q": [0.0, 0.05, 0, 0, 0, 0]},
               {"event": "recovered", "kind": "crash", "cue": 1}]
    log.write_text("".join(json.dumps(e) + "\n" for e in entries))
    rep = build_report(short, log, tmp_path / "none.json")
    assert rep["max_resume_jump_rad"] == pytest.approx(0.05)      # the runner's own 0.0 is not the last word


def test_pending_faults_from_the_log():
    from breathless_kit.show.state import pending_faults

    log = [{"event": "fault", "kind": "timeout", "fault_id": 0}, {"event": "recovered", "kind": "timeout"},
           {"event": "fault", "kind": "protective_stop", "fault_id": 1}, {"event": "fault", "kind": "crash"}]
    assert pending_faults(log) == (["protective_stop", "crash"], [0, 1])
    assert pending_faults(log + [{"event": "show_end", "phase": "done"}])[0] == []


def test_fault_plan():
    assert parse_faults("protective_stop:3,disconnect:3,crash:3,timeout:2") == \
           {"protective_stop": 3, "disconnect": 3, "crash": 3, "timeout": 2}
    for bad in ("melt:2", "crash:x", "crash:-1"):
        with pytest.raises(Exception, match="--faults"):
            parse_faults(bad)
    plan = fault_times({"crash": 3, "timeout": 2}, 1000.0, seed=5)
    times = [t for t, _ in plan]
    assert len(plan) == 5 and times == sorted(times) and 30 <= times[0] and times[-1] <= 970
    assert fault_times({"crash": 3, "timeout": 2}, 1000.0, seed=5) == plan
    assert sorted(k for _, k in plan) == ["crash"] * 3 + ["timeout"] * 2
    assert os.environ.get("SDL_AUDIODRIVER") == "dummy"


def test_hold_from_another_thread_ramps_the_arm_to_rest_while_a_cue_plays(short, tmp_path):
    """The widget, the console and OSC call ``command`` from their own threads: the hold reaches the
    robot at once (the driver process of the real-time sim), the arm ramps to rest, the phase says so."""
    import threading

    from breathless_kit.show.runner import Phase

    r = Runner(short, lambda: connect("sim", realtime=True, dancer=SimDancer(6)), tmp_path / "s.json",
               tmp_path / "l.jsonl", durable=False)
    cue = next(p.cue.index for p in short.plans if p.cue.kind == "motif")
    player = threading.Thread(target=r.play_cue, args=(cue,))
    player.start()
    try:
        end = time.monotonic() + 30
        while not (r.phase == Phase.BODY and r.state.position > 1.0) and time.monotonic() < end:
            time.sleep(0.01)
        assert r.phase == Phase.BODY
        moving = np.abs(r.robot.state().qd).max()
        r.command("hold")
        end = time.monotonic() + 3
        while r.phase != Phase.HELD and time.monotonic() < end:
            time.sleep(0.005)
        assert r.phase == Phase.HELD and r.status()["phase"] == "held"
        assert moving > 0.01 and np.abs(r.robot.state().qd).max() < 1e-3       # was moving, now at rest
        hold = [e for e in r.log.events if e["event"] == "command" and e["command"] == "hold"]
        assert len(hold) == 1 and 0 <= hold[0]["hold_latency_ms"] < 500 and r.hold_latencies
        assert r.status()["last_hold_ms"] == pytest.approx(hold[0]["hold_latency_ms"], abs=0.01)
    finally:
        r.command("stop")
        player.join(10)
        r.robot.close()
    assert not player.is_alive() and r.state.phase == "stopped"


def test_a_kernel_interrupt_during_a_cue_stops_the_arm_and_says_stopped(short, tmp_path):
    import _thread
    import threading

    r = Runner(short, lambda: connect("sim", realtime=True, dancer=SimDancer(7)), tmp_path / "s.json",
               tmp_path / "l.jsonl", durable=False)
    from breathless_kit.show.runner import Phase

    cue = next(p.cue.index for p in short.plans if p.cue.kind == "motif")
    pressed = []

    def press_stop_mid_body():
        """Jupyter's stop button, once the cue's body has played a second (however long the driver
        process took to start on a busy machine)."""
        end = time.monotonic() + 60
        while not (r.phase == Phase.BODY and r.state.position > 1.0) and time.monotonic() < end:
            time.sleep(0.01)
        pressed.append(r.phase)
        _thread.interrupt_main()

    threading.Thread(target=press_stop_mid_body, daemon=True).start()
    try:
        with pytest.raises(KeyboardInterrupt):
            r.play_cue(cue)
        assert pressed == [Phase.BODY]
        assert r.state.phase == "stopped" and r.status()["phase"] == "stopped"
        assert load_state(tmp_path / "s.json").phase == "stopped"          # what the display reads too
        assert np.abs(r.robot.state().qd).max() < 1e-3
        log = read_log(tmp_path / "l.jsonl")
        assert [e["event"] for e in log][-2:] == ["interrupted", "show_end"] and log[-1]["phase"] == "stopped"
    finally:
        if r.robot is not None:                # None: the interrupt came before the robot was up
            r.robot.close()
