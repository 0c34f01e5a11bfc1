"""Typed findings, the report that collects them, and the policy that decides.

A check never raises: it adds spans to the lint, which groups them into :class:`Finding`
objects of a :class:`Report`. One finding is one *cause*: the spans of one check, one
joint (or link pair) and one part of the motif (a sinusoid term, a key, the path, a cue)
are one finding with their count, the worst value against the limit (with units) and the
first and worst spans; ``spans`` holds every span (``--all`` prints them, ``--json``
always carries them). Findings are ordered by what to fix first (:data:`RANK`): unusable
input, then geometry that no timing can fix, then speed.

A :class:`Finding` is the kit's one :class:`~breathless_kit.problems.Problem`: ``what`` (what
was measured, how much against which limit, when) and ``fix`` (the change that removes it,
verified on a copy of the motif when the lint had one) apart, ``field`` the motif field to
change. :func:`enforce` is the policy — ``"advisory"`` (notebooks: return the report) or
``"strict"`` (before a show or a ``play``: raise :class:`SafetyError` when anything blocks).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..core.errors import UserError
from ..core.problems import Problem

CONTROLLER_SLOWDOWN = ("plane_slowdown", "orientation_slowdown", "joint_range_slowdown")
"""The controller's own slow-down before a safety plane, the tool cone or a joint range (the stream
would lag its timeline; :mod:`.approach`): the speed toward the limit against what the room allows."""
CONTROLLER_KINDS = ("joint_speed", "tool_speed", "elbow_speed", "momentum", "power", "stopping_time",
                    "stopping_distance", "torque") + CONTROLLER_SLOWDOWN
"""The controller's own limits (its safety configuration, less its tolerance) that slowing fixes."""
CONTROLLER_GEOMETRY = ("plane", "tool_orientation", "joint_range", "holding_torque")
"""The controller's limits no timing can fix: a safety plane, the tool's orientation cone, a
joint's configured position range, a torque gravity alone asks of a joint (the pose or the payload)."""

KINDS = ("position", "velocity", "acceleration", "jerk", "tcp_speed", "self_collision", "floor",
         "stand", "dancer_zone", "discontinuity", "stale_samples", "workspace", "singularity") \
    + CONTROLLER_GEOMETRY + CONTROLLER_KINDS

UNITS = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s²", "jerk": "rad/s³",
         "tcp_speed": "m/s", "self_collision": "m", "floor": "m", "stand": "m", "dancer_zone": "m",
         "discontinuity": "rad", "stale_samples": "samples", "workspace": "m", "singularity": "m",
         "joint_speed": "rad/s", "tool_speed": "m/s", "elbow_speed": "m/s", "momentum": "kg·m/s",
         "power": "W", "stopping_time": "s", "stopping_distance": "m", "torque": "N·m",
         "holding_torque": "N·m", "plane": "m", "tool_orientation": "rad", "joint_range": "rad",
         "plane_slowdown": "m/s", "orientation_slowdown": "rad/s", "joint_range_slowdown": "rad/s"}

INPUT_KINDS = ("discontinuity", "stale_samples")
"""Findings about the input itself (where it starts, readings that repeat): fix these first."""
GEOMETRY_KINDS = ("workspace", "singularity", "self_collision", "floor", "stand", "dancer_zone",
                  "position") + CONTROLLER_GEOMETRY
"""Where the arm goes: no timing can fix these."""
SPEED_KINDS = ("velocity", "acceleration", "jerk", "tcp_speed")
"""How fast it goes there (the kit's profile): slowing down fixes these."""
SLOWABLE_KINDS = SPEED_KINDS + CONTROLLER_KINDS
"""Everything slowing down fixes: the profile's speeds and the controller's speed-bound limits."""
RANK = {**{k: 0 for k in INPUT_KINDS}, **{k: 1 for k in GEOMETRY_KINDS}, **{k: 2 for k in SLOWABLE_KINDS}}
"""What to fix first: 0 input, 1 geometry, 2 speed (then by the time of the first span)."""


