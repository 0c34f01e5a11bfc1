"""Retime, don't refuse: slow a trajectory down exactly where a speed-dependent check fails.

``retime(t, q, profile=..., stage=...) -> (t2, q2, info)`` keeps the geometric path in
joint space (the same poses in the same order) and changes only *when* each pose is
reached. Checks that slowing can fix: joint velocity, acceleration, jerk, TCP speed and
the reduced TCP speed near the dancer zone. Checks it cannot fix — position limits,
self-collision, floor, stand, the dancer zone itself, stale samples — are refused with
the lint's own messages (:class:`RetimeRefused`, a :class:`SafetyError`), and nothing
is produced.

Method (and why)
----------------
The output is ``q2(τ) = Q(s(τ))``: ``Q`` the input path (input time ``s``), ``s(τ)`` a
smooth, monotone time law with rate ``r = ds/dτ ≤ 1``. ``r = 1`` everywhere except in
*dips*: around each span where a check fails, ``r`` falls to ``1/K`` over a blend, holds
``1/K`` (a constant local stretch ``K``) over the span and rises back to 1. Blends are
quintic smoothsteps in *output* time (``r``, ``r'``, ``r''`` continuous), so the time law
is C³, the warp adds no jerk steps, and its own contribution to the jerk
(``Q'·r''`` ≤ ``Q'·5.8·(1 - 1/K)/T²``) stays bounded for any ``K``; each blend lasts at most
``max_blend`` (0.5 s) of output time; the law is in closed form both ways. Outside a dip
plus its blends the output *is* the input shifted by a whole number of samples: ``K`` is
rounded up so that each dip adds an integer number of sample periods, and those samples
are copied, not interpolated — the dancer's rhythm survives exactly. Inside, poses come from the cubic B-spline through
the input samples (C², so finite-difference jerk of the output stays the path's own).

``K`` starts from the lint's own scaling (velocity ∝ 1/K, acceleration ∝ 1/K², jerk
∝ 1/K³, TCP speed ∝ 1/K) with a planning margin; the result is then checked with the
same finite differences the lint uses (against the limits × 0.995, room for a file's
rounding), and wherever a sample still fails (a blend that adds ``Q'·r''`` jerk, say) the
need there is raised to the local stretch times the excess and the dips rebuilt — spans
grow outward until the blends sit where the motion is slow enough. One constant factor per
span is a choice: each span reads as "this passage ×1.09", and the benchmark shows its
cost against the time-optimal law inside the spans (about 1.1×). A final full lint of the
output is part of the result (``info.report``).

Why not toppra alone: toppra (time-optimal path parameterisation by reachability) is
the field's standard for velocity and acceleration limits and gives the shortest time
along the path, but its time law has acceleration steps (unbounded jerk), it moves every
part of the path (the rhythm of the parts that were already safe is lost) and its
output must be re-sampled anyway. Here the fastest time is a *reference*:
``benchmarks/bench_safety.py`` compares the retimed duration with toppra's time-optimal
duration under velocity and acceleration limits alone on the same paths and reports
the ratios: inside the slowed spans (the same path speed at their edges) and over whole
passages (far above 1 there, since toppra also speeds up everything that was safe).
toppra 0.6 installs from PyPI on Python 3.11 with numpy 2 (``environment.txt``).

``rest=True`` (what :func:`breathless_kit.safety.clean` asks for) also brings both ends
to rest along the path: the time law's rate rises from 0 with a quintic smoothstep over
a ramp sized from the end speed and is checked like the rest, so a recording cut
mid-motion starts and ends still without leaving its recorded path.

Memory: the input, the output and an index map of the output (8 bytes per sample) plus
64 k-sample working blocks (an hour at 500 Hz: about 45 MB beyond the output itself).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..arm.controller import RATE
from ..core.errors import TrajectoryError
from ..arm.ur5e import JOINT_NAMES
from .controller_limits import STRETCH_CODES, ControllerCheck, get_safety
from .findings import SLOWABLE_KINDS, Report, SafetyError
from .geometry import tcp_positions
from ..arm.profiles import get_profile
from ..arm.stage import get_stage

SPEED_KINDS = ("velocity", "acceleration", "jerk", "tcp_speed")
"""Lint kinds that slowing down fixes."""

PLAN = 0.97
"""Dips are planned against the limits times this; the result is checked against ``CHECK``."""
CHECK = 0.995
"""Every retimed sample keeps within the limits times this (room for a file's rounding)."""
BLOCK = 65536
PAD = 3  # samples each finding is widened by (the finite-difference stencil)
MAX_ROUNDS = 40

_LIMITS = tuple(f"{kind} {j}" for kind in ("velocity", "acceleration", "jerk") for j in JOINT_NAMES) + (
    "tcp_speed", "tcp_speed near the dancer", "rest ramp") + tuple(f"controller {c}" for c in STRETCH_CODES)
_CONTROLLER_CODE = 21
"""Codes from here on are the controller's limits (:data:`~.controller_limits.STRETCH_CODES`)."""


class RetimeRefused(SafetyError):
    """A check that slowing down cannot fix failed; ``.report`` holds those findings."""


@dataclass(frozen=True)
class Span:
    """One slowed span. Times in seconds: ``t_in_*`` on the input's clock, ``t_out_*`` on the
    output's; the blends (at most ``max_blend`` each) lie just outside. ``factor``: the local
    stretch (output duration / input duration inside the span); ``limit``: what drove it,
    e.g. ``"velocity elbow"``, ``"jerk wrist_1"``, ``"tcp_speed near the dancer"``."""

    t_in_start: float
    t_in_end: float
    t_out_start: float
    t_out_end: float
    factor: float
    limit: str
    blend_in: float
    blend_out: float
    offset_before: float = 0.0
    """Output time minus input time before the span's blend (the shift of everything before it)."""
    offset_after: float = 0.0
    """The same after it: the timeline after the span is shifted by this much."""

    def to_dict(self) -> dict:
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in self.__dict__.items()}

    def __str__(self) -> str:
        return (f"{self.t_in_start:.2f}–{self.t_in_end:.2f} s ×{self.factor:.2f} ({self.limit}) "
                f"→ {self.t_out_start:.2f}–{self.t_out_end:.2f} s")


