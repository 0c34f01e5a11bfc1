"""Hints: each finding says what to change, naming the motif term when there is one.

Speed findings also name the tool that makes the change: ``breathless lint MOTIF --fix``
for a motif, ``breathless play … --fit`` for a trajectory file, ``breathless clean`` for a
recording (each slows down only where needed; :mod:`.retime`, :mod:`.fix`)."""
from __future__ import annotations

import numpy as np

from ..ur5e import JOINT_NAMES
from .findings import UNITS

_ORDER = {"position": 0, "velocity": 1, "acceleration": 2, "jerk": 3}

# The joints between two capsules: turning them changes that pair's distance.
_LINK_FRAME = {"base_link_inertia": 0, "shoulder_link": 1, "upper_arm_link": 2, "forearm_link": 3,
               "wrist_1_link": 4, "wrist_2_link": 5, "wrist_3_link": 6, "tool0": 6}


def _span(f) -> str:
    if abs(f.t_end - f.t_start) < 5e-4:
        return f"at {f.t_start:.2f} s"
    return f"at {f.t_start:.2f}–{f.t_end:.2f} s"


def largest_term(motif, joint: str, order: int, t0: float, t1: float):
    """Index of the term of ``joint`` with the largest |d^order/dt^order| over [t0, t1], or None."""
    terms = motif.joints[joint].terms
    if not terms:
        return None
    t = np.linspace(t0, max(t1, t0 + 1e-6), 64)
    size = [np.abs(term.derivative(t, order)).max() for term in terms]
    return int(np.argmax(size))


def _motif_joint_fix(motif, joint, order, f) -> str:
    k = largest_term(motif, joint, order, f.t_start, f.t_end)
    if order == 0:
        where = f"joints.{joint}.offset" + (f" or the amp of joints.{joint}.terms[{k}]" if k is not None else "")
        return f"move {where} inward"
    if k is None:
        return f"joints.{joint} has no terms here; check the transition into this motif"
    return f"lower amp or freq of joints.{joint}.terms[{k}] (`breathless lint --fix` finds the smallest change)"


def _distance(f, q, stage, profile) -> float:
    """The finding's pair / link clearance (m) at pose ``q`` (6,)."""
    from . import collision as col
    from .geometry import _exact

    q = np.asarray(q, dtype=float).reshape(1, 6)
    if f.kind == "self_collision":
        return float(col.self_distances(q, stage.tool_length, stage.tool_radius)[col.PAIRS.index(tuple(f.links)), 0])
    d = _exact(q, stage.with_dancer_zone(True), profile, True)[f.kind]
    return float(d[col.ENV_LINKS.index(f.links[0]), 0])


def contributing_term(motif, f, stage, profile):
    """The motif term whose removal opens the finding's clearance most at the middle of its
    span: ``(joint, k)``, or None when only offsets put the pose there."""
    tm = 0.5 * (f.t_start + f.t_end)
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


def tcp_term(motif, f, stage):
    """The motif term whose removal slows the TCP most at the middle of the finding's span:
    ``(joint, k)``, or None. The TCP velocity is Σ_j ∂p/∂q_j · q̇_j (∂p/∂q_j by central
    differences), and each term adds its own share of q̇_j."""
    from .geometry import tcp_positions

    tm = np.array([0.5 * (f.t_start + f.t_end)])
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


def _geometry_fix(f, motif, stage, profile, joints) -> str:
    if motif is None:
        return f"change the pose of {', '.join(joints)} there"
    term = contributing_term(motif, f, stage, profile)
    if term is None:
        return f"the offsets put the pose there: change the offset of {', '.join('joints.' + j for j in joints)}"
    j, k = term
    return f"lower amp of joints.{j}.terms[{k}] (it moves the pose there most) or change joints.{j}.offset"


def _moving_joints(motif, joints) -> list[str]:
    """Joints (of ``joints``) that move in the motif, else all of them."""
    moving = [j for j in joints if motif is not None and motif.joints[j].terms]
    return moving or list(joints)


