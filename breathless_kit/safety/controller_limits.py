"""The controller's own limits over a motion: what the UR5e's safety system will measure.

For a ``(t, q)`` trajectory and a :class:`~breathless_kit.arm.safety_config.SafetyConfig`,
:func:`controller_quantities` gives per sample (SI units): the robot's linear momentum and
mechanical power (:mod:`breathless_kit.arm.dynamics`, payload included), the tool (TCP) and
elbow speeds, each joint's torque against its rated torque, and the stopping time and
distance a protective stop would take from that sample. :func:`check_controller_limits` finds
the spans where one of them goes beyond its limit less the controller's tolerance
(:data:`~breathless_kit.arm.safety_config.TOLERANCE`), so that the kit stops short of the
controller.

Stopping model: the controller reacts within one period (``DT``), then every joint
decelerates in proportion, the fastest at
:data:`~breathless_kit.arm.controller.PROTECTIVE_DECELERATION`, so the arm stops along its
path and every point's speed falls linearly to zero. Stopping time from a sample is
``DT + max|q̇| / a``; a point moving at ``v`` travels ``v·DT + v·(time − DT)/2``. This is the kit's
model of the arm's braking (:mod:`breathless_kit.arm.braking`; the emulator brakes the same way); UR's published stopping
tables (user manual, appendix) measure longer stops for full extension and payload, so a
configured stopping limit close to the model's value leaves little margin — the check says
which quantity binds.

Derivatives are central differences on the samples (``np.gradient``, second order).
All but the joint positions fall with speed: momentum ∝ speed, power ∝ speed³ (inertial)
plus gravity's share, tool and elbow speed ∝ speed, stopping distance ∝ speed².

Fast path (:class:`ControllerCheck`, what the lint runs on every sample of an 8-hour show):
the full Newton–Euler pass costs tens of µs a sample in numpy, so each sample is first
screened by upper bounds that need only the joint speeds and accelerations. A point P
carried by joints 1..k moves at ``|v_P| ≤ Σᵢ |q̇ᵢ| ρᵢ(P)``, ``ρᵢ(P)`` a bound on its distance
from joint i's axis over every pose (the largest distance over :data:`POSES` random poses,
×1.05 + 5 mm: the distance is smooth in the joints, so the sampled maximum misses the true one
by far less than that, and ``tests/test_lint_controller.py`` checks that the screen never clears
a sample the exact pass would flag); its acceleration
``|a_P| ≤ Σᵢ |q̈ᵢ| ρᵢ(P) + 3·W·Σᵢ |q̇ᵢ| ρᵢ(P)`` besides gravity (sums over the joints that
move P, W = Σ|q̇ᵢ| over them: the axes' own turning and the centripetal terms); momentum
``≤ Σⱼ mⱼ |v_cⱼ|``; a joint's torque ``≤ Gᵢ + Σ_{j beyond it} mⱼ ρᵢⱼ |a_cⱼ|`` (Gᵢ the most gravity
asks of it over the same poses, the same ×1.05; 0 for the vertical base axis); power
``≤ Σᵢ |τᵢ| |q̇ᵢ|``. Only samples whose bound reaches a limit less its tolerance get the
exact pass (:func:`~breathless_kit.arm.dynamics.measures`), so the verdict is the exact one and
the cost is that of the bounds wherever the arm is far from its limits (most of a show).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..arm import dynamics
from ..arm.braking import braking_distance, braking_scale, stopping_time, stopping_time_scale
from ..arm.controller import DT
from ..arm.safety_config import TOLERANCE, LimitSet, SafetyConfig
from ..arm.ur5e import DH_A, DH_D, EFFORT_LIMIT, JOINT_NAMES

QUANTITIES = {"momentum": "kg·m/s", "power": "W", "tool_speed": "m/s", "elbow_speed": "m/s",
              "stopping_time": "s", "stopping_distance": "m", "torque": "N·m", "joint_speed": "rad/s"}
GENERAL_KINDS = ("momentum", "power", "tool_speed", "elbow_speed", "stopping_time", "stopping_distance")
"""The general limits the lint checks per sample (their limit set's value less the tolerance)."""


def stopping(qd, speed) -> tuple[np.ndarray, np.ndarray]:
    """``(time (N,) s, distance (N,) m)`` of a protective stop from joint speeds ``qd`` (N, 6)
    for a point moving at ``speed`` (N,) m/s (see the module docstring)."""
    w = np.abs(np.asarray(qd, dtype=float)).max(axis=1)
    return stopping_time(w), braking_distance(speed, w)


def controller_quantities(t, q, config: SafetyConfig) -> dict:
    """Per-sample quantities (see :data:`QUANTITIES`) of ``(t, q)``: t (N,) s, q (N, 6) rad.

    ``torque`` is (N, 6) N·m; the rest (N,). ``stopping_distance`` is the larger of the tool's
    and the elbow's (the controller limits both)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(t.size, 6)
    qd = np.gradient(q, t, axis=0, edge_order=2)
    qdd = np.gradient(qd, t, axis=0, edge_order=2)
    got = dynamics.measures(q, qd, qdd, config.payload, config.tcp)
    stop_t, tool_d = stopping(qd, got["tool"])
    _, elbow_d = stopping(qd, got["elbow"])
    return {"momentum": got["momentum"], "power": got["power"], "tool_speed": got["tool"],
            "elbow_speed": got["elbow"], "stopping_time": stop_t,
            "stopping_distance": np.maximum(tool_d, elbow_d), "torque": got["torque"]}


@dataclass(frozen=True)
class LimitSpan:
    """One span where a controller limit (less its tolerance) is exceeded."""

    kind: str
    limit_set: str
    t_start: float
    t_end: float
    value: float
    limit: float
    joint: str | None = None

    @property
    def unit(self) -> str:
        return QUANTITIES[self.kind]

    def message(self) -> str:
        who = f"{self.joint} " if self.joint else ""
        what = self.kind.replace("_", " ")
        return (f"{self.t_start:.3f}–{self.t_end:.3f} s: {who}{what} reaches {self.value:.3g} {self.unit} "
                f"against the controller's {self.limit_set} limit less its tolerance, {self.limit:.3g} {self.unit}; "
                "slow this span down (breathless lint --fix, play --fit) or raise the limit on the pendant")


def _spans(t, over, value, kind, limit, limit_set, joint=None) -> list[LimitSpan]:
    if not over.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], over.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        out.append(LimitSpan(kind, limit_set, float(t[a]), float(t[b - 1]), float(value[a:b].max()), float(limit), joint))
    return out


def check_controller_limits(t, q, config: SafetyConfig, mode: str = "normal",
                            limits: LimitSet | None = None) -> list[LimitSpan]:
    """Every span of ``(t, q)`` beyond the ``mode`` limit set of ``config`` less the controller's
    tolerance, and every span of a joint torque beyond its rated torque. ``limits``: the
    :class:`LimitSet` to use instead of ``config.limits(mode)`` (``mode`` then only names it)."""
    limits = config.limits(mode) if limits is None else limits
    got = controller_quantities(t, q, config)
    t = np.asarray(t, dtype=float).reshape(-1)
    out = []
    for kind in ("momentum", "power", "tool_speed", "elbow_speed", "stopping_time", "stopping_distance"):
        margin = limits.margin(kind)
        out += _spans(t, got[kind] > margin, got[kind], kind, margin, mode)
    tau = np.abs(got["torque"])
    for j, name in enumerate(JOINT_NAMES):
        out += _spans(t, tau[:, j] > EFFORT_LIMIT[j], tau[:, j], "torque", EFFORT_LIMIT[j], "rated", name)
    return sorted(out, key=lambda s: (s.t_start, s.kind))


# --- the fast path: bounds first, the exact pass where they cannot clear a sample ----------------

POSES = 4000
SCREEN_BLOCK = 128
"""Samples per block of the screen's first, block-wise pass."""
"""Random poses (seeded) over which the screen's distances and gravity torques are maximised."""


class Bounds:
    """The constants of the screen (see the module docstring) for one payload and TCP offset:
    ``tool`` (6,) and ``elbow`` (6,) m (ρᵢ of the TCP and of the elbow, 0 for joints that do not
    move it), ``com`` (6 joints, 6 links) m (ρᵢⱼ of link j's centre of mass from joint i's axis,
    0 for j < i), ``mass`` (6,) kg, ``momentum`` (6,) kg·m (Σⱼ mⱼ ρᵢⱼ), ``gravity`` (6,) N·m."""

    def __init__(self, payload=dynamics.Payload(), tcp=(0.0, 0.0, 0.0)):
        rng = np.random.default_rng(0)
        q = rng.uniform(-np.pi, np.pi, (POSES, 6))
        m = dynamics.arm_motion(q, np.zeros((POSES, 6)), None, payload)
        tool = m.origin[:, 6] + np.einsum("nij,j->ni", m.rot[:, 5], np.asarray(tcp, dtype=float))
        self.mass = m.mass

        def far(p, i):                   # the largest distance of points p (N, 3) from joint i's axis
            r = p - m.origin[:, i]
            return float(np.linalg.norm(np.cross(m.axis[:, i], r), axis=1).max()) * 1.05 + 0.005

        self.tool = np.array([far(tool, i) for i in range(6)])
        self.elbow = np.array([far(m.origin[:, 2], i) if i < 2 else 0.0 for i in range(6)])
        self.com = np.array([[far(m.com[:, j], i) if j >= i else 0.0 for j in range(6)] for i in range(6)])
        self.momentum = self.com @ self.mass
        g = np.abs(dynamics.inverse_dynamics(q, np.zeros((POSES, 6)), np.zeros((POSES, 6)), payload))
        self.gravity = g.max(axis=0) * 1.05
        self.gravity[0] = 0.0            # gravity has no moment about the vertical base axis


DEFAULT_SAFETY = "stage"
"""The configuration the lint checks when none is named: the kit's own (``arm/safety_configs/stage.yaml``)."""


def get_safety(safety=DEFAULT_SAFETY):
    """A :class:`SafetyConfig` from a config, a shipped name (``stage``) or a YAML path; None stays
    None (no controller checks). Shipped configurations are read once."""
    if safety is None or isinstance(safety, SafetyConfig):
        return safety
    from ..arm.safety_config import is_shipped_name, load_safety_config

    if not is_shipped_name(safety):       # the artist's own file (any name): read as it is now
        return load_safety_config(safety)
    return _load(str(safety))


@functools.lru_cache(maxsize=16)
def _load(name):
    from ..arm.safety_config import load_safety_config

    return load_safety_config(name)


@functools.lru_cache(maxsize=8)
def bounds(payload=dynamics.Payload(), tcp=(0.0, 0.0, 0.0)) -> Bounds:
    """The :class:`Bounds` of a payload and TCP offset, made once."""
    return Bounds(payload, tcp)


class ControllerCheck:
    """The controller's limits of one limit set, checked on blocks of samples (the lint's fast
    path): :meth:`over` gives, per kind, the samples beyond the limit less its tolerance and their
    exact values. ``limit_set`` names the set (``normal``/``reduced``); ``limits`` may be any
    :class:`LimitSet` (the show passes the reduced one)."""

    def __init__(self, config: SafetyConfig, limit_set: str = "normal", limits: LimitSet | None = None,
                 share: float = 1.0):
        self.config = config
        self.limit_set = limit_set
        self.limits = config.limits(limit_set) if limits is None else limits
        self.bounds = bounds(config.payload, tuple(config.tcp))
        self.share = share
        """How much of the controller's tolerance to keep: 1 (the lint, the retime, the planner) or ½
        (the governor: never stricter than the lint on what it passed, still short of the controller)."""
        self.margin = {k: getattr(self.limits, k) - share * (getattr(self.limits, k) - self.limits.margin(k))
                       for k in GENERAL_KINDS}
        self.joint_speed = np.asarray(self.limits.joint_speed, dtype=float) - share * TOLERANCE["joint_speed"]
        self.exact = 0          # samples that needed the exact pass (for the benchmark)
        self.screened = 0
        self.joint_speed_checked = np.ones(6, dtype=bool)
        """Joints whose speed this check judges; :meth:`within_profile` drops the joints a profile's
        velocity limit already holds tighter (its finding would repeat the profile's)."""

    def within_profile(self, velocity) -> "ControllerCheck":
        """Leave the joint speeds to a profile whose velocity limits (6,) rad/s are at or below these."""
        self.joint_speed_checked = np.asarray(velocity, dtype=float) > self.joint_speed
        return self

    def screen(self, qd, qdd) -> np.ndarray:
        """(N,) True where the bounds cannot clear the sample: the exact pass must decide.

        The bounds grow with every joint's |q̇| and |q̈|, so a stretch of samples whose per-joint
        maxima clear is clear sample by sample: the whole block of samples first, then blocks of
        :data:`SCREEN_BLOCK` samples, then the samples of the blocks that do not clear (a slow
        passage costs a few operations per chunk). The maxima are taken joint by joint over
        contiguous rows (a transposed copy: a strided reduction costs ten times more)."""
        n = qd.shape[0]
        B = SCREEN_BLOCK
        if n < 4 * B:
            return self._screen(np.abs(qd), np.abs(qdd))
        wT = np.abs(np.ascontiguousarray(qd.T))         # (6, N)
        aT = np.abs(np.ascontiguousarray(qdd.T))
        need = np.zeros(n, dtype=bool)
        if not self._screen(wT.max(axis=1)[None], aT.max(axis=1)[None])[0]:
            return need
        nb = n // B
        blocks = np.flatnonzero(self._screen(wT[:, :nb * B].reshape(6, nb, B).max(axis=2).T,
                                             aT[:, :nb * B].reshape(6, nb, B).max(axis=2).T))
        if blocks.size:
            rows = (blocks[:, None] * B + np.arange(B)).ravel()
            need[rows] = self._screen(np.abs(qd[rows]), np.abs(qdd[rows]))
        need[nb * B:] = self._screen(np.abs(qd[nb * B:]), np.abs(qdd[nb * B:]))
        return need

    def _screen(self, w, a) -> np.ndarray:
        b = self.bounds
        tool = w @ b.tool
        elbow = w @ b.elbow
        fastest = w.max(axis=1)
        m = self.margin
        need = (tool > m["tool_speed"]) | (elbow > m["elbow_speed"]) | (w @ b.momentum > m["momentum"])
        need |= stopping_time(fastest) > m["stopping_time"]
        need |= braking_distance(np.maximum(tool, elbow), fastest) > m["stopping_distance"]
        # |a_cⱼ| ≤ Σ_{i≤j} aᵢ ρᵢⱼ + 3 W_j Σ_{i≤j} wᵢ ρᵢⱼ besides gravity, per link j (N, 6)
        acc = a @ b.com + 3.0 * np.cumsum(w, axis=1) * (w @ b.com)
        tau = (acc * b.mass) @ b.com.T + b.gravity              # (N, 6): Gᵢ + Σ_{j≥i} mⱼ ρᵢⱼ |a_cⱼ|
        need |= (tau > EFFORT_LIMIT).any(axis=1)
        need |= np.einsum("ij,ij->i", tau, w) > m["power"]
        return need

    def over(self, t, q, qd, qdd) -> list:
        """``[(kind, joint or None, rows, values, limit)]`` for the samples of ``(q, q̇, q̈)`` (N, 6)
        beyond a limit less its tolerance (rated torque for ``torque``, the limit set's joint speed
        less 1.15 °/s for ``joint_speed``): ``rows`` indices into the block, ``values`` their
        exact measures (SI units)."""
        out = []
        for j in np.flatnonzero(self.joint_speed_checked):
            w = np.abs(qd[:, j])
            r = np.flatnonzero(w > self.joint_speed[j])
            if r.size:
                out.append(("joint_speed", JOINT_NAMES[j], r, w[r], float(self.joint_speed[j])))
        rows = np.flatnonzero(self.screen(qd, qdd))
        self.screened += len(q)
        self.exact += rows.size
        if rows.size == 0:
            return out
        got = dynamics.measures(q[rows], qd[rows], qdd[rows], self.config.payload, self.config.tcp)
        stop_t, tool_d = stopping(qd[rows], got["tool"])
        _, elbow_d = stopping(qd[rows], got["elbow"])
        values = {"momentum": got["momentum"], "power": got["power"], "tool_speed": got["tool"],
                  "elbow_speed": got["elbow"], "stopping_time": stop_t,
                  "stopping_distance": np.maximum(tool_d, elbow_d)}
        for kind in GENERAL_KINDS:
            sel = values[kind] > self.margin[kind]
            if sel.any():
                out.append((kind, None, rows[sel], values[kind][sel], self.margin[kind]))
        tau = np.abs(got["torque"])
        for j in np.flatnonzero((tau > EFFORT_LIMIT).any(axis=0)):
            sel = tau[:, j] > EFFORT_LIMIT[j]
            out.append(("torque", JOINT_NAMES[j], rows[sel], tau[sel, j], float(EFFORT_LIMIT[j])))
        return out

    def stretch(self, q, qd, qdd, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Per sample: the local time stretch ×K that brings every controller limit (× ``scale``)
        within reach, and the index of the driving one in :data:`STRETCH_CODES` (K ≤ 1: it passes).

        K from how each quantity falls with a stretch: speeds, momentum ∝ 1/K; the braking part
        of the stopping time ∝ 1/K; stopping distance ``v·DT/K + v·w/(2aK²)`` (its quadratic's
        root); power ≤ P/K (its gravity share ∝ 1/K, the rest faster); a torque's inertial share
        ∝ 1/K² over what gravity leaves of the rating (infinite when gravity alone takes it: a
        ``holding_torque`` the retime refuses beforehand). (The slow-down before a plane, the cone or
        a joint range, the last of :data:`STRETCH_CODES`, is the retime's: :func:`.approach.need`.)"""
        n = q.shape[0]
        need = np.zeros(n)
        code = np.zeros(n, dtype=np.int16)
        w = np.abs(qd)
        js = w / (self.joint_speed * scale) * self.joint_speed_checked
        j = np.argmax(js, axis=1)
        need = js[np.arange(n), j]
        code = j.astype(np.int16)
        rows = np.flatnonzero(self.screen(qd, qdd))
        if rows.size == 0:
            return need, code
        m = {k: v * scale for k, v in self.margin.items()}
        qr, qdr, qddr = q[rows], qd[rows], qdd[rows]
        got = dynamics.measures(qr, qdr, qddr, self.config.payload, self.config.tcp)
        wmax = np.abs(qdr).max(axis=1)
        v = np.maximum(got["tool"], got["elbow"])
        with np.errstate(divide="ignore"):              # the stretch 1/s that brings the stop within D
            k_dist = 1.0 / braking_scale(v, m["stopping_distance"], wmax)
        z = np.zeros_like(qr)
        held = np.abs(dynamics.inverse_dynamics(qr, z, z, self.config.payload))
        inertial = np.abs(got["torque"] - dynamics.inverse_dynamics(qr, z, z, self.config.payload))
        room = EFFORT_LIMIT * scale - held
        with np.errstate(divide="ignore", invalid="ignore"):
            k_tau = np.where(room > 0, np.sqrt(inertial / np.maximum(room, 1e-12)), np.inf).max(axis=1)
        cand = np.stack([got["tool"] / m["tool_speed"], got["elbow"] / m["elbow_speed"],
                         got["momentum"] / m["momentum"], got["power"] / m["power"],
                         1.0 / stopping_time_scale(wmax, max(m["stopping_time"], DT + 1e-9)), k_dist, k_tau], axis=1)
        c = np.argmax(cand, axis=1)
        k = cand[np.arange(rows.size), c]
        better = k > need[rows]
        need[rows[better]] = k[better]
        code[rows[better]] = (6 + c[better]).astype(np.int16)
        return need, code


STRETCH_CODES = tuple(f"joint speed {j}" for j in JOINT_NAMES) + (
    "tool speed", "elbow speed", "momentum", "power", "stopping time", "stopping distance", "torque",
    "slow-down before a plane, the tool cone or a joint range")
"""The limits :meth:`ControllerCheck.stretch` names, in its code order."""
