"""The whole show as one 500 Hz timeline, checked before anything moves.

:func:`compile_show` turns a :class:`~breathless_kit.show.sheet.CueSheet` into a
:class:`CompiledShow`: per cue a planned entry transition (from the pose the previous
cue ends in, by :func:`breathless_kit.safety.transitions.plan_transition`) and a body (the motif
variant, or a hold for the built-in sections whose motion a person makes). The
timeline is never held whole: :meth:`CompiledShow.chunks` yields ``(t, q)`` blocks
(``t`` shape (N,) s of show time, ``q`` shape (N, 6) rad) on one 2 ms grid, so eight
hours lint in bounded memory. Every motif cue fades in from rest at its centre pose and
out to rest there (:func:`fade_weight`, :data:`FADE` s), so cues join at rest and the
runner can enter, hold or resume any cue through a rest-to-rest transition.

Music (:mod:`~breathless_kit.show.sync`): every song's beats are tracked (cached on disk);
a cue whose motif counts in beats plays at its song's tempo unless the motif has
``tempo_fixed: true``; ``sync:beat`` cues keep their song's beat grid for the runner; the
summary lists each song's tempo.

Show-level checks (:func:`show_findings`): no song plays twice (an error), ``sync:beat`` on
a song without a beat (an error), a motif in beats on one (a warning), and a
warning when more than :data:`RUN_LIMIT` high-energy or literal-labour cues run in a
row (the performance alternated them). :func:`lint_sheet` is what ``breathless lint
SHEET`` calls.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..arm.ur5e import HOME
from ..core.errors import UserError
from ..core.problems import Problem, decide
from ..motion.motif import DEFAULT_RATE
from ..safety.findings import Finding, Report, order, problem_dict
from ..safety.transitions import plan_transition
from ..music.loops import song_loop
from .sheet import CueSheet, load_sheet
from .sync import follow_song, follows_song, song_grid, wants_sync

LABOUR = frozenset({"stirring", "digging", "stacking", "hammering", "mopping", "wall_painting", "folding_laundry",
                    "lightbulb", "picture_frames", "warehouse", "bartender_shake", "bartender_pour"})
"""Library motifs that mime literal labour (the rest — wake_up, bow, waving, still — are gestures)."""

HIGH_ENERGY_SPEED = 0.5
"""A motif variant whose peak joint speed reaches this (rad/s) counts as high-energy."""

RUN_LIMIT = 2
"""More than this many high-energy (or labour) cues in a row draw a warning."""

PARK = HOME.copy()
"""Where the arm waits during a ``break``: the ready pose facing the audience, rad."""

INTERACTIVE = ("teach", "force_hold", "tug_of_war", "wait_for_tap", "teach_keys")

FADE = 2.0
"""Seconds over which a cue's motif fades in from rest and out to rest (shorter cues: a quarter)."""


def fade_weight(t, seconds: float = FADE, total: float | None = None) -> np.ndarray:
    """The quintic fade ``w(t)``, shape like ``t``: 0 → 1 over ``seconds`` (and 1 → 0 before ``total``).

    ``w``, ``w'`` and ``w''`` vanish at both ends of each ramp, so ``c + w·(θ − c)`` starts
    and ends at rest with zero acceleration whatever the motif θ does there.
    """
    t = np.asarray(t, dtype=float)
    x = np.clip(t / seconds, 0.0, 1.0)
    w = x ** 3 * (10 - 15 * x + 6 * x ** 2)
    if total is not None:
        y = np.clip((total - t) / seconds, 0.0, 1.0)
        w = w * y ** 3 * (10 - 15 * y + 6 * y ** 2)
    return w


