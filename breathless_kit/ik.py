"""Closed-form inverse kinematics of the UR5e, from the DH model of :func:`breathless_kit.ur5e.fk`.

For a pose ``base_T_tool0`` there are up to eight joint solutions: two shoulder
branches × two elbow branches × two wrist branches. :func:`ik` returns all eight,
vectorised over ``(..., 4, 4)``, with a mask of the valid ones and a status per pose;
:func:`ik_branch` picks one branch by name, :func:`ik_nearest` the solution closest to
a previous pose (continuity along a path, angles unwrapped next to it).

Branch names, geometric (so they mean the same whatever the pose):

- ``shoulder``: ``right`` when the wrist centre lies ahead of the shoulder along the
  arm plane's x axis (x1 of the DH frame 1), ``left`` when behind it;
- ``elbow``: ``up`` when the elbow lies above the line from the shoulder joint to the
  wrist_1 joint (world z), ``down`` otherwise;
- ``wrist``: ``noflip`` when ``sin q5 < 0`` (as in :data:`~breathless_kit.ur5e.HOME`),
  ``flip`` otherwise.

Status per pose (:data:`OK`, :data:`UNREACHABLE` and singular flags): a pose outside
the workspace is ``UNREACHABLE`` (no valid solution; the returned angles are the
nearest boundary configuration, finite, never NaN); a pose within ``SINGULAR_TOL`` of
a singularity carries :data:`SHOULDER_SINGULAR` (wrist centre on the cylinder of radius
d4 about the base axis, the two shoulder branches merge), :data:`ELBOW_SINGULAR` (arm
stretched or folded, the elbow branches merge) or :data:`WRIST_SINGULAR` (q5 = 0 or π:
q4 and q6 turn about one axis; q6 is then taken from ``q6_hint``, default 0).

Angles are in (−π, π] (unwrapped next to the previous pose in :func:`ik_nearest`).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .ur5e import DH_A, DH_D

D1, A2, A3, D4, D5, D6 = DH_D[0], DH_A[1], DH_A[2], DH_D[3], DH_D[4], DH_D[5]

OK = 0
UNREACHABLE = 1
SHOULDER_SINGULAR = 2
ELBOW_SINGULAR = 4
WRIST_SINGULAR = 8
STATUS_NAMES = {UNREACHABLE: "unreachable", SHOULDER_SINGULAR: "shoulder singularity",
                ELBOW_SINGULAR: "elbow singularity", WRIST_SINGULAR: "wrist singularity"}

SINGULAR_TOL = 1e-3
"""Distance to a singularity (m for the shoulder, sine of the angle otherwise) reported as singular."""

SHOULDERS, ELBOWS, WRISTS = ("right", "left"), ("up", "down"), ("noflip", "flip")
BRANCHES = tuple(itertools.product(SHOULDERS, ELBOWS, WRISTS))
"""The eight branches in the order of :func:`ik`'s solution axis: (shoulder, elbow, wrist)."""


def branch_index(shoulder: str = "right", elbow: str = "up", wrist: str = "noflip") -> int:
    """Index into :data:`BRANCHES` of a named branch; a clear error for a wrong name."""
    for name, value, allowed in (("shoulder", shoulder, SHOULDERS), ("elbow", elbow, ELBOWS),
                                 ("wrist", wrist, WRISTS)):
        if value not in allowed:
            raise ValueError(f"{name}: expected {' or '.join(allowed)}, got {value!r}")
    return BRANCHES.index((shoulder, elbow, wrist))


def branch_of(q) -> tuple[str, str, str]:
    """The (shoulder, elbow, wrist) branch names of joint positions q (6,)."""
    from .ur5e import fk

    q = np.asarray(q, dtype=float)
    T = fk(q)
    p5 = T[:3, 3] - D6 * T[:3, 2]
    x5 = np.cos(q[0]) * p5[0] + np.sin(q[0]) * p5[1]          # wrist centre along x1
    x4 = A2 * np.cos(q[1]) + A3 * np.cos(q[1] + q[2])        # joint-4 origin along x1
    return ("right" if x5 > 0 else "left", "up" if np.sin(q[2]) * x4 < 0 else "down",
            "noflip" if np.sin(q[4]) < 0 else "flip")


