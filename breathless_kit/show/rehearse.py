"""``breathless rehearse``: the whole show on the simulated robot, with faults, crash-proof.

A parent process supervises a child runner process. The child runs the show on
``connect("sim", dancer=SimDancer(…), faults=…, arm_file=…, process=True)`` (fast or
real time): the simulated robot in its own driver process, as on stage, playing the
dancer's part (:class:`~breathless_kit.robot.sim.SimDancer`: she guides the arm in teach
sections and pushes it at ``wait_for_tap`` cues). Faults are drawn at random show times
(seeded): ``protective_stop``, ``disconnect`` and ``timeout`` are scripted into the
simulated controller; ``driver_crash`` makes the driver process abort (SIGABRT, or
SIGKILL) in the middle of whatever it does, as ur_rtde can — the runner's supervisor sees
it, starts a new driver and resumes; ``crash`` is the child runner SIGKILLing itself
(:func:`crash_watch`, a watcher thread) at a random instant shortly after its show clock
passes the crash time (mid-stream, mid-save or between saves); the parent sees the kill,
logs it and starts a new child that resumes from the saved state. The simulated arm
outlives both processes the way a real arm outlives the laptop: the sim keeps its actual
pose in ``arm.npy`` after every controller block, and the next sim starts there (not at
the runner's last saved pose, which can be behind).

With ``progress=True`` (``breathless rehearse``) a tqdm bar shows the show time done out
of the total and the faults so far.

``max_resume_jump_rad`` is the largest difference between the first command after a
resume and where the arm really was: its measured pose and where it came to rest after
an in-process fault (after its own deceleration), and for a crash the pose the killed
process's arm was left at (``arm_q`` of the crash entry in the log).

The report (``--report R.json``)::

    {"cues_total", "cues_completed", "show_duration_s", "faults_injected", "faults_recovered",
     "max_resume_jump_rad", "lint_violations", "log", "beat_sync_max_offset_ms", "beat_sync", "arc", ...}

``arc``: the day's arc (:mod:`.arc`), per cue the arm's planned Weight, Time, Space and Flow, the
song's tempo and loudness and the section; ``arc=PNG`` (``breathless rehearse --arc``) draws it.

``beat_sync_max_offset_ms``: for the cues with ``sync:beat``, the largest offset between a beat of
the song and the motion's matching phase, fitted to the samples actually commanded
(:func:`breathless_kit.show.sync.beat_offsets`); ``beat_sync`` has it per cue.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..core.errors import UserError
from .state import Phase, load_state, read_log

FAULT_KINDS = ("protective_stop", "disconnect", "crash", "timeout", "driver_crash")


def parse_faults(text: str | None) -> dict:
    """``"protective_stop:3,crash:2"`` → ``{"protective_stop": 3, "crash": 2}``."""
    out = {}
    if not text:
        return out
    for part in str(text).split(","):
        if not part.strip():
            continue
        kind, sep, n = part.strip().partition(":")
        if kind not in FAULT_KINDS:
            raise UserError(f"--faults {text}: unknown fault {kind!r}; use {', '.join(FAULT_KINDS)} (e.g. crash:2)")
        try:
            count = int(n) if sep else 1
            if count < 0:
                raise ValueError
        except ValueError:
            raise UserError(f"--faults {text}: {part.strip()!r} needs a count, e.g. {kind}:2") from None
        out[kind] = out.get(kind, 0) + count
    from ..core.limits import MAX_FAULTS

    if sum(out.values()) > MAX_FAULTS:
        raise UserError(f"--faults {text[:80]}: {sum(out.values())} faults, more than the {MAX_FAULTS} one "
                        "rehearsal injects; give fewer")
    return out


def fault_times(counts: dict, duration: float, seed: int = 0) -> list:
    """``[(show_time_s, kind), …]`` sorted: uniform over 3–97 % of the show, at least 1 % apart."""
    rng = np.random.default_rng(seed)
    kinds = [k for k in FAULT_KINDS for _ in range(counts.get(k, 0))]
    rng.shuffle(kinds)
    n = len(kinds)
    for _ in range(1000):
        t = np.sort(rng.uniform(0.03, 0.97, n)) * duration
        if n < 2 or np.diff(t).min() > 0.01 * duration:
            break
    return [(float(ti), k) for ti, k in zip(t, kinds)] if n else []


from ..robot.sim import SimDancer  # noqa: E402 - the dancer lives in the sim; importable here as before


# --- the parent ----------------------------------------------------------------------

def rehearse(sheet, fast: bool = True, faults=None, seed: int = 0, report=None, display=None,
             workdir=None, osc=None, quiet: bool = True, progress: bool = False, arc=None, safety=None) -> dict:
    """Rehearse ``sheet`` on the simulated robot; returns (and writes to ``report``) the report dict.
    ``safety``: the controller's safety configuration (name or file) its reduced-mode cues are checked against."""
    from ..core.files import check_output
    from ..core.options import check_hostport, check_port, check_seed

    check_seed("seed", seed)   # every argument, before the sheet compiles or a runner starts
    check_port("display", display)
    check_hostport("osc", osc)
    check_output(report, "report", (".json",))
    check_output(arc, "arc", (".png", ".svg", ".pdf"))
    check_output(workdir, "workdir", folder=True)
    from .compile import compile_show
    from .sheet import load_sheet

    counts = parse_faults(faults) if isinstance(faults, (str, type(None))) else dict(faults)
    sheet_obj = load_sheet(sheet)
    if safety is not None and not isinstance(safety, str):
        safety = str(safety)
    show = compile_show(sheet_obj, safety=safety)
    # a tap can come early: draw the times within the show's shortest possible length
    shortest = show.duration - sum(p.body_duration - 1.0 for p in show.plans if p.cue.kind == "wait_for_tap")
    plan = fault_times(counts, shortest, seed)
    workdir = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="breathless-rehearsal-"))
    workdir.mkdir(parents=True, exist_ok=True)
    state_path, log_path = workdir / "state.json", workdir / "show.jsonl"
    for p in [state_path, log_path, workdir / ARM_FILE, *workdir.glob("state.teach*.npy"),
              *workdir.glob("state.teach*.raw.txt")]:
        p.unlink(missing_ok=True)
    config = {"sheet": str(Path(sheet).resolve()), "fast": fast, "seed": seed, "faults": plan, "safety": safety,
              "state": str(state_path), "log": str(log_path), "display": display, "osc": osc}
    (workdir / "rehearsal.json").write_text(json.dumps(config, indent=1))
    crashes = [t for t, k in plan if k == "crash"]
    kill_rng = np.random.default_rng([seed, 7])   # the instant within the runner's cycle: random too
    wall0, runs = time.perf_counter(), 0
    bar = _Progress(show.duration, len(plan)) if progress else None
    env = dict(os.environ)
    if fast:
        env.setdefault("SDL_AUDIODRIVER", "dummy")
    while True:
        runs += 1
        argv = [sys.executable, "-m", "breathless_kit.show.rehearse", "--child", str(workdir / "rehearsal.json")]
        if crashes:   # the child SIGKILLs itself at a random instant after the crash time (see crash_watch)
            argv += [repr(crashes[0]), str(int(kill_rng.integers(1 << 30)))]
        errors = tempfile.TemporaryFile()      # a file, not a pipe: a long run never blocks on it
        child = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL if quiet else None, stderr=errors)
        while True:
            try:
                child.wait(0.25)
                break
            except subprocess.TimeoutExpired:
                if bar is not None:
                    bar.update_from(state_path, log_path)
        errors.seek(0)
        err = errors.read().decode(errors="replace")
        errors.close()
        if child.returncode == -signal.SIGKILL and crashes:
            from .runner import Resume

            st = load_state(state_path)   # what the dead runner left
            with open(log_path, "a", encoding="utf-8") as f:
                f.write(json.dumps({"t_wall": time.time(), "event": "fault", "kind": Resume.CRASH, "injected": True,
                                    "cue": st.cue, "position": st.position, "show_time": st.show_time,
                                    "planned_at": crashes[0], "arm_q": settled_arm(workdir)}) + "\n")
                if st.phase == Phase.DONE:   # killed while closing a finished show: nothing to resume
                    f.write(json.dumps({"t_wall": time.time(), "event": "recovered", "kind": Resume.CRASH,
                                        "cue": st.cue, "note": "the show had ended"}) + "\n")
            crashes.pop(0)
            if st.phase != Phase.DONE:
                continue
        elif child.returncode != 0:
            if bar is not None:
                bar.bar.close()   # the bar ends its line before the message starts its own
            raise UserError(_child_failure(sheet, child.returncode, err, workdir, show))
        break
    if bar is not None:
        bar.update_from(state_path, log_path)
        bar.close(state_path)
    out = build_report(show, log_path, state_path, wall_s=time.perf_counter() - wall0, runs=runs)
    out["faults_planned"] = [{"show_time_s": round(t, 3), "kind": k} for t, k in plan]
    from .arc import day_arc, save_arc

    the_arc = day_arc(show)
    out["arc"] = the_arc.to_dict()["cues"]
    if arc:
        out["arc_plot"] = save_arc(the_arc, arc)
    if report:
        from ..core.files import atomic_write_text

        atomic_write_text(report, json.dumps(out, indent=1))
    return out


