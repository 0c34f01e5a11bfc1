"""Findings grouped by cause, and advice that works: each fix is checked before it is offered.

:func:`group` turns the lint's spans into findings: the spans of one check, one joint (or
link pair) and one *cause* — the sinusoid term that dominates there, the key the motion
is heading for, the path, the cue (:func:`causes`) — are one finding with the count, the
worst value and the first and worst spans. A speed finding whose spans lie at a geometric
one (the joint speeds near a singularity) says it follows from it.

:func:`advise` writes what was found (every number with its unit) and the fix, in the
terms of the motif's kind: a sinusoid term's amp, a key's time or ``ease``, a path's
period, size or centre; ``breathless clean`` only for recordings, ``play … --fit`` for a
trajectory file. A change is offered only once the lint has tried it: the change is
applied to a copy of the motif in memory (its data, re-read by the motif reader), the copy
is linted (without hints) and the finding must be gone; a take (a trajectory file, a
recording) is retimed whole in memory by the tool the fix names (``retime`` as ``play --fit``
does, ``clean``), its output linted, and the fix says what that changed (the stretch). When
no tried change clears it, the fix says so and names what to change by hand. The arithmetic behind the proposals is
the closed form of each motion (a term's n-th derivative is at most amp·|s|ⁿ with
s = −decay + 2πi·freq; a quintic segment's n-th derivative scales as 1/Tⁿ); the check is
the lint itself.
"""
from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from ..arm.controller import RATE
from ..arm.ur5e import JOINT_NAMES
from .findings import CONTROLLER_GEOMETRY, CONTROLLER_KINDS, CONTROLLER_SLOWDOWN, GEOMETRY_KINDS, SPEED_KINDS, UNITS, Finding, order, span_text

_ORDER = {"position": 0, "velocity": 1, "acceleration": 2, "jerk": 3}

# The joints between two capsules: turning them changes that pair's distance.
_LINK_FRAME = {"base_link_inertia": 0, "shoulder_link": 1, "upper_arm_link": 2, "forearm_link": 3,
               "wrist_1_link": 4, "wrist_2_link": 5, "wrist_3_link": 6, "tool0": 6}

EXACT_CAUSES = 2000
"""Spans per check and joint whose cause is computed one by one; the rest take the cause of
the nearest span computed (a hostile motif's millions of spans stay cheap)."""

FIX_TOOL = "`breathless lint MOTIF --fix` finds the smallest change"


# --- the closed forms ---------------------------------------------------------------------

def largest_term(motif, joint: str, order: int, t0: float, t1: float):
    """Index of the term of ``joint`` with the largest |d^order/dt^order| over [t0, t1], or None."""
    terms = motif.joints[joint].terms
    if not terms:
        return None
    t = np.linspace(t0, max(t1, t0 + 1e-6), 64)
    size = [np.abs(term.derivative(t, order)).max() for term in terms]
    return int(np.argmax(size))


def _term_bound(term, order: int) -> float:
    """max over t ≥ 0 of |d^order/dt^order| of a term: amp·|s|^order (s = −decay + 2πi·freq)."""
    return abs(term.amp) * abs(complex(-term.decay, 2 * math.pi * term.freq)) ** order


def _limit(lim, i):
    return float(np.asarray(lim).reshape(-1)[i if np.size(lim) > 1 else 0])


def amp_fit(motif, joint: str, k: int, profile, keys=None) -> float | None:
    """The largest amp of term ``k`` of ``joint`` for which the joint keeps every speed limit
    of ``profile`` whatever the phases: amp·|s|ⁿ + (the keys' peak) + (the other terms'
    bounds) ≤ limitₙ for n = 1, 2, 3 (the triangle inequality, so it is sufficient). None
    when no amp fits (the keys alone, or the other terms, take the whole limit)."""
    i = JOINT_NAMES.index(joint)
    terms = motif.joints[joint].terms
    if keys is None:
        keys = motif.motion.peak_bounds()[:, i] if motif.motion is not None else np.zeros(3)
    fit = abs(terms[k].amp)
    for n, lim in enumerate((profile.velocity, profile.acceleration, profile.jerk), start=1):
        rest = keys[n - 1] + sum(_term_bound(t, n) for m, t in enumerate(terms) if m != k)
        room = _limit(lim, i) - rest
        unit = _term_bound(terms[k], n) / max(abs(terms[k].amp), 1e-300)
        if room <= 0:
            return None
        fit = min(fit, room / unit)
    return float(np.floor(fit * 1000) / 1000)


def layer_amp_fit(motif, joint: str, k: int, profile) -> float | None:
    """:func:`amp_fit` for a keyframe / path motif's ``layers.<joint>.terms[k]``."""
    return amp_fit(motif, joint, k, profile)


def _distance(f, q, stage, profile) -> float:
    """The finding's pair / link clearance (m) at pose ``q`` (6,)."""
    from . import collision as col
    from .geometry import _exact

    q = np.asarray(q, dtype=float).reshape(1, 6)
    if f.kind == "self_collision":
        return float(col.self_distances(q, stage.tool_length, stage.tool_radius)[col.PAIRS.index(tuple(f.links)), 0])
    d = _exact(q, stage.with_dancer_zone(True), profile, True)[f.kind]
    return float(d[col.ENV_LINKS.index(f.links[0]), 0])


def contributing_term(motif, f, stage, profile, tm=None):
    """The motif term whose removal opens the finding's clearance most at ``tm`` (default the
    middle of its worst span): ``(joint, k)``, or None when only offsets put the pose there."""
    if tm is None:
        a, b = f.worst or (f.t_start, f.t_end)
        tm = 0.5 * (a + b)
    q = motif.positions([tm])[0]
    base = _distance(f, q, stage, profile)
    best, gain = None, 1e-6
    for i, j in enumerate(JOINT_NAMES):
        for k, term in enumerate(motif.joints[j].terms):
            q2 = q.copy()
            q2[i] -= float(term.derivative(np.array([tm]), 0)[0])
            g = _distance(f, q2, stage, profile) - base
            if g > gain:
                best, gain = (j, k), g
    return best


def tcp_term(motif, f, stage, tm=None):
    """The motif term whose removal slows the TCP most at ``tm`` (default the middle of the
    finding's worst span): ``(joint, k)``, or None. The TCP velocity is Σ_j ∂p/∂q_j · q̇_j
    (∂p/∂q_j by central differences), and each term adds its own share of q̇_j."""
    from .geometry import tcp_positions

    if tm is None:
        a, b = getattr(f, "worst", None) or (f.t_start, f.t_end)
        tm = 0.5 * (a + b)
    tm = np.array([tm])
    q = motif.positions(tm)[0]
    h = 1e-6
    probe = np.concatenate([q + h * np.eye(6), q - h * np.eye(6)])
    p = tcp_positions(probe, stage.tool_length)
    jac = (p[:6] - p[6:]) / (2 * h)  # row j: ∂p/∂q_j (m/rad)
    v = motif.derivative(tm, 1)[0] @ jac
    best, gain = None, 1e-9
    for i, j in enumerate(JOINT_NAMES):
        for k, term in enumerate(motif.joints[j].terms):
            share = float(term.derivative(tm, 1)[0]) * jac[i]
            g = np.linalg.norm(v) - np.linalg.norm(v - share)
            if g > gain:
                best, gain = (j, k), g
    return best


def contributions(motif, f, order: int, span=None):
    """At the peak of ``span`` (default the finding's worst; the time where the closed-form
    |d^order q_joint| is largest): ``(t_peak, keys, layers, per_term)`` — the key segment's
    derivative, the layers' sum and each layer term's, in the finding's unit."""
    i = JOINT_NAMES.index(f.joint)
    a, b = span or getattr(f, "worst", None) or (f.t_start, f.t_end)
    t = np.linspace(a - 2e-3, b + 2e-3, 257)
    keys = motif.motion.derivative(t, order)[:, i]
    per = np.array([term.derivative(t, order) for term in motif.joints[f.joint].terms])
    p = int(np.argmax(np.abs(keys + per.sum(axis=0))))
    return float(t[p]), float(keys[p]), float(per[:, p].sum()), per[:, p]