def show_problem(kind: str, severity: str, cue: int | None, row: int | None, what: str, fix: str = "",
                 t_start: float | None = None, t_end: float | None = None) -> Problem:
    """A show-level finding as the kit's one typed :class:`~breathless_kit.core.problems.Problem`:
    ``severity`` "error" (blocks a strict run) or "warning"; ``cue`` 0-based, ``row`` the
    Sequence row; ``what`` what was found, ``fix`` the fix; ``t_start``/``t_end`` show seconds."""
    return Problem(source="", what=what, fix=fix, kind=kind, severity=severity, cue=cue, tab="Sequence", row=row,
                   t_start=t_start, t_end=t_end)


@dataclass
class CuePlan:
    """One cue in the timeline. Times are show seconds; poses (6,) rad."""

    cue: object
    t0: float                 # start of the entry transition
    entry: tuple              # (t, q) planned transition, local time from 0 (may be 1 sample)
    body_t0: float            # start of the body (= t0 + entry length)
    body_duration: float      # seconds, a multiple of the 2 ms period
    q_start: np.ndarray
    q_end: np.ndarray
    beat_grid: object = None  # the song's BeatGrid when the cue has sync:beat (show/sync.py)
    tempo: object = None      # the TempoChoice of a cue in beats that follows its song (show/sync.py)
    entry_profile: object = None   # a reduced cue's slowed profile for its entry (show/reduced.py)
    song_loop: object = None  # the SongLoop of a song shorter than its cue (music/loops.py)

    @property
    def end(self) -> float:
        return self.body_t0 + self.body_duration

    def repeats(self, rate: float = DEFAULT_RATE) -> np.ndarray:
        """Start times (s, local) of the motif's repetitions, plus the end: a cue longer than its
        motif plays it again (each time faded in and out), never past the motif's own duration."""
        m = self.cue.material.loaded
        n_total = int(round(self.body_duration * rate))
        n_motif = int(math.floor(m.duration * rate + 1e-9)) if m is not None else n_total
        reps = max(1, int(math.ceil(n_total / max(1, n_motif))))
        return np.round(np.linspace(0, n_total, reps + 1)) / rate

    def body(self, t_local) -> np.ndarray:
        """Planned body positions (N, 6) rad at local times (s from the body's start)."""
        t_local = np.atleast_1d(np.asarray(t_local, dtype=float))
        m = self.cue.material.loaded
        if m is not None:
            edges = self.repeats()
            k = np.clip(np.searchsorted(edges, t_local, side="right") - 1, 0, edges.size - 2)
            tau, length = t_local - edges[k], (edges[k + 1] - edges[k])
            c = m.centre()
            w = fade_weight(tau, np.minimum(FADE, length / 4), length)
            return c + w[:, None] * (m.positions(tau) - c)
        return np.broadcast_to(self.q_start, (t_local.size, 6)).copy()

    @property
    def interactive(self) -> bool:
        return self.cue.kind in INTERACTIVE