RUNNER_REFUSED = "the show cannot run: "
"""How a runner says it refused the show (a :class:`UserError`: findings with cue, row and fix)."""


def _child_failure(sheet, code, err: str, workdir: Path, show=None) -> str:
    """The message for a runner that stopped. A show that cannot run (the runner refused it: its
    lint's findings, each naming the cue, the sheet row and the fix) is said in full, with no file.
    Only the runner's own crash keeps its output in ``runner-stderr.txt``; the message still names
    the cue it was at and the last line of the error (a traceback is never pasted into it)."""
    if RUNNER_REFUSED in err:
        return f"rehearsal of {sheet}: " + err.split(RUNNER_REFUSED, 1)[1].strip()
    lines = [line for line in err.strip().splitlines() if line.strip()]
    last = lines[-1].strip() if lines else "no message"
    if "error: " in last:
        last = last.split("error: ", 1)[1]
    details = workdir / "runner-stderr.txt"
    try:
        details.write_text(err)
        where = f"; its output is in {details}"
    except OSError:
        where = ""
    at = ""
    try:
        st = load_state(workdir / "state.json")
    except UserError:
        st = None
    if st is not None and show is not None and st.cue < len(show.plans):
        cue = show.plans[st.cue].cue
        at = f" at cue {cue.index + 1} {cue.label} (Sequence row {cue.row})"
    return f"rehearsal of {sheet}: the runner crashed{at} (exit {code}): {last[:300]}{where}"
