"""The lint: every check on a trajectory ``(t, q)``, in chunks with bounded memory.

``t`` shape (N,) seconds (increasing), ``q`` shape (N, 6) radians. Derivatives are
finite differences of the samples (what the controller receives): velocity
``Δq/Δt``, then acceleration and jerk the same way. For a trajectory that keeps
its limits between samples these never exceed the limits (each is an average of
the true derivative over the stencil), so a clean sampled motion lints clean.

Within the file's own precision. A file written with 6 decimals holds every angle to
±δ/2 (δ = 1e-6 rad); over one 2 ms step that rounding alone makes a third difference of
up to 4δ, a "jerk" of 4δ/dt³ = 500 rad/s³ — noise, not motion. So the precision is
estimated from the data (:func:`file_precision`: the coarsest decimal step, or float32,
that every number of the chunk sits on; 0 for full-precision floats and motifs), and the
order-n difference is taken over samples ``m`` steps apart, with the smallest ``m`` for
which the rounding can add at most :data:`ROUNDING_SHARE` (1 %) of the smallest limit:
2ⁿ⁻¹·δ / (m·dt)ⁿ ≤ 1 % (:func:`stencils`; 6 decimals at 500 Hz: m = 1 velocity, 4
acceleration, 11 jerk). A finding needs the estimate to exceed the limit by more than
that worst-case rounding. Both directions hold: a motion within its limits still never
exceeds them (a wide difference is still an average of the true derivative, plus at most
the rounding allowed for), and a motion truly over a limit is reported with its value
within the averaging of a 22 ms stencil (a 2 Hz motion: −1 %) plus the 1 % of rounding.
Full-precision data (δ = 0) is checked sample to sample exactly as before. Rounded times
(``t`` written to 6 decimals at a rate that does not divide 1e6) count as uniform when
their steps differ by no more than their own rounding, and so do the times of a long
timeline computed as start + i·dt, off it by float rounding alone (:func:`_uniform_step`).

Checks: position, velocity, acceleration, jerk, TCP speed (slower near the dancer
zone), self-collision, floor, stand, dancer zone (see :mod:`.geometry`),
discontinuity (the first sample against ``start``), stale samples; and the controller's own
safety configuration (``safety=``, default the kit's ``stage.yaml``; one limit set, ``normal``
unless told): momentum, power, tool and elbow speed, stopping time and distance, joint speed
and torque, each its limit less the controller's tolerance (:mod:`.controller_limits`, on
central differences of the samples; a sample's verdict waits for the two samples after it),
a torque that gravity alone asks (``holding_torque``: no speed fixes it), and, when the
configuration has them, its safety planes (tool, elbow) and tool orientation cone — geometry:
refused, never retimed — and the controller's own slow-down before those (:mod:`.approach`:
``plane_slowdown``, ``orientation_slowdown``, ``joint_range_slowdown``; retimed). Consecutive
violating samples make one span; the spans of one check, joint (or link pair) and cause
(the sinusoid term, key, path or cue behind them, :func:`.hints.causes`) make one
finding, ordered root cause first, whose fix names a change the lint has verified on a
copy of the motif (:mod:`.hints`).
"""
from __future__ import annotations

import math

import numpy as np

from ..arm.controller import RATE
from ..arm.profiles import get_profile
from ..arm.stage import get_stage
from ..arm.safety_config import FULL_RANGE
from ..arm.ur5e import JOINT_NAMES
from ..core.errors import TrajectoryError
from .controller_limits import ControllerCheck, get_safety
from .findings import Report
from .geometry import clearances, tcp_positions

CHUNK = 65536
"""Samples per chunk (about 10 MB of working memory)."""

MAX_SPANS = 200_000
"""Spans kept in all (every span of any real motif or show; a memory cap of about 40 MB for a
hostile input); more are counted in ``Report.omitted``."""

ROUNDING_SHARE = 0.01
"""The most a file's rounding may add to a derivative estimate, as a share of the smallest limit."""

MAX_SPACING = 32
"""The widest stencil step, samples (64 ms at 500 Hz): coarser files keep that much of their noise."""


MAX_PRECISION = 1e-5
"""The coarsest rounding allowed for (5 decimals, rad): a coarser file's steps are what the
controller would receive, so it is judged sample to sample (and its rounding is reported)."""


