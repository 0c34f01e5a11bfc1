"""Where the arm stands against the configuration's geometric limits: safety planes, the tool
orientation cone and the joint position ranges, as signed margins (positive: inside).

The points the controller watches are the TCP (the tool flange ``tool0`` plus the configured
TCP offset) and the elbow (the origin of DH frame 2, the elbow joint); the tool axis is
``tool0``'s z axis (UR e-Series manual, "Safety Configuration > Planes / Tool Direction").
A plane restricts the side where ``(x − point)·normal > 0``: the margin is ``−(x − point)·normal``
(m). The cone's margin is its half-angle less the angle between the tool axis and the cone's
axis (rad). A joint's margin is its distance to the nearer end of its configured range (rad).
Margins are vectorised over samples: ``q`` (N, 6) rad → (N,) per limit. For one configuration,
:func:`watch` also gives the watched points' Jacobians (3, 6) — every joint revolute, column
``i`` is ``z_{i-1} × (p − o_{i-1})`` — so that :func:`rates` gives each margin's rate and
:func:`point_speed` the fastest watched point's speed for any joint speeds at the cost of a
matrix product (the emulator asks every 2 ms).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .safety_config import SafetyConfig
from .ur5e import DH_A, DH_ALPHA, DH_D, JOINT_NAMES, dh_frames


@dataclass(frozen=True)
class GeometricLimit:
    """One geometric limit: ``kind`` (plane, tool_orientation, joint_position), ``name`` (the plane's,
    ``cone``, or the joint's), ``point`` (tool, elbow, or the joint), ``unit`` (m or rad)."""

    kind: str
    name: str
    point: str
    unit: str


def watched(q, tcp=(0.0, 0.0, 0.0)) -> dict:
    """``tool`` and ``elbow`` (N, 3) m in the base frame and ``tool_axis`` (N, 3), for q (N, 6) rad."""
    frames = dh_frames(np.asarray(q, dtype=float).reshape(-1, 6))
    last = frames[5]
    tool = last[:, :3, 3] + np.einsum("nij,j->ni", last[:, :3, :3], np.asarray(tcp, dtype=float))
    return {"tool": tool, "elbow": frames[1][:, :3, 3], "tool_axis": last[:, :3, 2]}


def margins(q, config: SafetyConfig, w: dict | None = None) -> list[tuple[GeometricLimit, np.ndarray]]:
    """Every geometric limit of ``config`` with its margin (N,) at ``q`` (N, 6): restricting planes
    (tool; tool and elbow), the tool cone, the joint ranges narrower than ±2π. ``w``: the
    :func:`watched` points of ``q``, when already at hand."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    out = []
    planes = [p for p in config.planes if p.restrict in ("tool", "tool_and_elbow")]
    if planes or config.tool_cone is not None:
        w = watched(q, config.tcp) if w is None else w
        for p in planes:
            for who in ("tool", "elbow") if p.restrict == "tool_and_elbow" else ("tool",):
                beyond = (w[who] - np.asarray(p.point, dtype=float)) @ np.asarray(p.normal, dtype=float)
                out.append((GeometricLimit("plane", p.name, who, "m"), -beyond))
        if config.tool_cone is not None:
            axis, angle = config.tool_cone
            axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
            off = np.arccos(np.clip(w["tool_axis"] @ axis, -1.0, 1.0))
            out.append((GeometricLimit("tool_orientation", "cone", "tool", "rad"), angle - off))
    for j, (lo, hi) in enumerate(config.joint_position):
        if lo > -2 * np.pi or hi < 2 * np.pi:
            out.append((GeometricLimit("joint_position", JOINT_NAMES[j], JOINT_NAMES[j], "rad"),
                        np.minimum(q[:, j] - lo, hi - q[:, j])))
    return out


def margin_rates(q, qd, config: SafetyConfig) -> list[tuple[GeometricLimit, np.ndarray, np.ndarray]]:
    """:func:`rates` over many samples: ``(limit, margin (N,), rate (N,))`` for ``q``, ``qd`` (N, 6)
    (rad, rad/s), the limits and margins of :func:`margins` in its order, each margin's rate per
    second (< 0: heading for the limit). The watched points' velocities are ``Σᵢ q̇ᵢ zᵢ × (p − oᵢ)``
    over the joints that carry them; the cone angle's rate is ``(ω × axis_tool)·axis / sin θ``; a
    joint range's margin is to its nearer end, as the emulator takes it (:func:`rates`, one pose at
    a time, is the emulator's per-period shortcut; the tests hold the two equal)."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    qd = np.asarray(qd, dtype=float).reshape(q.shape)
    out = []
    planes = [p for p in config.planes if p.restrict in ("tool", "tool_and_elbow")]
    if planes or config.tool_cone is not None:
        frames = dh_frames(q)
        n = q.shape[0]
        origins = np.stack([np.zeros((n, 3))] + [f[:, :3, 3] for f in frames[:5]], axis=1)      # o_0..o_5
        axes = np.stack([np.broadcast_to([0.0, 0.0, 1.0], (n, 3))] + [f[:, :3, 2] for f in frames[:5]], axis=1)
        last = frames[5]
        tool = last[:, :3, 3] + np.einsum("nij,j->ni", last[:, :3, :3], np.asarray(config.tcp, dtype=float))
        elbow = frames[1][:, :3, 3]
        spin = axes * qd[:, :, None]                                   # q̇ᵢ zᵢ (N, 6, 3)
        v = {"tool": np.cross(spin, tool[:, None, :] - origins).sum(axis=1),
             "elbow": np.cross(spin[:, :2], elbow[:, None, :] - origins[:, :2]).sum(axis=1)}
        x = {"tool": tool, "elbow": elbow}
        for p in planes:
            nrm, point = np.asarray(p.normal, dtype=float), np.asarray(p.point, dtype=float)
            for who in ("tool", "elbow") if p.restrict == "tool_and_elbow" else ("tool",):
                out.append((GeometricLimit("plane", p.name, who, "m"), -((x[who] - point) @ nrm), -(v[who] @ nrm)))
        if config.tool_cone is not None:
            axis, angle = config.tool_cone
            axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
            z = last[:, :3, 2]
            c = np.clip(z @ axis, -1.0, 1.0)
            dcos = np.cross(spin.sum(axis=1), z) @ axis                  # d(cos θ)/dt
            sin = np.sqrt(np.maximum(1.0 - c * c, 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                rate = np.where(sin > 1e-9, dcos / sin, 0.0)
            out.append((GeometricLimit("tool_orientation", "cone", "tool", "rad"), angle - np.arccos(c), rate))
    for j, (lo, hi) in enumerate(config.joint_position):
        if lo > -2 * np.pi or hi < 2 * np.pi:
            low = q[:, j] - lo <= hi - q[:, j]
            out.append((GeometricLimit("joint_position", JOINT_NAMES[j], JOINT_NAMES[j], "rad"),
                        np.minimum(q[:, j] - lo, hi - q[:, j]), np.where(low, qd[:, j], -qd[:, j])))
    return out


def _chain(q):
    """UR's DH chain for one pose in plain floats (numpy's per-call overhead dominates a single
    chain): the origins o_0..o_6 (7, 3), the axes z_0..z_5 (6, 3) and tool0's rotation (3, 3) —
    the frames of :func:`breathless_kit.arm.ur5e.dh_frames`."""
    r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    p = [0.0, 0.0, 0.0]
    origins, axes = [tuple(p)], [(0.0, 0.0, 1.0)]
    for qi, ca, sa, a, d in zip(q.tolist(), _CA, _SA, _A, _D):
        c, s = math.cos(qi), math.sin(qi)
        tx, ty = a * c, a * s            # A = Rz(θ) Tz(d) Tx(a) Rx(α)
        p = [p[k] + r[3 * k] * tx + r[3 * k + 1] * ty + r[3 * k + 2] * d for k in range(3)]
        a01, a02, a11, a12 = -s * ca, s * sa, c * ca, -c * sa
        r = [v for k in range(3) for v in (r[3 * k] * c + r[3 * k + 1] * s,
                                           r[3 * k] * a01 + r[3 * k + 1] * a11 + r[3 * k + 2] * sa,
                                           r[3 * k] * a02 + r[3 * k + 1] * a12 + r[3 * k + 2] * ca)]
        origins.append(tuple(p))
        axes.append((r[2], r[5], r[8]))
    return np.array(origins), np.array(axes[:6]), np.array(r).reshape(3, 3)


_CA, _SA = [math.cos(x) for x in DH_ALPHA], [math.sin(x) for x in DH_ALPHA]
_A, _D = [float(x) for x in DH_A], [float(x) for x in DH_D]


def _cross(a, b):
    """Row-wise cross product of (k, 3) arrays (numpy's ``cross`` costs more for small arrays)."""
    return a[:, [1, 2, 0]] * b[:, [2, 0, 1]] - a[:, [2, 0, 1]] * b[:, [1, 2, 0]]


@dataclass(frozen=True)
class Watch:
    """One configuration's watched geometry: ``tool``, ``elbow``, ``flange`` (3,) m, ``tool_axis`` (3,),
    ``axes`` (6, 3) the joint axes ``z_0..z_5``, and the Jacobians (3, 6) m/rad of the three points."""

    q: np.ndarray
    tool: np.ndarray
    elbow: np.ndarray
    flange: np.ndarray
    tool_axis: np.ndarray
    axes: np.ndarray
    j_tool: np.ndarray
    j_elbow: np.ndarray
    j_flange: np.ndarray


def watch(q, tcp=(0.0, 0.0, 0.0)) -> Watch:
    """The :class:`Watch` of one configuration ``q`` (6,) rad."""
    q = np.asarray(q, dtype=float).reshape(6)
    origins, axes, rot6 = _chain(q)
    tool = origins[6] + rot6 @ np.asarray(tcp, dtype=float)
    j_tool = _cross(axes, tool - origins[:6]).T
    j_flange = _cross(axes, origins[6] - origins[:6]).T
    j_elbow = np.zeros((3, 6))
    j_elbow[:, :2] = _cross(axes[:2], origins[2] - origins[:2]).T
    return Watch(q, tool, origins[2], origins[6], rot6[:, 2], axes, j_tool, j_elbow, j_flange)


def point_speed(w: Watch, qd) -> float:
    """The fastest of the tool, flange and elbow (m/s) at joint speeds ``qd`` (6,)."""
    qd = np.asarray(qd, dtype=float)
    return float(max(np.linalg.norm(w.j_tool @ qd), np.linalg.norm(w.j_flange @ qd), np.linalg.norm(w.j_elbow @ qd)))


def rates(w: Watch, config: SafetyConfig, qd) -> list[tuple[GeometricLimit, float, float]]:
    """``(limit, margin, rate)`` for each geometric limit of :func:`margins` at ``w``'s configuration
    (the same margins) with the margin's rate per second at joint speeds ``qd`` (6,) (< 0: heading
    for the limit)."""
    qd = np.asarray(qd, dtype=float)
    out = []
    for p in config.planes:
        if p.restrict not in ("tool", "tool_and_elbow"):
            continue
        n, point = np.asarray(p.normal, dtype=float), np.asarray(p.point, dtype=float)
        for who in ("tool", "elbow") if p.restrict == "tool_and_elbow" else ("tool",):
            x, jac = (w.tool, w.j_tool) if who == "tool" else (w.elbow, w.j_elbow)
            out.append((GeometricLimit("plane", p.name, who, "m"), -float((x - point) @ n), -float(n @ (jac @ qd))))
    if config.tool_cone is not None:
        axis, angle = config.tool_cone
        axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        c = float(np.clip(w.tool_axis @ axis, -1.0, 1.0))
        omega = qd @ w.axes                                      # the tool's angular velocity
        spin = np.cross(omega, w.tool_axis) @ axis               # d(cos θ)/dt
        s = math.sqrt(max(1.0 - c * c, 0.0))
        out.append((GeometricLimit("tool_orientation", "cone", "tool", "rad"), angle - math.acos(c),
                    float(spin / s) if s > 1e-9 else 0.0))       # dθ/dt = −d(cos θ)/dt / sin θ; margin = angle − θ
    for j, (lo, hi) in enumerate(config.joint_position):
        if lo > -2 * np.pi or hi < 2 * np.pi:
            low = w.q[j] - lo <= hi - w.q[j]
            out.append((GeometricLimit("joint_position", JOINT_NAMES[j], JOINT_NAMES[j], "rad"),
                        float(min(w.q[j] - lo, hi - w.q[j])), float(qd[j] if low else -qd[j])))
    return out