class _Progress:
    """The rehearsal's tqdm bar: show time done of the total (from the saved state), faults so far."""

    def __init__(self, total_s: float, planned: int):
        from tqdm import tqdm

        self.bar = tqdm(total=round(total_s), unit="s", desc="rehearsal (show time)", dynamic_ncols=True,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} s [{elapsed}<{remaining}]"
                                   "{postfix}")
        self.planned, self.faults, self._log_pos = planned, 0, 0

    def update_from(self, state_path, log_path):
        try:
            st = load_state(state_path)
        except UserError:           # a state file being replaced: next time
            st = None
        if st is not None:
            self.bar.update(max(0, min(round(st.show_time), self.bar.total) - self.bar.n))
        try:
            with open(log_path, encoding="utf-8") as f:
                f.seek(self._log_pos)
                for line in f:
                    if not line.endswith("\n"):
                        break
                    self._log_pos += len(line.encode("utf-8"))
                    if '"event": "fault"' in line:
                        self.faults += 1
        except OSError:
            pass
        self.bar.set_postfix_str(f"faults {self.faults} of {self.planned} planned", refresh=True)

    def close(self, state_path=None):
        """End the bar. A finished show ends at 100 %: the total becomes the show time it took (the
        plan counts every tap wait in full; a tap that came early shortens the show)."""
        try:
            st = load_state(state_path) if state_path is not None else None
        except UserError:
            st = None
        if st is not None and st.phase == Phase.DONE:
            planned = self.bar.total
            self.bar.total = max(round(st.show_time), 1)
            self.bar.n = self.bar.total
            if self.bar.total != planned:
                self.bar.set_postfix_str(f"faults {self.faults} of {self.planned} planned; "
                                         f"{self.bar.total} s of the {planned} s planned (early taps)", refresh=False)
            self.bar.refresh()
        self.bar.close()