@dataclass
class CompiledShow:
    """The checked show. ``plans`` in running order; ``findings`` the show-level ones."""

    sheet: CueSheet
    plans: list
    rate: float = DEFAULT_RATE
    findings: list = field(default_factory=list)
    songs: dict = field(default_factory=dict)   # music path → (BeatGrid or None, why no beat), show/sync.py
    safety: object = None   # the controller's SafetyConfig the show is checked against (show/reduced.py)

    @property
    def duration(self) -> float:
        return self.plans[-1].end if self.plans else 0.0

    def chunks(self, seconds: float = 20.0):
        """Yield the timeline as ``(t, q)`` blocks of about ``seconds`` each (the last includes the end)."""
        dt = 1.0 / self.rate
        for k, plan in enumerate(self.plans):
            et, eq = plan.entry
            if et.size > 1:  # the transition without its last sample (= the body's first)
                yield plan.t0 + et[:-1], eq[:-1]
            n = int(round(plan.body_duration * self.rate))
            last = k == len(self.plans) - 1
            step = max(1, int(seconds * self.rate))
            for i in range(0, n + (1 if last else 0), step):
                j = min(i + step, n + (1 if last else 0))
                tl = np.arange(i, j) * dt
                yield plan.body_t0 + tl, plan.body(tl)

    def cue_at(self, t: float) -> int:
        """Index of the cue playing at show time ``t`` (s)."""
        starts = [p.t0 for p in self.plans]
        return max(0, int(np.searchsorted(starts, t, side="right")) - 1)

    def summary(self) -> dict:
        """Total time, cues, breaks and open-ended cues — what the operator reads before the show."""
        cues = [p.cue for p in self.plans]
        breaks = [c for c in cues if c.kind == "break"]
        return {
            "cues": len(cues),
            "total_s": round(float(self.duration), 3),
            "total": _hms(self.duration),
            "breaks": len(breaks),
            "break_s": round(float(sum(c.planned for c in breaks)), 3),
            "open_ended": [c.index for c in cues if c.open_ended],
            "music": sum(1 for c in cues if c.music),
            "music_outside": _music_outside(self.sheet, cues),
            "osc_cues": sum(1 for c in cues if c.osc),
            "kinds": {k: sum(1 for c in cues if c.kind == k) for k in sorted({c.kind for c in cues})},
            "songs": self.song_tempi(),
            "reduced": self.reduced_cues(),
            "safety": None if self.safety is None else self.safety.name,
        }

    def reduced_cues(self) -> list:
        """1-based numbers of the cues the controller plays in reduced mode (the sheet's Reduced column)."""
        return [p.cue.index + 1 for p in self.plans if p.cue.reduced]

    def song_tempi(self) -> list:
        """Each cue's song with its tempo: ``{"cue", "label", "file", "bpm", "confidence", "beats",
        "tempo_changes", "follow"}`` (bpm None: no reliable tempo; ``follow``: for a cue in beats that
        follows the song, the tempo it plays at and why — :meth:`TempoChoice.to_json` plus ``note``)."""
        out = []
        for p in self.plans:
            if p.cue.music is None:
                continue
            grid, _ = self.songs.get(p.cue.music, (None, None))
            entry = {"cue": p.cue.index + 1, "label": p.cue.label, "file": p.cue.music.name,
                     "bpm": None if grid is None else round(float(grid.bpm), 1),
                     "confidence": None if grid is None else round(float(getattr(grid, "confidence", 1.0)), 2),
                     "beats": 0 if grid is None else len(grid.beats),
                     "tempo_changes": 0 if grid is None else max(0, len(grid.segments) - 1),
                     "loop": None if p.song_loop is None else p.song_loop.to_json()}
            if p.tempo is not None:
                entry["follow"] = {**p.tempo.to_json(), "note": p.tempo.note()}
            elif grid is None and follows_song(p.cue.material.loaded):
                entry["follow"] = {"song_bpm": None, "motion_bpm": float(p.cue.material.loaded.tempo),
                                   "division": None, "adapted": True, "exceeded": "",
                                   "note": f"keeps its own tempo ({p.cue.material.loaded.tempo:g} BPM): "
                                           "the song has no reliable tempo"}
            out.append(entry)
        return out


