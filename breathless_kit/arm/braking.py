"""The kit's model of how the UR5e brakes in a protective stop, in one place.

The controller reacts within one period (``DT``), then every joint decelerates in proportion,
the fastest at :data:`~breathless_kit.arm.controller.PROTECTIVE_DECELERATION` (``a``), so the arm
stops along its path and every point's speed falls linearly to zero. From joint speeds whose
fastest is ``w`` (rad/s), a point (or a margin: a plane's distance, the tool cone's angle, a
joint's room to the end of its range) closing at ``v`` travels

    braking_distance = v·DT + v·w / (2a)            (stopping time DT + w/a)

Slowing the whole motion by ``s`` scales both ``v`` and ``w``: the distance is
``s·v·DT + s²·v·w/(2a)``, and :func:`braking_scale` is the largest ``s`` that keeps it within a
given room (the root of that quadratic). What uses it: the lint's stopping time and distance
(:mod:`breathless_kit.safety.controller_limits`) and its slow-down before planes, the tool cone
and joint ranges (:mod:`breathless_kit.safety.approach`); the emulator's own scaling for the same
limits (:mod:`breathless_kit.robot.emulator.state`) — the kit predicts exactly what the emulated
controller does. UR's published stopping tables measure longer stops for full extension and
payload; a real arm may brake later than this model says.
"""
from __future__ import annotations

import math

import numpy as np

from .controller import DT, PROTECTIVE_DECELERATION


def stopping_time(w, dt: float = DT):
    """Seconds a protective stop takes from a fastest joint speed ``w`` ≥ 0 rad/s (scalar or array)."""
    return dt + w / PROTECTIVE_DECELERATION


def stopping_time_scale(w, limit: float, dt: float = DT):
    """The largest ``s ≥ 0`` with ``stopping_time(s·w) ≤ limit``: ``a·(limit − dt)/w`` (``inf`` at rest,
    0 when the reaction alone takes the limit). Scalars or arrays."""
    room = max(float(limit) - dt, 0.0) * PROTECTIVE_DECELERATION
    if np.ndim(w) == 0:
        return math.inf if w <= 0 else room / float(w)
    with np.errstate(divide="ignore"):
        return np.where(np.asarray(w) > 0, room / np.asarray(w, dtype=float), np.inf)


def braking_distance(speed, w, dt: float = DT):
    """How far (m, or rad for an angle) a point closing at ``speed`` travels in a protective stop
    from a fastest joint speed ``w`` rad/s: ``speed·dt + speed·w/(2a)`` (scalars or arrays)."""
    return speed * dt + speed * w / (2 * PROTECTIVE_DECELERATION)


def braking_scale(speed, room, w, dt: float = DT):
    """The largest ``s ≥ 0`` with ``braking_distance(s·speed, s·w) ≤ room``: how much of its speed
    a motion may keep for the stop to end within ``room``. ``inf`` where nothing closes
    (``speed ≤ 0``), 0 where there is no room. Scalars (the emulator, every period) or arrays."""
    if np.ndim(speed) == 0 and np.ndim(room) == 0 and np.ndim(w) == 0:
        speed, room, w = float(speed), float(room), float(w)
        if speed <= 0:
            return math.inf
        if room <= 0:
            return 0.0
        a, b = speed * w / (2 * PROTECTIVE_DECELERATION), speed * dt
        return 2 * room / (b + math.sqrt(b * b + 4 * a * room))    # (−b + √(b² + 4a·room)) / 2a, stable
    speed, room, w = np.broadcast_arrays(np.asarray(speed, float), np.asarray(room, float), np.asarray(w, float))
    a, b = speed * w / (2 * PROTECTIVE_DECELERATION), speed * dt
    with np.errstate(divide="ignore", invalid="ignore"):
        s = 2 * room / (b + np.sqrt(b * b + 4 * a * np.maximum(room, 0.0)))
    return np.where(speed <= 0, np.inf, np.where(room <= 0, 0.0, s))


__all__ = ["braking_distance", "braking_scale", "stopping_time", "stopping_time_scale"]
