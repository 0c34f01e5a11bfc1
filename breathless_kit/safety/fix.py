"""The smallest change that makes a motif pass: ``breathless lint MOTIF --fix -o FIXED.yaml``.

When only speed checks fail (velocity, acceleration, jerk, TCP speed, and the controller's
limits that fall with speed: joint, tool and elbow speed, momentum, power, stopping time and
distance, torque beyond what gravity alone asks, the slow-down before a plane, the tool cone or a
joint range), two changes can fix it, and
:func:`fix_motif` writes the smaller (a controller limit names no one term: the stretch):

- a uniform time stretch ×k: every freq ÷ k and decay ÷ k, duration × k
  (``Motif.variant(speed=1/k)``) — the motion's shape is kept, its tempo slows;
- the amplitude of the one term the lint's hints name (the term with the largest
  contribution, :func:`~breathless_kit.safety.hints.largest_term` /
  :func:`~breathless_kit.safety.hints.tcp_term`) × a — the tempo is kept, that gesture
  gets smaller. Only when every speed finding names the same term.

Both are found (to 0.1 %) by bisection on the lint itself. The size of a change is the
largest relative change of a number in the motif file: k − 1 for the stretch (every
freq), 1 − a for the amplitude; the smaller is written, and the message says which.
Anything else (positions, collisions, the dancer zone) is not a matter of speed and is
refused with the lint's hints. :func:`fix_update` is notebook 03's slider callback.

The stretch means something different in each kind of motif, and the message says what
it changed there: sinusoid terms (and ``layers:``) in Hz get freq and decay ÷ k;
keyframes with ``t:`` get every key time and hold × k; ``beat:`` keys, ``beats`` terms and
``path.beats`` keep their beats and the motif's ``tempo`` ÷ k; a path with ``period`` gets
period × k; ``duration`` × k always. The verdict is the file's: :func:`write_fixed` writes
the motif beside the target, reads it back as ``breathless lint`` reads it (numbers
rounded as written), lints that, and moves it into place only when clean — "clean" is
never said of a motion the file does not hold. :func:`fix_motif` already chooses k on
the motif as written (:func:`as_written`), a step more when the file's rounding takes it
back over.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import MotifError, UserError
from .hints import _beat_timed, stretched
from .lint import lint_motif
from .retime import RetimeRefused, refusals

_ORDER = {"velocity": 1, "acceleration": 2, "jerk": 3, "tcp_speed": 1}
_STRETCH_ORDER = {**_ORDER, "joint_speed": 1, "tool_speed": 1, "elbow_speed": 1, "momentum": 1, "power": 1,
                  "stopping_time": 1, "stopping_distance": 2, "torque": 2,
                  "plane_slowdown": 1, "orientation_slowdown": 1, "joint_range_slowdown": 1}
"""How each slowable quantity falls with a stretch ×k (≈ 1/kⁿ): the first guess of the search."""


@dataclass
class MotifFix:
    """The fixed motif, the stretch ``k`` (1 = unchanged), what was done, its clean lint."""

    motif: object
    stretch: float
    change: str
    report: object
    amplitude: float = 1.0
    """The named term's amplitude factor (1 when the fix is a stretch)."""
    term: tuple | None = None
    reasons: tuple = ()
    """Why: each finding of the motif as given, ``"momentum 24.1 kg·m/s (limit 22 kg·m/s, normal)"``."""

    @property
    def why(self) -> str:
        return "; ".join(self.reasons)


def _bisect(ok, lo, hi, tolerance):
    """The smallest x in (lo, hi] with ``ok(x)`` (``ok(hi)`` true, ``ok`` monotone), to ``tolerance``."""
    while hi / lo > 1.0 + tolerance:
        mid = (lo * hi) ** 0.5
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


def named_terms(motif, report, profile="stage", stage=None):
    """The motif terms ``(joint, k)`` the speed findings' hints name (None where none is named)."""
    from .hints import largest_term, tcp_term
    from ..arm.stage import get_stage

    names = set()
    for f in report.findings:
        if f.kind == "tcp_speed":
            names.add(tcp_term(motif, f, get_stage(stage)))
        elif f.kind not in _ORDER:      # a controller limit: the whole arm's motion, no one term
            names.add(None)
        elif f.kind in _ORDER:
            k = largest_term(motif, f.joint, _ORDER[f.kind], f.t_start, f.t_end)
            names.add(None if k is None else (f.joint, k))
    return names