def unwind_turns(q_min, q_max, limit) -> int | None:
    """Whole turns k (≠ 0) such that [q_min, q_max] + 2πk lies within ±limit: the smallest |k|,
    or None when no whole turn brings the joint's whole range inside (it spans too much)."""
    for k in sorted(range(-3, 4), key=abs):
        if k and q_min + 2 * math.pi * k >= -limit and q_max + 2 * math.pi * k <= limit:
            return k
    return None


def unwind(q, limit):
    """``(q', turns)``: every joint of ``q`` (N, 6) rad that leaves ±``limit`` (6,) but fits when
    turned by whole turns is turned so (the same physical pose: a revolute joint at q and at
    q + 2π points the same way); ``turns`` (6,) ints, 0 where nothing changed."""
    q = np.array(q, dtype=float, copy=True)
    lim = np.broadcast_to(np.asarray(limit, dtype=float), (6,))
    turns = np.zeros(6, dtype=int)
    for j in range(6):
        lo, hi = float(q[:, j].min()), float(q[:, j].max())
        if lo >= -lim[j] and hi <= lim[j]:
            continue
        k = unwind_turns(lo, hi, lim[j])
        if k is not None:
            q[:, j] += 2 * math.pi * k
            turns[j] = k
    return q, turns


# --- causes -------------------------------------------------------------------------------

def causes(linter, kind, joint, links, mids, spans=None) -> list:
    """The cause of each span (its middle time in ``mids``): a field of the motif
    (``joints.elbow.terms[0]``, ``keyframes[2]``, ``layers.wrist_3.terms[0]``, ``path``), a
    label from ``linter.causes`` (a show: the cue), or None (one cause: a plain trajectory)."""
    mids = np.asarray(mids, dtype=float)
    if linter.causes is not None:
        return list(linter.causes(kind, joint, links, mids))
    motif = linter.motif
    if motif is None:
        return [None] * mids.size
    motion = getattr(motif, "motion", None)
    if motion is not None and getattr(motion, "kind", "") == "path":
        return ["path"] * mids.size
    if motion is not None:
        return _key_causes(motif, motion, kind, joint, mids, spans)
    if kind in ("velocity", "acceleration", "jerk") and joint:
        terms = motif.joints[joint].terms
        if not terms:
            return [f"joints.{joint}"] * mids.size
        order_ = _ORDER[kind]
        size = np.array([np.abs(term.derivative(mids, order_)) for term in terms])
        return [f"joints.{joint}.terms[{k}]" for k in np.argmax(size, axis=0)]
    if kind == "position" and joint:
        return [f"joints.{joint}"] * mids.size
    if kind == "tcp_speed" and linter.stage is not None:
        return _sparse(mids, lambda tm: _term_label(tcp_term(motif, None, linter.stage, tm)))
    return [None] * mids.size


def _term_label(term):
    return None if term is None else f"joints.{term[0]}.terms[{term[1]}]"


def _sparse(mids, fn):
    """``fn(t)`` at each of ``mids``, computed exactly for the first :data:`EXACT_CAUSES`."""
    out = [fn(float(tm)) for tm in mids[:EXACT_CAUSES]]
    if mids.size > EXACT_CAUSES:
        done = mids[:EXACT_CAUSES]
        out += [out[int(np.argmin(np.abs(done - tm)))] for tm in mids[EXACT_CAUSES:]]
    return out


def _key_causes(motif, motion, kind, joint, mids, spans=None):
    """A speed span's cause is the key the motion is heading for (or a layer term); a pose's
    (position, a clearance) is the key it is at: a span that holds a key's time is that key's
    (the one nearest its middle), else the key the motion is heading for."""
    keys = [motion.keys[motion.segment_at(float(tm))].label for tm in mids]
    if kind not in _ORDER or kind == "position":
        if spans is not None:
            at = np.array([k.t for k in motion.keys])
            until = at + np.array([k.hold for k in motion.keys])
            for n, (a, b) in enumerate(np.asarray(spans, dtype=float).reshape(-1, 2)):
                inside = np.flatnonzero((at <= b + 1e-9) & (until >= a - 1e-9))   # at the key or holding it
                if inside.size:
                    keys[n] = motion.keys[int(inside[np.argmin(np.abs(at[inside] - mids[n]))])].label
        return keys
    if kind not in ("velocity", "acceleration", "jerk") or not joint or not motif.joints[joint].terms:
        return keys
    order_ = _ORDER[kind]
    i = JOINT_NAMES.index(joint)
    terms = motif.joints[joint].terms
    key_d = motion.derivative(mids, order_)[:, i]
    per = np.array([term.derivative(mids, order_) for term in terms])
    layer_d = per.sum(axis=0)
    out = []
    for n, (kl, kc, lc) in enumerate(zip(keys, key_d, layer_d)):
        k = int(np.argmax(per[:, n] * np.sign(kc + lc)))
        layer = f"layers.{joint}.terms[{k}]"
        if abs(lc) >= abs(kc) * 1.5:
            out.append(layer)
        elif abs(kc) >= abs(lc) * 1.5:
            out.append(kl)
        else:
            out.append(f"{kl} and {layer}")
    return out


# --- grouping -----------------------------------------------------------------------------

def group(linter, report, relint):
    """Fill ``report.findings`` from ``linter``'s spans: one :class:`Finding` per cause, what
    and fix written (when ``linter.hints``; ``relint`` lints a changed copy of the motif to
    check a fix), root cause first."""
    raw = []
    for (kind, joint, links, limit), lst in linter.spans.spans.items():
        arr = np.array([(s[2], s[3], s[4]) for s in lst], dtype=float).reshape(-1, 3)
        labels = causes(linter, kind, joint, links, 0.5 * (arr[:, 0] + arr[:, 1]), arr[:, :2])
        near = kind == "tcp_speed" and links == ("near_dancer",)
        detail = links if kind in ("tcp_speed", "discontinuity") else None
        limit_set = None
        if kind in CONTROLLER_SLOWDOWN:
            pass                     # links: the plane and point, the cone, the joint range's end
        elif kind in CONTROLLER_KINDS or kind == "holding_torque":
            limit_set, links = links[0], None
        elif kind == "tool_orientation":
            limit_set, links = None, None
        links = links if kind not in ("tcp_speed", "discontinuity") else None
        worse = np.argmin if kind in ("self_collision", "floor", "stand", "dancer_zone") else np.argmax
        for label in dict.fromkeys(labels):
            sel = np.array([lb == label for lb in labels])
            f = _finding(kind, joint, links, limit, arr[sel], worse, label, near)
            if limit_set is not None:
                f = dataclasses.replace(f, limit_set=limit_set)
            if kind in CONTROLLER_SLOWDOWN:
                f = _slowdown_numbers(f, (kind, joint, links, limit), linter.slow_detail)
            raw.append((f, detail))
    motion = getattr(linter.motif, "motion", None)
    if motion is not None and hasattr(motion, "problems"):
        for kind, tag, spans, value, limit in motion.problems():
            arr = np.asarray(spans, dtype=float).reshape(-1, 3)
            raw.append((_finding(kind, None, (tag,), limit, arr, np.argmin, "path", False, value=value), None))
    _mark_follows(raw, getattr(motion, "period", None), getattr(motion, "duration", None))
    findings = [f for f, _ in raw]
    if linter.hints:
        ctx = Context(linter, relint)
        lead = [(f, detail) for f, detail in raw if not f.follows]
        findings = [advise(f, ctx, detail) for f, detail in lead if f.kind not in CONTROLLER_KINDS]
        findings = _one_change_per_cause(findings, ctx)
        findings += [_adopted(f, ctx, findings) or advise(f, ctx, detail)
                     for f, detail in lead if f.kind in CONTROLLER_KINDS]
        findings = _one_change_per_cause(findings, ctx)
        geo = {f"{g.kind}:{g.links[0]}": g for g in findings if g.kind in ("singularity", "workspace")}
        findings += [advise(f, ctx, detail, geo.get(f.follows)) for f, detail in raw if f.follows]
    report.findings = order(findings)
    return report


def _slowdown_numbers(f, key, numbers):
    """A slow-down finding in its units: each span's value the speed toward the limit at its worst
    sample, ``value``/``limit`` the worst span's speed and the most the kit allows there (their ratio
    the span's, :mod:`.approach`), ``detail`` its numbers."""
    spans = tuple((a, b, numbers[(key, a)][1] if (key, a) in numbers else v) for a, b, v in f.spans)
    worst = numbers.get((key, f.worst[0])) if f.worst else None
    if worst is None:
        return dataclasses.replace(f, spans=spans)
    _, speed, _, kit, *_ = worst
    return dataclasses.replace(f, value=speed, limit=kit, spans=spans, detail=worst[1:])