@dataclass(frozen=True)
class IKResult:
    """All eight solutions: ``q`` (..., 8, 6) rad, ``valid`` (..., 8), ``status`` (...) flags."""

    q: np.ndarray
    valid: np.ndarray
    status: np.ndarray

    def describe(self, index=()) -> str:
        """The status of one pose in words (``"ok"``, ``"unreachable"``, ``"wrist singularity"``)."""
        s = int(self.status[index])
        return ", ".join(v for k, v in STATUS_NAMES.items() if s & k) or "ok"


def _wrap(a):
    return np.remainder(a + np.pi, 2 * np.pi) - np.pi


def ik(T, q6_hint=None) -> IKResult:
    """All eight closed-form solutions of ``fk(q) == T``.

    Parameters
    ----------
    T : array-like, shape (..., 4, 4)
        ``base_T_tool0`` poses (metres).
    q6_hint : array-like, shape (...), optional
        q6 to use where the wrist is singular (default 0).

    Returns
    -------
    IKResult with ``q`` (..., 8, 6) in the order of :data:`BRANCHES`.
    """
    T = np.asarray(T, dtype=float)
    if T.shape[-2:] != (4, 4):
        raise ValueError(f"poses must have shape (..., 4, 4), got {T.shape}")
    batch = T.shape[:-2]
    R, p = T[..., :3, :3], T[..., :3, 3]
    z6 = R[..., 2]
    p5 = p - D6 * z6                                    # wrist centre (origin of frame 5)
    r = np.hypot(p5[..., 0], p5[..., 1])
    status = np.zeros(batch, dtype=np.int64)
    status |= np.where(r < D4, UNREACHABLE, 0)
    status |= np.where(np.abs(r - D4) < SINGULAR_TOL, SHOULDER_SINGULAR, 0)
    phi = np.arctan2(p5[..., 1], p5[..., 0])
    alpha = np.arccos(np.clip(D4 / np.maximum(r, 1e-300), -1.0, 1.0))
    # Shoulder: q1 = phi + pi/2 -/+ alpha; "right" (X > 0) is phi + pi/2 - alpha.
    q1 = np.stack([phi + np.pi / 2 - alpha, phi + np.pi / 2 + alpha], axis=-1)     # (..., 2)
    s1, c1 = np.sin(q1), np.cos(q1)
    c5 = (p[..., None, 0] * s1 - p[..., None, 1] * c1 - D4) / D6
    unreach5 = np.abs(c5) > 1 + 1e-12
    c5 = np.clip(c5, -1.0, 1.0)
    a5 = np.arccos(c5)
    q5 = np.stack([-a5, a5], axis=-1)                                               # (..., 2 sh, 2 wr): noflip, flip
    s5 = np.sin(q5)
    wrist_sing = np.abs(s5) < SINGULAR_TOL
    num = -(R[..., None, 0, 1] * s1 - R[..., None, 1, 1] * c1)
    den = R[..., None, 0, 0] * s1 - R[..., None, 1, 0] * c1
    sgn = np.where(s5 < 0, -1.0, 1.0)
    q6 = np.arctan2(sgn * num[..., None], sgn * den[..., None])
    hint = np.zeros(batch) if q6_hint is None else np.broadcast_to(np.asarray(q6_hint, dtype=float), batch)
    q6 = np.where(np.abs(s5) < 1e-12, hint[..., None, None], q6)   # only q4 + q6 is defined there
    s6, c6 = np.sin(q6), np.cos(q6)
    x6, y6 = R[..., None, None, :, 0], R[..., None, None, :, 1]
    # Origin of frame 4 and the x axis of frame 4, from the wrist angles.
    o4 = p5[..., None, None, :] + D5 * (s6[..., None] * x6 + c6[..., None] * y6)
    c5b = np.cos(q5)
    x4 = c5b[..., None] * (c6[..., None] * x6 - s6[..., None] * y6) - s5[..., None] * z6[..., None, None, :]
    S1, C1 = s1[..., None], c1[..., None]
    X = C1 * o4[..., 0] + S1 * o4[..., 1]                # in frame 1: x1 = (c1, s1, 0), y1 = base z
    Y = o4[..., 2] - D1
    c3 = (X * X + Y * Y - A2 * A2 - A3 * A3) / (2 * A2 * A3)
    unreach3 = np.abs(c3) > 1 + 1e-12
    elbow_sing = np.abs(np.sqrt(np.maximum(0.0, 1 - np.clip(c3, -1, 1) ** 2))) < SINGULAR_TOL
    a3 = np.arccos(np.clip(c3, -1.0, 1.0))
    # Elbow up when sin(q3)·X < 0.
    sx = np.where(X >= 0, 1.0, -1.0)
    q3 = np.stack([-sx * a3, sx * a3], axis=-1)                                     # (..., 2, 2, 2 el): up, down
    s3, c3b = np.sin(q3), np.cos(q3)
    Xe, Ye = X[..., None], Y[..., None]
    q2 = np.arctan2(Ye, Xe) - np.arctan2(A3 * s3, A2 + A3 * c3b)
    x4_1 = (C1 * x4[..., 0] + S1 * x4[..., 1])[..., None]
    x4_2 = x4[..., 2][..., None]
    q4 = np.arctan2(x4_2, x4_1) - q2 - q3
    shape = batch + (2, 2, 2)
    out = np.empty(shape + (6,))
    out[..., 0] = np.broadcast_to(q1[..., :, None, None], shape)
    out[..., 1] = q2
    out[..., 2] = q3
    out[..., 3] = q4
    out[..., 4] = np.broadcast_to(q5[..., None], shape)
    out[..., 5] = np.broadcast_to(q6[..., None], shape)
    out = _wrap(out)
    # order (shoulder, wrist, elbow) -> (shoulder, elbow, wrist)
    out = np.swapaxes(out, -3, -2).reshape(batch + (8, 6))
    valid = ~(np.broadcast_to((r < D4)[..., None, None, None], shape)
              | np.broadcast_to(unreach5[..., None, None], shape) | np.broadcast_to(unreach3[..., None], shape))
    valid = np.swapaxes(valid, -2, -1).reshape(batch + (8,))
    status |= np.where(~valid.any(axis=-1), UNREACHABLE, 0)
    status |= np.where(wrist_sing.any(axis=(-1, -2)), WRIST_SINGULAR, 0)
    status |= np.where((elbow_sing & ~unreach3).any(axis=(-1, -2)), ELBOW_SINGULAR, 0)
    return IKResult(q=out, valid=valid, status=status)


