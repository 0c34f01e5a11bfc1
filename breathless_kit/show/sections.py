"""How each kind of cue moves the arm, for :class:`~breathless_kit.show.runner.Runner`.

- motif cues and holds (``still``, ``break``): the body as streams that each start and
  end at rest — one per repetition of the motif, or per :data:`HOLD_SEGMENT` of a hold —
  so memory stays bounded however long the cue; resuming inside one blends in from rest
  (:func:`reentry`);
- ``teach``: record (the robot's teach mode), clean and retime (slowed where the dancer was
  too fast; the cue keeps its length, see :func:`replay`), lint strictly, save, replay
  (forwards, backwards, … to fill the cue); an unsafe recording is never replayed;
- ``force_hold``, ``tug_of_war``, ``wait_for_tap``: the robot's own sections.

Music and lighting start with the cue. The position in the cue and the show clock are
kept in the runner's state, saved every ``save_every`` show seconds.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..arm.controller import RATE
from ..core.errors import UserError
from ..safety.findings import problem_dict
from .compile import FADE

HOLD_SEGMENT = 60.0
"""Seconds per stream while holding still (breaks, built-in still): the arm is at rest throughout."""


def reentry(plan, position: float, seconds: float = FADE, rate: float = RATE, end: float | None = None):
    """The cue body from ``position`` to ``end`` (s, default the body's end), blended in from rest.

    q(τ) = q_p + w(τ)·(body(p + τ) − q_p) with the quintic fade ``w`` over ``seconds``:
    starts at the pose of the body at ``position`` with zero velocity and acceleration.
    Returns ``(t, q)``: t shape (N,) s local to the body, q shape (N, 6) rad.
    """
    from .compile import fade_weight

    n_end = int(round((plan.body_duration if end is None else end) * rate))
    k0 = int(round(position * rate))
    t = np.arange(k0, max(n_end, k0) + 1) / rate
    q = plan.body(t)
    if k0 > 0 and plan.cue.material.loaded is not None:
        w = fade_weight(t - t[0], seconds)
        q = q[0] + w[:, None] * (q - q[0])
    return t, q


def segments(plan, rate: float = RATE) -> np.ndarray:
    """Times (s, local) where the body is at rest and a stream may end: repetition edges, or every
    :data:`HOLD_SEGMENT` s of a hold. Includes 0 and the end."""
    if plan.cue.material.loaded is not None:
        return plan.repeats(rate)
    n = int(round(plan.body_duration * rate))
    step = int(HOLD_SEGMENT * rate)
    return np.unique(np.append(np.arange(0, n, step), n)) / rate


def replay(q, seconds: float, rate: float = RATE, profile="stage"):
    """A recording ``q`` (N, 6) rad played forwards, backwards, forwards … for ``seconds``.

    Returns ``(t, q)`` from t = 0 at ``rate``; turns happen on a sample, so the path is
    continuous (the cleaned recording is at rest at both ends, where it turns). The cue
    keeps its length — the timeline after it never shifts — so a recording that the
    retiming made longer simply fits fewer passes; a pass still moving at the cue's end
    is brought to rest along its path with a jerk-limited ramp
    (:func:`breathless_kit.safety.retime.stop_along_path`).
    """
    from ..safety.retime import stop_along_path

    n = int(round(seconds * rate)) + 1
    loop = np.vstack([q, q[-2:0:-1]]) if len(q) > 2 else q
    reps = int(np.ceil(n / len(loop)))
    out = np.tile(loop, (reps, 1))[:n + 1]
    return np.arange(n) / rate, stop_along_path(out, n, profile, rate=rate)


class CuePlayer:
    """Plays cues on a robot, given everything it uses explicitly:

    robot : a zero-argument callable returning the robot now in use (a recovery may replace it)
    clock : the show clock (:class:`~breathless_kit.show.runner.ShowClock`): ``position`` and
        ``show_time`` (read), ``moved(position=…, show_time=…)`` (write), ``tick()`` (from the robot)
    saver : a zero-argument callable that saves the state (and tells the display)
    log, audio, lighting : the show log, the music player, the lighting desk
    stop : the event that ends a stream early (an operator command); ``after_stop()`` is called
        when a stream ended early (the runner raises the command there)
    recordings : the path whose name the teach recordings are saved beside
    """

    def __init__(self, show, *, robot, clock, saver, log, audio, lighting, stop, after_stop, recordings,
                 profile="stage", save_every=0.5):
        self.show, self._robot, self.clock, self._save = show, robot, clock, saver
        self.log, self.audio, self.lighting = log, audio, lighting
        self.interrupt, self._after_stop, self.state_path = stop, after_stop, Path(recordings)
        self.profile, self.save_every = profile, save_every
        self._next_save = 0.0
        self.beat_probe = None     # set by a sync:beat cue's BeatSync (show/sync.py): told what each stream sent
        self.audio_delay_s = 0.0   # the mixer's measured start delay of the cue's song (s), for the beat sync

    def play_body(self, plan):
        """Play what is left of the cue's body, by its kind (:data:`BODIES`; motif cues and holds stream)."""
        BODIES.get(plan.cue.kind, CuePlayer._stream_body)(self, plan)

    @property
    def robot(self):
        return self._robot()

    def _tick(self):
        self.clock.tick()

    def _target(self, plan, position):
        if plan.cue.kind == "teach" and position > 0 and self._recording(plan) is not None:
            t, q = self._replay(plan)
            return q[self._replay_index(plan, t)]
        t, q = reentry(plan, position, rate=self.show.rate, end=position)
        return q[0]

    def _start_media(self, cue, loop=None):
        """The cue's song (``loop``: its :class:`~breathless_kit.music.loops.SongLoop` when it is shorter
        than the cue) and lighting, as the cue starts."""
        started = time.perf_counter()
        if cue.music is not None:
            try:
                r = self.audio.start(cue.music, cue_started=started, loop=loop)
                self.log.write("audio", cue=cue.index, **r)
                self.audio_delay_s = (r.get("offset_ms") or 0.0) / 1000.0 if r.get("playing") else 0.0
            except Exception as e:  # noqa: BLE001 - a sound problem never stops the show
                self.log.write("audio_error", cue=cue.index, file=str(cue.music), message=str(e))
        if cue.osc:
            try:
                sent = self.lighting.fire(cue.osc)
                self.log.write("lighting", cue=cue.index, text=cue.lighting, messages=sent)
            except OSError as e:
                self.log.write("lighting_error", cue=cue.index, message=str(e))

    def _stream_body(self, plan):
        """The body as one stream per segment (each starts and ends at rest): bounded memory."""
        rate = self.show.rate
        edges = segments(plan, rate)
        for a, b in zip(edges[:-1], edges[1:]):
            p = self.clock.position
            if b <= p + 0.5 / rate and b < edges[-1]:
                continue
            if p > a + 0.5 / rate:                  # resuming inside this segment: blend in from rest
                t, q = reentry(plan, p, seconds=max(min(FADE, b - p), 1.0 / rate), rate=rate, end=b)
            else:
                start = a + (1.0 / rate if a > 0 else 0.0)   # the previous stream ended on sample a
                t = np.arange(int(round(start * rate)), int(round(b * rate)) + 1) / rate
                q = plan.body(t)
            self._stream(t, q, 0.0)
            self.clock.moved(position=float(b))

    def _stream(self, t, q, offset):
        """Play ``(t, q)`` as one stream; the position in the cue is ``offset + t_i`` (s)."""
        t0_show = self.clock.show_time
        self._next_save = offset + t[0] + self.save_every
        dt = 1.0 / self.show.rate

        def on_block(i0, i1, ts, _q):
            """Samples i0 … i1 − 1 sent: save at the last of them once the save is due (one save per
            block at most: the latest position is the one a resume needs)."""
            ti = ts[i1 - 1]
            if ti + offset >= self._next_save:
                self.clock.moved(position=float(ti + offset), show_time=t0_show + i1 * dt)
                self._next_save = ti + offset + self.save_every
                self._save()

        def on_sample(i, ti, qi):
            on_block(i, i + 1, t, None)

        on_sample.block = on_block

        try:
            stats = self.robot.play(t, q, stop=self.interrupt, on_sample=on_sample)
        except Exception as e:
            self._played(t, offset, getattr(e, "stats", None), t0_show)
            raise
        self._played(t, offset, stats, t0_show)
        if stats.stopped_early:
            self._after_stop()

    def _played(self, t, offset, stats, t0_show):
        """After a stream (complete, stopped or faulted): position and show time from what was sent."""
        sent = getattr(stats, "samples_sent", 0) or 0
        if self.beat_probe is not None:   # a sync:beat cue measures what was sent
            self.beat_probe(t0_show, t, offset, stats)
        if sent:
            self.clock.moved(position=float(t[min(sent, len(t)) - 1] + offset),
                             show_time=t0_show + sent / self.show.rate)
        self._tick()
        self._save()

    def _interactive(self, plan):
        """A force-mode or tap section for what is left of the cue. An operator command ends it early
        (the robot honours ``request_stop``): the position keeps the part done, and the command is
        applied as after a stream (HOLD: held at rest, GO resumes the section for the time left)."""
        cue, r = plan.cue, self.robot
        position = self.clock.position
        seconds = max(0.0, plan.body_duration - position)
        if self.interrupt.is_set():        # a command before the section started
            self._after_stop()
        if cue.kind == "force_hold":
            t, _ = r.force_hold(seconds, damping=cue.material.args.get("damping", 0.2))
            done = float(t[-1]) if len(t) else 0.0
        elif cue.kind == "tug_of_war":
            t, _ = r.tug_of_war(seconds)
            done = float(t[-1]) if len(t) else 0.0
        else:
            ev = r.wait_for_tap(threshold=cue.material.args.get("threshold", 20.0), timeout=seconds)
            done = float(r.tap_waited_s)    # the wait's own length (its trace keeps only the newest seconds)
            cut = ev is None and self.interrupt.is_set()
            self.log.write("tap", cue=cue.index, tapped=ev is not None,
                           waited_s=None if ev is None else round(ev.waited_s, 3),
                           force_n=None if ev is None else round(ev.force, 2), **({"stopped": True} if cut else {}))
        if self.interrupt.is_set() and (cue.kind != "wait_for_tap" or ev is None):   # cut short by a command
            self.clock.moved(position=min(plan.body_duration, position + done))
            self._tick()
            self._save()
            self._after_stop()
        self.clock.moved(position=plan.body_duration)
        self._tick()
        self._save()

    def _teach_keys(self, plan):
        """Pose and tap, then dance her keys: see :mod:`.teach_keys`."""
        from . import teach_keys

        teach_keys.run(self, plan)

    # teach: record, clean, lint, replay ------------------------------------------------
    def _rec_path(self, plan) -> Path:
        return self.state_path.with_name(f"{self.state_path.stem}.teach{plan.cue.index:03d}.npy")

    def _recording(self, plan):
        """The saved recording (N, 7) of a teach cue, or None: checked again every time the file changes.

        The state folder is the operator's (0700), but a file there is still input: it is read
        without pickles, must be finite (N ≥ 2, 7 columns), and its replay is linted again
        before the arm may follow it (a recording edited or swapped since it was taught is
        refused, naming the file)."""
        p = self._rec_path(plan)
        try:
            st = p.stat()
        except FileNotFoundError:
            return None
        key = (st.st_mtime_ns, st.st_size, st.st_ino)
        cached = getattr(self, "_checked", {}).get(p)
        if cached is not None and cached[0] == key:
            return cached[1]
        fix = f"delete {p} to teach cue {plan.cue.index + 1} again"
        try:
            data = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise UserError(f"{p}: not a teach recording the kit wrote ({e}); {fix}") from None
        if data.ndim != 2 or data.shape[1] != 7 or len(data) < 2 or not np.all(np.isfinite(data)):
            raise UserError(f"{p}: a teach recording is N×7 finite numbers (t and six joints); this one is "
                            f"{data.shape}; {fix}")
        from ..safety import lint

        seconds = plan.cue.material.args.get("seconds", 10.0)
        t, q = replay(data[:, 1:], plan.body_duration - seconds, self.show.rate, self.profile)
        report = lint(t, q, profile=self.profile, recording=True, source=f"teach cue {plan.cue.index + 1}")
        if not report.ok:
            hints = "; ".join(f.hint for f in report.findings[:3])
            self.log.write("teach_refused", cue=plan.cue.index, file=str(p), findings=hints)
            raise UserError(f"{p}: the saved teach recording does not pass the lint any more ({hints}); "
                            f"it is not replayed; {fix}")
        self._checked = {**getattr(self, "_checked", {}), p: (key, data, (t, q))}
        return data

    def _replay(self, plan):
        """The replay ``(t, q)`` of the saved recording (see :func:`replay`), linted (see :meth:`_recording`)."""
        self._recording(plan)
        return self._checked[self._rec_path(plan)][2]

    def _replay_index(self, plan, t):
        seconds = plan.cue.material.args.get("seconds", 10.0)
        k0 = int(round(max(0.0, self.clock.position - seconds) * self.show.rate))
        return min(k0, len(t) - 1)

    def _teach(self, plan):
        from ..core.errors import TrajectoryError
        from ..safety import clean, lint
        from ..safety.retime import RetimeRefused

        cue, r = plan.cue, self.robot
        seconds = cue.material.args.get("seconds", 10.0)
        if self._recording(plan) is None:
            if self.interrupt.is_set():    # a command before teach mode started
                self._after_stop()
            t, q = r.teach(seconds)        # an operator command ends it early: the recording so far is kept
            from ..robot.teach import save_recording_safely   # the dancer's raw recording is never lost

            save_recording_safely(self._rec_path(plan).with_suffix(".raw.txt"), t, q, beside=self.state_path)
            source = f"teach cue {cue.index + 1}"
            retimed, findings = {}, []
            try:  # cleaned and retimed: a fast dancer is replayed slower where needed, not refused
                (t, q), info = clean(t, q, rate=self.show.rate, profile=self.profile, source=source)
                retimed = {"stretch": round(info.retime.stretch, 4),
                           "spans": [str(s) for s in info.retime.spans[:10]]}
                tr, qr = replay(q, plan.body_duration - seconds, self.show.rate, self.profile)
                report = lint(tr, qr, profile=self.profile, recording=True, source=source)
                ok, findings = report.ok, [problem_dict(f, spans=False) for f in report.findings[:5]]
            except RetimeRefused as e:  # what slowing cannot fix (a collision, the dancer zone)
                ok, findings = False, [problem_dict(f, spans=False) for f in e.report.findings[:5]]
            except TrajectoryError as e:  # too short to clean (teach mode ended at once by a HOLD)
                ok, findings = False, [str(e)]
            if not ok:  # never replay an unsafe recording: hold still instead
                q = np.repeat(q[:1], max(len(q), 2), axis=0)
            from ..core.files import PRIVATE, atomic_path

            with atomic_path(self._rec_path(plan), mode=PRIVATE) as tmp:
                with open(tmp, "wb") as f:
                    np.save(f, np.column_stack([np.arange(len(q)) / self.show.rate, q]))
            self.log.write("teach_recorded", cue=cue.index, seconds=round(len(q) / self.show.rate, 3), ok=ok,
                           findings=findings, **retimed)
            self.clock.moved(position=seconds)
            self._tick()
            self._save()
            if self.interrupt.is_set():    # cut short by a command: apply it (GO then replays what was taught)
                self._after_stop()
        t, q = self._replay(plan)
        k0 = self._replay_index(plan, t)
        t, q = t[k0:], q[k0:]
        if k0 > 0:   # resuming inside the replay: blend in from rest, as reentry() does for motifs
            from .compile import fade_weight

            w = fade_weight(t - t[0], min(FADE, max(t[-1] - t[0], 1.0 / self.show.rate)))
            q = q[0] + w[:, None] * (q - q[0])
        self.robot.move_to(q[0])
        self._tick()
        self._stream(t, q, seconds)
        self.clock.moved(position=plan.body_duration)
        self._save()


BODIES = {"teach": CuePlayer._teach, "teach_keys": CuePlayer._teach_keys, "force_hold": CuePlayer._interactive,
          "tug_of_war": CuePlayer._interactive, "wait_for_tap": CuePlayer._interactive}
"""Cue kind → how its body plays (:meth:`CuePlayer.play_body`); every other kind (motif cues, ``still``,
``break``) streams its planned body (:meth:`CuePlayer._stream_body`)."""