def path_problem_lines(motion) -> list[str]:
    """A path's reach and singularity problems in words (the design notebook's status), one a cause."""
    out = []
    for kind, tag, spans, value, limit in motion.problems():
        arr = np.asarray(spans, dtype=float).reshape(-1, 3)
        out.append(f"{motion.name} {describe(_finding(kind, None, (tag,), limit, arr, np.argmin, 'path', False, value))}")
    return out


def _one_change_per_cause(findings, ctx):
    """Findings of one cause whose verified changes differ only in amount (three periods for the
    velocity, acceleration and jerk of one path) get the one change that clears them all, so the
    motif's one reason reads as one change."""
    by: dict = {}
    for n, f in enumerate(findings):
        if f.change and not f.follows:
            by.setdefault((f.field, tuple(sorted(f.change))), []).append(n)
    for idx in by.values():
        changes = {repr(sorted(findings[n].change.items())): n for n in idx}
        if len(changes) < 2:
            continue
        for n in changes.values():
            ch = findings[n].change
            if all(ctx.clears(findings[m], ch, same_cause=True) for m in idx):
                for m in idx:
                    findings[m] = dataclasses.replace(findings[m], fix=findings[n].fix, change=ch)
                break
    return findings


def _adopted(f, ctx, others):
    """A controller limit's finding with another finding's verified change (a term's amp, a key's
    time) when that change clears it too, or None: one cause, one change (a too-fast key breaks the
    profile's speeds and the controller's tool speed alike). Tried before the controller's own
    stretch, which costs a lint of a slowed copy per try. A finding of one cause (a key, a term)
    takes only that cause's change, and only its own spans must clear (the next key's are its own)."""
    if ctx.motif is None or ctx.show:
        return None
    for g in others:
        if not g.change or g.kind in CONTROLLER_KINDS or g.follows or (f.field and g.field != f.field):
            continue
        if ctx.clears(f, g.change, same_cause=bool(f.field)):
            return dataclasses.replace(f, what=describe(f), field=g.field, fix=g.fix, change=g.change)
    return None


def _finding(kind, joint, links, limit, arr, worse, label, near, value=None) -> Finding:
    arr = arr[np.argsort(arr[:, 0], kind="stable")]
    v = arr[:, 2]
    best = v[int(worse(v))]
    tol = 1e-6 * max(abs(best), 1e-9)   # a periodic motion's equal peaks: the first is the worst
    w = int(np.flatnonzero(np.abs(v - best) <= tol)[0])
    return Finding(kind=kind, joint=joint, links=links, t_start=float(arr[0, 0]), t_end=float(arr[0, 1]),
                   value=float(arr[w, 2] if value is None else value), limit=float(limit), near_dancer=near,
                   count=int(arr.shape[0]), worst=(float(arr[w, 0]), float(arr[w, 1])),
                   spans=tuple(tuple(map(float, row)) for row in arr), field=label)


def _mark_follows(raw, period=None, duration=None):
    """A finding whose every span lies where the path leaves the workspace, meets a singularity
    or jumps (a branch change, the wrap of a path that does not close) follows from that: the IK
    there gives the nearest boundary pose or a sudden change of branch, and the speeds,
    collisions and held poses there are its consequences. Speed spans count within a margin
    (the approach to the singular point: a tenth of the period). The shoulder column's problems
    (out of reach inside it, its singularity, the branch change and the open loop it causes) are
    one zone; the wrist's and the elbow's singularities each their own."""
    geo = [f for f, _ in raw if f.kind in ("singularity", "workspace") and f.links]
    if not geo:
        return
    column = ("workspace", "shoulder singularity", "branch", "open")
    groups = []
    col = sorted((g for g in geo if g.links[0] in column), key=lambda g: column.index(g.links[0]))
    if col:
        groups.append((col[0], col))
    groups += [(g, [g]) for g in geo if g.links[0] not in column]
    margin = max(0.25, 0.1 * period) if period else 0.25
    for n, (f, detail) in enumerate(raw):
        if f.kind in ("singularity", "workspace"):
            continue
        pad = margin if f.kind in SPEED_KINDS else 0.05
        for head, members in groups:
            zones = []
            for g in members:
                if g.links[0] == "open" and period:   # the jump where each period wraps
                    zones += [(k * period - pad, k * period + pad)
                              for k in range(1, int(math.ceil((duration or period) / period)) + 1)]
                else:
                    zones += [(a - pad, b + pad) for a, b, _ in g.spans]
            if all(any(lo <= a and b <= hi for lo, hi in zones) for a, b, _ in f.spans):
                raw[n] = (dataclasses.replace(f, follows=f"{head.kind}:{head.links[0]}"), detail)
                break


# --- advice -------------------------------------------------------------------------------

class Context:
    """What advice needs: the lint's profile, stage, motif, what kind of input, the joints'
    ranges; the verifying lints done so far (one per change, shared by the findings)."""

    def __init__(self, linter, relint):
        self.relint = relint      # the lint of a motif (lint.lint_motif, passed in: the lint imports this module)
        self.profile, self.stage, self.motif = linter.profile, linter.stage, linter.motif
        self.recording = linter.recording
        self.q_min, self.q_max = linter.q_min, linter.q_max
        self.trajectory = getattr(linter, "trajectory", None)   # a plain trajectory's (t, q), or its loader
        self.tools = getattr(linter, "tools", None)             # runs clean / play --fit on it (.takes.try_tool)
        self.show = linter.causes is not None                   # a show's timeline: its cues advise themselves
        self.safety_kw = {"safety": getattr(linter, "safety", None), "limit_set": getattr(linter, "limit_set", "normal"),
                          "limits": getattr(getattr(linter, "controller", None), "limits", None)}
        self.duration = 0.0 if linter.t_first is None else linter.t_last - linter.t_first
        self.samples = linter.n
        self._fit: dict = {}
        self._data = None
        self._checked: dict = {}
        self._edited: dict = {}
        self.unchecked = False    # a change was not tried: the budget of checks was spent

    # -- the motif's data, edited --------------------------------------------------------
    def data(self):
        """The motif as plain data (its file format), or None when that does not reproduce it
        (a variant made in memory): then no change can be tried and none is offered."""
        if self._data is None:
            self._data = False
            from ..motion.motif import MotifError, motif_to_dict, parse_motif

            try:
                data = motif_to_dict(self.motif)
                again = parse_motif(data, source="copy")
                t = np.linspace(0.0, self.motif.duration, 17)
                if np.allclose(again.positions(t), self.motif.positions(t), atol=1e-5):
                    self._data = data
            except (MotifError, ValueError, TypeError, KeyError):
                pass
        return self._data or None

    def edited(self, change: dict):
        """The motif with ``change`` applied (a copy read back by the motif reader), or None when
        the change makes an unusable motif. Made once per change."""
        key = repr(sorted(change.items()))
        if key not in self._edited:
            self._edited[key] = None
            data = self.data()
            if data is not None:
                from ..core.errors import UserError
                from ..motion.motif import parse_motif

                try:
                    self._edited[key] = parse_motif(apply_change(data, change), source="copy")
                except (UserError, ValueError, TypeError, KeyError, IndexError):
                    pass
        return self._edited[key]

    def check(self, change: dict):
        """The lint (no hints) of the motif with ``change`` applied, or None when the change
        makes an unusable motif or the checks' budget is spent (:data:`~breathless_kit.core.limits.MAX_FIX_CHECKS`
        copies, motifs of at most :data:`~breathless_kit.core.limits.MAX_FIX_SECONDS`; then
        ``unchecked`` is set). Done once per change."""
        from ..core import limits

        key = repr(sorted(change.items()))
        if key not in self._checked and (len(self._checked) >= limits.MAX_FIX_CHECKS
                                         or self.motif.duration > limits.MAX_FIX_SECONDS):
            self.unchecked = True
            return None
        if key not in self._checked:
            edited = self.edited(change)
            if edited is None:
                self._checked[key] = None
            else:
                self._checked[key] = self.relint(edited, self.profile, stage=self.stage, hints=False,
                                                 **self.safety_kw)
        return self._checked[key]

    def clears(self, f, change: dict, same_cause=False) -> bool:
        """True when the motif with ``change`` no longer has finding ``f`` (its check on its joint
        or links). ``same_cause``: only the spans of its cause count (a key's finding after the
        key moved); ``"overlap"``: the spans of its cause or any span at the times of ``f``'s (a
        layer lowered: whatever moves the joint there must now keep the limit)."""
        rep = self.check(change)
        if rep is None:
            return False
        for g in rep.findings:
            if g.kind == f.kind and g.joint == f.joint and g.links == f.links and g.near_dancer == f.near_dancer:
                if not same_cause or g.field == f.field or (g.field or "").startswith(f"{f.field} "):
                    return False
                if same_cause == "overlap" and any(a <= d and c <= b for a, b, _ in f.spans for c, d, _ in g.spans):
                    return False
        return True

    # -- a plain trajectory or a recording, retimed --------------------------------------
    def fit(self, tool: str | None = None):
        """The tool a take's fix names (``"clean"``, ``"play --fit"``; default the take's speed tool)
        tried on the whole take in memory by the lint's ``tools``
        (:func:`~breathless_kit.safety.takes.try_tool`, passed in: the tools lint with this module).
        A :class:`~breathless_kit.safety.takes.FitTrial`, or None when it was not tried (no take or
        no tools at hand, a take longer than
        :data:`~breathless_kit.core.limits.MAX_FIT_SECONDS` or with more samples than that at the
        controller's rate, or the budget of checks spent: then
        ``unchecked`` is set). Tried once per file."""
        from ..core import limits

        tool = tool or ("clean" if self.recording else "play --fit")
        if tool not in self._fit:
            if self.trajectory is None or self.tools is None or self.duration > limits.MAX_FIT_SECONDS \
                    or self.samples > limits.MAX_FIT_SECONDS * RATE \
                    or len(self._checked) >= limits.MAX_FIX_CHECKS:
                self._fit[tool] = None
            else:
                self._checked[tool] = None
                self._fit[tool] = self.tools(tool, self.trajectory, self.profile, self.stage, **self.safety_kw)
        if self._fit[tool] is None:
            self.unchecked = True
        return self._fit[tool]

    def first(self, f, candidates, same_cause=False, pre=None):
        """The first ``(change, text)`` of ``candidates`` that clears ``f``, or None. ``pre``
        (edited motif → bool) skips, before any lint, a candidate that cannot work."""
        for change, text in candidates:
            if not change:
                continue
            if pre is not None:
                m = self.edited(change)
                if m is None or not pre(m):
                    continue
            if self.clears(f, change, same_cause):
                return change, text
        return None


