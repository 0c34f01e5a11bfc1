"""The governor: the last check before any robot, one command at a time.

Each command ``q`` (6,) rad is checked against the profile with the last commands
actually sent: position, velocity ``(q − q₁)/dt`` and acceleration
``(q − 2q₁ + q₂)/dt²``. It also refuses a command after which no stop within the
limits would exist (the arm moving so fast towards a position limit, or with so
much acceleration, that braking would break a limit). A refused command is never
sent: the governor computes a jerk-limited ramp to rest from the last sent state
and raises :class:`GovernorFault` carrying it; the robot layer sends the ramp, then
reports the fault.

The braking rule makes the governor slightly stricter than the lint near the limits:
a stream already close to its velocity limit *and* accelerating hard towards it
(v + a|a|/2J above the limit, J = 0.9 × the jerk limit the stop uses) is refused,
because even the fastest jerk-limited stop would overshoot. A single sinusoid that
lints clean with its jerk within 0.9 of the limit never meets this; transitions
(ruckig at 0.9 of every limit) never do.

:meth:`Governor.step` checks one command; :meth:`Governor.check_chunk` checks a
block (the simulator's fast mode) with the same rules: it returns the block when
all of it passes, otherwise raises with ``accepted`` = the length of the prefix that
passed (the robot sends that prefix, then the ramp).

A stream read from a rounded file (6 decimals: every command on a 1e-6 rad grid) carries
rounding "acceleration" of up to 2δ/dt² = 0.5 rad/s² from one 2 ms step to the next: the
governor sees what the lint saw (:mod:`.lint`, "within the file's own precision"). Each block
(with the commands before it) tells its rounding step (:func:`~.lint.file_precision`, at most
:data:`MAX_PRECISION` here); the acceleration is then taken over commands m steps apart, m the
lint's stencil (4 at 6 decimals), and allowed the rounding's worst case on top of the limit
(≤ 1 % of it). Full-precision streams (every motif, transition and ramp): m = 1, no allowance
— exactly the sample-to-sample check.

The controller's own limits (``safety=``, default the kit's ``stage`` configuration; one limit
set): each command's momentum, power, tool/elbow/joint speed, stopping time and distance and
joint torques, from the same backward differences, against the limit less *half* the
controller's tolerance — the lint keeps the whole tolerance on central differences, so a stream
it passed is never refused for the half-sample between the two, and the governor still stops
short of the controller. The bounds-first screen of :class:`~.controller_limits.ControllerCheck`
clears a command in a few vector operations; the exact Newton–Euler pass runs only for a
command the bounds cannot clear (``benchmarks/bench_controller_limits.py`` measures both).
"""
from __future__ import annotations

import numpy as np

from ..arm.controller import DT
from ..arm.ur5e import JOINT_NAMES
from .controller_limits import QUANTITIES, ControllerCheck, get_safety
from .findings import Finding
from ..arm.profiles import get_profile
from .transitions import MARGIN, stop_ramp


class GovernorFault(Exception):
    """A command was refused. ``ramp`` (N, 6) rad: the stop to send, one row per period,
    starting one period after the last sent sample; ``accepted``: how many commands
    of the block were sent before the refused one; ``finding``: what was wrong."""

    def __init__(self, finding: Finding, ramp: np.ndarray, accepted: int, index: int):
        super().__init__(f"governor refused command {index}: {finding.hint}; stopping with a "
                         f"{len(ramp)}-sample jerk-limited ramp")
        self.finding = finding
        self.ramp = ramp
        self.accepted = accepted
        self.index = index


MAX_PRECISION = 1e-6
"""The coarsest command rounding the governor allows for (6 decimals, rad)."""

HISTORY = 16
"""Sent commands kept (the widest acceleration stencil the allowance may need, 2·m, and more)."""