def build_report(show, log_path, state_path, wall_s=None, runs=None) -> dict:
    """The rehearsal report from the show log and the final state."""
    from .runner import Resume

    events = read_log(log_path)
    state = load_state(state_path)
    completed = {e["cue"] for e in events if e["event"] == "cue_end" and e.get("completed")}
    faults = [e for e in events if e["event"] == "fault"]
    recovered = [e for e in events if e["event"] == "recovered"]
    jumps = [e["jump_rad"] for e in events if e["event"] == "resume" and e.get("kind") != Resume.HOLD]
    for k, e in enumerate(events):   # a crash: the new runner's first command against the dead one's arm
        if e["event"] == "fault" and e["kind"] == "crash" and e.get("arm_q") is not None:
            resume = next((r for r in events[k + 1:] if r["event"] in ("resume", "fault")), None)
            if resume is not None and resume["event"] == "resume" and resume.get("first_q"):
                jumps.append(float(np.abs(np.subtract(resume["first_q"], e["arm_q"])).max()))
    lint = next((e for e in events if e["event"] == "lint"), {})
    audio = [e["offset_ms"] for e in events if e["event"] == "audio" and e.get("offset_ms") is not None]
    by_kind = {}
    for e in faults:
        by_kind.setdefault(e["kind"], [0, 0])[0] += 1
    for e in recovered:
        by_kind.setdefault(e["kind"], [0, 0])[1] += 1
    return {
        "cues_total": len(show.plans),
        "cues_completed": len(completed),
        "show_duration_s": round(state.show_time, 3) if state else 0.0,
        "faults_injected": sum(1 for e in faults if e.get("injected")),
        "faults_recovered": len(recovered),
        "max_resume_jump_rad": float(max(jumps)) if jumps else 0.0,
        "lint_violations": int(lint.get("safety_violations", 0)) + int(lint.get("show_errors", 0)),
        "log": str(log_path),
        "faults_by_kind": {k: {"injected": v[0], "recovered": v[1]} for k, v in sorted(by_kind.items())},
        "finished": bool(state and state.phase == Phase.DONE),
        "wall_s": None if wall_s is None else round(wall_s, 3),
        "runner_runs": runs,
        "audio_offset_ms_max": max(audio) if audio else None,
        "lint_warnings": lint.get("warnings", []),
        "summary": show.summary(),
        # the cues the runner played under the controller's reduced limit set, as the show log says
        "reduced_cues": sorted({e["cue"] + 1 for e in events if e["event"] == "cue_start" and e.get("mode") == "reduced"}),
        **_beat_sync_report(events),
    }


def _beat_sync_report(events) -> dict:
    """Synced cues (sync:beat): the largest offset between a song's beat and the motion's matching
    phase, measured from the commanded samples (show/sync.py)."""
    from .sync import sync_report

    cues = sync_report(events)
    offsets = [c["max_offset_ms"] for c in cues if c["max_offset_ms"] is not None]
    return {"beat_sync": cues, "beat_sync_max_offset_ms": max(offsets) if offsets else None}