def _music_outside(sheet, cues) -> list:
    """Music files outside the sheet's folder (resolved relative to it), named so the operator
    knows the show needs them: copy them beside the sheet before moving it."""
    from pathlib import Path

    src = Path(sheet.source)
    base = (src if src.is_dir() else src.parent).resolve()
    out = []
    for c in cues:
        if c.music is not None:
            m = Path(c.music).resolve()
            if not m.is_relative_to(base) and str(m) not in out:
                out.append(str(m))
    return out


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def compile_show(sheet, profile="stage", start=None, rate=DEFAULT_RATE, safety=None) -> CompiledShow:
    """Plan every cue: entry transitions and bodies on one grid. ``start`` (6,) rad, default HOME.

    ``sheet`` is a :class:`CueSheet` or a path to one. ``safety``: the controller's safety
    configuration (a name, a file or a SafetyConfig); a sheet with ``Reduced: yes`` cues is
    checked against its reduced set (the kit's ``stage`` when none is given; show/reduced.py).
    """
    from .reduced import as_config, entry_profile

    if not isinstance(sheet, CueSheet):
        sheet = load_sheet(sheet)
    config = as_config(safety)
    if config is None and any(c.reduced for c in sheet.cues):
        config = as_config("stage")
    q = np.array(HOME if start is None else start, dtype=float)
    plans, t = [], 0.0
    transitions: dict = {}
    songs = _song_grids(sheet)
    for cue in sheet.cues:
        grid = songs[cue.music][0] if cue.music is not None else None
        # a motif in beats plays at its song's tempo, or half or a quarter of it where that is what the
        # profile allows (show/sync.py): a song never makes a motion unsafe
        cue, choice = follow_song(cue, grid, profile)
        m = cue.material.loaded
        if m is not None:
            target = m.centre()
        elif cue.kind == "break":
            target = PARK
        else:
            target = q
        key = (tuple(np.round(q, 9)), tuple(np.round(target, 9)), bool(cue.reduced))
        if key not in transitions:
            if cue.reduced:   # into reduced mode: switched at rest, the transition within the reduced set
                transitions[key] = entry_profile(q, target, config, profile, rate)
            else:
                transitions[key] = (None, plan_transition(q, target, profile, rate))   # safety/transitions.py
        slowed, (et, eq) = transitions[key]
        n = max(1, int(round(cue.planned * rate)))
        body_duration = n / rate
        plan = CuePlan(cue=cue, t0=t, entry=(et, eq), body_t0=t + et[-1], body_duration=body_duration,
                       q_start=np.array(target), q_end=np.array(target),
                       beat_grid=grid if wants_sync(cue) else None, tempo=choice, entry_profile=slowed)
        plan.q_end = plan.body([body_duration])[0]  # = q_start: every cue ends at rest where it began
        if cue.music is not None:   # the song starts with the cue's entry; shorter than the cue, it loops
            plan.song_loop = song_loop(grid, _song_seconds(cue.music, grid), plan.end - plan.t0)
        plans.append(plan)
        t, q = plan.end, plan.q_end
    show = CompiledShow(sheet=sheet, plans=plans, rate=rate, songs=songs, safety=config)
    show.findings = show_findings(show)
    return show


def _song_seconds(path, grid) -> float:
    """The song's length (s): its grid's, or the file's (0 when it cannot be read: the song's problem
    is the show's finding already)."""
    if grid is not None:
        return float(grid.duration)
    try:
        import soundfile

        info = soundfile.info(str(path))
        return info.frames / info.samplerate if info.samplerate else 0.0
    except Exception:  # noqa: BLE001 - an unreadable song: no loop (its lint finding says why)
        return 0.0


def _song_grids(sheet) -> dict:
    """music path → ``(BeatGrid or None, why no beat)`` for every song of the sheet (show/sync.py)."""
    return {c.music: song_grid(c.music) for c in sheet.cues if c.music is not None}


# --- show-level checks ---------------------------------------------------------------

def categories(plan: CuePlan) -> set:
    """``{"labour", "high_energy"}`` subsets for one cue (built-ins have none)."""
    m = plan.cue.material.loaded
    if m is None:
        return set()
    out = set()
    if plan.cue.material.motif in LABOUR:
        out.add("labour")
    t = np.linspace(0.0, min(plan.body_duration, m.duration), 2001)
    if np.abs(m.derivative(t, 1)).max() >= HIGH_ENERGY_SPEED:
        out.add("high_energy")
    return out