def apply_change(data: dict, change: dict) -> dict:
    """A deep copy of motif ``data`` with each ``field path → value`` set (``joints.elbow.terms[0].amp``,
    ``keyframes[3].t``, ``path.centre``, ``tempo_fixed``)."""
    import copy

    out = copy.deepcopy(data)
    for path, value in change.items():
        parts = [p for p in re.split(r"\.|\[(\d+)\]", path) if p]
        node = out
        for a, b in zip(parts[:-1], parts[1:]):
            key = int(a) if a.isdigit() else a
            if isinstance(node, dict) and key not in node:
                node[key] = [] if b.isdigit() else {}
            node = node[key]
        last = parts[-1]
        node[int(last) if last.isdigit() else last] = value
    return out


def _when(f) -> str:
    first = span_text(f.t_start, f.t_end)
    if f.count == 1:
        return first
    worst = span_text(*f.worst) if f.worst else first
    if f.kind == "workspace" or (f.value == 0 and f.limit == 0):   # nothing measured: no worst
        return f"in {f.count} spans, first {first}"
    if worst == first:
        return f"in {f.count} spans, first and worst {first}"
    return f"in {f.count} spans, first {first}, worst {worst}"


def _num(x, unit, digits=2) -> str:
    return f"{x:.{digits}f} {unit}"


def describe(f) -> str:
    """What was found: the measure against the limit, with units, and when."""
    u = UNITS.get(f.kind, "")
    k = f.kind
    if k in ("velocity", "acceleration", "jerk"):
        return f"{f.joint} reaches {_num(f.value, u)} (limit {_num(f.limit, u)}) {_when(f)}"
    if k == "position":
        return f"{f.joint} reaches {_num(f.value, u)} (limit ±{_num(f.limit, u)}) {_when(f)}"
    if k == "tcp_speed":
        near = " near the dancer zone" if f.near_dancer else ""
        return f"the TCP reaches {_num(f.value, u)}{near} (limit {_num(f.limit, u)}) {_when(f)}"
    if k == "self_collision":
        a, b = f.links
        return f"{a} and {b} come within {_num(f.value, 'm', 3)} (need {_num(f.limit, 'm', 3)}) {_when(f)}"
    if k in ("floor", "stand"):
        return f"{f.links[0]} comes within {_num(f.value, 'm', 3)} of the {k} (need {_num(f.limit, 'm', 3)}) {_when(f)}"
    if k == "dancer_zone":
        return f"{f.links[0]} enters the dancer zone {_when(f)}"
    if k == "workspace":
        return f"leaves the reachable workspace {_when(f)}"
    if k == "singularity":
        tag = f.links[0] if f.links else "singularity"
        if tag == "branch":
            return f"changes IK branch (the joints jump) {_when(f)}"
        if tag == "open":
            return "does not come back to its start pose after one period (the IK changes branch on the way)"
        if tag == "shoulder singularity":
            return (f"crosses the {tag}, {f.value:.3f} m from it (keep {f.limit:.3f} m away) "
                    f"{_when(f)}")
        return (f"crosses the {tag}, sine of the angle {f.value:.3f} (keep {f.limit:.3f} away) "
                f"{_when(f)}")
    if k == "stale_samples":
        return f"the same reading repeats up to {f.value:.0f} samples in a row {_when(f)} while the arm moves"
    if k in CONTROLLER_KINDS or k in CONTROLLER_GEOMETRY:
        return describe_controller(f)
    return f"{k} {_when(f)}"


_CONTROLLER_NAMES = {"joint_speed": "speed", "tool_speed": "the tool's speed", "elbow_speed": "the elbow's speed",
                     "momentum": "the robot's momentum", "power": "the robot's power",
                     "stopping_time": "the stopping time", "stopping_distance": "the stopping distance",
                     "torque": "torque"}


def describe_controller(f) -> str:
    """A controller limit's finding in words: the limit set, the value with its unit against the
    configured limit less the controller's tolerance, the span."""
    u = UNITS.get(f.kind, "")
    if f.kind == "holding_torque":
        return (f"{f.joint} must hold {_num(f.value, u, 1)} against gravity alone (rated {_num(f.limit, u, 0)}) "
                f"{_when(f)}")
    if f.kind == "torque":
        return f"{f.joint} torque reaches {_num(f.value, u, 1)} (rated {_num(f.limit, u, 0)}) {_when(f)}"
    if f.kind == "plane":
        name, who = f.links
        return (f"the {who} is {abs(f.value) * 1000:.0f} mm {'beyond' if f.value > 0 else 'inside'} safety plane "
                f"{name!r} (the kit keeps {abs(f.limit) * 1000:.0f} mm inside it, the controller's tolerance) {_when(f)}")
    if f.kind == "joint_range":
        above = f.links == ("above",)
        angle, bound = (f.value, f.limit) if above else (-f.value, -f.limit)
        return (f"{f.joint} reaches {math.degrees(angle):.1f}°, {'above' if above else 'below'} its configured "
                f"position range (the kit keeps within {math.degrees(bound):.1f}°: the range less 5°) {_when(f)}")
    if f.kind in CONTROLLER_SLOWDOWN:
        return describe_slowdown(f)
    if f.kind == "tool_orientation":
        return (f"the tool points {math.degrees(f.value):.1f}° from the cone's axis (the kit keeps within "
                f"{math.degrees(f.limit):.1f}°: the cone less 3°) {_when(f)}")
    from ..arm.safety_config import TOLERANCE

    name = _CONTROLLER_NAMES[f.kind]
    who = f"{f.joint} {name}" if f.joint else name
    tol = TOLERANCE["joint_speed" if f.kind == "joint_speed" else "speed" if f.kind.endswith("speed") else f.kind]
    digits = 3 if u in ("s", "m") else 2
    return (f"{who} reaches {_num(f.value, u, digits)} (the controller's {f.limit_set} limit "
            f"{_num(f.limit + tol, u, digits)} less its tolerance {_num(tol, u, digits)}: {_num(f.limit, u, digits)}) "
            f"{_when(f)}")


