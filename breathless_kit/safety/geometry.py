"""Clearance checks over whole trajectories: self-collision, floor, stand, dancer zone.

Exact capsule distances cost a few microseconds per pose, too much for an 8-hour
show at 500 Hz. :func:`clearances` computes them on every ``stride``-th sample (an
anchor) and certifies the samples in between with the Lipschitz bound of
:func:`collision.lipschitz_weights`: a pose within ``Σ L_j |Δq_j|`` of a pose that
is well clear is clear too. An anchor's pair distance is exact wherever it could
decide its block (below the clearance plus the most the block moves); elsewhere a
cheap lower bound, above that, certifies the block as well. Only samples the bound
cannot certify get the exact computation — so every sample is checked, and the
answer is the same as checking each one exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arm import ur5e
from . import collision as col
from ..arm.stage import Stage


@dataclass
class Clearances:
    """Violations of one batch of poses: for each check, ``name → (indices, distance)``.

    ``self_`` is keyed by link pair, the others by link; ``indices`` are positions
    in the batch whose surface distance (m) is below the required clearance.
    """

    self_: dict
    floor: dict
    stand: dict
    dancer_zone: dict
    exact_fraction: float = 0.0


def _exact(q, stage: Stage, profile, zone_active: bool, self_clearance=None):
    """Distances for poses ``q`` (n, 6): dict check → (K, n) array, exact wherever they are
    below the check's clearance (above it they may be lower bounds). ``self_clearance`` (n,)
    replaces the profile's self-clearance pose by pose (the anchors of :func:`clearances` need
    the exact distance wherever it could decide a neighbour)."""
    model = col.capsule_model(stage.tool_length, stage.tool_radius)
    a, b = col._segments_arm_plane(q, model)
    out = {"self": col.self_distances(q, stage.tool_length, stage.tool_radius,
                                      clearance=profile.self_clearance if self_clearance is None else self_clearance,
                                      segments=(a, b))}
    env = [col.CAPSULE_LINKS.index(n) for n in col.ENV_LINKS]
    ea, eb = col._to_base(a[env], q), col._to_base(b[env], q)
    rad = model[3][env]
    out["floor"] = np.minimum(ea[:, 2], eb[:, 2]) - rad[:, None] - stage.floor_z
    out["stand"] = col.box_distances(ea, eb, rad, stage.stand_box, profile.stand_clearance)
    if zone_active:
        out["dancer_zone"] = col.box_distances(ea, eb, rad, stage.dancer_zone, 0.0)
    return out


def _thresholds(profile):
    return {"self": profile.self_clearance, "floor": profile.floor_clearance,
            "stand": profile.stand_clearance, "dancer_zone": 0.0}


def clearances(q, stage: Stage, profile, stride: int = 16) -> Clearances:
    """Every sample of ``q`` (N, 6) checked; see the module docstring.

    Returns the violating samples per pair / link with their exact distances (m).
    """
    q = np.asarray(q)
    n = q.shape[0]
    zone = bool(stage.dancer_zone_active)
    thr = _thresholds(profile)
    anchors = np.arange(0, n, stride)
    if anchors[-1] != n - 1:
        anchors = np.append(anchors, n - 1)
    # Nearest anchor at or before each sample (sample i's is anchor i // stride: the first
    # ``groups`` anchors own ``stride`` samples each), and the bound on how far each sample moved
    # from it (the weights in q's precision, 1e-5 larger to cover its rounding).
    groups = -(-n // stride)

    def owner(per_anchor):   # per anchor → per sample
        return np.repeat(per_anchor[:groups], stride, axis=0)[:n]

    dq = np.abs(q - owner(q[anchors]))
    tl, tr = stage.tool_length, stage.tool_radius
    weights = [(col.lipschitz_weights(tl, tr, links, pan=pan) * (1 + 1e-5)).astype(q.dtype)
               for links, pan in ((col.CAPSULE_LINKS, False), (col.ENV_LINKS, True))]
    move_self, move_env = dq @ weights[0], dq @ weights[1]
    # An anchor's self-distance decides its block only where it is below the clearance plus the
    # most the block moves; above that, the cheap lower bound certifies the block as well.
    block = np.zeros(anchors.size, move_self.dtype)
    block[:groups] = np.pad(move_self, (0, groups * stride - n)).reshape(groups, stride).max(1)
    coarse = _exact(q[anchors], stage, profile, zone, self_clearance=thr["self"] + block)
    need = np.zeros(n, dtype=bool)
    for name, d in coarse.items():
        worst = owner(d.min(axis=0)) - (move_self if name == "self" else move_env)
        need |= worst <= thr[name]
    need[anchors] = False
    exact_idx = np.flatnonzero(need)
    fine = _exact(q[exact_idx], stage, profile, zone) if exact_idx.size else None
    results = {}
    keys = {"self": list(col.PAIRS), "floor": list(col.ENV_LINKS), "stand": list(col.ENV_LINKS),
            "dancer_zone": list(col.ENV_LINKS)}
    for name in ("self", "floor", "stand", "dancer_zone"):
        found = {}
        if name in coarse:
            idx = np.concatenate([anchors, exact_idx])
            vals = coarse[name] if fine is None else np.concatenate([coarse[name], fine[name]], axis=1)
            order = np.argsort(idx, kind="stable")
            idx, vals = idx[order], vals[:, order]
            for k, key in enumerate(keys[name]):
                bad = vals[k] < thr[name]
                if bad.any():
                    found[key] = (idx[bad], vals[k, bad])
        results[name] = found
    return Clearances(results["self"], results["floor"], results["stand"], results["dancer_zone"],
                      exact_fraction=(anchors.size + exact_idx.size) / max(n, 1))


def tcp_positions(q, tool_length: float = 0.05) -> np.ndarray:
    """The tool tip (tool0 moved ``tool_length`` along its z) in ``base``, (N, 3) m.

    Closed form, component by component (the lint computes it at every sample, in
    float32 when ``q`` is float32: about 1e-6 m, 1e-3 m/s on speeds at 500 Hz).
    """
    q = np.asarray(q)
    if q.dtype != np.float32:
        q = q.astype(float)
    d1, d4, d5, d6 = (float(v) for v in ur5e.DH_D[[0, 3, 4, 5]])
    a2, a3 = float(ur5e.DH_A[1]), float(ur5e.DH_A[2])
    p2 = q[:, 1]
    p3 = p2 + q[:, 2]
    p4 = p3 + q[:, 3]
    c4, s4, c5, s5 = np.cos(p4), np.sin(p4), np.cos(q[:, 4]), np.sin(q[:, 4])
    # arm-plane coordinates (u along the arm, v up, w along the parallel joint axes)
    reach = d6 + float(tool_length)
    u = a2 * np.cos(p2) + a3 * np.cos(p3) + d5 * s4 - reach * s5 * c4
    v = d1 + a2 * np.sin(p2) + a3 * np.sin(p3) - d5 * c4 - reach * s5 * s4
    w = d4 + reach * c5
    c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
    return np.stack([c1 * u + s1 * w, s1 * u - c1 * w, v], -1)
