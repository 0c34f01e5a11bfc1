"""Where the arm stands against the configuration's geometric limits: safety planes, the tool
orientation cone and the joint position ranges, as signed margins (positive: inside).

The points the controller watches are the TCP (the tool flange ``tool0`` plus the configured
TCP offset) and the elbow (the origin of DH frame 2, the elbow joint); the tool axis is
``tool0``'s z axis (UR e-Series manual, "Safety Configuration > Planes / Tool Direction").
A plane restricts the side where ``(x − point)·normal > 0``: the margin is ``−(x − point)·normal``
(m). The cone's margin is its half-angle less the angle between the tool axis and the cone's
axis (rad). A joint's margin is its distance to the nearer end of its configured range (rad).
Margins are vectorised over samples: ``q`` (N, 6) rad → (N,) per limit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .safety_config import SafetyConfig
from .ur5e import JOINT_NAMES, dh_frames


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


def margins(q, config: SafetyConfig) -> list[tuple[GeometricLimit, np.ndarray]]:
    """Every geometric limit of ``config`` with its margin (N,) at ``q`` (N, 6): restricting planes
    (tool; tool and elbow), the tool cone, the joint ranges narrower than ±2π."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    out = []
    planes = [p for p in config.planes if p.restrict in ("tool", "tool_and_elbow")]
    if planes or config.tool_cone is not None:
        w = watched(q, config.tcp)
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