def hint_for(f, profile, stage, motif=None, recording=False, detail=None) -> str:
    """A one-line message: what, how much against which limit, when, and what to change."""
    motion = getattr(motif, "motion", None)  # keyframes / paths name their keys and path
    if motion is not None and motion.hint(f, profile):
        return motion.hint(f, profile)
    unit = UNITS[f.kind]
    when = _span(f)
    k = f.kind
    if k in _ORDER:
        order = _ORDER[k]
        what = f"{f.joint} reaches {f.value:.2f} {unit} {when}, limit {f.limit:.2f}"
        if motif is not None:
            return f"{what}: {_motif_joint_fix(motif, f.joint, order, f)}"
        if order == 0:
            return f"{what}: keep the joint within ±{f.limit:.2f} rad"
        if recording:
            return f"{what}: run `breathless clean` on the recording (it slows it down where needed)"
        factor = (f.value / f.limit) ** (1.0 / order)
        return (f"{what}: slow the trajectory down (stretch time by ×{factor:.2f} there; "
                "`breathless play … --fit` retimes only where needed)")
    if k == "tcp_speed":
        near = f.near_dancer
        where = " near the dancer zone" if near else ""
        what = f"the TCP reaches {f.value:.2f} m/s{where} {when}, limit {f.limit:.2f}"
        if near:
            return f"{what}: move slower near the dancer (stage right), or face away from her"
        if motif is not None:
            term = tcp_term(motif, f, stage)
            if term is not None:
                j, k = term
                return (f"{what}: lower amp or freq of joints.{j}.terms[{k}] (it moves the tool most there; "
                        "`breathless lint --fix` finds the smallest change)")
            return f"{what}: lower the amps or freqs of the joints that move the tool most (shoulder_lift, elbow)"
        return (f"{what}: slow the trajectory down (stretch time by ×{f.value / f.limit:.2f} there; "
                "`breathless play … --fit` retimes only where needed)")
    if k == "self_collision":
        a, b = f.links
        lo, hi = sorted((_LINK_FRAME[a], _LINK_FRAME[b]))
        joints = _moving_joints(motif, JOINT_NAMES[lo:hi]) if hi > lo else list(JOINT_NAMES[1:4])
        what = (f"{a} and {b} come within {f.value:.3f} m {when} (need {f.limit:.3f} m)")
        return f"{what}: {_geometry_fix(f, motif, stage, profile, joints)}"
    if k in ("floor", "stand"):
        link = f.links[0]
        what = f"{link} comes within {f.value:.3f} m of the {k} {when} (need {f.limit:.3f} m)"
        if motif is not None:
            return f"{what}: {_geometry_fix(f, motif, stage, profile, ['shoulder_lift', 'elbow'])}"
        return f"{what}: lift the arm (shoulder_lift) or fold the elbow less"
    if k == "dancer_zone":
        link = f.links[0]
        lo, hi = stage.dancer_zone.lo, stage.dancer_zone.hi
        what = f"{link} enters the dancer zone {when} (stage right, y {lo[1]:g}…{hi[1]:g} m)"
        fix = (_geometry_fix(f, motif, stage, profile, ["shoulder_pan", "shoulder_lift", "elbow"]) if motif is not None
               else "turn shoulder_pan away from stage right or reach less")
        return f"{what}: {fix}; for a planned-contact section lift the zone (Stage(dancer_zone_active=False))"
    if k == "discontinuity":
        if detail and detail[0] == "velocity":
            return (f"{f.joint} starts {f.value:.3f} rad/s away from the current velocity (limit {f.limit:.3f}): "
                    "start with a safe transition (safety.transition)")
        return (f"the first sample of {f.joint} is {f.value:.3f} rad from the current pose (limit {f.limit:.3f}): "
                "start with a safe transition (safety.transition / Robot.move_to)")
    if k == "stale_samples":
        return (f"the same reading repeats up to {f.value:.0f} samples in a row {when} while the arm moves: "
                "run `breathless clean` on the recording")
    return f"{k} {when}"