@dataclass
class RetimeInfo:
    """What :func:`retime` did: durations (s), ``stretch`` = output / input duration,
    ``added`` = extra seconds, the slowed ``spans``, the rest ramps (s) and the output's lint."""

    duration_in: float
    duration_out: float
    spans: list[Span] = field(default_factory=list)
    ramp_in: float = 0.0
    ramp_out: float = 0.0
    rounds: int = 0
    report: Report | None = None

    @property
    def stretch(self) -> float:
        return self.duration_out / self.duration_in if self.duration_in > 0 else 1.0

    @property
    def added(self) -> float:
        return self.duration_out - self.duration_in

    def to_dict(self) -> dict:
        return {"stretch": round(self.stretch, 6), "added_s": round(self.added, 6),
                "duration_in": round(self.duration_in, 6), "duration_out": round(self.duration_out, 6),
                "ramp_in": round(self.ramp_in, 6), "ramp_out": round(self.ramp_out, 6),
                "spans": [s.to_dict() for s in self.spans]}

    def lines(self) -> list[str]:
        if not self.spans:
            head = f"timing kept, nothing slowed ({self.duration_in:.2f} s in, {self.duration_out:.2f} s out)"
        else:
            head = (f"slowed {len(self.spans)} span(s): stretch ×{self.stretch:.3f} "
                    f"(+{self.added:.2f} s, {self.duration_in:.2f} → {self.duration_out:.2f} s)")
        out = [head] + [f"  {s}" for s in self.spans]
        if self.ramp_in or self.ramp_out:
            out.append(f"  at rest at both ends: ramps {self.ramp_in:.2f} s in / {self.ramp_out:.2f} s out")
        return out

    def summary(self) -> str:
        return "\n".join(self.lines())