def describe_slowdown(f) -> str:
    """A slow-down finding in words: what heads for which limit how fast, with how much room; what a
    protective stop from there needs; the most the room allows (the controller's, the kit's)."""
    from .approach import MARGIN

    if f.kind == "plane_slowdown":
        name, who = f.links
        what = f"the {who} heads for safety plane {name!r}"
        size = lambda x: f"{x * 1000:.0f} mm"                      # noqa: E731
        fast = lambda x: f"{x:.3f} m/s"                            # noqa: E731
    else:
        if f.kind == "orientation_slowdown":
            what = "the tool axis turns toward the edge of its cone"
        else:
            what = f"{f.joint} heads for the {'upper' if f.links == ('above',) else 'lower'} end of its configured range"
        size = lambda x: f"{math.degrees(x):.1f}°"                 # noqa: E731
        fast = lambda x: f"{math.degrees(x):.1f} °/s"              # noqa: E731
    if f.detail is None:                      # (a span beyond the memory cap)
        return f"{what} faster than the controller lets it brake short of it {_when(f)}"
    speed, ctrl, kit, room, braking, w = f.detail
    return (f"{what} at {fast(speed)} with {size(room)} to go {_when(f)}: a protective stop from there "
            f"(the fastest joint {w:.2f} rad/s) needs {size(braking)}, so the controller slows the arm down "
            f"(the stream lags its timeline) above {fast(ctrl)}; the kit keeps {MARGIN:.0%} under it, "
            f"{fast(kit)}")


def advise(f, ctx, detail=None, cause=None) -> Finding:
    """``f`` with ``what``, ``fix`` and the verified ``change`` written; ``cause`` the geometric
    finding a speed finding follows from (already advised)."""
    ctx.unchecked = False
    what, fix, change, *field = _advice(f, ctx, detail)
    if change is None and ctx.unchecked and ctx.motif is None:
        from ..core import limits

        why = (f"the lint retimes takes of at most {limits.MAX_FIT_SECONDS:g} s to check it"
               if ctx.trajectory is not None and ctx.tools is not None
               else "this lint was not given the take and the tools to try it: `breathless lint FILE` does")
        fix = f"{fix}; not checked ({why})"
    elif change is None and ctx.unchecked:
        from ..core import limits

        fix = (f"not checked (the lint checks at most {limits.MAX_FIX_CHECKS} changes per file, on motifs of at most "
               f"{limits.MAX_FIX_SECONDS:g} s): change it by hand"
               + ("; `breathless lint MOTIF --fix` for speed" if f.kind in SPEED_KINDS else ""))
    if field:
        f = dataclasses.replace(f, field=field[0])
    if f.follows:
        geo, tag = f.follows.split(":", 1)
        where = f"the {tag}" if geo == "singularity" and tag not in ("open", "branch") else \
            ("the edge of the workspace" if geo == "workspace" else "the branch change")
        what = f"{what}, at {where}"
        fix = f"this follows from the {geo} finding: fix that first"
        if cause is not None and cause.change and ctx.clears(f, cause.change):
            fix += " (its fix removes this too)"
            change = cause.change
    return dataclasses.replace(f, what=what, fix=fix, change=change)


def _advice(f, ctx, detail):
    what = describe(f)
    k = f.kind
    motif = ctx.motif
    if k == "discontinuity":
        if detail and detail[0] == "velocity":
            return (f"{f.joint} starts {f.value:.3f} rad/s away from the current velocity (limit {f.limit:.3f} rad/s)",
                    "start with a safe transition (safety.transition)", None)
        return (f"the first sample of {f.joint} is {f.value:.3f} rad from the current pose (limit {f.limit:.3f} rad)",
                "start with a safe transition (safety.transition / Robot.move_to)", None)
    if k == "stale_samples":
        return what, "run `breathless clean` on the recording (it drops the repeats)", None
    if k in CONTROLLER_GEOMETRY:
        return (what, _controller_geometry_fix(f), None)
    if k in CONTROLLER_KINDS and motif is not None:
        if f.follows:              # advise() writes the geometry's fix over it: no stretch to try
            return what, "", None
        return (what, *_controller_stretch(f, ctx))
    if motif is None:
        return (what, *_trajectory_fix(f, ctx))
    motion = getattr(motif, "motion", None)
    if motion is not None and getattr(motion, "kind", "") == "path":
        return _path_advice(f, ctx, what, motion)
    if motion is not None:
        return _keys_advice(f, ctx, what, motion)
    return _sinusoid_advice(f, ctx, what)


def _controller_geometry_fix(f) -> str:
    """What no timing can fix in the controller's limits: refused, never retimed."""
    if f.kind == "holding_torque":
        return ("slowing cannot fix it (gravity does not fall with speed): hold the arm less far out there "
                "(fold the elbow, lift the shoulder), or lighten the payload")
    if f.kind == "plane":
        return "slowing cannot fix it: keep the arm on the allowed side there (change the pose), or move the plane on the pendant"
    if f.kind == "joint_range":
        return (f"slowing cannot fix it: keep {f.joint} inside its range there (change the pose), or widen the "
                "joint's position range on the pendant")
    return "slowing cannot fix it: turn the wrist so the tool stays within the cone, or widen it on the pendant"


_STRETCH_ORDER = {"joint_speed": 1, "tool_speed": 1, "elbow_speed": 1, "momentum": 1, "power": 1,
                  "stopping_time": 1, "stopping_distance": 2, "torque": 2,
                  **{k: 1 for k in CONTROLLER_SLOWDOWN}}
"""How each controller quantity falls with a time stretch ×k (≈ 1/kⁿ; power's gravity share ∝ 1/k)."""


def _controller_stretch(f, ctx):
    """``(fix, change)`` for a controller limit of a motif: the uniform time stretch that clears it
    (``--fix``'s, :func:`~.fix.stretched`), as the edit of every field it changes (freqs, key
    times, tempo, period, duration), tried on a copy like any change; ``--fix`` finds the smallest."""
    from ..core import limits

    if ctx.show:
        return "", None            # a cue's speed: is written by the show's lint
    data = ctx.data()
    if data is None or ctx.motif.duration > limits.MAX_FIX_SECONDS:
        ctx.unchecked = True
        return FIX_TOOL, None
    from ..motion.motif import motif_to_dict

    k0 = max(f.value / max(f.limit, 1e-9), 1.0) ** (1.0 / _STRETCH_ORDER[f.kind])
    for extra in (1.02, 1.15, 1.5, 2.5):
        k = math.ceil(k0 * extra * 100) / 100
        try:
            change = _leaf_changes(data, motif_to_dict(stretched(ctx.motif, k)))
        except (ValueError, TypeError, KeyError):
            continue
        if change and ctx.clears(f, change):
            return (f"slow the motif down ×{k:.2f} (checked: that stretch clears it; "
                    f"{', '.join(sorted(change))}); {FIX_TOOL}"), change
    return _not_found("slowing the whole motif down up to ×" f"{math.ceil(k0 * 2.5 * 100) / 100:.2f}"), None


def _beat_timed(motif) -> bool:
    """Whether anything in ``motif`` counts in beats of its tempo (terms, keys or a path)."""
    if motif.tempo is None:
        return False
    return motif.uses_beats or any(t.beats is not None for m in motif.joints.values() for t in m.terms)


def stretched(motif, k: float):
    """The uniform time stretch ×k; a tempo nothing counts in is left as written."""
    import dataclasses

    fixed = motif.variant(speed=1.0 / k)
    return fixed if _beat_timed(motif) else dataclasses.replace(fixed, tempo=motif.tempo)