def _scaled_term(motif, joint, k, a):
    from .views import edit

    return edit(motif, {f"joints.{joint}.terms[{k}].amp": motif.joints[joint].terms[k].amp * a})


def fix_motif(motif, profile="stage", tolerance: float = 0.001, **lint_kw) -> MotifFix:
    """The smaller of a uniform time stretch and one named term's amplitude that makes
    ``motif`` lint clean; raises :class:`~breathless_kit.safety.retime.RetimeRefused` (its
    ``.report`` the lint's findings) for what slowing cannot fix."""
    report = lint_motif(motif, profile, **lint_kw)
    if report.ok:
        return MotifFix(motif, 1.0, "nothing to fix", report)
    if refusals(report).findings:
        raise RetimeRefused(refusals(report))
    reasons = tuple(dict.fromkeys(
        f"{f.kind}{' ' + f.joint if f.joint else ''} {f.value:.3g} {f.unit} (limit {f.limit:.3g} {f.unit}"
        f"{', ' + f.limit_set if f.limit_set else ''})" for f in report.findings))
    fixed = _fix_motif(motif, profile, tolerance, report, lint_kw)
    return dataclasses.replace(fixed, reasons=reasons) if fixed.stretch != 1.0 or fixed.amplitude != 1.0 else fixed


def _fix_motif(motif, profile, tolerance, report, lint_kw) -> MotifFix:
    hi = max(max(f.value / f.limit, 1.0) ** (1.0 / _STRETCH_ORDER[f.kind]) for f in report.findings) * 1.02
    quick = {**lint_kw, "hints": False}   # the search needs the verdict alone, not the advice
    while not lint_motif(stretched(motif, hi), profile, **quick).ok:
        hi *= 1.1
        if hi > 100:
            return MotifFix(motif, hi, "no time stretch up to ×100 makes it pass", report)
    hi = _bisect(lambda k: lint_motif(stretched(motif, k), profile, **quick).ok, 1.0, hi, tolerance)
    terms = named_terms(motif, report, profile, lint_kw.get("stage"))
    if len(terms) == 1 and None not in terms:
        (joint, i), = terms
        ok = lambda inv: lint_motif(_scaled_term(motif, joint, i, 1.0 / inv), profile, **quick).ok  # noqa: E731
        a_min = 2.0 - hi  # an amplitude change as big as the stretch: 1 - a = k - 1
        if a_min > 0.05 and ok(1.0 / a_min):
            inv = _bisect(ok, 1.0, 1.0 / a_min, tolerance)
            a = np.floor((1.0 / inv) * 10000) / 10000
            fixed = as_written(_scaled_term(motif, joint, i, a))
            rep = lint_motif(fixed, profile, **lint_kw)
            if rep.ok and 1.0 - a < hi - 1.0:
                amp = motif.joints[joint].terms[i].amp
                part = "layers" if getattr(motif, "motion", None) is not None else "joints"
                change = (f"amplitude of {part}.{joint}.terms[{i}] × {a:.4f} ({amp:.4g} → {amp * a:.4g} rad), "
                          f"a smaller change than slowing the whole motif ×{hi:.3f}")
                return MotifFix(fixed, 1.0, change, rep, amplitude=a, term=(joint, i))
    k = round(hi + 5e-4, 3)
    for _ in range(4):  # the rounding of k (or of the file's numbers) took it back over: a step more
        if _beat_timed(motif):  # a tempo the file writes exactly (0.01 BPM): the file's times are these
            k = motif.tempo / (math.floor(motif.tempo / k * 100) / 100)
        try:
            fixed = as_written(stretched(motif, k))
        except MotifError as e:   # cannot happen by design; if it does, it is the fix's failure to report
            return MotifFix(motif, k, f"the stretched motif does not read back ({e})", report)
        rep = lint_motif(fixed, profile, **lint_kw)
        if rep.ok:
            break
        k = round(k * 1.005 + 5e-4, 3)
    return MotifFix(fixed, k, describe_stretch(motif, fixed, k), rep)