# --- the checks, as a required stretch per sample ---------------------------------------------
def _limit_arrays(profile, scale):
    p = profile
    return (p.velocity * scale, p.acceleration * scale, p.jerk * scale,
            p.tcp_speed * scale, p.tcp_speed_near_dancer * scale)


def _needs_block(q, dt, lims, stage, steps=None, controller=None, scale=PLAN):
    """Per sample of ``q`` (n, 6): the stretch the speed checks ask for (≤ 1 means it passes)
    and the code of the driving limit (index into ``_LIMITS``). Each finite difference is
    charged to every sample of its stencil. ``steps``: per order ``(m, tol)`` of
    :func:`~breathless_kit.safety.lint.stencils` (the input's rounding; default sample to sample)."""
    from .lint import _wide_difference

    n = q.shape[0]
    need = np.zeros(n)
    code = np.zeros(n, dtype=np.int16)
    for order in (1, 2, 3):
        m, tol = steps[order - 1] if steps else (1, 0.0)
        if n <= order * m:
            break
        d = _wide_difference(q, order, m)
        ratio = np.maximum(np.abs(d) - tol, 0.0) / (lims[order - 1] * (m * dt) ** order)
        j = np.argmax(ratio, axis=1)
        k = ratio[np.arange(ratio.shape[0]), j] ** (1.0 / order)
        c = (order - 1) * 6 + j
        for shift in range(order * m + 1):
            sl = slice(shift, shift + k.size)
            better = k > need[sl]
            need[sl] = np.where(better, k, need[sl])
            code[sl] = np.where(better, c, code[sl])
    if n >= 2:
        p = tcp_positions(q.astype(np.float32), stage.tool_length).astype(float)
        speed = np.sqrt(np.einsum("ij,ij->i", np.diff(p, axis=0), np.diff(p, axis=0))) / dt
        slow = stage.slow_box
        inside = slow.contains(p)
        near = inside[1:] | inside[:-1]
        lim = np.where(near, lims[4], lims[3])
        k = speed / lim
        c = np.where(near, 19, 18)
        for shift in (0, 1):
            sl = slice(shift, shift + k.size)
            better = k > need[sl]
            need[sl] = np.where(better, k, need[sl])
            code[sl] = np.where(better, c, code[sl])
    if controller is not None and n >= 3:   # the controller's limits, on central differences
        from .approach import has_geometry, need as approach_need

        qd = np.gradient(q, dt, axis=0, edge_order=2)
        qdd = np.gradient(qd, dt, axis=0, edge_order=2)
        found = [controller.stretch(q, qd, qdd, scale)]
        if has_geometry(controller.config):  # its slow-down before a plane, the cone, a joint range
            k = approach_need(q, qd, controller.config, scale)
            found.append((k, np.full(n, len(STRETCH_CODES) - 1, dtype=np.int16)))
        for k, c in found:
            for shift in (-2, -1, 0, 1, 2):        # charged to the samples of its stencil
                lo, hi = max(shift, 0), n + min(shift, 0)
                src = slice(lo - shift, hi - shift)
                better = k[src] > need[lo:hi]
                need[lo:hi] = np.where(better, k[src], need[lo:hi])
                code[lo:hi] = np.where(better, c[src] + _CONTROLLER_CODE, code[lo:hi])
    return need, code


def needs(q, dt, profile, stage, scale=PLAN, lo=0, hi=None, steps=None, controller=None):
    """:func:`_needs_block` over ``q[lo:hi]`` in blocks (bounded memory), stencils across blocks."""
    hi = q.shape[0] if hi is None else hi
    lims = _limit_arrays(profile, scale)
    need = np.zeros(hi - lo, dtype=np.float32)
    code = np.zeros(hi - lo, dtype=np.int16)
    width = 3 * max((m for m, _ in steps), default=1) if steps else 3
    for a in range(lo, hi, BLOCK):
        b = min(a + BLOCK, hi)
        a0 = max(a - width, lo)
        nd, cd = _needs_block(q[a0:b], dt, lims, stage, steps, controller, scale)
        cur = need[a0 - lo:b - lo]
        better = nd > cur
        need[a0 - lo:b - lo] = np.where(better, nd, cur)
        code[a0 - lo:b - lo] = np.where(better, cd, code[a0 - lo:b - lo])
    return need, code


