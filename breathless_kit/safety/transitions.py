"""Jerk-limited moves between states, with ruckig: transitions and stop ramps.

A state is position (6,) rad, velocity (6,) rad/s and acceleration (6,) rad/s².
Every move is sampled at ``dt`` (default 1/500 s) as ``(t, q)`` with ``t[0] = 0``
the starting state and the last sample exactly on the target (ruckig's discrete
duration). Limits are the profile's times ``margin`` (0.9), so the sampled
finite differences keep inside the profile.

Ruckig's waypoint mode needs its cloud service, so routes through intermediate
poses are chained point-to-point segments that pause at each via pose.
"""
from __future__ import annotations

import numpy as np

from ..arm.controller import DT, RATE
from ..core.errors import UserError
from ..motion.trajectory import resample
from ..arm.ur5e import HOME
from ..arm.profiles import get_profile
from ..arm.stage import get_stage

MARGIN = 0.9
SAFE_WRIST = HOME[3:].copy()
"""wrist_1..3 of the ready pose: folded clear of the elbow, the via pose for risky moves."""


def _state(x, default=0.0):
    return np.full(6, default) if x is None else np.asarray(x, dtype=float).reshape(6)


def _limits(inp, profile, margin):
    inp.max_velocity = (profile.velocity * margin).tolist()
    inp.max_acceleration = (profile.acceleration * margin).tolist()
    inp.max_jerk = (profile.jerk * margin).tolist()


def _sample(traj, dt) -> tuple[np.ndarray, np.ndarray]:
    n = int(round(traj.duration / dt))
    t = np.arange(n + 1) * dt
    q = np.array([traj.at_time(float(min(x, traj.duration)))[0] for x in t]).reshape(n + 1, 6)
    return t, q


def _run(inp, dt):
    from ruckig import DurationDiscretization, Result, Ruckig, Trajectory

    inp.duration_discretization = DurationDiscretization.Discrete
    otg = Ruckig(6, dt)
    traj = Trajectory(6)
    try:
        result = otg.calculate(inp, traj)
    except RuntimeError as e:  # ruckig raises on inputs it rejects
        raise UserError(f"no jerk-limited move for this state: {e}") from None
    if result not in (Result.Working, Result.Finished):
        raise UserError(f"no jerk-limited move for this state (ruckig: {result})")
    return _sample(traj, dt)