def ik_branch(T, shoulder: str = "right", elbow: str = "up", wrist: str = "noflip", q6_hint=None):
    """One named branch: ``(q (..., 6), valid (...), status (...))``."""
    k = branch_index(shoulder, elbow, wrist)
    res = ik(T, q6_hint)
    return res.q[..., k, :], res.valid[..., k], res.status


def unwrap_near(q, q_ref):
    """``q`` moved by whole turns per joint to lie within π of ``q_ref`` (broadcasting)."""
    q = np.asarray(q, dtype=float)
    return q + 2 * np.pi * np.round((np.asarray(q_ref, dtype=float) - q) / (2 * np.pi))


def ik_nearest(T, q_prev):
    """The valid solution nearest ``q_prev`` (..., 6), unwrapped next to it.

    Returns ``(q (..., 6), valid (...), status (...), branch index (...))``; where no
    solution is valid, ``q`` is the nearest boundary configuration and ``valid`` False.
    """
    q_prev = np.asarray(q_prev, dtype=float)
    res = ik(T, q6_hint=q_prev[..., 5])
    cand = unwrap_near(res.q, q_prev[..., None, :])
    d = np.abs(cand - q_prev[..., None, :]).max(axis=-1)
    d = np.where(res.valid, d, d + 1e6)
    k = np.argmin(d, axis=-1)
    q = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :]
    valid = np.take_along_axis(res.valid, k[..., None], axis=-1)[..., 0]
    return q, valid, res.status, k


def pose(xyz, rpy) -> np.ndarray:
    """``base_T_tool0`` (4, 4) from a position (m) and roll-pitch-yaw (rad), R = Rz(y)·Ry(p)·Rx(r)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    T = np.eye(4)
    T[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                 [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                 [-sp, cp * sr, cp * cr]]
    T[:3, 3] = [float(v) for v in xyz]
    return T


def rpy_of(R) -> np.ndarray:
    """Roll-pitch-yaw (3,) rad of a rotation matrix (3, 3), the inverse of :func:`pose`."""
    R = np.asarray(R, dtype=float)
    return np.array([np.arctan2(R[2, 1], R[2, 2]), np.arcsin(np.clip(-R[2, 0], -1, 1)),
                     np.arctan2(R[1, 0], R[0, 0])])


def rot_z(angle) -> np.ndarray:
    """A turn about the base's z axis (4, 4), e.g. for a motif's facing."""
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T
