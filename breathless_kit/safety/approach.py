"""The controller's slow-down before its geometric limits, predicted: planes, the tool cone, joint ranges.

The UR manual: "the joint position limits, the safety planes and the tool orientation limits take
the expected stopping distance into account, i.e. the robot motion will slow down before the limit
is reached". The controller (and the kit's emulator, :meth:`~breathless_kit.robot.emulator.state.
Controller._approach_scale`) scales the arm's speed down whenever a protective stop from its
present speed would not end short of a limit it heads for: with the margin ``g`` to the limit
itself (a plane's distance, m; the cone's half-angle less the tool axis' angle, rad; a joint's
room to the nearer end of its configured range, rad), its rate ``v`` toward it (the watched
point's velocity along the plane's normal, the cone angle's rate, the joint's speed) and the
fastest joint ``w``, it slows the arm when

    v·DT + v·w / (2a) > g                  (:func:`~breathless_kit.arm.braking.braking_distance`)

A servoJ stream it slows falls behind its timeline: the show drifts off the music. So the lint
flags every sample where the motion, :data:`MARGIN` faster than it is, would be slowed
(:func:`~breathless_kit.arm.braking.braking_scale` below ``1 + MARGIN``): the kit stops short of
the controller by 5 % of speed (about 10 % of braking distance) — room for the servo's pull when a
stream's packets arrive late. The rates are analytic (Jacobians at each sample, on central
differences of the samples), the same margins and rates the emulator computes one pose at a time
(:func:`~breathless_kit.arm.safety_geometry.margin_rates`). What the finding says: the speed
toward the limit (m/s, or rad/s for the cone and a joint) against the most the room allows there
(the controller's and the kit's, 5 % under it), the room and the braking distance. It falls with
speed (a stretch ×k multiplies the allowed share by k exactly): retimable, unlike the limit itself.
Most samples never need the exact rates: bounds from the joint speeds alone clear them first
(:func:`screen`). The model is the kit's emulator's; a real controller's braking (UR's stopping
tables) and its own slow-down law may begin earlier than this predicts.
"""
from __future__ import annotations

import numpy as np

from ..arm.braking import braking_distance, braking_scale
from ..arm.safety_config import SafetyConfig
from ..arm.safety_geometry import margin_rates
from ..arm.ur5e import JOINT_NAMES

MARGIN = 0.05
"""How much faster (a share of speed) a motion the lint passes could go before the controller's
slow-down before a plane, the cone or a joint range would begin."""

KINDS = {"plane": "plane_slowdown", "tool_orientation": "orientation_slowdown",
         "joint_position": "joint_range_slowdown"}
"""The lint's finding kind per geometric limit kind."""


def has_geometry(config: SafetyConfig | None) -> bool:
    """Whether ``config`` has a restricting plane, a tool cone or a joint range narrower than ±2π."""
    return config is not None and (any(p.restrict in ("tool", "tool_and_elbow") for p in config.planes)
                                   or config.tool_cone is not None
                                   or any(lo > -2 * np.pi or hi < 2 * np.pi for lo, hi in config.joint_position))


def approach(q, qd, config: SafetyConfig):
    """Per geometric limit of ``config``: ``(limit, margin g (N,), speed toward it (N,) ≥ 0, share (N,))``
    for ``q``, ``qd`` (N, 6) — ``share`` = ``braking_scale`` of the sample: the share of its speed
    the motion may keep before the controller slows it (``inf`` where it does not head for it)."""
    w = np.abs(np.asarray(qd, dtype=float)).max(axis=1)
    out = []
    for limit, g, rate in margin_rates(q, qd, config):
        speed = np.maximum(-rate, 0.0)
        out.append((limit, g, speed, braking_scale(speed, g, w)))
    return out


def screen(q, qd, config: SafetyConfig, w: dict | None = None, scale: float = 1.0) -> np.ndarray:
    """(N,) True where a sample may be slowed before a limit (:data:`MARGIN` faster, within ``scale``):
    the exact rates (:func:`approach`) are needed only there. Bounds on the speed toward each limit
    from the joint speeds alone: a watched point's ≤ Σ|q̇ᵢ|ρᵢ (ρᵢ its farthest distance from joint i's
    axis, :func:`~.controller_limits.bounds`, the bounds the controller check screens with), the cone
    angle's ≤ |ω| ≤ Σ|q̇ᵢ|, a joint's its own speed; the braking needs the margin (at hand from
    ``w``, the :func:`~breathless_kit.arm.safety_geometry.watched` points, or computed)."""
    from ..arm.safety_geometry import margins
    from .controller_limits import bounds

    q = np.asarray(q, dtype=float).reshape(-1, 6)
    a = np.abs(np.asarray(qd, dtype=float).reshape(q.shape))
    fastest = a.max(axis=1)
    b = bounds(config.payload, tuple(config.tcp))
    need = np.zeros(q.shape[0], dtype=bool)
    for limit, g in margins(q, config, w):
        if limit.kind == "plane":
            v = a @ (b.tool if limit.point == "tool" else b.elbow)
        elif limit.kind == "tool_orientation":
            v = a.sum(axis=1)
        else:
            v = a[:, JOINT_NAMES.index(limit.name)]
        need |= braking_scale(v, g, fastest) * scale < 1.0 + MARGIN
    return need


def need(q, qd, config: SafetyConfig, scale: float = 1.0) -> np.ndarray:
    """The stretch (N,) each sample needs so that the controller, :data:`MARGIN` faster, would not slow
    it before a geometric limit (≤ 1: it passes); ``scale`` (< 1) plans inside that. Exact where
    :func:`screen` cannot clear the sample."""
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    k = np.zeros(q.shape[0])
    rows = np.flatnonzero(screen(q, qd, config, scale=scale))
    if rows.size == 0:
        return k
    for _, g, _, share in approach(q[rows], qd[rows], config):
        with np.errstate(divide="ignore"):
            k[rows] = np.maximum(k[rows], np.where(g > 0, (1.0 + MARGIN) / (share * scale), 0.0))
    return k


def detail(g, speed, share, w) -> tuple:
    """``(speed, allowed by the controller, allowed by the kit, room, braking distance, w)`` of one
    sample (SI units; rad for angles): what a finding says."""
    return (float(speed), float(share * speed), float(share * speed / (1.0 + MARGIN)), float(g),
            float(braking_distance(speed, w)), float(w))


__all__ = ["KINDS", "MARGIN", "approach", "detail", "has_geometry", "need", "screen"]
