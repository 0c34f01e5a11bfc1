"""The smallest change that makes a motif pass: ``breathless lint MOTIF --fix -o FIXED.yaml``.

When only speed checks fail (velocity, acceleration, jerk, TCP speed), a uniform time
stretch fixes it: every freq ÷ k and decay ÷ k, duration × k (``Motif.variant(speed=1/k)``).
:func:`fix_motif` finds the smallest such k (to 0.5 %) by bisection on the lint itself,
starting from the lint's own estimate ``(value / limit)^(1/order)``. Anything else
(positions, collisions, the dancer zone) is not a matter of time and is refused.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import UserError
from .lint import lint_motif
from .retime import SPEED_KINDS

_ORDER = {"velocity": 1, "acceleration": 2, "jerk": 3, "tcp_speed": 1}


@dataclass
class MotifFix:
    """The fixed motif, the stretch ``k`` (1 = unchanged), what was done, its clean lint."""

    motif: object
    stretch: float
    change: str
    report: object


def fix_motif(motif, profile="stage", tolerance: float = 0.005, **lint_kw) -> MotifFix:
    report = lint_motif(motif, profile, **lint_kw)
    if report.ok:
        return MotifFix(motif, 1.0, "nothing to fix", report)
    other = [f for f in report.findings if f.kind not in SPEED_KINDS]
    if other:
        raise UserError(f"{motif.source or motif.name}: slowing down cannot fix this:\n  "
                        + "\n  ".join(f.hint for f in other[:10]))
    hi = max((f.value / f.limit) ** (1.0 / _ORDER[f.kind]) for f in report.findings) * 1.02
    while not lint_motif(motif.variant(speed=1.0 / hi), profile, **lint_kw).ok:
        hi *= 1.1
        if hi > 100:
            raise UserError(f"{motif.source or motif.name}: no time stretch up to ×100 makes it pass")
    lo = 1.0
    while hi / lo > 1.0 + tolerance:
        mid = (lo * hi) ** 0.5
        if lint_motif(motif.variant(speed=1.0 / mid), profile, **lint_kw).ok:
            hi = mid
        else:
            lo = mid
    k = round(hi + 5e-4, 3)
    fixed = motif.variant(speed=1.0 / k)
    rep = lint_motif(fixed, profile, **lint_kw)
    if not rep.ok:  # the rounding of k took it back over: one step more
        k = round(k * 1.005, 3)
        fixed = motif.variant(speed=1.0 / k)
        rep = lint_motif(fixed, profile, **lint_kw)
    change = (f"uniform time stretch ×{k:.3f}: every freq and decay ÷ {k:.3f}, "
              f"duration {motif.duration:.2f} → {fixed.duration:.2f} s")
    return MotifFix(fixed, k, change, rep)
