"""The show runner: GO / auto-advance, hold, skip ±N, go to cue N, stop; crash-proof resume.

Every cue starts and ends at rest (the motif fades in and out, see
:func:`~breathless_kit.show.compile.fade_weight`), so a cue is: a safe transition from
wherever the arm is (``robot.move_to``) to the cue's start pose, then its body
(:mod:`~breathless_kit.show.sections`: streams that start and end at rest). After a
crash, a protective stop or a time-out the runner recovers the robot and resumes *the
same cue at the saved position* through a safe transition and a re-entry blend that
starts at rest (:func:`~breathless_kit.show.sections.reentry`) — no jump.

State (:mod:`~breathless_kit.show.state`) is saved atomically at every change and every
``save_every`` show seconds; a restarted runner continues from it. Every cue start/end,
fault, recovery and operator command goes to the JSON-lines show log.

Operator commands (:meth:`Runner.command`, thread-safe): ``go``, ``hold``, ``skip N``
(±), ``goto N`` (0-based), ``stop``. They take effect at the next sample block.
"""
from __future__ import annotations

import hashlib
import queue
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import UserError
from .audio import Player
from .compile import PARK, CompiledShow, lint_show, require_clean
from .lighting import Lighting
from .sections import CuePlayer, reentry, segments
from .state import ShowLog, ShowState, load_state, pending_faults, read_log, save_state
from .sync import BeatSync

MAX_RETRIES = 6
"""Faults in a row on one cue before the runner gives up and stops the show."""


def show_digest(show: CompiledShow) -> str:
    """A fingerprint of the compiled show (cues, lengths, poses) — a saved state belongs to one show."""
    h = hashlib.sha256()
    for p in show.plans:
        h.update(f"{p.cue.label}|{p.cue.kind}|{p.body_duration:.6f}|".encode())
        h.update(np.round(p.q_start, 6).tobytes())
    return h.hexdigest()[:16]