def move(q_from, q_to, qd_from=None, qdd_from=None, qd_to=None, qdd_to=None, profile="stage",
         dt: float = DT, margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """One time-optimal jerk-limited segment from a state to a state (no collision routing)."""
    from ruckig import InputParameter

    p = get_profile(profile)
    inp = InputParameter(6)
    inp.current_position = _state(q_from).tolist()
    inp.current_velocity = _state(qd_from).tolist()
    inp.current_acceleration = _state(qdd_from).tolist()
    inp.target_position = _state(q_to).tolist()
    inp.target_velocity = _state(qd_to).tolist()
    inp.target_acceleration = _state(qdd_to).tolist()
    _limits(inp, p, margin)
    return _run(inp, dt)


def stop_ramp(q, qd, qdd=None, profile="stage", dt: float = DT,
              margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """The shortest jerk-limited stop from a moving state: ``(t, q)``, ``t[0] = 0`` the state itself,
    ending at rest (velocity and acceleration 0) wherever the braking takes it."""
    from ruckig import ControlInterface, InputParameter

    p = get_profile(profile)
    inp = InputParameter(6)
    inp.control_interface = ControlInterface.Velocity
    inp.current_position = _state(q).tolist()
    inp.current_velocity = _state(qd).tolist()
    inp.current_acceleration = _state(qdd).tolist()
    inp.target_velocity = [0.0] * 6
    inp.target_acceleration = [0.0] * 6
    _limits(inp, p, margin)
    return _run(inp, dt)


def _chain(segments):
    ts, qs, t0 = [], [], 0.0
    for k, (t, q) in enumerate(segments):
        s = 0 if k == 0 else 1
        ts.append(t[s:] + t0)
        qs.append(q[s:])
        t0 += t[-1]
    return np.concatenate(ts), np.concatenate(qs)


def _route(a, b, vias, qd_from, qdd_from, qd_to, qdd_to, p, dt):
    """Chained point-to-point moves ``a → vias… → b`` (a pause at each via pose)."""
    points = [a, *vias, b]
    segs = []
    for k, (x, y) in enumerate(zip(points[:-1], points[1:])):
        first, last = k == 0, k == len(points) - 2
        segs.append(move(x, y, qd_from if first else None, qdd_from if first else None,
                         qd_to if last else None, qdd_to if last else None, p, dt))
    return _chain(segs)


def _lint_route(t, q, p, st, safety="stage"):
    from .lint import lint

    return lint(t, q, p, stage=st, hints=False, safety=safety)   # the planner reads kinds and values, not advice


def _slower(report, profile):
    """The profile scaled so the TCP and the controller's limits that fall with speed (momentum,
    power, tool/elbow/joint speed, stopping time and distance, torque) keep under the findings of
    ``report``, or None. Scaling velocity, acceleration and jerk ×f scales each of those by f or
    less (stopping distance by f², gravity's share of power by f), so f from the worst ratio suffices."""
    from .findings import CONTROLLER_KINDS

    if not report.findings or report.kinds() - {"tcp_speed", *CONTROLLER_KINDS}:
        return None
    factor = 0.9 * min(f.limit / f.value for f in report.findings)
    return profile.scaled(factor, name=profile.name)


def transition(q_from, q_to, qd_from=None, qdd_from=None, profile="stage", *, qd_to=None, qdd_to=None,
               stage=None, dt: float = DT, safety="stage") -> tuple[np.ndarray, np.ndarray]:
    """A safe jerk-limited move from any state into the next state (e.g. a motif's start).

    Tries the direct move; when it would self-collide or touch the floor, stand or
    dancer zone, routes through safe intermediate wrist configurations (as the
    performance did): wrist_2, then wrist_1, then the whole wrist at their
    :data:`SAFE_WRIST` values while the rest turns; then through the ready pose. Every
    candidate is linted against the profile, the stage and the controller's configuration
    ``safety`` (every check); one whose only findings are TCP speed (e.g. near the dancer zone)
    or controller limits that fall with speed (momentum, power, …) is planned again with
    slower joint limits. Raises :class:`UserError` when no route lints clean.

    Returns ``(t, q)``: t (N,) s from 0, q (N, 6) rad; ``q[0]`` is ``q_from`` and the last
    sample is ``q_to`` arriving with ``qd_to`` / ``qdd_to`` (default: at rest).
    """
    p, st = get_profile(profile), get_stage(stage)
    a, b = _state(q_from), _state(q_to)
    routes = [[]]  # the direct move first
    # move the wrist joints concerned to their safe values first, turn, then back:
    # wrist_2 alone (the tool swings clear of the arm), wrist_1 alone, the whole wrist
    for joints in ([4], [3], [3, 4, 5]):
        wa, wb = a.copy(), b.copy()
        wa[joints] = wb[joints] = SAFE_WRIST[[j - 3 for j in joints]]
        routes.append([wa, wb])
    ha, hb = HOME.copy(), HOME.copy()
    ha[0], hb[0] = a[0], b[0]
    routes.append([ha, hb])
    for vias in routes:
        plan = p
        for _ in range(4):  # the profile's limits, then slower for the TCP and the controller
            try:
                t, q = _route(a, b, vias, qd_from, qdd_from, qd_to, qdd_to, plan, dt)
            except UserError:  # e.g. arriving faster than the slower limits allow
                break
            report = _lint_route(t, q, p, st, safety)
            if report.ok:
                return t, q
            plan = _slower(report, plan)
            if plan is None:
                break
    raise UserError("no safe transition found between these poses (direct, via the folded wrist and via the "
                    "ready pose all come too close to the arm itself, the stand, the floor or the dancer zone, "
                    "or move the tool too fast near it): start the next section from a more open pose")


def motif_state(motif, at: str = "start"):
    """``(q, qd, qdd)`` of a motif at its start or end, from its closed form."""
    t = 0.0 if at == "start" else motif.duration
    return tuple(motif.derivative([t], k)[0] for k in range(3))


def between_motifs(a, b, profile="stage", stage=None, dt: float = DT):
    """The transition from the end of motif ``a`` (moving or not) into the start of motif ``b``."""
    q0, v0, a0 = motif_state(a, "end")
    q1, v1, a1 = motif_state(b, "start")
    return transition(q0, q1, v0, a0, profile, qd_to=v1, qdd_to=a1, stage=stage, dt=dt)


def to_rest(motif, profile="stage", dt: float = DT):
    """A jerk-limited stop after a motif that ends mid-motion (``t[0]`` = the motif's end)."""
    return stop_ramp(*motif_state(motif, "end"), profile=profile, dt=dt)


def plan_transition(q_from, q_to, profile="stage", rate: float = RATE, safety="stage"):
    """A cue's entry transition ``(t, q)`` from 0 on the ``rate`` grid (one sample when already there),
    planned slow enough for the controller's configuration ``safety`` too."""
    q_from, q_to = np.asarray(q_from, float), np.asarray(q_to, float)
    if np.abs(q_to - q_from).max() < 1e-9:
        return np.zeros(1), q_to.reshape(1, 6).copy()
    t, q = transition(q_from, q_to, profile=profile, safety=safety)
    t = np.asarray(t, dtype=float).reshape(-1)
    return resample(t - t[0], q, rate)   # on the show grid from 0 (it usually already is)