def _leaf_changes(a, b, path="") -> dict:
    """The ``field path → value`` edits (:func:`apply_change`'s paths) that turn data ``a`` into ``b``."""
    out = {}
    if isinstance(a, dict) and isinstance(b, dict):
        for key in b:
            sub = f"{path}.{key}" if path else str(key)
            if key not in a:
                out[sub] = b[key]
            elif a[key] != b[key]:
                out.update(_leaf_changes(a[key], b[key], sub))
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and path:
        for i, (x, y) in enumerate(zip(a, b)):
            if x != y:
                out.update(_leaf_changes(x, y, f"{path}[{i}]"))
        return out
    return {path: b} if path else {}


def _trajectory_fix(f, ctx):
    """``(fix, change)`` for a plain trajectory or a recording: the speed fixes (``play … --fit``,
    ``breathless clean``) and a recording's unwinding are tried on the take (:meth:`Context.fit`)."""
    k = f.kind
    if k == "position":
        j = JOINT_NAMES.index(f.joint)
        turns = unwind_turns(float(ctx.q_min[j]), float(ctx.q_max[j]), f.limit)
        if turns is not None:
            lo, hi = ctx.q_min[j] + 2 * math.pi * turns, ctx.q_max[j] + 2 * math.pi * turns
            turned = (f"{f.joint} points the same way turned by {'+' if turns > 0 else '−'}{abs(turns)}×2π over the "
                      f"whole take ({lo:.2f}…{hi:.2f} rad, within ±{f.limit:.2f} rad)")
            return _fit_words(f, ctx, f"{turned}: `breathless clean` unwinds it", "clean")
        span = span_text(f.t_start, f.t_end).replace("at ", "")
        who = "the dancer moved" if ctx.recording else "the trajectory takes"
        return (f"re-teach: {who} {f.joint} past its range at {span} (it spans "
                f"{ctx.q_min[j]:.2f}…{ctx.q_max[j]:.2f} rad, more than a turn fits within ±{f.limit:.2f} rad)"), None
    if k in SPEED_KINDS or k in CONTROLLER_KINDS:
        if ctx.show:
            return "", None        # a cue's own terms (tempo, speed:) are written by the show's lint
        words = ("`breathless clean` slows the recording only where needed" if ctx.recording
                 else "`breathless play … --fit` slows it only where needed")
        return _fit_words(f, ctx, words)
    if k == "self_collision":
        return "change the pose there (the joints between those links)", None
    if k in ("floor", "stand"):
        return "lift the arm (shoulder_lift) or fold the elbow less", None
    if k == "dancer_zone":
        return ("turn shoulder_pan away from stage right or reach less; for a planned-contact section lift the zone "
                "(Stage(dancer_zone_active=False))"), None
    return "", None


def _fit_words(f, ctx, words, tool=None):
    """``(fix, change)``: ``words`` (naming ``tool``; default the take's speed tool) with what the
    tool did to the take, when it was tried and clears ``f``; else why it does not."""
    trial = ctx.fit(tool)
    if trial is None:
        return words, None          # (advise says "not checked": the take was too long or not at hand)
    if trial.refused:
        what = ", ".join(trial.refused)
        return (f"{words} once the {what} finding(s) are fixed (not checked: it refuses them now, slowing "
                "cannot cure them)"), None
    if trial.error:
        return _not_found(f"{'`breathless clean`' if trial.tool == 'clean' else '`play … --fit`'}: {trial.error}"), None
    if not trial.clears(f):
        return _not_found("retiming the whole take"), None
    info = trial.info
    if f.kind == "position":
        did = "checked: its output is within range"
    elif info.spans:
        did = (f"checked: {len(info.spans)} span(s) slowed, ×{max(s.factor for s in info.spans):.2f} at most, the "
               f"take {info.added:+.2f} s (×{info.stretch:.3f}); its output lints clean of this")
    else:
        did = "checked: its output lints clean of this"
    return f"{words} ({did})", trial.change()


def _not_found(tried: str) -> str:
    return f"no single change the lint tried clears it ({tried}): change it by hand"


def _round_down(x, step=0.001):
    return float(math.floor(x / step) * step)


def _term_candidates(f, ctx, joint, k, prefix="joints"):
    """Amps for term k of joint that the closed form says fit (then smaller), as changes."""
    motif, profile = ctx.motif, ctx.profile
    term = motif.joints[joint].terms[k]
    field = f"{prefix}.{joint}.terms[{k}].amp"
    amps = []
    fit = amp_fit(motif, joint, k, profile)
    if fit is not None and fit < abs(term.amp):
        amps.append(fit)
    if f.kind == "tcp_speed" or f.kind in GEOMETRY_KINDS:
        ratio = f.limit / f.value if f.kind == "tcp_speed" and f.value > 0 else 0.5
        amps += [abs(term.amp) * ratio * 0.95, abs(term.amp) * ratio * 0.7, abs(term.amp) * 0.5,
                 abs(term.amp) * 0.25]
    elif fit is not None:
        amps += [fit * 0.8, fit * 0.6]
    out = []
    for a in dict.fromkeys(_round_down(a) for a in amps if a >= 0):
        if a >= abs(term.amp):
            continue
        new = math.copysign(a, term.amp)
        out.append(({field: new}, f"set {field} to {new:g} rad (from {term.amp:g} rad)"))
    return out


def _sinusoid_advice(f, ctx, what):
    motif, k = ctx.motif, f.kind
    if k in ("velocity", "acceleration", "jerk"):
        m = re.match(r"joints\.(\w+)\.terms\[(\d+)\]$", f.field or "")
        if not m:
            return what, f"joints.{f.joint} has no terms here; check the transition into this motif", None
        j, t = m.group(1), int(m.group(2))
        hit = ctx.first(f, _term_candidates(f, ctx, j, t))
        if hit:
            return what, f"{hit[1]}; {FIX_TOOL}", hit[0]
        return what, _not_found(f"lower amps of {f.field}"), None
    if k == "tcp_speed":
        if f.near_dancer:
            return what, "move slower near the dancer (stage right), or face away from her", None
        term = tcp_term(motif, f, ctx.stage)
        if term is None:
            return what, "lower the amps or freqs of the joints that move the tool most (shoulder_lift, elbow)", None
        j, t = term
        f = dataclasses.replace(f, field=f"joints.{j}.terms[{t}]")
        what += f" (joints.{j}.terms[{t}] moves the tool most there)"
        hit = ctx.first(f, _term_candidates(f, ctx, j, t))
        if hit:
            return what, f"{hit[1]}; {FIX_TOOL}", hit[0]
        return what, _not_found(f"lower amps of joints.{j}.terms[{t}]"), None
    if k == "position":
        j = f.joint
        jm = motif.joints[j]
        reach = sum(abs(t.amp) for t in jm.terms)
        cands = []
        room = f.limit - reach - 0.02
        if room > 0 and abs(jm.offset) > room:
            new = round(math.copysign(room, jm.offset), 3) - (motif.facing if j == "shoulder_pan" else 0.0)
            cands.append(({f"joints.{j}.offset": new}, f"set joints.{j}.offset to {new:g} rad (from "
                           f"{jm.offset - (motif.facing if j == 'shoulder_pan' else 0.0):g} rad)"))
        if jm.terms:
            big = int(np.argmax([abs(t.amp) for t in jm.terms]))
            over = f.value - f.limit + 0.02
            amp = jm.terms[big].amp
            if abs(amp) > over:
                new = round(math.copysign(abs(amp) - over, amp), 3)
                cands.append(({f"joints.{j}.terms[{big}].amp": new},
                              f"set joints.{j}.terms[{big}].amp to {new:g} rad (from {amp:g} rad)"))
        f = dataclasses.replace(f, field=f"joints.{j}")
        hit = ctx.first(f, cands)
        if hit:
            return what, hit[1], hit[0]
        return what, _not_found(f"moving joints.{j}.offset inward"), None
    if k in ("self_collision", "floor", "stand", "dancer_zone"):
        term = contributing_term(motif, f, ctx.stage, ctx.profile)
        zone = ("; for a planned-contact section lift the zone (Stage(dancer_zone_active=False))"
                if k == "dancer_zone" else "")
        if term is None:
            joints = ", ".join(f"joints.{j}.offset" for j in JOINT_NAMES if j in motif.explicit) or "the offsets"
            return what, f"the offsets put the pose there: change {joints}{zone}", None
        j, t = term
        hit = ctx.first(f, _term_candidates(f, ctx, j, t))
        if hit:
            return what + f" (joints.{j}.terms[{t}] moves the pose there most)", f"{hit[1]}{zone}", hit[0], \
                f"joints.{j}.terms[{t}]"
        return what, _not_found(f"lower amps of joints.{j}.terms[{t}]") + zone, None
    return what, "", None