# --- the time law --------------------------------------------------------------------------
def _s5(x):
    """Quintic smoothstep 0 → 1 on [0, 1] (zero slope and curvature at both ends)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def _i5(x):
    """∫₀ˣ smoothstep; ``_i5(1) = 0.5``."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 4 * (2.5 + x * (-3.0 + x))


@dataclass
class _Dip:
    """Input samples ``a ≤ i0 ≤ i1 ≤ b``: the rate ``ds/dτ`` falls from 1 to ``1/K`` over the
    output blend ``Tl``, holds ``1/K`` over [i0, i1] (``C = K·(i1 - i0)`` output samples) and
    rises back over ``Tr``. The smoothstep acts in *output* time, so the time law's
    derivatives are bounded by the blend's length whatever ``K`` is. ``m`` whole samples are
    added; ``out_a`` is the output position of input sample ``a``."""

    a: int
    i0: int
    i1: int
    b: int
    K: float
    m: int
    code: int
    out_a: int = 0

    @property
    def Tl(self) -> float:
        return 2.0 * (self.i0 - self.a) / (1.0 + 1.0 / self.K)

    @property
    def Tr(self) -> float:
        return 2.0 * (self.b - self.i1) / (1.0 + 1.0 / self.K)

    @property
    def C(self) -> float:
        return self.K * (self.i1 - self.i0)

    @property
    def out_b(self) -> int:
        return self.out_a + (self.b - self.a) + self.m

    def inverse(self, u):
        """Input positions for output positions ``u`` (relative to ``out_a``), in closed form."""
        u = np.asarray(u, dtype=float)
        K, Tl, C, Tr = self.K, self.Tl, self.C, self.Tr
        drop = 1.0 - 1.0 / K
        s = self.i0 + (u - Tl) / K  # the core
        if Tl > 0:
            s = np.where(u < Tl, self.a + u - drop * Tl * _i5(u / Tl), s)
        if Tr > 0:
            v = u - Tl - C
            s = np.where(v > 0, self.i1 + v / K + drop * Tr * _i5(v / Tr), s)
        return np.clip(s, self.a, self.b)

    def stretch(self, u):
        """dτ/ds (= 1 / rate) at output positions ``u`` (relative to ``out_a``)."""
        u = np.asarray(u, dtype=float)
        K, Tl, C, Tr = self.K, self.Tl, self.C, self.Tr
        drop = 1.0 - 1.0 / K
        r = np.full(u.shape, 1.0 / K)
        if Tl > 0:
            r = np.where(u < Tl, 1.0 - drop * _s5(u / Tl), r)
        if Tr > 0:
            v = u - Tl - C
            r = np.where(v > 0, 1.0 / K + drop * _s5(v / Tr), r)
        return 1.0 / r


def _output_length(nl, L, nr, K):
    return (nl + nr) * 2.0 * K / (K + 1.0) + L * K


