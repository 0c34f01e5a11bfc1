"""The UR5e's rigid-body dynamics: joint torques, the robot's linear momentum, its mechanical
power, and the speeds of the points the controller's safety system watches.

The model is Universal Robots' own ("DH parameters for calculations of kinematics and
dynamics"): six links, each a point mass at the centre of mass UR gives in the link's DH
frame (the frame after its joint). UR notes that the UR3e/UR5e inertia tensors are negligible
beside the masses, so they are zero by default; a tensor per link (about its centre of mass,
in its DH frame) may be given, which the cross-check against Pinocchio uses. The payload, as
set on the pendant (mass, centre of gravity in the tool flange frame ``tool0``), rides on link 6
and counts as part of the robot (for momentum and power too, as the controller counts it).
The ROS-style inertials of the URDF in ``airo-models`` differ from UR's table and are not used.

Algorithm: recursive Newton–Euler, vectorised over samples. Outward, each DH frame's origin
``o_i``, joint axis ``z_{i-1}``, angular velocity ``ω_i = ω_{i-1} + q̇_i z_{i-1}`` and
acceleration ``α_i = α_{i-1} + q̈_i z_{i-1} + ω_{i-1} × q̇_i z_{i-1}``, and the linear velocity and
acceleration of every centre of mass, all in the base frame (gravity enters as an upward
acceleration of the base). Inward, joint i carries every link beyond it:
``τ_i = z_{i-1} · Σ_{j≥i} [(c_j − o_{i-1}) × m_j a_j + I_j α_j + ω_j × I_j ω_j]``, the sum taken as a
reverse cumulative sum from the tool. Shapes: ``q, qd, qdd`` (N, 6) rad, rad/s, rad/s² →
torques (N, 6) N·m. Tested against Pinocchio's RNEA (``tests/test_dynamics.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ur5e import dh_frames

GRAVITY = 9.81
"""m/s², along −z of the base frame (the arm stands upright on its stand)."""

LINK_MASS = np.array([3.761, 8.058, 2.846, 1.37, 1.3, 0.365])
"""kg, links 1..6 (shoulder, upper arm, forearm, wrist 1, wrist 2, wrist 3): UR's table."""
LINK_COM = np.array([
    [0.0, -0.02561, 0.00193],
    [0.2125, 0.0, 0.11336],
    [0.15, 0.0, 0.0265],
    [0.0, -0.0018, 0.01634],
    [0.0, 0.0018, 0.01634],
    [0.0, 0.0, -0.001159],
])
"""m, each link's centre of mass in its own DH frame (the frame after its joint): UR's table."""
RATED_PAYLOAD = 5.0
"""kg, the UR5e's rated payload."""


@dataclass(frozen=True)
class Payload:
    """What the pendant's payload setting says: ``mass`` kg at ``cog`` (m, in ``tool0``)."""

    mass: float = 0.0
    cog: tuple = (0.0, 0.0, 0.0)


@dataclass
class ArmMotion:
    """The arm's motion in the base frame, per sample (N) and link (6; index 0 is link 1).

    origin (N, 7, 3): the base and DH frames 1..6 (``origin[:, 2]`` is the elbow, ``origin[:, 6]``
    the tool flange); axis (N, 6, 3): joint i's axis ``z_{i-1}``; omega, alpha (N, 6, 3);
    com (N, 6, 3) the centres of mass (link 6 with the payload); com_v, com_a (N, 6, 3);
    mass (6,) kg (link 6 with the payload); rot (N, 6, 3, 3) each link frame in the base.
    """

    origin: np.ndarray
    axis: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    com: np.ndarray
    com_v: np.ndarray
    com_a: np.ndarray
    mass: np.ndarray
    rot: np.ndarray
    origin_v: np.ndarray


def _cross(a, b):
    """Cross product over the last axis (3), broadcasting: numpy's own ``cross`` spends most of its
    time moving axes on the small arrays of one sample (the emulator asks every period)."""
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1], axis=-1)


def _as(x, n):
    x = np.asarray(x, dtype=float)
    return np.broadcast_to(x.reshape(-1, 6), (n, 6)) if x.size else np.zeros((n, 6))


def link_masses(payload: Payload = Payload()) -> tuple[np.ndarray, np.ndarray]:
    """``(mass (6,), com (6, 3))``: UR's links with the payload merged into link 6."""
    mass, com = LINK_MASS.copy(), LINK_COM.copy()
    if payload.mass > 0:
        m6 = mass[5] + payload.mass
        com[5] = (mass[5] * com[5] + payload.mass * np.asarray(payload.cog, dtype=float)) / m6
        mass[5] = m6
    return mass, com