# --- keyframes ----------------------------------------------------------------------------

def _key_index(label: str) -> int | None:
    m = re.match(r"keyframes\[(\d+)\]", label or "")
    return int(m.group(1)) if m else None


def shift_keys(data: dict, index: int, seconds: float, tempo) -> tuple[dict, str]:
    """The change that gives key ``index`` ``seconds`` more: it and every later key move later
    (a beat key by whole half-beats), the duration grows the same. ``(change, words)``."""
    keys = data.get("keyframes") or []
    change, words = {}, ""
    beats = None
    if tempo:
        beats = math.ceil(seconds * tempo / 60.0 * 2) / 2
    for i in range(index, len(keys)):
        spec = keys[i]
        if "beat" in spec and beats is not None:
            from ..motion.expr import parse_number

            new = parse_number(spec["beat"]) + beats
            change[f"keyframes[{i}].beat"] = new
            if i == index:
                words = f"beat: {spec['beat']} → {new:g}"
        elif "t" in spec:
            from ..motion.expr import parse_number

            new = round(parse_number(spec["t"]) + seconds, 3)
            change[f"keyframes[{i}].t"] = new
            if i == index:
                words = f"t: {spec['t']} → {new:g} s"
    if "duration" in data:
        extra = beats * 60.0 / tempo if (beats is not None and any("beat" in k for k in keys[index:])) else seconds
        change["duration"] = math.ceil((float(data["duration"]) + max(extra, seconds)) * 1e6 - 1e-3) / 1e6
    return change, words


def _keys_advice(f, ctx, what, motion):
    motif, k = ctx.motif, f.kind
    label = f.field or ""
    i = _key_index(label)
    layer = re.search(r"layers\.(\w+)\.terms\[(\d+)\]", label)
    key = motion.keys[i] if i is not None else None
    where = f"{label}: " if label else ""
    if key is not None and f.joint in key.unwrapped:
        near, chosen = key.unwrapped[f.joint]
        what += (f" (the nearest IK solution of {key.label} would put {f.joint} at {near:.2f} rad, beyond its "
                 f"±{ctx.profile.position[JOINT_NAMES.index(f.joint)]:.2f} rad range, so it turns to {chosen:.2f} rad)")
    if k in ("velocity", "acceleration", "jerk", "tcp_speed") and not f.near_dancer:
        parts, change = [], {}
        if layer and k != "tcp_speed":
            j, t = layer.group(1), int(layer.group(2))
            _, key_c, layer_c, _ = contributions(motif, f, _ORDER[k])
            u = UNITS[k]
            a, b = f.worst or (f.t_start, f.t_end)
            who = motion.keys[motion.segment_at(0.5 * (a + b))].label
            what += f" ({abs(key_c):.2f} {u} from {who}, {abs(layer_c):.2f} {u} from the layers)"
            hit = ctx.first(f, _term_candidates(f, ctx, j, t, prefix="layers"), same_cause="overlap")
            if hit:
                parts.append(hit[1])
                change = hit[0]
        if key is not None:
            more = _more_time(f, ctx, motion, key)
            data = ctx.data()
            if data is not None:
                cands = []
                for m in (more, more * 1.6, more * 2.5):
                    sec = math.ceil(m * 10) / 10
                    ch, words = shift_keys(data, key.index, sec, motif.tempo)
                    cands.append((ch, f"give {key.label} {sec:.1f} s more ({words}; the keys after it move "
                                      "as much later)"))
                hit = ctx.first(f, cands, same_cause=True)
                if hit:
                    parts.append(hit[1])
                    change = change or hit[0]
                if key.ease == "smooth" and 0 < key.index < len(motion.keys) - 1:
                    ease = {f"keyframes[{key.index}].ease": "through"}
                    if ctx.clears(f, ease, same_cause=True):
                        parts.append(f"set {key.label}.ease: through")
                        change = change or ease
        if parts:
            step = "; a step cut needs that time before the key" if key is not None and key.ease == "step" else ""
            return f"{where}{what}", " or ".join(parts) + step, change
        tried = "giving the key more time" if key is not None else "lower amps of the layer"
        return f"{where}{what}", _not_found(tried), None
    if k == "tcp_speed":
        return f"{where}{what}", "move slower near the dancer (stage right), or face away from her", None
    if k == "position" and key is not None:
        fix, change = _key_position_fix(f, ctx, key)
        return f"{where}{what}", fix, change
    if f.links and key is not None:
        cands = _key_pose_candidates(ctx, motion, key)
        hit = ctx.first(f, cands, same_cause=True)
        if hit:
            return f"{where}{what}", hit[1], hit[0]
        tried = "moving each of the key's joints back towards the key before" if cands else "nothing: a tool pose"
        return f"{where}{what}", _not_found(tried) + f"; change the pose of {label} or of the keys around it", None
    if f.links:
        return f"{where}{what}", "change the poses there", None
    return f"{where}{what}", "", None


def _key_pose_candidates(ctx, motion, key):
    """Changes that move one joint of a ``joints:`` key back towards the key before it (¼, ½,
    ¾ and all the way), the smallest first."""
    data = ctx.data()
    spec = key.spec
    if data is None or "joints" not in spec or not isinstance(spec["joints"], dict):
        return []
    before = motion.keys[key.index - 1].q if key.index > 0 else motion.keys[0].q
    out = []
    for alpha in (0.75, 0.5, 0.25, 0.0):
        for j in spec["joints"]:
            if j not in JOINT_NAMES:
                continue
            i = JOINT_NAMES.index(j)
            off = ctx.motif.facing if j == "shoulder_pan" else 0.0
            now = float(key.q[i]) - off
            new = round(float(before[i] - off + alpha * (key.q[i] - before[i])), 3)
            if abs(new - now) < 1e-3:
                continue
            out.append(({f"keyframes[{key.index}].joints.{j}": new},
                        f"set keyframes[{key.index}].joints.{j} to {new:g} rad (from {now:.4g} rad)"))
    return out


def _more_time(f, ctx, motion, key) -> float:
    """Seconds more the key's segment needs (its n-th derivative scales as 1/Tⁿ)."""
    i = key.index
    prev_dep = motion.keys[i - 1].t + motion.keys[i - 1].hold if i > 0 else 0.0
    arrive = key.t if (i > 0 or not motion.loop) else motion.duration
    if i == 0 and motion.loop:
        prev_dep = motion.keys[-1].t + motion.keys[-1].hold
    span = max(arrive - prev_dep, 1e-9)
    if f.kind == "tcp_speed":
        factor = f.value / f.limit
    else:
        a, b = f.worst or (f.t_start, f.t_end)
        factor = _stretch(motion, 0.5 * (a + b), ctx.profile, f, _ORDER[f.kind])
    return max(span * (factor - 1.0) * 1.02, 0.05)


def _stretch(motion, t: float, profile, f, order: int) -> float:
    """How much longer the key segment at t must be for velocity, acceleration and jerk to fit
    (a quintic's n-th derivative scales as 1/Tⁿ)."""
    from ..motion.keyframes import Piecewise

    factor = (f.value / f.limit) ** (1.0 / order)
    b = motion.curve.breaks
    k = int(np.clip(np.searchsorted(b, t, side="right") - 1, 0, b.size - 2))
    piece = Piecewise(b[k:k + 2], motion.curve.coef[k:k + 1]).peaks(256)
    for n, lim in enumerate((profile.velocity, profile.acceleration, profile.jerk)):
        factor = max(factor, float(np.max((piece[n] / lim) ** (1.0 / (n + 1)))))
    return factor