# --- the simulated arm outlives the runner -------------------------------------------

FAST_SAVE_S = 5.0
"""Show seconds between state saves in a fast rehearsal (the real-time show saves every 0.25 s): eight hours
at hundreds of times real time would otherwise spend most of their CPU saving; a crash resumes from
at most this far back, as after any crash, through a safe transition from where the arm is."""

ARM_FILE = "arm.npy"
KILL_JITTER_S = 0.005
KILL_POLL_S = 0.001
"""How often the kill watcher reads the show clock, s."""
"""A crash kills the runner up to this long (wall s) after its show clock passes the crash time."""


def settled_arm(workdir, timeout: float = 5.0) -> list | None:
    """The arm's pose once it stopped changing: after a runner dies, its driver process (which sees its
    owner gone) still brings the arm to rest and ends; the next runner must find the arm there, and the
    crash's jump is measured from there."""
    from ..robot.sim import read_arm as read

    path, last, still = Path(workdir) / ARM_FILE, None, 0
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = read(path)
        still = still + 1 if got == last else 0
        if still >= 5:                # unchanged for 5 reads 20 ms apart: no process writes it any more
            break
        last = got
        time.sleep(0.02)
    return last[0] if last else None


def read_arm(workdir) -> list | None:
    """The simulated arm's last pose (6 floats, rad) kept in ``workdir/arm.npy`` by the sim, or None."""
    from ..robot.sim import read_arm as read

    got = read(Path(workdir) / ARM_FILE)
    return got[0] if got else None


# --- the child -----------------------------------------------------------------------

def crash_watch(runner, at: float, seed: int, started):
    """Start a thread that SIGKILLs this process once ``runner``'s show clock passes ``at`` (s).

    The kill comes a random 0–:data:`KILL_JITTER_S` wall seconds later, so it lands anywhere in
    the runner's cycle: mid-stream, mid-save, between saves. ``started`` (an Event) is set at the
    runner's first save: a runner is killed only once it has started.
    """
    import threading

    delay = float(np.random.default_rng(seed).uniform(0.0, KILL_JITTER_S))

    def watch():
        started.wait()
        while runner.state.show_time < at:
            time.sleep(KILL_POLL_S)
        time.sleep(delay)
        os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watch, name="crash", daemon=True).start()


def child_main(config_path, crash_at=None, crash_seed=0) -> int:
    """One runner process: resume the saved state (if any) and run to the end (or a crash at ``crash_at``)."""
    from ..robot import connect
    from ..music.audio import Player
    from .compile import compile_show
    from .display import CueDisplay
    from .lighting import Lighting
    from .runner import Runner

    import threading

    cfg = json.loads(Path(config_path).read_text())
    workdir = Path(cfg["state"]).parent
    show = compile_show(cfg["sheet"], safety=cfg.get("safety"))
    saved = load_state(cfg["state"])
    runs = saved.runs if saved else 0
    q0 = read_arm(workdir) or (saved.robot_q if saved and saved.robot_q else None)
    # the faults the simulated controller still has to play (by their index in the plan)
    done = set()
    if Path(cfg["log"]).exists():
        done = {e["fault_id"] for e in read_log(cfg["log"]) if e.get("event") == "fault" and
                e.get("fault_id") is not None}
    faults = [(t, k, i) for i, (t, k) in enumerate(cfg["faults"]) if k != "crash" and i not in done]

    started = threading.Event()

    def robot():   # a reconnect too finds the arm where it is, not where this process started
        return connect("sim", q0=read_arm(workdir) or q0, realtime=not cfg["fast"], seed=cfg["seed"] * 1000 + runs,
                       dancer=SimDancer(cfg["seed"] * 7 + runs), faults=faults,
                       t0=saved.show_time if saved else 0.0, arm_file=workdir / ARM_FILE, process=True)

    runner = Runner(show, robot, cfg["state"], cfg["log"], auto=True,
                    audio=Player(enabled=True), lighting=Lighting(cfg.get("osc")),
                    save_every=FAST_SAVE_S if cfg["fast"] else 0.25, durable=not cfg["fast"],
                    on_status=lambda status: started.set())
    if crash_at is not None:
        crash_watch(runner, crash_at, crash_seed, started)
    display = None
    if cfg.get("display") is not None:
        display = CueDisplay(runner.status, port=int(cfg["display"])).start()
    try:
        runner.run()
    except UserError as e:   # the show cannot run (its lint, a bad song…): the message, not a traceback
        print(f"{RUNNER_REFUSED}{e}", file=sys.stderr)
        return 2
    finally:
        if display:
            display.close()
        runner.close()   # the show log, the music, the robot
    return 0