def show_findings(show: CompiledShow, run_limit: int = RUN_LIMIT) -> list:
    """Songs played twice (errors) and runs of high-energy / labour cues (warnings)."""
    out, songs = [], {}
    for p in show.plans:
        c = p.cue
        if c.music is None:
            continue
        key = c.music.resolve()
        if key in songs:
            first = songs[key]
            out.append(show_problem("song_repeated", "error", c.index, c.row,
                                    f"cue {c.index + 1} (Sequence row {c.row}) plays {c.music.name}, already played "
                                    f"by cue {first.index + 1} (row {first.row})",
                                    "the show never repeats a song: pick another or leave Music empty", p.t0, p.end))
        else:
            songs[key] = c
    out += beat_findings(show)
    from .reduced import reduced_findings

    out += reduced_findings(show, show_problem)   # the cues played in reduced mode, against the reduced set
    labels = {"high_energy": "high-energy", "labour": "literal-labour"}
    for cat, label in labels.items():
        run = []
        for p in [*show.plans, None]:
            if p is not None and cat in categories(p):
                run.append(p)
                continue
            if len(run) > run_limit:
                names = ", ".join(f"{r.cue.index + 1} {r.cue.label}" for r in run)
                out.append(show_problem(f"{cat}_run", "warning", run[0].cue.index, run[0].cue.row,
                                        f"{len(run)} {label} cues in a row (cues {names})",
                                        "the performance alternated them: move one or put a gesture, teach or "
                                        "break between", run[0].t0, run[-1].end))
            run = []
    return out


def beat_findings(show: CompiledShow) -> list:
    """sync:beat on a song without a reliable tempo (an error); a motif in beats on one (a warning: it
    keeps its own tempo); a motif in beats that no division of its song's tempo keeps within the
    profile (a warning: it keeps its own tempo, and the fix is named)."""
    out = []
    for p in show.plans:
        c = p.cue
        if c.music is None:
            continue
        grid, problem = show.songs.get(c.music, (None, None))
        where = f"cue {c.index + 1} {c.label} (Sequence row {c.row})"
        if grid is not None:
            choice = p.tempo
            if choice is not None and choice.division is None:
                m = c.material.loaded
                out.append(show_problem("song_tempo", "warning", c.index, c.row,
                                        f"{where}: {c.material.motif} counts in beats, but following {c.music.name} "
                                        f"at {choice.song_bpm:.1f} BPM (or half or a quarter of it) would exceed the "
                                        f"profile ({choice.exceeded}); it keeps its own tempo ({m.tempo:g} BPM)",
                                        "to say so, set tempo_fixed: true in the motif file; to follow the song, "
                                        f"give the cue a lower speed: in its Args (Material tab, row {c.material.row})",
                                        p.t0, p.end))
            continue
        if wants_sync(c):
            out.append(show_problem("beat_sync", "error", c.index, c.row,
                                    f"{where} has sync:beat but {problem}", "", p.t0, p.end))
        elif follows_song(c.material.loaded):
            out.append(show_problem("song_tempo", "warning", c.index, c.row,
                                    f"{where}: its motif counts in beats but {problem}",
                                    f"it keeps its own tempo ({c.material.loaded.tempo:g} BPM)", p.t0, p.end))
    return out


# --- linting -------------------------------------------------------------------------

@dataclass
class ShowReport(Report):
    """The safety findings of the whole timeline (one per cue and cause, each naming its cue)
    plus the show-level problems: the kit's one report type (:class:`~breathless_kit.safety.Report`),
    ``ok`` when nothing blocks. ``overview`` the show's summary (cues, total time, songs)."""

    overview: dict = field(default_factory=dict)
    _plans: list = field(default_factory=list, repr=False)

    @property
    def safety(self) -> Report:
        """The motion's findings alone (a :class:`~breathless_kit.safety.Report`)."""
        return Report(findings=[f for f in self.findings if isinstance(f, Finding)], source=self.source,
                      profile=self.profile, samples=self.samples, duration=self.duration, omitted=self.omitted)

    @property
    def show_findings(self) -> list:
        """The show-level problems (songs, beat sync, runs of cues)."""
        return [f for f in self.findings if not isinstance(f, Finding)]

    @property
    def cue_of(self) -> list:
        """The cue index (0-based) of each motion finding."""
        return [f.cue for f in self.findings if isinstance(f, Finding)]

    def to_dict(self) -> dict:
        return {"source": self.source, "ok": self.ok, "summary": self.overview, "safety": self.safety.to_dict(),
                "safety_cues": self.cue_of, "show": [problem_dict(f) for f in self.show_findings]}

    def lines(self, all_spans: bool = False) -> list:
        """Readable lines, one per cause, naming the cue and the sheet row."""
        out = []
        plans = self._plans
        for line, f in self.safety.line_items(all_spans):
            if f is None:
                out.append(f"{self.source}: {line.strip()}")
                continue
            cue = plans[f.cue].cue if f.cue is not None and f.cue < len(plans) else None
            where = f"cue {cue.index + 1} {cue.label} (Sequence row {cue.row})" if cue else "show"
            out.append(f"{self.source}: {where}: {line}")
        for f in self.show_findings:
            out.append(f"{self.source}: {f.severity}: {f.hint}")
        return out