def span_text(t0: float, t1: float) -> str:
    """``"at 1.20 s"`` or ``"at 1.20–1.56 s"``."""
    if abs(t1 - t0) < 5e-4:
        return f"at {t0:.2f} s"
    return f"at {t0:.2f}–{t1:.2f} s"


@dataclass(frozen=True)
class Finding(Problem):
    """One cause of violations: one check, one joint or link pair, one part of the motif.

    ``value`` is the worst measured value over all its spans and ``limit`` the bound it
    broke, both in :data:`UNITS` of the kind (for distances: the smallest clearance
    between surfaces against the required clearance). ``t_start``/``t_end`` the first span,
    ``worst`` the worst span ``(t_start, t_end)``, ``spans`` every span ``(t_start, t_end,
    value)`` in time order, ``count`` how many. ``joint`` names the joint (joint checks),
    ``links`` the two things that come too close (a link pair, or a link and ``"floor"`` /
    ``"stand"`` / ``"dancer_zone"``). ``near_dancer`` (TCP speed only): the span was held
    to the profile's reduced speed near the dancer zone. ``field`` the part of the motif
    that causes it (``joints.elbow.terms[0]``, ``keyframes[2]``, ``path``), ``follows`` for
    a speed finding that only follows from a geometric one (that one's ``kind``/``field``),
    ``change`` the verified edit the fix names (field path → value), or None.
    """

    source: str = ""
    what: str = ""
    kind: str = ""
    joint: str | None = None
    links: tuple | None = None
    t_start: float = 0.0
    t_end: float = 0.0
    value: float = 0.0
    limit: float = 0.0
    near_dancer: bool = False
    count: int = 1
    worst: tuple | None = None
    spans: tuple = ()
    follows: str | None = None
    change: dict | None = field(default=None, compare=False)
    limit_set: str | None = None
    """A controller limit's set: ``normal``, ``reduced`` or ``rated`` (a joint's rated torque)."""
    detail: tuple | None = field(default=None, compare=False)
    """A slow-down finding's worst sample (:data:`CONTROLLER_SLOWDOWN`): ``(speed toward the limit,
    the most the controller allows there, the most the kit allows, room, braking distance, fastest
    joint rad/s)`` (:func:`~breathless_kit.safety.approach.detail`)."""

    @property
    def unit(self) -> str:
        """The unit of ``value`` and ``limit`` (a wrist or elbow singularity's distance is a sine: none)."""
        if self.kind == "singularity" and self.links and self.links[0] in ("wrist singularity", "elbow singularity"):
            return ""
        return UNITS.get(self.kind, "")

    @property
    def rank(self) -> int:
        return RANK.get(self.kind, 0)

    @property
    def where(self) -> str:
        """``file: field`` (the part of the motif to change) or the file."""
        return ": ".join(x for x in (self.source, self.field) if x)

    def line(self) -> str:
        """The readable line: ``kind: what; fix``."""
        return f"{self.kind}: {self.hint}"

    def each(self) -> list["Finding"]:
        """One finding per span (count 1), for a reader that walks the spans."""
        import dataclasses

        return [dataclasses.replace(self, t_start=a, t_end=b, value=v, count=1, worst=(a, b), spans=((a, b, v),))
                for a, b, v in self.spans]

    def span_lines(self) -> list[str]:
        """Every span, one a line (``--all``)."""
        return [f"{span_text(a, b)}: {v:.3f} {self.unit}" for a, b, v in self.spans]

    def to_dict(self, spans: bool = True) -> dict:
        """Plain data for ``--json`` and logs: every span (``spans=False``: the count, first and
        worst only, for a log line), what and fix apart, the hint whole."""
        d = {"kind": self.kind, "joint": self.joint, "links": list(self.links) if self.links else None,
             "t_start": round(float(self.t_start), 6), "t_end": round(float(self.t_end), 6),
             "value": round(float(self.value), 6), "limit": round(float(self.limit), 6), "unit": self.unit,
             "count": self.count, "worst": [round(float(x), 6) for x in self.worst] if self.worst else None,
             "spans": [[round(float(a), 6), round(float(b), 6), round(float(v), 6)] for a, b, v in self.spans]
             if spans else None,
             "field": self.field, "what": self.what, "fix": self.fix, "hint": self.hint,
             "follows": self.follows, "change": self.change, "severity": self.severity}
        if self.kind == "tcp_speed":
            d["near_dancer"] = self.near_dancer
        if self.limit_set is not None:
            d["limit_set"] = self.limit_set
        if self.detail is not None:
            d["detail"] = dict(zip(("speed", "controller_allows", "kit_allows", "room", "braking_distance",
                                    "fastest_joint"), (round(float(x), 6) for x in self.detail)))
        return d