def arm_motion(q, qd, qdd=None, payload: Payload = Payload(), gravity: float = GRAVITY) -> ArmMotion:
    """The outward pass: frames, angular rates and the centres of mass' motion (see :class:`ArmMotion`).

    Accelerations include gravity as an upward base acceleration (what the joints must hold up);
    ``qdd=None`` means zero joint accelerations.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    n = q.shape[0]
    qd = _as(qd, n)
    qdd = np.zeros((n, 6)) if qdd is None else _as(qdd, n)
    frames = dh_frames(q)
    rot = np.stack([f[:, :3, :3] for f in frames], axis=1)               # (N, 6, 3, 3)
    origin = np.concatenate([np.zeros((n, 1, 3)), np.stack([f[:, :3, 3] for f in frames], axis=1)], axis=1)
    axis = np.concatenate([np.broadcast_to([0.0, 0.0, 1.0], (n, 1, 3)), rot[:, :5, :, 2]], axis=1)
    mass, com_local = link_masses(payload)
    com = origin[:, 1:] + np.einsum("nkij,kj->nki", rot, com_local)
    omega = np.cumsum(qd[:, :, None] * axis, axis=1)
    w_prev = np.concatenate([np.zeros((n, 1, 3)), omega[:, :-1]], axis=1)
    alpha = np.cumsum(qdd[:, :, None] * axis + _cross(w_prev, qd[:, :, None] * axis), axis=1)
    step = origin[:, 1:] - origin[:, :-1]                                  # o_i − o_{i-1}
    ov = np.cumsum(_cross(omega, step), axis=1)                          # velocity of o_i
    oa = np.cumsum(_cross(alpha, step) + _cross(omega, _cross(omega, step)), axis=1)
    oa = oa + np.array([0.0, 0.0, gravity])
    r = com - origin[:, 1:]
    com_v = ov + _cross(omega, r)
    com_a = oa + _cross(alpha, r) + _cross(omega, _cross(omega, r))
    origin_v = np.concatenate([np.zeros((n, 1, 3)), ov], axis=1)
    return ArmMotion(origin, axis, omega, alpha, com, com_v, com_a, mass, rot, origin_v)


def inverse_dynamics(q, qd, qdd, payload: Payload = Payload(), inertia=None, gravity: float = GRAVITY) -> np.ndarray:
    """Joint torques (N, 6) N·m that move the arm along ``(q, q̇, q̈)`` against gravity.

    ``inertia``: optional (6, 3, 3) kg·m² per link about its centre of mass, in its DH frame
    (UR's model: zero). See the module docstring for the method.
    """
    return _torques(arm_motion(q, qd, qdd, payload, gravity), inertia)


def _torques(m: ArmMotion, inertia=None) -> np.ndarray:
    force = m.mass[None, :, None] * m.com_a                                # (N, 6, 3)
    moment = _cross(m.com, force)                                        # about the base origin
    if inertia is not None:
        inertia_b = np.einsum("nkij,kjl,nkml->nkim", m.rot, np.asarray(inertia, dtype=float), m.rot)
        iw = np.einsum("nkij,nkj->nki", inertia_b, m.omega)
        moment = moment + np.einsum("nkij,nkj->nki", inertia_b, m.alpha) + _cross(m.omega, iw)
    total_f = np.cumsum(force[:, ::-1], axis=1)[:, ::-1]                   # Σ_{j≥i}
    total_m = np.cumsum(moment[:, ::-1], axis=1)[:, ::-1]
    about_joint = total_m - _cross(m.origin[:, :-1], total_f)            # moment about o_{i-1}
    return np.einsum("nki,nki->nk", about_joint, m.axis)


def momentum(q, qd, payload: Payload = Payload()) -> np.ndarray:
    """The robot's linear momentum Σ mⱼ vⱼ (N, 3) kg·m/s, payload included."""
    m = arm_motion(q, qd, None, payload)
    return np.einsum("k,nki->ni", m.mass, m.com_v)


def power(q, qd, qdd, payload: Payload = Payload()) -> np.ndarray:
    """Mechanical power the joints deliver (N,) W: Σᵢ max(τᵢ q̇ᵢ, 0).

    UR limits "the mechanical work produced by the robot"; the kit takes the sum of the
    positive joint powers, which bounds that work from above (braking joints give none back).
    """
    qd = np.asarray(qd, dtype=float).reshape(-1, 6)
    tau = inverse_dynamics(q, qd, qdd, payload)
    return np.clip(tau * qd, 0.0, None).sum(axis=1)


def point_speeds(q, qd, tcp=(0.0, 0.0, 0.0)) -> dict:
    """Speeds (N,) m/s of the points the controller limits: ``tool`` (the TCP, ``tcp`` m in
    ``tool0``), ``flange`` (``tool0``'s origin) and ``elbow`` (the elbow joint, DH frame 2)."""
    return _speeds(arm_motion(q, qd, None), tcp)


def measures(q, qd, qdd, payload: Payload = Payload(), tcp=(0.0, 0.0, 0.0)) -> dict:
    """Everything the controller's safety system measures, from one outward pass: ``torque``
    (N, 6) N·m, ``momentum`` (N,) kg·m/s, ``power`` (N,) W (:func:`power`), and the ``tool``,
    ``flange`` and ``elbow`` speeds (N,) m/s (:func:`point_speeds`)."""
    qd = np.asarray(qd, dtype=float).reshape(-1, 6)
    m = arm_motion(q, qd, qdd, payload)
    tau = _torques(m)
    out = {"torque": tau, "momentum": np.linalg.norm(np.einsum("k,nki->ni", m.mass, m.com_v), axis=1),
           "power": np.clip(tau * qd, 0.0, None).sum(axis=1)}
    out.update(_speeds(m, tcp))
    return out


def _speeds(m: ArmMotion, tcp) -> dict:
    r = np.einsum("nij,j->ni", m.rot[:, 5], np.asarray(tcp, dtype=float))
    tool_v = m.origin_v[:, 6] + _cross(m.omega[:, 5], r)
    return {"tool": np.linalg.norm(tool_v, axis=1), "flange": np.linalg.norm(m.origin_v[:, 6], axis=1),
            "elbow": np.linalg.norm(m.origin_v[:, 2], axis=1)}