def _cue_causes(show):
    def causes(kind, joint, links, mids):
        return [f"cue {show.cue_at(float(t)) + 1}" for t in mids]
    return causes


def _cue_motif_lint(show, k, profile, args=None, tempo_fixed=None, sk=None):
    """``(report, choice)``: the lint (no hints) of cue ``k``'s body as the show would play it with its
    Args changed to ``args`` or its motif's ``tempo_fixed`` set (the sheet's variant, the song's tempo
    or the division of it :func:`~breathless_kit.show.sync.follow_song` then chooses, the fades), and
    that :class:`~breathless_kit.show.sync.TempoChoice` (None when the cue then follows no song);
    ``(None, None)`` when the change cannot be made."""
    import dataclasses

    from ..motion.motif import load_motif
    from ..safety import lint

    plan, sheet_cue = show.plans[k], show.sheet.cues[k]
    mat = sheet_cue.material
    loaded = mat.loaded
    if args is not None:
        if not loaded.source:
            return None, None
        a = {**mat.args, **args}
        loaded = load_motif(loaded.source).variant(speed=a.get("speed", 1.0), amp=a.get("amp", 1.0),
                                                   facing=a.get("facing"), duration=a.get("seconds"), name=mat.name)
        mat = dataclasses.replace(mat, args=a, loaded=loaded)
    if tempo_fixed is not None:
        mat = dataclasses.replace(mat, loaded=dataclasses.replace(loaded, tempo_fixed=tempo_fixed))
    cue = dataclasses.replace(sheet_cue, material=mat)
    grid = show.songs[cue.music][0] if cue.music is not None else None
    cue, choice = follow_song(cue, grid, profile)
    played = dataclasses.replace(plan, cue=cue, tempo=choice)   # as the show plays it
    t = np.arange(int(round(plan.body_duration * show.rate)) + 1) / show.rate
    return lint(t, played.body(t), profile, hints=False, **(sk or {})), choice


def _plays(name: str, choice, song: str) -> str:
    """What a cue in beats with a song plays, for a finding: ``the cue plays hammering at half-time of
    its song (05_hammer_song.wav, 168 BPM ÷ 2 = 84 BPM; the motif is written at 42 BPM)``."""
    own = choice.own_bpm / choice.speed            # the motif file's tempo (the variant's is × speed)
    sp = f" × speed {choice.speed:g}" if choice.speed != 1 else ""
    written = f"the motif is written at {own:g} BPM"
    if choice.division is None:
        return (f"the cue plays {name} at its own tempo ({choice.own_bpm:g} BPM{f'; {written}' if sp else ''}), "
                f"not its song's: following {song} at {choice.song_bpm:.1f} BPM{sp}, half-time or a quarter of "
                f"it would exceed the profile ({choice.exceeded})")
    if choice.division == 1:
        return f"the cue plays {name} at its song's tempo ({song}, {choice.song_bpm:.1f} BPM{sp}; {written})"
    part = {2: "half-time", 4: "a quarter of the tempo"}[choice.division]
    return (f"the cue plays {name} at {part} of its song ({song}, {choice.song_bpm:.1f} BPM{sp} "
            f"÷ {choice.division} = {choice.bpm:.1f} BPM; {written}), because its full tempo would exceed the "
            f"profile ({choice.exceeded})")