def _dips(need, code, n, dt, max_blend):
    """Dips from the per-sample need (> 1 where a check fails), in order, with their offsets."""
    bad = need > 1.0
    if not bad.any():
        return []
    idx = np.flatnonzero(bad)
    brk = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[brk + 1]])
    ends = np.concatenate([idx[brk], [idx[-1]]])
    runs = []
    merge = int(2 * max_blend / dt)
    for s0, e0 in zip(starts, ends):
        s0, e0 = max(int(s0) - PAD, 0), min(int(e0) + PAD, n - 1)
        if runs and s0 - runs[-1][1] <= merge:
            runs[-1][1] = e0
        else:
            runs.append([s0, e0])
    dips = []
    for r, (i0, i1) in enumerate(runs):
        seg = need[i0:i1 + 1]
        top = int(np.argmax(seg))
        K0 = float(seg[top])
        cap = int(np.floor(max_blend / dt * (1.0 + 1.0 / (1.05 * K0)) / 2.0))  # input samples of a blend
        left_room = i0 - (runs[r - 1][1] if r else 0)
        right_room = (runs[r + 1][0] if r + 1 < len(runs) else n - 1) - i1
        nl = min(cap, left_room // 2 if r else left_room)
        nr = min(cap, right_room // 2 if r + 1 < len(runs) else right_room)
        if i1 <= i0:
            i1 = i0 + 1
        L = i1 - i0
        target = int(np.ceil(_output_length(nl, L, nr, K0) - 1e-9))
        target = max(target, (nl + L + nr) + 1)
        lo, hi = 1.0, max(K0, 1.0) * 2.0 + 1.0
        while _output_length(nl, L, nr, hi) < target:
            hi *= 2.0
        for _ in range(100):  # K with a whole number of output samples (monotone in K)
            mid = 0.5 * (lo + hi)
            if _output_length(nl, L, nr, mid) < target:
                lo = mid
            else:
                hi = mid
        dips.append(_Dip(a=i0 - nl, i0=i0, i1=i1, b=i1 + nr, K=hi, m=target - (nl + L + nr),
                         code=int(code[i0 + top])))
    off = 0
    for d in dips:
        d.out_a = d.a + off
        off += d.m
    return dips


class _Law:
    """Output sample index → input position: the dips, then the rest ramps (in output samples)."""

    def __init__(self, n, dips, ramp_in=0, ramp_out=0):
        self.n, self.dips = n, dips
        self.ramp_in, self.ramp_out = ramp_in, ramp_out  # even numbers of samples
        self.m_dip = (n - 1) + sum(d.m for d in dips)  # last index after the dips
        self.last = self.m_dip + ramp_in // 2 + ramp_out // 2

    def _undip(self, u):
        """Positions after the dips → input positions (integers stay exact where no dip acts)."""
        s = np.array(u, dtype=float)
        if not self.dips:
            return s
        outa = np.array([d.out_a for d in self.dips])
        outb = np.array([d.out_b for d in self.dips])
        shift = np.concatenate([[0], np.cumsum([d.m for d in self.dips])])
        k = np.searchsorted(outa, u, side="right") - 1  # last dip starting at or before u
        inside = (k >= 0) & (u < outb[np.maximum(k, 0)])
        s = u - shift[k + 1]  # after dip k (or before the first when k = -1)
        s = np.where(inside, 0.0, s)
        for i in np.unique(k[inside]):
            sel = inside & (k == i)
            d = self.dips[i]
            s[sel] = d.inverse(u[sel] - d.out_a)
        return s

    def input_positions(self, j0, j1):
        """Input positions of output samples ``j0 … j1 - 1``."""
        j = np.arange(j0, j1, dtype=float)
        u = j - self.ramp_in // 2
        if self.ramp_in:
            T = float(self.ramp_in)
            sel = j < T
            u = np.where(sel, T * _i5(j / T), u)
        if self.ramp_out:
            T = float(self.ramp_out)
            e = self.last - T
            sel = j > e
            u = np.where(sel, (e - self.ramp_in // 2) + T * (0.5 - _i5(1.0 - (j - e) / T)), u)
        return self._undip(u)

    def stretch_at_output(self, j):
        """dτ/ds of the dips at output samples ``j`` (outside the rest ramps)."""
        u = np.asarray(j, dtype=float) - self.ramp_in // 2
        k = np.ones_like(u)
        for d in self.dips:
            sel = (u > d.out_a) & (u < d.out_b)
            if sel.any():
                k[sel] = d.stretch(u[sel] - d.out_a)
        return k

    def span_output(self, d):
        """Output positions where dip ``d``'s constant stretch starts and ends."""
        start = self.ramp_in // 2 + d.out_a + d.Tl
        return start, start + d.C


def _extend(q_tail, k):
    """``k`` samples continuing ``q_tail`` (m, 6) past its last row: the least-squares cubic."""
    m = q_tail.shape[0]
    x = np.arange(m, dtype=float) - (m - 1)
    coef, *_ = np.linalg.lstsq(np.vander(x, 4), q_tail, rcond=None)
    return np.vander(np.arange(1, k + 1, dtype=float), 4) @ coef


def _sample(q, s):
    """``q`` at input positions ``s``: copies at whole positions, the cubic B-spline between."""
    from scipy.ndimage import map_coordinates, spline_filter1d

    out = np.empty((s.size, 6))
    whole = s == np.floor(s)
    wi = np.flatnonzero(whole)
    out[wi] = q[s[wi].astype(np.int64)]
    frac = np.flatnonzero(~whole)
    P = 24
    n = q.shape[0]
    for c in range(0, frac.size, BLOCK):
        sel = frac[c:c + BLOCK]
        ss = s[sel]
        lo, hi = int(np.floor(ss.min())) - P, int(np.ceil(ss.max())) + P + 1
        a, b = max(lo, 0), min(hi, n)
        slab = q[a:b]
        # beyond the ends the path continues as the cubic through its last samples (velocity,
        # acceleration and jerk carry on; a reflection would bend the spline near the end)
        pre = _extend(q[:8][::-1], a - lo)[::-1] if a > lo else np.zeros((0, 6))
        post = _extend(q[-8:], hi - b) if hi > b else np.zeros((0, 6))
        slab = np.concatenate([pre, slab, post])
        coef = spline_filter1d(slab, order=3, axis=0, mode="mirror")
        x = ss - lo
        for jn in range(6):
            out[sel, jn] = map_coordinates(coef[:, jn], x[None], order=3, mode="mirror", prefilter=False)
    return out


def _build(q, law):
    """The output: its input positions (M,) and poses (M, 6), block by block (bounded temporaries)."""
    M = law.last + 1
    s_all = np.empty(M)
    q2 = np.empty((M, 6))
    for j0 in range(0, M, BLOCK):
        j1 = min(j0 + BLOCK, M)
        s_all[j0:j1] = law.input_positions(j0, j1)
        q2[j0:j1] = _sample(q, s_all[j0:j1])
    return s_all, q2


def _ramp_samples(q, dt, profile, end):
    """An even ramp length (samples) from the speed at one end (0 = start, -1 = end)."""
    if q.shape[0] < 4:
        return 2
    if end == 0:
        v = (q[1] - q[0]) / dt
    else:
        v = (q[-1] - q[-2]) / dt
    v = np.abs(v)
    T = max(0.1,
            float(np.max(1.875 * v / (0.5 * profile.acceleration))),
            float(np.max(np.sqrt(5.78 * v / (0.4 * profile.jerk)))))
    return 2 * int(np.ceil(T / dt / 2))


def _is_uniform(t):
    steps = np.diff(t)
    dt = float(steps.mean())
    return dt, float(np.abs(steps - dt).max()) <= 1e-6 * dt


def refusals(report: Report) -> Report:
    """The findings of ``report`` that slowing cannot fix (a :class:`Report` of those alone)."""
    keep = [f for f in report.findings if f.kind not in SLOWABLE_KINDS]
    return Report(findings=keep, source=report.source, profile=report.profile, samples=report.samples,
                  duration=report.duration, omitted=0 if len(keep) == len(report.findings) else report.omitted)


def retime(t, q, profile="stage", stage=None, *, rest: bool = False, max_blend: float = 0.5, source=None,
           recording: bool = False, precision="auto", hints: bool = True, safety="stage", limit_set="normal",
           limits=None):
    """Slow ``(t, q)`` down only where a speed-dependent check fails; see the module docstring.

    Parameters
    ----------
    t : (N,) s, uniformly spaced (any rate)
    q : (N, 6) rad
    profile, stage : as for :func:`lint`
    rest : also bring both ends (True / ``"both"``), or only ``"start"`` or ``"end"``, to rest
        along the path (ramps of the time law)
    max_blend : longest blend (s of output time) on either side of a slowed span
    precision : the rounding step of ``q`` (rad); ``"auto"`` estimates it from the data (a file
        written with 6 decimals: 1e-6), so rounding is not retimed as jerk (see :mod:`.lint`)
    safety, limit_set, limits : the controller's configuration and limit set, as for :func:`lint`
        (momentum, power, tool/elbow speed, stopping time/distance, joint speed and torque, and the
        controller's slow-down before a plane, the tool cone or a joint range are slowed for too;
        a torque gravity alone asks, and the planes, cone and ranges themselves, are refused)
    hints : the lints before and after write their fixes (False: the verdict alone, what the
        lint asks for when it tries this retime to check its own ``--fit`` advice)

    Returns
    -------
    ``(t2, q2, info)`` — ``t2`` uniform at the input's rate from ``t[0]``, ``q2`` poses of the
    input path, :class:`RetimeInfo` (stretch, spans, the output's lint in ``info.report``).

    Raises :class:`RetimeRefused` when a check that slowing cannot fix fails (nothing is
    returned), :class:`TrajectoryError` for unusable input.
    """
    from .lint import lint

    p = get_profile(profile)
    st = get_stage(stage)
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    name = source or "trajectory"
    if q.shape != (t.size, 6) or t.size < 2:
        raise TrajectoryError(f"{name}: needs (N,) times and (N, 6) joint angles, N ≥ 2; got {t.shape}, {q.shape}")
    dt, uniform = _is_uniform(t)
    if not uniform or dt <= 0:
        raise TrajectoryError(f"{name}: retiming needs uniformly spaced samples; run `breathless clean` on it "
                              "(it re-samples any rate and uneven stamps)")
    from .lint import file_precision, stencils

    delta = file_precision(q) if precision == "auto" else float(precision)
    steps = stencils(delta, dt, p)
    sk = {"safety": get_safety(safety), "limit_set": limit_set, "limits": limits}
    controller = None if sk["safety"] is None else \
        ControllerCheck(sk["safety"], limit_set, limits).within_profile(p.velocity)
    before = lint(t, q, p, stage=st, recording=recording, source=source, precision=delta, hints=hints, **sk)
    refused = refusals(before)
    if refused.findings:
        raise RetimeRefused(refused)
    n = t.size
    need, code = needs(q, dt, p, st, steps=steps, controller=controller)
    pad = 3 * max(m for m, _ in steps)   # the widest stencil, samples (3 at full precision)
    if rest not in (False, True, "start", "end", "both"):
        raise ValueError(f"rest must be False, True, 'start', 'end' or 'both', got {rest!r}")
    if not 10 * dt <= max_blend <= 5.0:
        raise ValueError(f"max_blend must be between {10 * dt:g} and 5 s, got {max_blend!r}")
    ramp_in = _ramp_samples(q, dt, p, 0) if rest in (True, "both", "start") else 0
    ramp_out = _ramp_samples(q, dt, p, -1) if rest in (True, "both", "end") else 0
    lims_check = CHECK
    rounds = 0
    s_all = q2 = None
    while True:
        rounds += 1
        dips = _dips(need, code, n, dt, max_blend)
        law = _Law(n, dips, ramp_in, ramp_out)
        if law.ramp_in + law.ramp_out > law.last:
            # the rest ramps would overlap: the path is too short to come to rest at its speed
            raise TrajectoryError(
                f"{name}: too short to bring to rest: {n} samples ({(n - 1) * dt:.3f} s) move too fast "
                f"at the ends to stop along the path ({(ramp_in + ramp_out) * dt:.2f} s of ramps needed); "
                "record a longer take that starts and ends still")
        s_all = q2 = None  # free the last round's output before building the next
        s_all, q2 = _build(q, law)
        # check where the law is not a plain shift (dips and ramps, plus the stencil)
        regions = [(law.ramp_in // 2 + d.out_a - pad - 1, law.ramp_in // 2 + d.out_b + pad + 2) for d in dips]
        if ramp_in:
            regions.append((0, ramp_in + pad + 2))
        if ramp_out:
            regions.append((law.last - ramp_out - pad - 1, law.last + 1))
        fixes = False
        for lo, hi in regions:
            lo, hi = max(lo, 0), min(hi, law.last + 1)
            nd, cd = needs(q2, dt, p, st, lims_check, lo, hi, steps, controller)
            badj = np.flatnonzero(nd > 1.0)
            if badj.size == 0:
                continue
            fixes = True
            j = badj + lo
            if law.ramp_in and (j <= law.ramp_in + 3).any():  # a rest ramp too short: lengthen it
                ramp_in = max(ramp_in, 2 * int(np.ceil(law.ramp_in * 1.25 / 2)))
            if law.ramp_out and (j >= law.last - law.ramp_out - 3).any():
                ramp_out = max(ramp_out, 2 * int(np.ceil(law.ramp_out * 1.25 / 2)))
            mid = (j > law.ramp_in + 3) & (j < law.last - law.ramp_out - 3)
            if mid.any():
                s = s_all[j[mid]]
                kcur = law.stretch_at_output(j[mid])
                want = kcur * nd[badj[mid]] * 1.01
                i = np.clip(np.rint(s).astype(np.int64), 0, n - 1)
                for w in range(-pad, pad + 1):
                    ii = np.clip(i + w, 0, n - 1)
                    raise_ = want > need[ii]
                    need[ii[raise_]] = want[raise_]
                    code[ii[raise_]] = cd[badj[mid]][raise_]
        if not fixes:
            break
        if rounds >= MAX_ROUNDS:
            raise TrajectoryError(f"{name}: could not retime within {MAX_ROUNDS} rounds; "
                                  "please report this recording")
    t2 = t[0] + np.arange(law.last + 1) * dt
    report = lint(t2, q2, p, stage=st, source=source, precision=delta, hints=hints, **sk)
    if not report.ok:
        raise SafetyError(report)
    spans = []
    for d in dips:
        t_in0, t_in1 = t[0] + d.i0 * dt, t[0] + d.i1 * dt
        p0, p1 = law.span_output(d)
        o0, o1 = t[0] + p0 * dt, t[0] + p1 * dt
        spans.append(Span(t_in_start=float(t_in0), t_in_end=float(t_in1), t_out_start=float(o0),
                          t_out_end=float(o1), factor=float(d.K), limit=_LIMITS[d.code],
                          blend_in=float(o0 - (t[0] + (law.ramp_in // 2 + d.out_a) * dt)),
                          blend_out=float(t[0] + (law.ramp_in // 2 + d.out_b) * dt - o1),
                          offset_before=(law.ramp_in // 2 + d.out_a - d.a) * dt,
                          offset_after=(law.ramp_in // 2 + d.out_b - d.b) * dt))
    info = RetimeInfo(duration_in=float(t[-1] - t[0]), duration_out=float(t2[-1] - t2[0]), spans=spans,
                      ramp_in=ramp_in * dt, ramp_out=ramp_out * dt, rounds=rounds, report=report)
    return t2, q2, info


def stop_along_path(q, n, profile="stage", stage=None, rate: float = RATE):
    """The first ``n`` samples of ``q`` (N, 6), ending at rest: when ``q`` still moves at sample
    ``n``, it is cut earlier and brought to rest *along its path* with a jerk-limited ramp of
    the time law (:func:`retime` with ``rest="end"``), then held, so exactly ``n`` samples."""
    q = np.asarray(q, dtype=float)
    n = min(int(n), q.shape[0])
    dt = 1.0 / rate
    p = get_profile(profile)
    if n < 8 or np.abs(q[n - 1] - q[n - 2]).max() < 1e-9:
        return q[:n]
    cut = n - _ramp_samples(q[:n], dt, p, -1) // 2 - 2
    for _ in range(8):
        cut = max(cut, 4)
        t = np.arange(cut) * dt
        _, q2, _ = retime(t, q[:cut], p, stage, rest="end")
        if q2.shape[0] <= n or cut == 4:
            break
        cut -= (q2.shape[0] - n) + 2
    q2 = q2[:n]
    return np.concatenate([q2, np.repeat(q2[-1:], n - q2.shape[0], axis=0)])


__all__ = ["RetimeInfo", "stop_along_path", "RetimeRefused", "SPEED_KINDS", "Span", "needs", "refusals", "retime"]