def file_precision(x) -> float:
    """The rounding step of the numbers in ``x`` (a column or an (N, k) block, in order): the
    coarsest ``10⁻ᵈ`` (d = 0 … 9) that every change between consecutive samples is a whole
    multiple of (to within float64 parsing), else the float32 step when they all are float32,
    else 0 (full precision). Told from the changes, not the values, so a still pose written
    as ``1.5`` says nothing; at least 8 changes are needed. Coarser than
    :data:`MAX_PRECISION`: 0 (judged sample to sample)."""
    step = _precision(x)
    return 0.0 if step is None else step


def _precision(x):
    """:func:`file_precision`, or None when ``x`` has too few changes to tell."""
    x = np.asarray(x, dtype=float)
    x = x.reshape(x.shape[0], -1) if x.ndim else x.reshape(1, 1)
    if x.shape[0] < 2 or not np.isfinite(x).all():
        return None
    scale = max(float(np.abs(x).max()), 1.0)
    tol9 = 1e-3 + scale * 1e9 * 4e-16
    head = x[:200]   # full-precision data (every motif, every show) is told from its first rows
    if not np.all(head.astype(np.float32) == head):
        s = np.diff(head, axis=0).ravel()
        s = s[s != 0] * 1e9
        if s.size >= 8 and not np.all(np.abs(s - np.rint(s)) < tol9):
            return 0.0
    d = np.diff(x, axis=0).ravel()
    d = d[d != 0]
    if d.size > 50000:
        d = d[:: d.size // 50000]
    if d.size < 8:
        return None
    if np.all(x.astype(np.float32) == x):
        step = float(np.spacing(np.float32(np.abs(x).max())))
        return step if step <= MAX_PRECISION else 0.0
    s = d * 1e9   # off the finest grid (full-precision floats): off every coarser one too
    if not np.all(np.abs(s - np.rint(s)) < tol9):
        return 0.0
    for digits in range(10):   # the coarsest grid the changes sit on
        s = d * 10.0 ** digits
        r = np.rint(s)
        if np.all(r != 0) and np.all(np.abs(s - r) < 1e-3 + scale * 10.0 ** digits * 4e-16):
            return 10.0 ** -digits if 10.0 ** -digits <= MAX_PRECISION * 1.0001 else 0.0
    return 0.0


def stencils(precision: float, dt: float, profile) -> list[tuple[int, float]]:
    """Per order (velocity, acceleration, jerk): ``(m, tol)`` — the stencil step in samples and
    the most the rounding ``precision`` (rad) can add to the order-n difference over it (rad)."""
    p = get_profile(profile)
    out = []
    for n, lim in enumerate((p.velocity, p.acceleration, p.jerk), start=1):
        if precision <= 0:
            out.append((1, 0.0))
            continue
        noise = 2 ** (n - 1) * precision
        H = (noise / (ROUNDING_SHARE * float(np.min(lim)))) ** (1.0 / n)
        m = int(min(max(np.ceil(H / dt - 1e-9), 1), MAX_SPACING))
        out.append((m, noise))
    return out


class _Spans:
    """Runs of violating samples, merged across chunks. Keyed by (kind, joint, links, limit)."""

    def __init__(self):
        self.spans: dict = {}
        self.omitted = 0
        self.kept = 0

    def add(self, key, idx, values, t0, t1, worse=np.maximum):
        """``idx`` sorted global sample indices of violations; ``values`` the measurements;
        ``t0``/``t1`` each violation's start/end time."""
        if idx.size == 0:
            return
        brk = np.flatnonzero(np.diff(idx) > 1) + 1
        starts = np.concatenate([[0], brk])
        ends = np.concatenate([brk - 1, [idx.size - 1]])
        worst = worse.reduceat(values, starts)
        lst = self.spans.setdefault(key, [])
        for s, e, w in zip(starts, ends, worst):
            if lst and lst[-1][1] + 1 >= idx[s]:
                last = lst[-1]
                last[1], last[3] = int(idx[e]), float(t1[e])
                last[4] = float(worse(last[4], w))
            elif self.kept < MAX_SPANS:
                lst.append([int(idx[s]), int(idx[e]), float(t0[s]), float(t1[e]), float(w)])
                self.kept += 1
            else:
                self.omitted += 1


def _start_state(start):
    if start is None:
        return None, None
    if isinstance(start, (tuple, list)) and len(start) == 2 and np.ndim(start[0]) == 1:
        q0, qd0 = start
        return np.asarray(q0, float).reshape(6), None if qd0 is None else np.asarray(qd0, float).reshape(6)
    return np.asarray(start, float).reshape(6), np.zeros(6)


class Linter:
    """Feed chunks of one trajectory in order with :meth:`feed`, then :meth:`finish`.

    Keeps only the last few samples between chunks, so memory stays bounded whatever
    the length. :func:`lint` and :func:`lint_chunks` wrap it.
    """

    def __init__(self, profile="stage", *, stage=None, start=None, recording=False, motif=None,
                 source=None, hints=True, causes=None, precision="auto", trajectory=None, tools=None,
                 safety="stage", limit_set="normal", limits=None):
        self.profile = get_profile(profile)
        self.safety = get_safety(safety)
        """The controller's safety configuration (a :class:`SafetyConfig`; None: not checked)."""
        self.limit_set = limit_set
        self.controller = None if self.safety is None else \
            ControllerCheck(self.safety, limit_set, limits).within_profile(self.profile.velocity)
        self._ctl_done = 0        # samples whose controller verdict is given (global index)
        self.trajectory = trajectory  # the whole (t, q), or a loader of it: the lint retimes it to check --fit
        self.tools = tools            # (tool, trajectory, profile, stage) → a trial (.takes.try_tool; passed in)
        self.hints = hints        # False: findings without what/fix (the verifying lint of a hint)
        self.causes = causes      # (kind, joint, t_mid (n,)) → cause labels; default from the motif
        self.precision = precision
        """The rounding step of the angles (rad): ``"auto"`` estimates it from the data
        (:func:`file_precision`, chunk by chunk), a number fixes it, 0 is exact."""
        self._q_step = 0.0 if precision == "auto" else float(precision)
        self._t_step = 0.0
        self._stencils = [(1, 0.0)] * 3   # per order (m, tol) of the last chunk: see stencils()
        self.stage = get_stage(stage)
        self.start = _start_state(start)
        self.recording = recording
        self.motif = motif
        self.source = source or (getattr(motif, "source", None) if motif is not None else None)
        self.spans = _Spans()
        self.n = 0
        self.t_first = self.t_last = None
        self.tail_t = np.zeros(0)
        self.tail_q = np.zeros((0, 6))
        self.tail_p = np.zeros((0, 3))
        self.run = None  # the reading still held: [global start, length, t_start, q]
        self._slow_tail = (np.zeros(0), np.zeros((0, 6)))   # the last samples, for the slow-down's speeds
        self._slow_watch: dict = {}       # the watched points of the last sample (its verdict waits)
        self.slow_detail: dict = {}       # (span key, span start time) → the worst sample's numbers (:mod:`.approach`)
        self.q_min = np.full(6, np.inf)   # each joint's range over the whole trajectory (rad)
        self.q_max = np.full(6, -np.inf)

    # -- one chunk ------------------------------------------------------------------
    def feed(self, t, q) -> None:
        """Check the next chunk: ``t`` (n,) s continuing the previous chunk, ``q`` (n, 6) rad."""
        t = np.asarray(t, dtype=float).reshape(-1)
        q = np.asarray(q, dtype=float)
        if q.shape != (t.size, 6):
            raise ValueError(f"q must have shape ({t.size}, 6), got {q.shape}")
        if t.size == 0:
            return
        self._validate(t, q)
        if self.t_first is None:
            self.t_first = float(t[0])
            self._discontinuity(t, q)
        g0 = self.n  # global index of t[0]
        lo, hi = _column_range(q)
        self.q_min = np.minimum(self.q_min, lo)
        self.q_max = np.maximum(self.q_max, hi)
        if (np.maximum(hi, -lo) > self.profile.position).any():
            self._positions(t, q, g0)
        h = self.tail_t.size
        te = np.concatenate([self.tail_t, t])
        qe = np.concatenate([self.tail_q, q])
        ge = g0 - h  # global index of te[0]
        self._derivatives(te, qe, h, ge)
        q32 = q.astype(np.float32)  # geometry in float32: ~1e-6 m, and trig many times faster
        pe = np.concatenate([self.tail_p, tcp_positions(q32, self.stage.tool_length).astype(float)])
        self._tcp_speed(te, pe, h, ge)
        self._controller(te, qe, ge, final=False)
        self._geometry(t, q32, g0)
        if self.safety is not None and (self.safety.planes or self.safety.tool_cone
                                        or self.safety.joint_position != FULL_RANGE):
            self._planes(t, q, g0)
        if self.motif is None:   # a motif's samples are computed, never stale readings
            self._stale(t, q, g0)
        keep = min(max(3 * max(m for m, _ in self._stencils), 6), te.shape[0])   # the widest stencil's history
        self.tail_t, self.tail_q, self.tail_p = te[-keep:], qe[-keep:], pe[-keep:]
        self.n += t.size
        self.t_last = float(t[-1])

    def _validate(self, t, q):
        """Unusable samples stop the lint (nothing would be checked right): NaN, time not increasing."""
        name = self.source or "trajectory"
        if not np.isfinite(q).all() or not np.isfinite(t).all():
            bad = np.flatnonzero(~(np.isfinite(q).all(axis=1) & np.isfinite(t)))[0]
            raise TrajectoryError(f"{name}: sample {self.n + bad} is not a number; remove or re-record it")
        prev = self.tail_t[-1:] if self.tail_t.size else t[:0]
        steps = np.diff(np.concatenate([prev, t]))
        if steps.size and steps.min() <= 0:
            k = int(np.argmax(steps <= 0)) + (0 if prev.size else 1)  # index in t
            raise TrajectoryError(f"{name}: sample {self.n + k}: time {t[k]:g} s does not increase; times must "
                                  "increase (run `breathless clean` on raw recordings)")

    def _derivatives(self, te, qe, h, ge):
        """Velocity, acceleration, jerk by finite differences over the extended chunk.

        Uniform steps: row i of the order-n difference over step m uses extended samples
        i, i+m, …, i+n·m (m from :func:`stencils`, 1 at full precision); the raw differences
        are compared with ``limit · (m·dt)ⁿ`` plus the rounding allowance (no division).
        Uneven steps: sample-to-sample divided differences, as written.
        """
        steps = np.diff(te)
        if steps.size == 0:
            return
        if self.precision == "auto":   # each chunk by its own numbers (the tail included for its changes);
            q_step = _precision(qe[max(h - 1, 0):])   # a chunk too short to tell keeps the last one's
            t_step = _precision(te[max(h - 1, 0):])
            self._q_step = self._q_step if q_step is None else q_step
            self._t_step = self._t_step if t_step is None else t_step
        dt = float(te[-1] - te[0]) / steps.size
        uniform = _uniform_step(te, self._t_step) is not None
        self._stencils = stencils(self._q_step, dt, self.profile)
        prev = None   # the last order's difference, when its step was 1 sample (the next is its difference)
        for order, kind in enumerate(("velocity", "acceleration", "jerk"), start=1):
            m, tol = self._stencils[order - 1]
            width = order * m
            if qe.shape[0] <= width:
                break
            if uniform:
                d = np.diff(prev, axis=0) if m == 1 and prev is not None else _wide_difference(qe, order, m)
                prev = d if m == 1 else None
                scale = (m * dt) ** order
                allow = tol
            else:   # divided differences over samples m apart; the rounding allowed for at their spacing
                d, tt = qe, te
                for _ in range(order):
                    d = (d[m:] - d[:-m]) / (tt[m:] - tt[:-m])[:, None]
                    tt = 0.5 * (tt[m:] + tt[:-m])
                scale = 1.0
                allow = tol / (((te[width:] - te[:-width]) / order)[:, None]) ** order
            first = max(h - width, 0)  # rows whose last sample is new in this chunk
            seg = d[first:]
            if seg.shape[0] == 0:
                continue
            limit = getattr(self.profile, kind)
            lim = limit * scale + (allow if np.ndim(allow) == 0 else allow[first:])
            if np.ndim(lim) == 1 and max(seg.max(), -seg.min()) <= lim.min():
                continue   # the common case, told by two whole-array reductions (a per-joint one is ~20× slower)
            bad = np.abs(seg) > lim
            if not bad.any():
                continue
            for j in np.flatnonzero(bad.any(axis=0)):
                r = np.flatnonzero(bad[:, j]) + first
                self.spans.add((kind, JOINT_NAMES[j], None, float(limit[j])), r + width + ge,
                               np.abs(d[r, j]) / scale, te[r], te[r + width])

    def _tcp_speed(self, te, pe, h, ge):
        """TCP speed between consecutive samples; the slower limit near the dancer zone."""
        first = max(h - 1, 0)
        if pe.shape[0] - first < 2:
            return
        dp = np.diff(pe[first:], axis=0)
        speed_sq = np.einsum("ij,ij->i", dp, dp) / np.diff(te[first:]) ** 2
        p = self.profile
        cand = np.flatnonzero(speed_sq > min(p.tcp_speed, p.tcp_speed_near_dancer) ** 2)
        if cand.size == 0:
            return
        speed = np.sqrt(speed_sq[cand])
        slow = self.stage.slow_box
        r = cand + first
        near = slow.contains(pe[r]) | slow.contains(pe[r + 1])
        for is_near, lim in ((False, p.tcp_speed), (True, p.tcp_speed_near_dancer)):
            sel = (near == is_near) & (speed > lim)
            if sel.any():
                self.spans.add(("tcp_speed", None, ("near_dancer",) if is_near else None, lim),
                               r[sel] + 1 + ge, speed[sel], te[r[sel]], te[r[sel] + 1])

    def _controller(self, te, qe, ge, final):
        """The controller's limits (:class:`~.controller_limits.ControllerCheck`) on the samples
        whose central differences are complete (all of them when ``final``)."""
        if self.controller is None or te.size < 2:
            return
        lo = max(self._ctl_done - ge, 0)
        hi = te.size if final else te.size - 2
        if hi <= lo:
            return
        order = 2 if te.size >= 3 else 1
        a = max(lo - 2, 0)
        b = min(hi + 2, te.size)
        tt, qq = te[a:b], qe[a:b]
        h = _uniform_step(tt)
        x = tt if h is None else h   # uniform: the scalar step (faster)
        qd = np.gradient(qq, x, axis=0, edge_order=order)
        qdd = np.gradient(qd, x, axis=0, edge_order=order)
        r0, r1 = lo - a, hi - a
        tr, qr, qdr, qddr = tt[r0:r1], qq[r0:r1], qd[r0:r1], qdd[r0:r1]
        for kind, joint, rows, values, limit in self.controller.over(tr, qr, qdr, qddr):
            key = ("rated",) if kind == "torque" else (self.limit_set,)
            if kind == "torque":
                from ..arm.dynamics import inverse_dynamics

                j = JOINT_NAMES.index(joint)
                z = np.zeros((rows.size, 6))
                held = np.abs(inverse_dynamics(qr[rows], z, z, self.safety.payload)[:, j]) > limit
                if held.any():
                    g = rows[held] + lo + ge
                    self.spans.add(("holding_torque", joint, ("rated",), limit), g, values[held], te[g - ge], te[g - ge])
                rows, values = rows[~held], values[~held]
                if rows.size == 0:
                    continue
            g = rows + lo + ge
            self.spans.add((kind, joint, key, limit), g, values, te[g - ge], te[g - ge])
        self._ctl_done = hi + ge

    def _planes(self, t, q, g0):
        """The configuration's safety planes (tool; tool and elbow), tool orientation cone and joint
        position ranges, each kept the controller's tolerance inside (40 mm, 3°, 5°)."""
        from ..arm.safety_config import TOLERANCE
        from ..arm.safety_geometry import watched

        w = watched(q, self.safety.tcp)
        tool, elbow = w["tool"], w["elbow"]
        tol = TOLERANCE["plane"]
        for plane in self.safety.planes:
            if plane.restrict == "trigger_reduced":
                continue
            points = (("tool", tool),) + ((("elbow", elbow),) if plane.restrict == "tool_and_elbow" else ())
            for who, p in points:
                d = (p - np.asarray(plane.point)) @ np.asarray(plane.normal)
                r = np.flatnonzero(d > -tol)
                if r.size:
                    self.spans.add(("plane", None, (plane.name, who), -tol), r + g0, d[r], t[r], t[r])
        if self.safety.tool_cone is not None:
            axis, angle = self.safety.tool_cone
            z = w["tool_axis"]
            ang = np.arccos(np.clip(z @ (np.asarray(axis, float) / np.linalg.norm(axis)), -1.0, 1.0))
            lim = angle - TOLERANCE["tool_orientation"]
            r = np.flatnonzero(ang > lim)
            if r.size:
                self.spans.add(("tool_orientation", None, ("tool",), lim), r + g0, ang[r], t[r], t[r])
        tol = TOLERANCE["joint_position"]
        for j, (lo, hi) in enumerate(self.safety.joint_position):
            if (lo, hi) == FULL_RANGE[j]:
                continue
            for side, value, limit in (("above", q[:, j], hi - tol), ("below", -q[:, j], -(lo + tol))):
                r = np.flatnonzero(value > limit)   # below: −q past −(min + 5°)
                if r.size:
                    self.spans.add(("joint_range", JOINT_NAMES[j], (side,), limit), r + g0, value[r], t[r], t[r])
        self._slowdown(t, q, g0, w)

    def _slowdown(self, t, q, g0, watch=None, final=False):
        """The controller's slow-down before those limits (:mod:`.approach`): samples where a protective
        stop from the motion's speed (5 % faster) would not end short of a limit it heads for. Joint
        speeds are central differences, across chunks too: a chunk's last sample waits for the next
        chunk (the last three samples are carried over), the trajectory's last one for :meth:`finish`
        (``final``; its ends take the second-order one-sided difference). Samples already within the
        limit's tolerance are its own finding. ``watch``: the chunk's watched points (:meth:`_planes`'):
        the samples a bound clears (:func:`.approach.screen`) need no exact rates."""
        from ..arm.safety_config import TOLERANCE
        from .approach import KINDS, MARGIN, approach, detail, screen

        prev_t, prev_q = self._slow_tail
        te, qe = np.concatenate([prev_t, t]), np.concatenate([prev_q, q])
        h = prev_t.size
        pending, here = self._slow_watch, watch or {}
        ws = {k: np.concatenate([pending[k], here[k]]) if pending else here[k] for k in here} or pending
        self._slow_tail = te[-3:], qe[-3:]
        self._slow_watch = {k: v[-1:] for k, v in here.items()}
        lo, hi = max(h - 1, 0), te.size if final else te.size - 1   # the last chunk's last sample, not this one's
        if hi <= lo:
            return
        qd = np.gradient(qe, te, axis=0, edge_order=2 if te.size >= 3 else 1)[lo:hi] if te.size >= 2 \
            else np.zeros((hi - lo, 6))
        t, q, g0 = te[lo:hi], qe[lo:hi], g0 - h + lo
        cand = np.flatnonzero(screen(q, qd, self.safety, {k: v[:hi - lo] for k, v in ws.items()} or None))
        if cand.size == 0:
            return
        t, q, qd, g0 = t[cand], q[cand], qd[cand], g0 + cand      # g0: now each candidate's global index
        w = np.abs(qd).max(axis=1)
        for limit, g, speed, share in approach(q, qd, self.safety):
            r = np.flatnonzero((share < 1.0 + MARGIN) & (g > TOLERANCE[limit.kind]))
            if r.size == 0:
                continue
            ratio = (1.0 + MARGIN) / share[r]
            if limit.kind == "joint_position":
                lo, hi = self.safety.joint_position[JOINT_NAMES.index(limit.name)]
                upper = hi - q[r, JOINT_NAMES.index(limit.name)] < q[r, JOINT_NAMES.index(limit.name)] - lo
                groups = [(("above",), upper), (("below",), ~upper)]
                joint = limit.name
            else:
                groups = [((limit.name, limit.point), np.ones(r.size, dtype=bool))]
                joint = None
            for links, sel in groups:
                if not sel.any():
                    continue
                key = (KINDS[limit.kind], joint, links, 1.0)
                rr = r[sel]
                idx = g0[rr]
                self.spans.add(key, idx, ratio[sel], t[rr], t[rr])
                self._slow_details(key, idx, ratio[sel], [detail(g[rr[i]], speed[rr[i]], share[rr[i]], w[rr[i]])
                                                          for i in _run_worst(idx, ratio[sel])])

    def _slow_details(self, key, idx, ratio, worst):
        """Keep, per span of ``key`` (by its start time), the worst sample's numbers (:func:`.approach.detail`):
        ``worst`` are those of each run of consecutive ``idx``' worst sample."""
        lst = self.spans.spans.get(key, [])
        brk = np.flatnonzero(np.diff(idx) > 1) + 1
        starts = np.concatenate([[0], brk])
        top = np.maximum.reduceat(ratio, starts)
        i = len(lst) - 1
        for s, v, d in zip(starts[::-1], top[::-1], worst[::-1]):
            while i >= 0 and lst[i][0] > idx[s]:
                i -= 1
            if i < 0 or lst[i][1] < idx[s]:
                continue                 # a span beyond the memory cap
            k = (key, lst[i][2])
            if k not in self.slow_detail or self.slow_detail[k][0] < v:
                self.slow_detail[k] = (float(v),) + d

    def _positions(self, t, q, g0):
        lim = self.profile.position
        bad = np.abs(q) > lim
        if bad.any():
            for j in np.flatnonzero(bad.any(axis=0)):
                r = np.flatnonzero(bad[:, j])
                self.spans.add(("position", JOINT_NAMES[j], None, float(lim[j])), r + g0,
                               np.abs(q[r, j]), t[r], t[r])

    def _geometry(self, t, q, g0):
        c = clearances(q, self.stage, self.profile)
        p = self.profile
        for kind, found, limit in (("self_collision", c.self_, p.self_clearance),
                                   ("floor", c.floor, p.floor_clearance),
                                   ("stand", c.stand, p.stand_clearance),
                                   ("dancer_zone", c.dancer_zone, 0.0)):
            for key, (idx, dist) in found.items():
                links = tuple(key) if kind == "self_collision" else (key, kind)
                self.spans.add((kind, None, links, limit), idx + g0, dist, t[idx], t[idx], worse=np.minimum)

    def _stale(self, t, q, g0):
        """Runs of identical readings followed by a step: a reader polling slower than the controller."""
        prev = np.concatenate([self.tail_q[-1:] if self.tail_q.shape[0] else q[:1] + 1.0, q[:-1]])
        same = q[:, 0] == prev[:, 0]
        for j in range(1, 6):  # column by column: numpy reduces short rows slowly
            same &= q[:, j] == prev[:, j]
        change = np.flatnonzero(~same)  # samples that bring a new reading
        if self.run is not None:  # the reading held at the end of the last chunk
            if change.size == 0:
                self.run[1] += t.size
                return
            start, n, t_start, q_held = self.run
            n += int(change[0])
            self._report_stale(np.array([start]), np.array([n]), np.array([t_start]),
                               q_held[None], q[change[:1]], t[change[:1]])
        self.run = None
        if change.size == 0:
            return
        s = change[-1]
        self.run = [g0 + int(s), int(t.size - s), float(t[s]), q[s].copy()]  # still open
        starts = change[:-1]
        lengths = np.diff(change)
        sel = lengths >= self.profile.stale_repeats
        if sel.any():
            s0, n = starts[sel], lengths[sel]
            self._report_stale(s0 + g0, n, t[s0], q[s0], q[s0 + n], t[s0 + n])

    def _report_stale(self, start, n, t_start, q_held, q_next, t_next):
        """Report runs (global ``start``, length ``n``) whose next reading moved on."""
        n = np.asarray(n)
        keep = n >= self.profile.stale_repeats
        step = np.max(np.abs(q_next - q_held), axis=1)
        keep &= step > 0.01 * (t_next - t_start)  # it moved at ≥ 0.01 rad/s meanwhile: stale
        if not keep.any():
            return
        start, n, t_start, t_next = start[keep], n[keep], t_start[keep], t_next[keep]
        idx = np.repeat(start, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
        self.spans.add(("stale_samples", None, None, float(self.profile.stale_repeats - 1)), idx,
                       np.repeat(n, n).astype(float), np.repeat(t_start, n), np.repeat(t_next, n))

    def _discontinuity(self, t, q):
        q0, qd0 = self.start
        if q0 is None:
            return
        tol = self.profile.jump_tolerance
        jump = np.abs(q[0] - q0)
        for j in np.flatnonzero(jump > tol):
            self.spans.add(("discontinuity", JOINT_NAMES[j], None, tol), np.array([0]),
                           jump[j:j + 1], t[:1], t[:1])
        if qd0 is not None and t.size >= 2:
            v = (q[1] - q[0]) / (t[1] - t[0])
            vtol = self.profile.acceleration * (t[1] - t[0])
            dv = np.abs(v - qd0)
            for j in np.flatnonzero(dv > vtol):
                self.spans.add(("discontinuity", JOINT_NAMES[j], ("velocity",), float(vtol[j])),
                               np.array([1]), dv[j:j + 1], t[:1], t[1:2])

    # -- the report -----------------------------------------------------------------
    def finish(self) -> Report:
        """The :class:`Report`: one finding per cause, root cause first (:func:`.hints.group`)."""
        # (a reading still held at the end is a pose at rest, not a stale reading)
        from .hints import group

        if self.controller is not None and self.tail_t.size:   # the last samples' verdicts
            self._controller(self.tail_t, self.tail_q, self.n - self.tail_t.size, final=True)
        if self._slow_tail[0].size:                             # the last sample's slow-down verdict
            self._slowdown(np.zeros(0), np.zeros((0, 6)), self.n, final=True)
        dur = 0.0 if self.t_first is None else self.t_last - self.t_first
        report = Report(findings=[], source=self.source, profile=self.profile.name, samples=self.n,
                        duration=dur, omitted=self.spans.omitted,
                        controller=None if self.safety is None else f"{self.safety.name} {self.limit_set}")
        return group(self, report, lint_motif)


def _uniform_step(t, t_step: float = 0.0) -> float | None:
    """The step (s) of times ``t`` (N ≥ 2,) when they come from a uniform clock, else None: steps
    equal to 1e-9 of the step; or each time within 8 float ulps of t0 + i·dt (a long timeline
    computed as start + i·dt: at 8 h one ulp is 3.6e-12 s, 2e-9 of a 2 ms step, so its steps
    differ by more than the first test allows); or, for times rounded to ``t_step`` (300 Hz
    written to 6 decimals), within half that step. Jittered stamps drift further: uneven."""
    if t.size < 2:
        return None
    steps = np.diff(t)
    dt = float(t[-1] - t[0]) / steps.size
    if float(steps.max() - steps.min()) <= 1e-9 * dt:
        return dt
    allowed = 8 * float(np.spacing(max(abs(float(t[0])), abs(float(t[-1]))))) + 1e-9 * dt
    if 0 < t_step <= 0.01 * dt:
        allowed = max(allowed, 0.51 * t_step + 1e-9 * dt)
    ideal = t[0] + dt * np.arange(t.size)
    return dt if float(np.abs(t - ideal).max()) <= allowed else None


def _column_range(q, rows: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Each column's min and max of ``q`` (N, k): ``q.min(axis=0)`` reduces a narrow array row by
    row (~15× slower at k = 6); folding ``rows`` rows into one wide row first reduces contiguously."""
    n, k = q.shape
    m = n - n % rows
    parts = [q[m:]] if m < n else []
    if m:
        wide = q[:m].reshape(-1, rows * k)
        parts += [wide.min(axis=0).reshape(rows, k), wide.max(axis=0).reshape(rows, k)]
    both = np.concatenate(parts)
    return both.min(axis=0), both.max(axis=0)


def _run_worst(idx, values):
    """Index into ``idx`` of the largest of ``values`` in each run of consecutive indices (in order)."""
    brk = np.flatnonzero(np.diff(idx) > 1) + 1
    starts = np.concatenate([[0], brk])
    ends = np.concatenate([brk, [idx.size]])
    return [int(a + np.argmax(values[a:b])) for a, b in zip(starts, ends)]


def _wide_difference(q, order: int, m: int) -> np.ndarray:
    """The order-n forward difference of ``q`` (N, 6) over samples ``m`` apart: row i uses
    q[i], q[i+m], …, q[i+n·m] (binomial weights), shape (N − n·m, 6)."""
    if m == 1:
        return np.diff(q, n=order, axis=0)
    n = q.shape[0] - order * m
    out = np.zeros((n, q.shape[1]))
    for k in range(order + 1):
        c = (-1) ** (order - k) * math.comb(order, k)
        out += c * q[k * m:k * m + n]
    return out


def lint_chunks(chunks, profile="stage", **kwargs) -> Report:
    """Lint a trajectory given as an iterable of ``(t, q)`` chunks, in order (bounded memory)."""
    linter = Linter(profile, **kwargs)
    for t, q in chunks:
        linter.feed(t, q)
    return linter.finish()


def lint(t, q, profile="stage", *, stage=None, start=None, recording=False, motif=None, source=None,
         chunk: int = CHUNK, precision="auto", **kwargs) -> Report:
    """Lint a trajectory.

    Parameters
    ----------
    t : array-like, shape (N,), seconds, increasing
    q : array-like, shape (N, 6), radians
    profile : ``"stage"`` (default), ``"ur5e"`` or a :class:`Profile`
    stage : the scene (:class:`Stage`; default stand, floor and active dancer zone)
    start : the robot's current pose (6,) — assumed at rest — or ``(q, qd)``; checks the
        first sample against it (position and velocity). None skips the check.
    recording : the trajectory is a teach recording (hints point at ``breathless clean``)
    motif : the :class:`Motif` it was sampled from (hints name its terms); without one, and
        given ``tools`` (:func:`breathless_kit.safety.lint` gives them), the speed hints
        (``play … --fit``, ``breathless clean``) are checked by retiming ``(t, q)``
    source : a name for the report (a file path)
    precision : the rounding step of ``q`` (rad): ``"auto"`` (default) estimates it from the
        data, 0 checks sample to sample exactly (see the module docstring)
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    if motif is None:
        kwargs.setdefault("trajectory", (t, q))
    return lint_chunks(((t[i:i + chunk], q[i:i + chunk]) for i in range(0, t.size, chunk)), profile,
                       stage=stage, start=start, recording=recording, motif=motif, source=source,
                       precision=precision, **kwargs)


def lint_motif(motif, profile="stage", rate: float = RATE, **kwargs) -> Report:
    """Lint a motif sampled at ``rate`` Hz, chunk by chunk (bounded memory); hints name its terms,
    keys or path and are verified on a copy of the motif; a path's reach and singularities are
    findings too."""
    kwargs.setdefault("source", motif.source or motif.name)
    return lint_chunks(motif.sample_chunks(rate, CHUNK), profile, motif=motif, **kwargs)


__all__ = ["Linter", "lint", "lint_chunks", "lint_motif", "CHUNK", "file_precision", "stencils"]