def as_written(motif):
    """``motif`` as ``breathless lint`` will read it back from the file :func:`save_motif` writes
    (its numbers rounded as written); the source name is kept."""
    from ..motion.motif import dump_motif, parse_motif
    from ..core.safeyaml import load_yaml

    name = motif.source or motif.name
    return parse_motif(load_yaml(dump_motif(motif), source=str(name)), source=motif.source)


def describe_stretch(motif, fixed, k: float) -> str:
    """What a uniform time stretch ×k changed, in the terms of this kind of motif."""
    parts, by_beat = [], []
    terms = [t for m in motif.joints.values() for t in m.terms]
    hz = [t for t in terms if t.beats is None or motif.tempo is None]
    layers = motif.motion is not None
    if hz:
        decay = " and decay" if any(t.decay for t in hz) else ""
        parts.append(f"every {'layer ' if layers else ''}freq{decay} ÷ {k:.3f}")
    if len(hz) < len(terms):
        by_beat.append("layers in beats" if layers else "terms in beats")
    motion = motif.motion
    if motion is not None and motion.kind == "keyframes":
        n_t = sum("t" in key.spec for key in motion.keys)
        n_beat = len(motion.keys) - n_t
        holds = sum(key.hold > 0 for key in motion.keys)
        if n_t:
            parts.insert(0, f"{n_t} key time(s) (t:) × {k:.3f}")
        if holds:
            parts.append(f"{holds} hold(s) × {k:.3f}")
        if n_beat:
            by_beat.insert(0, f"{n_beat} key(s) by beat:")
    elif motion is not None and motion.kind == "path":
        if "period" in motion.spec:
            parts.insert(0, f"path.period {motion.period:g} → {fixed.motion.period:g} s")
        else:
            by_beat.insert(0, f"path.beats {motion.spec['beats']}")
    if by_beat and motif.tempo:
        parts.insert(0, f"tempo {motif.tempo:.4g} → {fixed.tempo:.4g} BPM ({', '.join(by_beat)} kept)")
    parts.append(f"duration {motif.duration:.2f} → {fixed.duration:.2f} s")
    return f"uniform time stretch ×{k:.3f}: " + ", ".join(parts)


def write_fixed(fix: MotifFix, out, profile="stage", **lint_kw):
    """Write ``fix.motif`` to ``out`` only if the file, read back as ``breathless lint`` reads it,
    lints clean; returns that lint (``out`` untouched otherwise)."""
    from pathlib import Path

    from ..core.errors import MotifError
    from ..core.files import write_verified
    from ..motion.motif import load_motif, save_motif

    out = Path(out)

    def verify(tmp):
        try:
            back = load_motif(tmp)
        except MotifError as e:  # the file does not read back: say so as the file's verdict
            raise UserError(f"{out}: the fixed motif does not read back ({e}); nothing written") from None
        return lint_motif(back, profile, source=str(out), **lint_kw)

    return write_verified(out, lambda tmp: save_motif(fix.motif, tmp), verify)


def fix_update(motif, changes: dict, stretch: float = 1.0, profile="stage"):
    """Notebook 03's slider callback (pure): edit ``motif`` by ``changes`` (field → value, as
    the hints name them), stretch its time ×``stretch`` (what ``--fix`` writes), lint it.
    Returns ``(motif, report, text)``; ``text`` is the one-line verdict the cell shows."""
    from .views import edit

    if not stretch >= 1.0:
        raise ValueError(f"stretch must be at least 1, got {stretch}")
    fixed = edit(motif, changes).variant(speed=1.0 / stretch) if stretch != 1.0 else edit(motif, changes)
    report = lint_motif(fixed, profile, source=f"{motif.name} (edited)")
    what = ", ".join(f"{k.split('.', 1)[1]} = {v:g}" for k, v in changes.items())
    head = f"{what}, time ×{stretch:.2f}: "
    if report.ok:
        return fixed, report, head + f"clean (profile {report.profile})"
    kinds = sorted(report.kinds())
    return fixed, report, (head + f"{len(report.findings)} finding(s) — {', '.join(kinds)}\n  "
                           + report.findings[0].hint)