def _together_line(same) -> str:
    """Findings of one cause and one fix as one line: the first's what, then the others' (their
    measures alone when they are speeds of that cause)."""
    first = same[0]
    kinds = "/".join(dict.fromkeys(f.kind for f in same))
    if first.kind in SPEED_KINDS and all(f.kind in SLOWABLE_KINDS for f in same):
        # the profile's speeds by their measures; a controller limit in its own words (its limit set)
        also = ", ".join(f"{f.kind}{' of ' + f.joint if f.joint and f.joint != first.joint else ''} "
                         f"{f.value:.2f} {f.unit} (limit {f.limit:.2f} {f.unit})" if f.kind in SPEED_KINDS
                         else f.what for f in same[1:])
    else:
        words = [f.what.split(" ") for f in same]
        n = 0                      # the words every what starts with (``path (line)``): said once
        while all(len(w) > n + 1 and w[n] == words[0][n] for w in words):
            n += 1
        also = "; ".join(" ".join(w[n:]) for w in words[1:])
    return f"{kinds}: {first.what}; also {also}; {first.fix}"


def follower_line(found) -> str:
    """``+ 31 finding(s) follow from it (12 self_collision, 6 velocity, …; `--all` lists them)``."""
    kinds: dict = {}
    for f in found:
        kinds[f.kind] = kinds.get(f.kind, 0) + 1
    parts = ", ".join(f"{n} {k}" if n > 1 else k for k, n in kinds.items())
    return f"+ {len(found)} finding(s) follow from it ({parts}; `--all` lists them)"


def problem_dict(p, spans: bool = True) -> dict:
    """Any problem as plain data (a :class:`Finding` with its spans unless ``spans=False``; a show or
    file problem)."""
    if hasattr(p, "to_dict"):
        return p.to_dict(spans)
    return {"kind": p.kind, "severity": p.severity, "cue": p.cue, "row": p.row, "field": p.field,
            "what": p.what, "fix": p.fix, "hint": p.hint, "t_start": p.t_start, "t_end": p.t_end}


def order(findings) -> list:
    """Root cause first: input, geometry, speed (:data:`RANK`); then by the first span."""
    return sorted(findings, key=lambda f: (RANK.get(f.kind, 0) if isinstance(f, Finding) else 0,
                                           f.t_start if f.t_start is not None else -1.0,
                                           f.kind or "", getattr(f, "joint", None) or "",
                                           tuple(getattr(f, "links", None) or ())))