class Governor:
    """Stream guard for one robot. ``q0`` (6,) rad the pose it starts at (at rest, unless
    ``qd0`` / ``qdd0`` say otherwise); ``dt`` the command period (s)."""

    def __init__(self, profile="stage", q0=None, dt: float = DT, qd0=None, qdd0=None, *, safety="stage",
                 limit_set="normal", limits=None):
        self.profile = get_profile(profile)
        self.dt = float(dt)
        self._safety = (safety, limit_set, limits)
        cfg = get_safety(safety)
        self.controller = None if cfg is None else \
            ControllerCheck(cfg, limit_set, limits, share=0.5).within_profile(self.profile.velocity)
        q0 = np.zeros(6) if q0 is None else np.asarray(q0, float).reshape(6)
        qd0 = np.zeros(6) if qd0 is None else np.asarray(qd0, float).reshape(6)
        qdd0 = np.zeros(6) if qdd0 is None else np.asarray(qdd0, float).reshape(6)
        # the last three sent samples, whose differences give the velocity and acceleration
        dt = self.dt
        back = np.arange(HISTORY)[::-1, None] * dt     # the commands before q0, oldest first
        self.hist = q0 - qd0 * back + 0.5 * qdd0 * back * back
        self.sent = 0
        self.faulted = False
        self._margin = 1e-9

    # -- state ------------------------------------------------------------------------
    @property
    def q1(self) -> np.ndarray:
        return self.hist[-1]

    @property
    def q2(self) -> np.ndarray:
        return self.hist[-2]

    @property
    def q3(self) -> np.ndarray:
        return self.hist[-3]

    @property
    def q(self) -> np.ndarray:
        """The last sent command (6,) rad."""
        return self.q1.copy()

    @property
    def qd(self) -> np.ndarray:
        """Velocity of the last sent step (6,) rad/s."""
        return (self.q1 - self.q2) / self.dt

    def reset(self, q0, qd0=None, qdd0=None) -> None:
        """Start again from a measured state (after a recovery)."""
        safety, limit_set, limits = self._safety
        self.__init__(self.profile, q0, self.dt, qd0, qdd0, safety=safety, limit_set=limit_set, limits=limits)

    # -- checks -------------------------------------------------------------------------
    def _violations(self, qb: np.ndarray, stencil=None):
        """Per command of ``qb`` (n, 6): ``(ok (n,), kind, joint, value, limit)`` of the first problem."""
        p, dt = self.profile, self.dt
        prev = np.concatenate([self.q2[None], self.q1[None], qb])
        v = np.diff(prev, axis=0) / dt  # v[k] is the step into prev[k+1]
        a = np.diff(v, axis=0) / dt  # a[k] uses prev[k..k+2]; a[k] belongs to qb[k]
        v = v[1:]
        amax = p.acceleration
        a_check, a_allow = np.abs(a), 0.0
        m, tol = self._stencil(qb) if stencil is None else stencil
        if m > 1 or tol > 0:   # a rounded stream: the acceleration over m steps, with the rounding's allowance
            full = np.concatenate([self.hist, qb])
            n0 = self.hist.shape[0]
            idx = np.arange(n0, n0 + qb.shape[0])
            wide = (full[idx] - 2 * full[idx - m] + full[idx - 2 * m]) / (m * dt) ** 2
            a_check, a_allow = np.abs(wide), tol / (m * dt) ** 2
            a = wide   # the braking rule too reads the acceleration the motion has, not its rounding
        A, J = amax * MARGIN, p.jerk * MARGIN  # the limits the stop ramp uses
        # After this command, can the arm still stop inside the limits? While the
        # acceleration unwinds (jerk J) velocity heads to v + a|a|/2J; a stop takes at
        # most T = (|a| + A)/J + |v_peak|/A + A/J (+ rounding to whole periods), so it
        # travels less than max(|v|, |v_peak|)·T.
        v_peak = v + a * np.abs(a) / (2 * J)
        t_stop = (np.abs(a) + 2 * A) / J + np.abs(v_peak) / A + 2 * dt
        reach = np.abs(qb) + np.maximum(np.abs(v), np.abs(v_peak)) * t_stop
        checks = (
            ("position", np.abs(qb), p.position),
            ("velocity", np.abs(v), p.velocity + (tol / 2 / dt if tol else 0.0)),
            ("acceleration", a_check, amax + a_allow),
            ("velocity", np.abs(v_peak), p.velocity),
            ("position", reach, p.position),
        )
        bad = np.zeros(qb.shape[0], dtype=bool)
        for _, value, limit in checks:
            bad |= np.any(value > limit + self._margin, axis=1)
        if self.controller is not None:
            for kind, joint, rows, values, limit in self.controller.over(None, qb, v, a):
                val = np.zeros((qb.shape[0], 6))
                val[rows, JOINT_NAMES.index(joint) if joint else 0] = values
                lim = np.full(6, np.inf)
                lim[JOINT_NAMES.index(joint) if joint else 0] = limit
                checks = checks + ((kind, val, lim),)
                bad[rows] = True
        return bad, checks

    def _stencil(self, qb):
        """``(m, tol)`` for the acceleration of this block: the lint's stencil for the rounding the
        block and the commands before it show (m = 1, tol = 0 at full precision)."""
        from .lint import _precision, stencils

        if qb.shape[0] < 2:
            return 1, 0.0
        delta = _precision(qb)   # the block's own changes (the commands before may be a transition's)
        if not delta or delta > MAX_PRECISION:
            return 1, 0.0
        m, tol = stencils(delta, self.dt, self.profile)[1]
        return min(m, HISTORY // 2), tol

    def _fault(self, qb, k, checks, t_index):
        for kind, value, limit in checks:
            over = value[k] > limit + self._margin
            if over.any():
                j = int(np.argmax(value[k] - limit))
                break
        joint = JOINT_NAMES[j]
        if kind in QUANTITIES:          # a controller limit
            unit = QUANTITIES[kind]
            who = f"{joint} {kind.replace('_', ' ')}" if kind in ("torque", "joint_speed") else kind.replace("_", " ")
            set_ = "rated" if kind == "torque" else self.controller.limit_set
            what = (f"{who} would reach {float(value[k, j]):.3g} {unit}, the controller's {set_} limit less half "
                    f"its tolerance {float(limit[j]):.3g} {unit} (command {t_index})")
            joint = joint if kind in ("torque", "joint_speed") else None
        else:
            what = {"position": "would reach", "velocity": "would move at", "acceleration": "would accelerate at"}
            unit = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s²"}[kind]
            what = (f"{joint} {what[kind]} {float(value[k, j]):.3f} {unit}, limit {float(limit[j]):.3f} {unit} "
                    f"(command {t_index})")
        finding = Finding(kind=kind, joint=joint, links=None, t_start=t_index * self.dt,
                          t_end=t_index * self.dt, value=float(value[k, j]), limit=float(limit[j]), what=what)
        ramp = self.stop()
        return GovernorFault(finding, ramp, k, t_index)

    def stop(self) -> np.ndarray:
        """The ramp to rest from the last sent state, (N, 6) rad, excluding that state."""
        dt = self.dt
        v = (self.q1 - self.q2) / dt
        a = (self.q1 - 2 * self.q2 + self.q3) / dt ** 2
        a = np.clip(a, -self.profile.acceleration * MARGIN, self.profile.acceleration * MARGIN)
        _, q = stop_ramp(self.q1, v, a, self.profile, dt)
        return q[1:]

    def check_chunk(self, q_block) -> np.ndarray:
        """Check a block of commands (n, 6) rad; returns it when all pass.

        Raises :class:`GovernorFault` at the first refused command, after taking the
        accepted prefix as sent; ``fault.ramp`` then stops from the prefix's end.
        """
        if self.faulted:
            raise RuntimeError("the governor has stopped the arm; call reset() with the measured state")
        qb = np.asarray(q_block, dtype=float).reshape(-1, 6)
        if qb.shape[0] == 0:
            return qb
        stencil = self._stencil(qb)
        bad, checks = self._violations(qb, stencil)
        if not bad.any():
            self._advance(qb)
            return qb
        k = int(np.argmax(bad))
        if k:
            self._advance(qb[:k])
        # recompute the refused command's values against the advanced state for the message
        _, checks = self._violations(qb[k:k + 1], stencil)
        fault = self._fault(qb[k:k + 1], 0, checks, self.sent)
        fault.accepted = k
        self.faulted = True
        raise fault

    def step(self, q_cmd) -> np.ndarray:
        """Check one command (6,) rad; returns it to send, or raises :class:`GovernorFault`."""
        return self.check_chunk(np.asarray(q_cmd, dtype=float).reshape(1, 6))[0]

    def _advance(self, qb):
        self.hist = np.concatenate([self.hist, qb])[-HISTORY:].copy()
        self.sent += qb.shape[0]