def _cue_advice(show, f, profile, memo, sk=None):
    """A motion finding in a cue, advised in the cue's terms: what the cue plays (its song's tempo, half-
    time or a quarter of it, or its own tempo where no division of the song's is safe), and the fixes
    a cue has — ``tempo_fixed: true`` in the motif file (only where the cue follows its song: it then
    keeps its own tempo), its Args ``speed:`` (and what the cue then plays) — each change checked on the
    cue's body as the show would play it. Never ``play --fit``: that is for a trajectory file."""
    import dataclasses

    from ..safety.findings import SLOWABLE_KINDS as SPEED_KINDS   # the profile's speeds and the controller's

    sk = sk or {}
    k = show.cue_at(0.5 * (f.t_start + f.t_end))
    plan = show.plans[k]
    cue, sheet_cue = plan.cue, show.sheet.cues[k]
    f = dataclasses.replace(f, cue=k, field=f"cue {k + 1} {cue.label}", tab="Sequence", row=cue.row)
    m = sheet_cue.material.loaded
    if f.kind not in SPEED_KINDS or m is None or f.follows:
        return f

    def clears(key, **change):
        """``(cleared, choice)``: whether the change clears the finding, and the tempo the cue then plays."""
        from ..core import limits

        if key not in memo and (len(memo) >= limits.MAX_FIX_CHECKS or plan.body_duration > limits.MAX_FIX_SECONDS):
            unchecked.append(key)      # not tried: the budget of checks is spent
            return False, None
        if key not in memo:
            try:
                memo[key] = _cue_motif_lint(show, k, profile, sk=sk, **change)
            except UserError:
                memo[key] = (None, None)
        rep, choice = memo[key]
        return (rep is not None and not any(g.kind == f.kind and g.joint == f.joint and g.near_dancer == f.near_dancer
                                            for g in rep.findings)), choice

    speed = float(sheet_cue.material.args.get("speed", 1.0))
    name = sheet_cue.material.motif
    where = f"Material tab row {sheet_cue.material.row}"
    fixes, change, unchecked = [], None, []
    choice = plan.tempo
    order = {"velocity": 1, "acceleration": 2, "jerk": 3, "tcp_speed": 1, "stopping_distance": 2,
             "torque": 2}.get(f.kind, 1)
    factor = (f.value / f.limit) ** (1.0 / order)   # how much slower the motion must be
    if choice is not None:
        what = f"{f.what}: " + _plays(name, choice, cue.music.name)
        own = choice.own_bpm / choice.speed
        if choice.division is not None:
            ok, _ = clears((k, "fixed"), tempo_fixed=True)
            if ok:
                fixes.append(f"set tempo_fixed: true in {name}'s motif file (the cue then keeps the motif's own "
                             f"tempo, {choice.own_bpm:g} BPM, off the song's beat)")
                change = {"tempo_fixed": True}
        # speeds to try: the one that brings the song's tempo (or the division followed) down to the
        # motif's own, then slower by the finding's factor; each checked as the show would play it
        tries = []
        if choice.division is not None:
            tries.append(math.floor(own * choice.division / choice.song_bpm * 100 + 1e-6) / 100)
        tries += [math.floor(speed / (factor * extra) * 100) / 100 for extra in (1.05, 1.3, 1.8)]
        for z in sorted({z for z in tries if 0.05 <= z < speed}, reverse=True):
            ok, then = clears((k, "speed", z), args={"speed": z})
            if ok:
                plays = f": the cue then {then.note()}" if then is not None else ""
                fixes.append(f"give the cue speed:{z:g} in its Args ({where}; now {speed:g}){plays}")
                change = change or {"Args.speed": z}
                break
    else:
        what = f.what
        for extra in (1.05, 1.3, 1.8):
            z = math.floor(speed / (factor * extra) * 100) / 100
            if z >= 0.05 and clears((k, "speed", z), args={"speed": z})[0]:
                fixes.append(f"give the cue speed:{z:g} in its Args ({where}; now {speed:g})")
                change = {"Args.speed": z}
                break
    from ..core import limits

    if not fixes and unchecked:
        fix = (f"not checked (the lint checks at most {limits.MAX_FIX_CHECKS} changes per show, on cues of at most "
               f"{limits.MAX_FIX_SECONDS:g} s): slow the cue with speed: in its Args, or lint {name}'s motif file alone")
    else:
        fix = " or ".join(fixes) if fixes else (f"no change of the cue's speed the lint tried clears it; "
                                                f"lint {name}'s motif file alone for its fix")
    return dataclasses.replace(f, what=what, fix=fix, change=change)