def demo_section(out_dir) -> str:
    """The rehearsal for the demo gallery: the 8-hour workday with 11 faults (the short show under CI).

    Writes ``rehearsal.json`` into ``out_dir`` and returns an HTML fragment with the report.
    """
    from html import escape

    from ..core.ci import shorten

    root = Path(__file__).resolve().parents[2] / "media" / "show"
    if not root.is_dir():
        return None, (f"no sample show at {root} (the kit was installed without its source folder); "
                      "run the demo in a clone of breathless-kit (`make demo`)")
    from .samples import ensure_music

    ensure_music(root)     # its songs, where `make setup` has not rendered them (a few seconds, once)
    sheet = root / shorten("workday", "short")
    faults = shorten("protective_stop:3,disconnect:3,crash:3,timeout:2", "protective_stop:1,crash:1")
    out_dir = Path(out_dir)
    rep = rehearse(sheet, fast=True, faults=faults, seed=1, report=out_dir / "rehearsal.json",
                   workdir=out_dir / "rehearsal", arc=out_dir / "arc.png")
    rep["arc_plot"] = "arc.png"
    rep["log"] = "rehearsal/show.jsonl"
    (out_dir / "rehearsal.json").write_text(json.dumps(rep, indent=1))
    rows = "".join(f"<tr><th>{escape(k)}</th><td>{escape(str(rep[k]))}</td></tr>" for k in
                   ("cues_total", "cues_completed", "show_duration_s", "faults_injected", "faults_recovered",
                    "max_resume_jump_rad", "lint_violations", "wall_s"))
    fragment = (f'<section id="rehearsal"><h2>Dress rehearsal: {escape(sheet.name)} '
                f'({escape(rep["summary"]["total"])} of show, faults {escape(faults)})</h2>'
                f'<table>{rows}</table><p><img src="arc.png" alt="the day\'s arc" style="max-width:100%"></p>'
                f'<p><a href="rehearsal.json">report</a> · '
                f'<a href="rehearsal/show.jsonl">show log</a></p></section>')
    unrecovered = {k: v for k, v in rep["faults_by_kind"].items() if v["injected"] != v["recovered"]}
    if not rep["finished"] or rep["cues_completed"] != rep["cues_total"] or unrecovered:
        return fragment, (f"the rehearsal of {sheet.name} completed {rep['cues_completed']} of {rep['cues_total']} "
                          f"cues" + (f"; faults not recovered: {', '.join(unrecovered)}" if unrecovered else ""))
    return fragment


if __name__ == "__main__":
    if len(sys.argv) in (3, 5) and sys.argv[1] == "--child":
        sys.exit(child_main(sys.argv[2], *([float(sys.argv[3]), int(sys.argv[4])] if len(sys.argv) == 5 else [])))
    print("usage: breathless rehearse SHEET (this module's --child is for the supervisor)", file=sys.stderr)
    sys.exit(2)
