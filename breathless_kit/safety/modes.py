"""Normal and reduced mode over a motion: which of the controller's two limit sets applies at
each sample, and the spans that break the set in force.

The UR safety system switches to its *reduced* limit set when the tool crosses a
``trigger_reduced`` plane or a configured safety input says so (UR e-Series user manual,
"Safety-related Functions and Interfaces > Modes"). The rule that matters for a show: the
reduced limits apply **from the moment of the switch**, so the arm must already be within
them there, or the controller protective-stops it (for an input the controller accepts both
sets for up to 500 ms; the kit does not lean on that grace). Leaving reduced mode is free
(reduced ≤ normal), but on the way back across a trigger plane the controller keeps the
reduced set within 20 mm of the plane.

The kit's model, a little stricter than the controller's: a sample is *reduced* when the
show asks for it (a cue with ``Reduced: yes``, from the start of its entry transition, where
the arm is at rest, to its end, at rest again) or when the TCP is within the planes'
tolerance (:data:`~breathless_kit.arm.safety_config.TOLERANCE` ``plane``, 40 mm) of a trigger
plane's restricted side, or past it. Every reduced sample is checked against the reduced set
less the controller's tolerance, every other sample against the normal set: so the switch
sample itself is checked against the set it switches into. :func:`mode_spans` returns
:class:`~breathless_kit.safety.controller_limits.LimitSpan`\\ s naming the limit set; all of
them but the planes fall with speed, so slowing the cue (``speed:``) fixes them.
"""
from __future__ import annotations

import numpy as np

from ..arm.safety_config import TOLERANCE, SafetyConfig
from ..arm.ur5e import JOINT_NAMES
from .controller_limits import LimitSpan, controller_quantities

MODES = ("normal", "reduced")
CHECKED = ("momentum", "power", "tool_speed", "elbow_speed", "stopping_time", "stopping_distance")


def tool_position(q, tcp=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The TCP (``tcp`` m in ``tool0``) in the base frame, (N, 3) m, for q (N, 6) rad."""
    from ..arm.safety_geometry import watched

    return watched(q, tcp)["tool"]


def triggered(q, config: SafetyConfig) -> np.ndarray:
    """(N,) bool: the TCP is past a ``trigger_reduced`` plane, or within the plane tolerance of it."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    planes = [p for p in config.planes if p.restrict == "trigger_reduced"]
    out = np.zeros(q.shape[0], dtype=bool)
    if not planes:
        return out
    x = tool_position(q, config.tcp)
    for p in planes:
        out |= (x - np.asarray(p.point)) @ np.asarray(p.normal) > -TOLERANCE["plane"]
    return out


def reduced_mask(q, config: SafetyConfig, asked=None) -> np.ndarray:
    """(N,) bool: where the reduced set applies — asked for (``asked`` (N,) bool or a bool) or a trigger plane."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    mask = triggered(q, config)
    if asked is not None:
        mask |= np.broadcast_to(np.asarray(asked, dtype=bool), mask.shape)
    return mask


def _runs(mask):
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return zip(edges[::2], edges[1::2])


def mode_spans(t, q, config: SafetyConfig, reduced=None, got=None) -> list[LimitSpan]:
    """Every span of ``(t, q)`` beyond the limit set in force less the controller's tolerance.

    ``reduced`` (N,) bool says where the reduced set applies (:func:`reduced_mask`; None: the
    trigger planes alone). Checks momentum, power, tool and elbow speed, stopping time and
    distance, and each joint's speed against the set's joint speed limit; torques are the
    lint's (rated, the same in both sets). ``got``: :func:`controller_quantities` already computed.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(t.size, 6)
    red = reduced_mask(q, config) if reduced is None else np.asarray(reduced, dtype=bool).reshape(t.size)
    if red.any() and config.reduced is None:
        config.limits("reduced")      # raises: the configuration has no reduced set
    got = controller_quantities(t, q, config) if got is None else got
    qd = np.abs(np.gradient(q, t, axis=0, edge_order=2)) if t.size > 2 else np.zeros_like(q)
    out = []
    for mode, where in (("normal", ~red), ("reduced", red)):
        if not where.any():
            continue
        lim = config.limits(mode)
        checks = [(kind, got[kind], lim.margin(kind), None) for kind in CHECKED]
        checks += [("joint_speed", qd[:, j], lim.joint_speed[j] - TOLERANCE["joint_speed"], name)
                   for j, name in enumerate(JOINT_NAMES)]
        for kind, value, limit, joint in checks:
            over = where & (value > limit)
            for a, b in _runs(over):
                out.append(LimitSpan(kind, mode, float(t[a]), float(t[b - 1]), float(value[a:b].max()),
                                     float(limit), joint))
    return sorted(out, key=lambda s: (s.t_start, s.kind))


def switches(t, reduced) -> list[tuple[float, str]]:
    """``[(time s, "reduced" | "normal"), …]``: where the mode changes along ``t``."""
    red = np.asarray(reduced, dtype=bool)
    t = np.asarray(t, dtype=float)
    idx = np.flatnonzero(np.diff(red.astype(np.int8))) + 1
    return [(float(t[i]), "reduced" if red[i] else "normal") for i in idx]