def _one_speed_per_cue(findings, memo):
    """The speed findings of one cue get the one ``speed:`` (the slowest proposed) when that one,
    already linted, clears them all: one cause, one change."""
    import dataclasses

    by_cue: dict = {}
    for n, f in enumerate(findings):
        if isinstance(f, Finding) and f.change and "Args.speed" in f.change and len(f.change) == 1:
            by_cue.setdefault(f.cue, []).append(n)
    for k, idx in by_cue.items():
        slowest = min(idx, key=lambda n: findings[n].change["Args.speed"])
        rep = memo.get((k, "speed", findings[slowest].change["Args.speed"]), (None, None))[0]
        if rep is None:
            continue
        if all(not any(g.kind == findings[n].kind and g.joint == findings[n].joint for g in rep.findings) for n in idx):
            for n in idx:
                findings[n] = dataclasses.replace(findings[n], fix=findings[slowest].fix, change=findings[slowest].change)
    return findings


def lint_show(show: CompiledShow, profile="stage", chunk_seconds: float = 20.0, safety="stage",
              limit_set="normal", limits=None) -> ShowReport:
    """Lint the whole timeline in chunks (bounded memory) plus the show-level checks; a motion
    finding is one per cue and cause, advised in the cue's terms. ``safety``, ``limit_set``,
    ``limits``: the controller's configuration and limit set (:class:`~breathless_kit.safety.Linter`)."""
    import dataclasses

    from ..safety import lint_chunks

    if safety == "stage" and show.safety is not None:   # the default: the configuration the show was compiled with
        safety = show.safety
    sk = {"safety": safety, "limit_set": limit_set, "limits": limits}
    report = lint_chunks(show.chunks(chunk_seconds), profile=profile, start=show.plans[0].entry[1][0]
                         if show.plans else None, causes=_cue_causes(show), **sk)
    memo: dict = {}
    findings = [_cue_advice(show, f, profile, memo, sk) if show.plans else f for f in report.findings]
    findings = _one_speed_per_cue(findings, memo)
    return ShowReport(findings=order(findings) + list(show.findings), source=show.sheet.source,
                      profile=report.profile, samples=report.samples, duration=report.duration,
                      omitted=report.omitted, overview=show.summary(), _plans=show.plans)


def lint_sheet(path, profile="stage", safety="stage", limit_set="normal") -> ShowReport:
    """``breathless lint SHEET``: load, compile and lint a cue sheet; ``report.ok`` and ``report.lines()``.
    ``safety``: the controller's configuration — the whole timeline kept inside its ``limit_set``
    (normal unless told), its reduced-mode cues checked against its reduced set."""
    show = compile_show(load_sheet(path), profile=profile, safety=safety)
    return lint_show(show, profile=profile, safety=safety, limit_set=limit_set)


def require_clean(report: ShowReport):
    """Strict policy before a show: raise :class:`ShowLintError` listing every blocking finding
    (the report's typed errors; warnings never block)."""
    errors = report.errors
    if errors:
        decide(errors, ShowLintError, limit=40,
               head=f"{report.source}: the show does not pass the strict lint ({len(errors)} problem(s)); "
                    "nothing moved:")


class ShowLintError(UserError):
    """The compiled show breaks the safety profile or a show-level rule."""