@dataclass
class Report:
    """Everything a lint found, grouped by cause and ordered by what to fix first.

    ``findings`` are :class:`Finding` s (and, for a show, the show's own problems);
    ``omitted`` counts spans beyond the lint's memory cap (never in a normal motif).
    The one report type of the kit: a show's :class:`~breathless_kit.show.compile.ShowReport`
    is one too."""

    findings: list = field(default_factory=list)
    source: str | None = None
    profile: str = "stage"
    samples: int = 0
    duration: float = 0.0
    omitted: int = 0
    controller: str | None = None
    """The controller's configuration and limit set the lint kept inside (``stage normal``), or None."""

    @property
    def errors(self) -> list:
        return [f for f in self.findings if f.severity == "error"]

    @property
    def warnings(self) -> list:
        return [f for f in self.findings if f.severity == "warning"]

    @property
    def ok(self) -> bool:
        return not self.errors

    def kinds(self) -> set[str]:
        return {f.kind for f in self.findings}

    def every(self) -> list:
        """Every span as its own finding (:meth:`Finding.each`), in time order."""
        out = [x for f in self.findings for x in (f.each() if isinstance(f, Finding) else [f])]
        return sorted(out, key=lambda f: f.t_start if f.t_start is not None else -1.0)

    def spans(self) -> int:
        """How many violating spans the findings hold together."""
        return sum(getattr(f, "count", 1) for f in self.findings)

    def to_dict(self) -> dict:
        """``{"path", "ok", "violations": [...]}`` — one file entry of ``breathless lint --json`` (every span)."""
        d = {"path": self.source, "ok": self.ok, "violations": [problem_dict(f) for f in self.findings]}
        if self.omitted:
            d["omitted"] = self.omitted
        return d

    def lines(self, all_spans: bool = False) -> list[str]:
        """One line per cause, root cause first (:meth:`line_items`)."""
        return [text for text, _ in self.line_items(all_spans)]

    def line_items(self, all_spans: bool = False) -> list:
        """``(line, finding)`` pairs. Findings of one cause with one fix (a term too fast in
        velocity, acceleration, jerk and TCP speed) read as one line; a finding that only follows
        from a geometric one is folded under it (one line counting them). With ``all_spans``
        every finding has its own line and every span a line under it (``finding`` None)."""
        out = []
        if all_spans:
            for f in self.findings:
                out.append((f.line() if isinstance(f, Finding) else f"{f.severity}: {f.hint}", f))
                if isinstance(f, Finding) and f.count > 1:
                    out += [(f"    {s}", None) for s in f.span_lines()]
            return out
        followers: dict = {}
        together: dict = {}
        for f in self.findings:
            if not isinstance(f, Finding):
                continue
            if f.follows:
                followers.setdefault(f.follows, []).append(f)
            elif f.fix and f.change:      # (a take's speed findings: one retime, field None)
                together.setdefault((f.field, f.fix), []).append(f)
        done = set()
        for f in self.findings:
            if not isinstance(f, Finding):
                out.append((f"{f.severity}: {f.hint}", f))
                continue
            if f.follows or id(f) in done:
                continue
            same = together.get((f.field, f.fix), [f]) if f.change else [f]
            same = sorted(same, key=lambda g: (KINDS.index(g.kind) if g.kind in KINDS else 99))
            done.update(id(g) for g in same)
            out.append((f.line() if len(same) == 1 else _together_line(same), f))
            follow = [g for m in same if m.links for g in followers.pop(f"{m.kind}:{m.links[0]}", [])]
            if follow:
                out.append(("  " + follower_line(follow), None))
        for rest in followers.values():     # (their cause was not in this report)
            out += [(f.line(), f) for f in rest]
        return out

    def summary(self, all_spans: bool = False) -> str:
        name = self.source or "trajectory"
        if self.ok and not self.findings:
            under = f", controller {self.controller}" if self.controller else ""
            return f"{name}: clean ({self.samples} samples, {self.duration:.1f} s, profile {self.profile}{under})"
        n = len(self.findings)
        spans = self.spans()
        more = f" over {spans} span(s)" if spans > n else ""
        lines = [f"{name}: {n} finding(s){more} (profile {self.profile})"]
        lines += [f"  {x}" for x in self.lines(all_spans)]
        if self.omitted:
            lines.append(f"  … and {self.omitted} more span(s) beyond the lint's memory cap")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


class SafetyError(UserError):
    """A strict lint found something: nothing moves. ``.report`` holds the findings."""

    exit_code = 1

    def __init__(self, report: Report, limit: int = 10):
        lines = [f.line() if isinstance(f, Finding) else f.hint for f in report.errors[:limit]]
        more = len(report.errors) - limit
        if more > 0:
            lines.append(f"… and {more} more")
        super().__init__(f"{report.source or 'trajectory'}: unsafe, nothing moved:\n  " + "\n  ".join(lines))
        self.report = report


def enforce(report: Report, policy: str = "strict") -> Report:
    """Apply a policy: ``strict`` raises :class:`SafetyError` on any blocking finding; ``advisory`` returns."""
    from ..core.problems import decide

    decide(report.findings, lambda _message: SafetyError(report), policy)   # the kit's one policy
    return report