def _key_position_fix(f, ctx, key):
    """``(fix, change)`` for a key that puts a joint beyond its range: the same direction a whole
    turn nearer, when that is within the range and clears it; else what to change."""
    spec = key.spec
    j = f.joint
    if "tcp" in spec or ("pose" in spec and "tcp" in ctx.motif.motion.poses.get(spec["pose"], {})):
        return (f"no IK solution of this tool pose keeps {j} within ±{f.limit:.2f} rad next to the key before: "
                "change the key's xyz or rpy, or the keys before it"), None
    q = float(key.q[JOINT_NAMES.index(j)])
    turns = unwind_turns(q, q, f.limit)
    if turns is not None:
        new = q + 2 * math.pi * turns - (ctx.motif.facing if j == "shoulder_pan" else 0.0)
        if "pose" in spec:
            field = f"poses.{spec['pose']}.joints.{j}"
            data = ctx.data()
            if data is not None and isinstance(data.get("poses", {}).get(spec["pose"]), dict) \
                    and "joints" not in data["poses"][spec["pose"]]:
                field = f"poses.{spec['pose']}.{j}"
        else:
            field = f"keyframes[{key.index}].joints.{j}"
        change = {field: round(new, 4)}
        f2 = dataclasses.replace(f, field=key.label)
        if ctx.clears(f2, change, same_cause=True):
            return (f"set {field} to {new:.4g} rad: the same direction, {abs(turns)} turn(s) "
                    f"{'more' if turns > 0 else 'less'}"), change
    return f"change {j} in {key.label} to within ±{f.limit:.2f} rad", None


# --- paths --------------------------------------------------------------------------------

def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.2f}" for x in v) + "]"


def _path_geometry_clear(tags):
    """A pre-check: the edited path has none of the reference problems ``tags``."""
    def pre(m):
        return not any(tag in tags for _, tag, _, _, _ in m.motion.problems())
    return pre


def _path_centre_moves(motion, spec, dirs, steps):
    from ..motion.expr import parse_number

    c = [parse_number(x) for x in spec.get("centre", spec.get("center"))]
    key = "path.centre" if "centre" in spec else "path.center"
    out = []
    for d in steps:
        for u in dirs:
            new = [round(float(c[i] + d * u[i]), 3) + 0.0 for i in range(3)]
            out.append(({key: new}, f"move {key} to {_fmt(new)} m (from {_fmt(c)} m)"))
    return out


def _horizontal_away(motion, spec):
    """Directions (in the file's frame) that take the path away from the base axis."""
    from ..motion.expr import parse_number

    c = np.array([parse_number(x) for x in spec.get("centre", spec.get("center"))], dtype=float)
    r = np.hypot(c[0], c[1])
    if r > 0.02:
        radial = np.array([c[0] / r, c[1] / r, 0.0])
        return [radial]
    u = np.array([motion.u[0], motion.u[1], 0.0])
    perp = np.array([-u[1], u[0], 0.0]) if np.linalg.norm(u) > 0.1 else np.array([1.0, 0.0, 0.0])
    perp /= np.linalg.norm(perp)
    return [np.array([1.0, 0.0, 0.0]), perp, -perp] if abs(perp[0]) < 0.9 else [perp * np.sign(perp[0] or 1)]


def _size_candidates(spec, factors):
    size = spec.get("size")
    out = []
    for k in factors:
        if isinstance(size, list):
            new = [round(float(x) * k, 3) for x in size]
        else:
            new = round(float(size) * k, 3)
        out.append(({"path.size": new}, f"set path.size to {new} m (from {size} m)"))
    return out


def _path_advice(f, ctx, what, motion):
    data = ctx.data()
    spec = (data or {}).get("path", {})
    name = motion.name
    what = f"{name} {what}" if f.kind in ("workspace", "singularity") else f"{name}: {what}"
    if f.follows:
        return what, "", None
    if data is None:
        return what, "change the path's period, size or centre", None
    k = f.kind
    if k in SPEED_KINDS and not f.near_dancer:
        factor = f.value / f.limit if k == "tcp_speed" else (f.value / f.limit) ** (1.0 / _ORDER[k])
        if factor > 10:
            return what, (f"{factor:.0f}× too fast for any tempo: the joints jump there (look at the path's "
                          "geometry at that time: a singularity or a branch change)"), None
        cands = []
        for extra in (1.05, 1.4, 2.0):
            if "beats" in spec:
                b = float(spec["beats"])
                new = float(math.ceil(b * factor * extra))
                cands.append(({"path.beats": new}, f"set path.beats to {new:g} (from {b:g}; a longer period)"))
            else:
                p = float(motion.period)
                new = math.ceil(p * factor * extra * 10) / 10
                cands.append(({"path.period": new}, f"set path.period to {new:g} s (from {p:g} s)"))
        cands += _size_candidates(spec, (0.7, 0.5))
        hit = ctx.first(f, cands)
        if hit:
            return what, hit[1], hit[0]
        return what, _not_found("a longer period, a smaller size"), None
    if k == "tcp_speed":
        return what, "move slower near the dancer (stage right), or face away from her", None
    tag = f.links[0] if f.links else None
    column = {"workspace", "open", "branch", "shoulder singularity"}
    if k == "workspace":
        towards = [-np.array([*motion.centre_xyz[:2], 0.0]) / max(np.hypot(*motion.centre_xyz[:2]), 1e-9)]
        shrink = _size_candidates(spec, (0.8, 0.6, 0.4, 0.25))
        closer = _path_centre_moves(motion, spec, towards, (0.1, 0.2, 0.3)) if np.hypot(*motion.centre_xyz[:2]) > 0.05 \
            else []
        away = _path_centre_moves(motion, spec, _horizontal_away(motion, spec), (0.1, 0.15, 0.2, 0.25, 0.3, 0.4))
        near_axis = np.hypot(*motion.centre_xyz[:2]) < 0.3
        cands = away + shrink + closer if near_axis else shrink + closer + away
        hit = ctx.first(f, cands, pre=_path_geometry_clear(column))
        if hit:
            return what, hit[1], hit[0]
        return what, _not_found("a smaller size, the centre closer to the shoulder or off the base axis"), None
    if k == "singularity" or k == "position":
        if tag == "wrist singularity":
            from ..motion.expr import parse_number
            from ..arm.ik import rpy_of

            base = ([parse_number(x) for x in spec["rpy"]] if "rpy" in spec else list(rpy_of(motion.R0)))
            cands = []
            for d in (0.2, -0.2, 0.4, -0.4):
                new = [round(base[0], 4), round(base[1] + d, 4), round(base[2], 4)]
                cands.append(({"path.rpy": new}, f"tilt the tool: set path.rpy to {_fmt(new)} rad "
                                                 f"(from {_fmt(base)} rad)"))
        elif tag == "elbow singularity":
            cands = _size_candidates(spec, (0.7, 0.5)) + _path_centre_moves(
                motion, spec, [-np.array([*motion.centre_xyz[:2], 0.0]) / max(np.hypot(*motion.centre_xyz[:2]), 1e-9)],
                (0.1, 0.2))
        else:   # the shoulder column, a branch change, a path that does not close, a joint wound past its range
            cands = _path_centre_moves(motion, spec, _horizontal_away(motion, spec),
                                       (0.1, 0.15, 0.2, 0.25, 0.3, 0.4))
        pre = _path_geometry_clear(column | {tag}) if k == "singularity" else None
        hit = ctx.first(f, cands, pre=pre)
        if hit:
            return what, hit[1], hit[0]
        if k == "position":
            return what, (f"the path turns {f.joint} past ±{f.limit:.2f} rad (its range): move the path off the "
                          "base axis so the joint need not wind"), None
        return what, _not_found("moving the centre, tilting the tool"), None
    if f.links:
        if k in ("floor", "stand"):
            cands = _path_centre_moves(motion, spec, [np.array([0.0, 0.0, 1.0])], (0.05, 0.1, 0.15, 0.25))
        elif k == "dancer_zone":
            cands = _path_centre_moves(motion, spec, [np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])],
                                       (0.1, 0.2, 0.3))
        else:
            cands = _size_candidates(spec, (0.7, 0.5)) + _path_centre_moves(
                motion, spec, [np.array([0.0, 0.0, 1.0])], (0.1, 0.2))
        cands += _size_candidates(spec, (0.6, 0.4))
        hit = ctx.first(f, cands)
        if hit:
            return what, hit[1], hit[0]
        return what, _not_found("moving the centre, a smaller size"), None
    return what, "", None


__all__ = ["group", "advise", "causes", "describe", "apply_change", "amp_fit", "layer_amp_fit", "largest_term",
           "tcp_term", "contributing_term", "contributions", "unwind", "unwind_turns", "Context"]