class Runner(CuePlayer):
    """Runs a compiled show on a robot.

    Parameters
    ----------
    show : CompiledShow
    robot : a :class:`~breathless_kit.robot.Robot` (or a zero-argument factory returning one)
    state_path, log_path : where the state (JSON) and the show log (JSON lines) live
    auto : start without GO and run open-ended cues for their planned length
    dancer : rehearsal only — an object whose ``before(kind, robot, seconds)`` plays the
        dancer's part on the simulated robot (guiding, pushing)
    audio, lighting : a :class:`~breathless_kit.show.audio.Player` / :class:`Lighting`
    faults : rehearsal only — ``[(show_time_s, kind), …]`` to inject into the sim robot
    save_every : show seconds between position saves; durable : fsync each save
    profile : safety profile name
    """

    def __init__(self, show: CompiledShow, robot, state_path, log_path=None, *, auto=False, dancer=None,
                 audio=None, lighting=None, faults=(), save_every=0.5, durable=True, profile="stage",
                 on_status=None):
        self.show = show
        self._factory = robot if callable(robot) and not hasattr(robot, "play") else None
        self.robot = None if self._factory else robot
        self.state_path = Path(state_path)
        self.log = log_path if isinstance(log_path, ShowLog) else ShowLog(log_path)
        self.auto = auto
        self.dancer = dancer
        self.audio = audio if audio is not None else Player(enabled=False)
        self.lighting = lighting if lighting is not None else Lighting()
        self.faults = sorted((float(t), k) for t, k in faults)
        self.save_every = save_every
        self.durable = durable
        self.profile = profile
        self.on_status = on_status
        self.digest = show_digest(show)
        self.commands: queue.Queue = queue.Queue()
        self.interrupt = threading.Event()
        self.state = ShowState()
        self._show_anchor = (0.0, 0.0)   # (show_time, robot timestamp) at the last sync
        self._next_save = 0.0
        self._lock = threading.Lock()
        self.stopped = False
        self._unrecovered: list = []   # faults (and crashes) not yet followed by a successful resume
        self._rest_q = None            # where the arm came to rest after the last fault (rad), for the jump

    # -- operator ---------------------------------------------------------------------
    def command(self, name: str, arg=None):
        """Queue an operator command (``go``, ``hold``, ``skip``, ``goto``, ``stop``) from any thread."""
        if name not in ("go", "hold", "skip", "goto", "stop"):
            raise UserError(f"unknown command {name!r}; use go, hold, skip N, goto N or stop")
        self.commands.put((name, arg))
        self.interrupt.set()

    def status(self) -> dict:
        """What the cue display shows: current and next cue, notes, lighting, countdown (s)."""
        with self._lock:
            s = self.state
            plans = self.show.plans
            cur = plans[s.cue] if s.cue < len(plans) else None
            nxt = plans[s.cue + 1] if s.cue + 1 < len(plans) else None
            left = max(0.0, cur.body_duration - s.position) if cur else 0.0
            return {
                "cue": s.cue, "cues": len(plans), "phase": s.phase,
                "current": _cue_view(cur), "next": _cue_view(nxt),
                "countdown_s": round(left, 1), "countdown": _mmss(left) if cur else "",
                "open_ended": bool(cur and cur.cue.open_ended and not self.auto),
                "show_time_s": round(s.show_time, 1), "show_total_s": round(self.show.duration, 1),
            }

    # -- the loop ---------------------------------------------------------------------
    def run(self) -> ShowState:
        """Run (or resume) the show to its end or a stop; returns the final state."""
        resume_kind = self.start()
        if (self._fresh or self._was_stopped) and not self.auto:
            self._set(phase="waiting")
            if not self._wait_for_go():
                return self._finish("stopped")
        self._loop(resume_kind)
        if not self.stopped:
            return self._finish("done")
        return self.state

    def start(self):
        """Load the saved state (or a fresh one), lint, connect; returns the resume kind (or None)."""
        if getattr(self, "_has_started", False):
            return None
        self._has_started = True
        saved = load_state(self.state_path)
        if saved is not None and saved.sheet_digest != self.digest:
            raise UserError(f"{self.state_path}: this state belongs to another version of the show; "
                            "delete it (or use --restart) to start from the top")
        fresh = saved is None or saved.phase == "done"
        self.state = ShowState(sheet_digest=self.digest) if fresh else saved
        self.state.runs += 1
        crashed = not fresh and self.state.phase not in ("ready", "stopped")
        self._fresh, self._was_stopped = fresh, self.state.phase == "stopped"
        if self._was_stopped:
            self.state.phase = "entry"
        self._preflight()
        self._connect()
        self._sync_clock()
        self.log.write("runner_start", run=self.state.runs, cue=self.state.cue, position=self.state.position,
                       show_time=self.state.show_time, resumed=not fresh)
        if self.state.wall_start is None:
            self.state.wall_start = time.time()
        # faults not yet followed by a resume: from the log (append-only, flushed), so a runner killed
        # between logging a fault and saving the state still owes its recovery (and does not redo the fault)
        self._unrecovered = [] if fresh else self._pending_faults()
        if crashed and "crash" not in self._unrecovered:   # no supervisor logged it: say so here
            self.log.write("fault", kind="crash", injected=False, cue=self.state.cue,
                           position=round(self.state.position, 3), show_time=round(self.state.show_time, 3),
                           message="the previous runner ended without closing the show")
            self._unrecovered.append("crash")
        self._schedule_faults()
        try:
            self.audio.prepare()
        except Exception as e:  # noqa: BLE001 - no sound device: the show goes on without music
            self.log.write("audio_error", message=str(e).splitlines()[0])
            self.audio.enabled = False
        self._save()
        self._started = ("crash" if crashed else self._unrecovered[-1]) if crashed or self._unrecovered else None
        return self._started

    def _pending_faults(self) -> list:
        """Kinds of the faults in the show log that no ``recovered`` entry has answered yet."""
        path = self.log.path
        events = read_log(path) if path is not None and Path(path).exists() else list(self.log.events)
        kinds, fault_ids = pending_faults(events)
        done = self.state.extra.setdefault("faults_done", [])
        done.extend(k for k in fault_ids if k not in done)
        return kinds

    def play_cue(self, index: int) -> ShowState:
        """Play one cue (the live-show notebook's cells): go to ``index``, play it, stop there."""
        resume_kind = self.start()
        if index != self.state.cue or self.state.phase in ("done", "stopped"):
            self._advance(index)
            resume_kind = None
        self._loop(resume_kind, stop_after=index)
        return self.state

    def _loop(self, resume_kind, stop_after=None):
        retries = 0
        while self.state.cue < len(self.show.plans) and not self.stopped:
            try:
                done = self._play_cue(self.show.plans[self.state.cue], resume_kind)
                resume_kind, retries = None, 0
            except _Command as c:
                resume_kind = self._handle(c.name, c.arg)
                continue
            except Exception as e:
                from ..robot.base import RobotFault
                if not isinstance(e, RobotFault) and type(e).__name__ != "GovernorFault":
                    raise
                retries += 1
                resume_kind = self._fault(e, retries)
                continue
            if done:
                finished = self.state.cue
                self._advance(self.state.cue + 1)
                if stop_after is not None and finished >= stop_after:
                    return

    # -- steps ------------------------------------------------------------------------
    def _preflight(self):
        if self.state.extra.get("lint_digest") == self.digest:
            return
        t0 = time.perf_counter()
        report = lint_show(self.show, profile=self.profile)
        self.log.write("lint", ok=report.ok, safety_violations=len(report.safety.findings),
                       show_errors=sum(1 for f in report.show_findings if f.severity == "error"),
                       warnings=[f.hint for f in report.show_findings if f.severity == "warning"],
                       seconds=round(time.perf_counter() - t0, 3), summary=report.summary)
        require_clean(report)
        self.state.extra["lint_digest"] = self.digest
        self.state.extra["lint_violations"] = len(report.safety.findings)

    def _connect(self):
        if self.robot is None:
            self.robot = self._factory()

    def _sync_clock(self):
        self._show_anchor = (self.state.show_time, self.robot.state().timestamp)

    def _clock(self, robot_time=None) -> float:
        """Show seconds from the controller's clock (anchored at start; it runs on through faults)."""
        show0, r0 = self._show_anchor
        r = self.robot.state().timestamp if robot_time is None else robot_time
        if r < r0:   # a controller that restarted its clock: continue from the last known show time
            self._show_anchor = (self.state.show_time, r)
            return self.state.show_time
        return show0 + (r - r0)

    def _schedule_faults(self):
        done = set(self.state.extra.get("faults_done", []))
        if not hasattr(self.robot, "inject"):
            return
        now_r = self.robot.state().timestamp
        for k, (t, kind) in enumerate(self.faults):
            if k in done or kind == "crash":
                continue
            self.robot.inject(kind, at_time=now_r + max(0.0, t - self.state.show_time))

    def _set(self, **fields):
        with self._lock:
            for k, v in fields.items():
                setattr(self.state, k, v)
        self._save()

    def _save(self):
        try:
            q = self.robot.state().q.tolist() if self.robot is not None else self.state.robot_q
        except Exception:  # a robot that just faulted: keep the last known pose
            q = self.state.robot_q
        self.state.robot_q = q
        self.state.extra["unrecovered"] = list(self._unrecovered)
        save_state(self.state_path, self.state, durable=self.durable)
        if self.on_status:
            self.on_status(self.status())

    def _measured_q(self):
        """The arm's measured pose (6,) rad, or None when the robot does not answer."""
        try:
            return np.asarray(self.robot.state().q, dtype=float).copy()
        except Exception:  # noqa: BLE001 - a robot still faulted
            return None

    def _advance(self, cue: int):
        self._set(cue=int(cue), position=0.0, phase="entry")

    def _finish(self, phase: str) -> ShowState:
        self.audio.stop()
        self.log.write("show_end", phase=phase, show_time=round(self.state.show_time, 3),
                       wall_s=round(time.time() - (self.state.wall_start or time.time()), 3))
        self._set(phase=phase)
        return self.state

    def _check_commands(self):
        if self.interrupt.is_set() or not self.commands.empty():
            try:
                name, arg = self.commands.get_nowait()
            except queue.Empty:
                self.interrupt.clear()
                return
            if self.commands.empty():
                self.interrupt.clear()
            raise _Command(name, arg)

    def _wait_for_go(self, leave_on_jump: bool = False):
        """Block until GO (True) or stop (False); other commands are applied while waiting.

        Skip and goto move the show and wait on, or, with ``leave_on_jump``, return None."""
        while True:
            name, arg = self.commands.get()
            self.interrupt.clear()
            self.log.write("command", command=name, arg=arg, cue=self.state.cue)
            if name == "go":
                return True
            if name == "stop":
                return False
            if name in ("skip", "goto"):
                self._jump(name, arg)
                if leave_on_jump:
                    return None
            # hold: the arm is already holding still; wait on

    def _jump(self, name, arg):
        n = len(self.show.plans)
        target = self.state.cue + int(arg or 1) if name == "skip" else int(arg)
        target = int(np.clip(target, 0, n - 1))
        self.log.write("cue_end", cue=self.state.cue, label=self.show.plans[self.state.cue].cue.label,
                       completed=False, reason=name, show_time=round(self.state.show_time, 3))
        self._advance(target)

    def _handle(self, name, arg):
        """Apply an operator command caught mid-cue; returns the resume kind for the next attempt."""
        self.log.write("command", command=name, arg=arg, cue=self.state.cue, position=round(self.state.position, 3))
        if name == "stop":
            self.stopped = True
            self._finish("stopped")
            return None
        if name == "hold":
            self._set(phase="held")
            self.audio.stop()
            if not self._wait_for_go():
                self.stopped = True
                self._finish("stopped")
            return "hold"
        if name == "go":   # GO during a cue: end it now, on to the next
            self.log.write("cue_end", cue=self.state.cue, label=self.show.plans[self.state.cue].cue.label,
                           completed=True, reason="go", show_time=round(self.state.show_time, 3))
            self._advance(self.state.cue + 1)
            return None
        self._jump(name, arg)
        return None

    def _fault(self, e, retries):
        """Log a fault, recover the robot (reconnecting if need be); returns the resume kind."""
        kind = _fault_kind(e)
        position = self.state.position
        steps, failures = None, []
        if retries <= MAX_RETRIES:
            for attempt in range(5):
                try:
                    steps = self.robot.recover()
                    break
                except Exception as err:  # noqa: BLE001 - the robot may fail again while recovering
                    failures.append(str(err).splitlines()[0])
                    time.sleep(0.0 if self.auto else 0.5 * (attempt + 1))
                    if self._factory and attempt >= 1:
                        self.robot = self._factory()
        self._tick()      # the controller's clock ran on through the fault: when it happened
        now = self.state.show_time
        fid = self._match_fault(kind, now)
        self._rest_q = self._measured_q() if steps is not None else None
        self.log.write("fault", kind=kind, message=str(e).splitlines()[0], cue=self.state.cue,
                       position=round(position, 3), show_time=round(now, 3), injected=fid is not None, fault_id=fid,
                       q_rest=None if self._rest_q is None else np.round(self._rest_q, 6).tolist())
        for k, msg in enumerate(failures):
            self.log.write("recover_failed", kind=kind, attempt=k + 1, message=msg)
        if steps is not None:
            self.log.write("recover_steps", kind=kind, steps=list(steps or []), attempt=len(failures) + 1)
        self._unrecovered.append(kind)
        self._set(phase="fault")
        if steps is None:
            self.stopped = True
            self._finish("stopped")
            raise UserError(f"cue {self.state.cue + 1}: {retries} fault(s) in a row ({kind}) and the robot does "
                            "not recover; the show is stopped at this cue: check the robot, then run the show "
                            "again to resume here") from e
        return kind

    def _match_fault(self, kind, now):
        done = self.state.extra.setdefault("faults_done", [])
        for k, (t, fk) in enumerate(self.faults):
            if k not in done and fk == kind and t <= now + 0.5:
                done.append(k)
                return k
        return None

    # -- one cue ------------------------------------------------------------------------
    def _play_cue(self, plan, resume_kind) -> bool:
        """Play ``plan`` from the saved position; True when the cue is complete."""
        cue = plan.cue
        s = self.state
        fresh_start = s.position <= 0 and resume_kind is None and s.phase in ("entry", "ready", "waiting")
        if fresh_start:
            self.log.write("cue_start", cue=cue.index, label=cue.label, kind=cue.kind, row=cue.row,
                           planned_s=round(plan.body_duration, 3), show_time=round(s.show_time, 3))
            self._start_media(cue)
        sync = BeatSync(self, plan, fresh_start)   # sync:beat (show/sync.py); inactive for other cues
        self._check_commands()
        # the entry: a safe transition from wherever the arm is to where the cue continues
        target = self._target(plan, s.position)
        before = self.robot.state()
        self._set(phase="entry")
        try:
            stats = sync.entry(target)   # = self.robot.move_to(target), slowed to arrive on a beat for sync:beat
        except UserError as e:
            from ..robot.base import RobotFault
            if isinstance(e, RobotFault) or self.auto:
                raise
            # no safe way from where the arm was left: the operator frees it (pendant), then GO
            self.log.write("entry_blocked", cue=cue.index, message=str(e).splitlines()[0])
            self._set(phase="blocked")
            if not self._wait_for_go():
                self.stopped = True
                self._finish("stopped")
                return False
            if self.state.cue != cue.index:   # the operator skipped away from it
                return False
            return self._play_cue(plan, resume_kind or "blocked")
        first = np.asarray(stats.q_sent[0] if stats.samples_sent and stats.q_sent is not None else target)
        self._tick()
        if resume_kind is not None:
            # the jump: the first command after the fault against where the arm really is — measured
            # just now and where it came to rest after the fault (after its own deceleration)
            refs = [before.q] + ([self._rest_q] if self._rest_q is not None else [])
            jump = max(float(np.abs(first - r).max()) for r in refs)
            self._rest_q = None
            self.log.write("resume", kind=resume_kind, cue=cue.index, position=round(s.position, 3),
                           jump_rad=jump, first_q=np.round(first, 6).tolist(),
                           transition_s=round(stats.duration_s, 3), show_time=round(s.show_time, 3))
            for k in self._unrecovered:   # back on track: every fault since the last good resume
                self.log.write("recovered", kind=k, cue=cue.index)
            self._unrecovered.clear()
        self._set(phase="body")
        kind = cue.kind
        if kind in ("teach",):
            self._teach(plan)
        elif kind == "teach_keys":
            self._teach_keys(plan)
        elif kind in ("force_hold", "tug_of_war", "wait_for_tap"):
            self._interactive(plan)
        else:
            self._stream_body(plan)
        sync.finish()   # logs beat_sync: the measured offset between the song's beats and the motion
        self.log.write("cue_end", cue=cue.index, label=cue.label, completed=True, reason="done",
                       show_time=round(s.show_time, 3))
        return self._after_body(plan)

    def _tick(self, robot_time=None):
        try:
            now = self._clock(robot_time)
        except Exception:  # noqa: BLE001 - a faulted robot: keep the last known show time
            return
        with self._lock:
            self.state.show_time = now

    def _after_body(self, plan) -> bool:
        """At the end of a body: auto-advance, or hold for GO (open-ended cues, manual mode)."""
        if plan.cue.open_ended and not self.auto:
            self._set(phase="waiting")
            self.log.write("waiting_for_go", cue=plan.cue.index)
            go = self._wait_for_go(leave_on_jump=True)
            if go is False:
                self.stopped = True
                self._finish("stopped")
            return bool(go)      # a skip or goto left the cue (False): the show is already there
        return True


class _Command(Exception):
    def __init__(self, name, arg):
        super().__init__(name)
        self.name, self.arg = name, arg


def _fault_kind(e) -> str:
    name = type(e).__name__
    return {"ProtectiveStop": "protective_stop", "ConnectionLost": "disconnect", "RobotTimeout": "timeout",
            "GovernorFault": "governor", "EmergencyStop": "emergency_stop"}.get(name, name)


def _cue_view(plan) -> dict | None:
    if plan is None:
        return None
    c = plan.cue
    return {"index": c.index, "number": c.index + 1, "label": c.label, "kind": c.kind, "notes": c.notes,
            "lighting": c.lighting, "music": c.music.name if c.music else "", "duration_s": round(plan.body_duration, 1)}


def _mmss(seconds: float) -> str:
    s = int(np.ceil(seconds))
    return f"{s // 60}:{s % 60:02d}" if s < 3600 else f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


__all__ = ["Runner", "reentry", "segments", "show_digest", "PARK"]
