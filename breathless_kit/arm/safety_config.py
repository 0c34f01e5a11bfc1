"""The controller's own safety configuration, as data: what the pendant's Safety screens hold.

A configuration has two limit sets, ``normal`` and ``reduced`` (reduced when the tool crosses
a trigger plane or an input says so), each with the general robot limits — power (W),
momentum (kg·m/s), stopping time (s), stopping distance (m), tool speed and force, elbow
speed and force (m/s, N) — and joint speed limits (rad/s); joint position ranges (rad; in files
``joint_position: [[min, max] °] × 6``, ±360° when not given); the payload and TCP offset as
set on the pendant; safety planes (a point and an outward normal in the base frame;
``restrict: tool`` or ``tool_and_elbow``, or ``trigger_reduced``); and a tool orientation cone
(``tool_orientation: {axis: [x, y, z], angle: °}``: the tool flange's z axis stays within
``angle`` of ``axis``, in the base frame).

The controller checks each limit with a tolerance (UR e-Series user manual, "Safety-related
functions and interfaces"): :data:`TOLERANCE`. The kit stays that far inside every limit, so
that what it lets through is never what the controller stops. Files are YAML (``safety:``
block), read with the kit's bounded YAML reader; every problem names the field and the fix.
Units in files: the pendant's (W, kg·m/s, ms, mm, mm/s, N, °/s, °); in code: SI and radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..core.errors import UserError
from ..core.problems import Problems, decide
from .dynamics import Payload

TOLERANCE = {
    "joint_position": math.radians(5.0), "joint_speed": math.radians(1.15), "plane": 0.040,
    "tool_orientation": math.radians(3.0), "speed": 0.050, "force": 25.0, "momentum": 3.0,
    "power": 10.0, "stopping_time": 0.050, "stopping_distance": 0.040,
}
"""How far outside a limit the safety controller may let the arm go before it stops it
(SI units, rad): the kit's margin inside every configured limit."""

FULL_RANGE = ((-2 * math.pi, 2 * math.pi),) * 6
"""Every joint's position range when a configuration gives none (the UR5e's ±360°)."""

GENERAL = ("power", "momentum", "stopping_time", "stopping_distance", "tool_speed", "tool_force",
           "elbow_speed", "elbow_force")
_FILE_UNITS = {"power": ("W", 1.0), "momentum": ("kg m/s", 1.0), "stopping_time": ("ms", 1e-3),
               "stopping_distance": ("mm", 1e-3), "tool_speed": ("mm/s", 1e-3), "tool_force": ("N", 1.0),
               "elbow_speed": ("mm/s", 1e-3), "elbow_force": ("N", 1.0)}
CONFIG_DIR = Path(__file__).with_name("safety_configs")


@dataclass(frozen=True)
class LimitSet:
    """One limit set (SI units): the general limits and the joint speed limits (6,) rad/s."""

    power: float
    momentum: float
    stopping_time: float
    stopping_distance: float
    tool_speed: float
    tool_force: float
    elbow_speed: float
    elbow_force: float
    joint_speed: tuple = (math.pi,) * 6

    def margin(self, name: str) -> float:
        """The limit less the controller's tolerance: what the kit allows itself."""
        tol = TOLERANCE["speed" if name.endswith("speed") and name != "joint_speed" else
                        "force" if name.endswith("force") else name]
        return getattr(self, name) - tol


@dataclass(frozen=True)
class Plane:
    """A safety plane: ``point`` (3,) m and outward ``normal`` (3,) in ``base``; the restricted
    side is where ``(x − point)·normal > 0``. ``restrict``: ``tool``, ``tool_and_elbow`` or
    ``trigger_reduced`` (crossing it switches to the reduced set)."""

    name: str
    point: tuple
    normal: tuple
    restrict: str = "tool_and_elbow"


@dataclass(frozen=True)
class SafetyConfig:
    """A controller safety configuration (see the module docstring)."""

    name: str
    source: str
    normal: LimitSet
    reduced: LimitSet | None       # None: reduced mode not configured (no trigger plane or input)
    joint_position: tuple = FULL_RANGE
    payload: Payload = Payload()
    tcp: tuple = (0.0, 0.0, 0.0)
    planes: tuple = ()
    tool_cone: tuple | None = None   # (axis (3,), max angle rad)

    def limits(self, mode: str = "normal") -> LimitSet:
        if mode not in ("normal", "reduced"):
            raise UserError(f"limit set {mode!r}: use normal or reduced")
        if mode == "reduced" and self.reduced is None:
            raise UserError(f"safety configuration {self.name!r} has no reduced limit set (reduced mode is not "
                            "configured on its pendant): give it a safety.reduced block, or play the cue in normal mode")
        return self.normal if mode == "normal" else self.reduced

    def with_payload(self, mass: float, cog=(0.0, 0.0, 0.0)) -> "SafetyConfig":
        return replace(self, payload=Payload(float(mass), tuple(float(c) for c in cog)))


def _limit_set(p: Problems, data, where: str) -> LimitSet | None:
    if not isinstance(data, dict):
        p.add(field=where, what=f"expected a mapping of {', '.join(GENERAL)}, got {data!r}")
        return None
    values = {}
    for name in GENERAL:
        unit, scale = _FILE_UNITS[name]
        if name not in data:
            p.add(field=f"{where}.{name}", what=f"missing; give the pendant's {name.replace('_', ' ')} in {unit}")
            continue
        v = data[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            p.add(field=f"{where}.{name}", what=f"expected a positive number of {unit}, got {v!r}")
            continue
        values[name] = float(v) * scale
    speeds = data.get("joint_speed", [180.0] * 6)
    if (not isinstance(speeds, (list, tuple)) or len(speeds) != 6
            or not all(isinstance(s, (int, float)) and not isinstance(s, bool) and 0 < s <= 180 for s in speeds)):
        p.add(field=f"{where}.joint_speed", what=f"expected six joint speeds in °/s, each in (0, 180], got {speeds!r}")
        speeds = None
    unknown = sorted(set(data) - set(GENERAL) - {"joint_speed"})
    for k in unknown:
        p.add(field=f"{where}.{k}", what=f"unknown limit; the limits are {', '.join(GENERAL)}, joint_speed")
    if len(values) < len(GENERAL) or speeds is None:
        return None
    return LimitSet(**values, joint_speed=tuple(math.radians(s) for s in speeds))


def parse_safety_config(data, source: str = "<config>") -> SafetyConfig:
    """A :class:`SafetyConfig` from the mapping of a file's ``safety:`` block; a UserError
    naming every wrong field otherwise."""
    p = Problems(source)
    wrapped = isinstance(data, dict) and "safety" in data
    if wrapped:
        data = data["safety"]
    if isinstance(data, dict) and not wrapped and "normal" not in data:
        raise UserError(f"{source}: not a safety configuration (a mapping with no safety: block and no normal: "
                        "limit set); expected a safety: mapping with normal: and reduced: limit sets")
    if not isinstance(data, dict):
        found = {type(None): "nothing", str: "text", list: "a list", bool: "a yes/no"}.get(
            type(data), "a number" if isinstance(data, (int, float)) else type(data).__name__)
        raise UserError(f"{source}: not a safety configuration (it holds {found}, not a mapping); expected a "
                        "safety: mapping with normal: and reduced: limit sets")
    normal = _limit_set(p, data.get("normal"), "safety.normal")
    # ``reduced: none`` (or no block): reduced mode is not configured, as on a factory-new pendant
    has_reduced = data.get("reduced", "none") not in (None, "none")
    reduced = _limit_set(p, data.get("reduced"), "safety.reduced") if has_reduced else None
    if normal and reduced:
        for name in GENERAL:
            if getattr(reduced, name) > getattr(normal, name):
                p.add(field=f"safety.reduced.{name}", what="is above the normal limit; the controller requires reduced ≤ normal")
    payload = data.get("payload", {}) or {}
    mass = payload.get("mass", 0.0) if isinstance(payload, dict) else None
    cog = payload.get("cog", [0.0, 0.0, 0.0]) if isinstance(payload, dict) else None
    if not isinstance(mass, (int, float)) or isinstance(mass, bool) or not 0 <= mass <= 5.0:
        p.add(field="safety.payload.mass", what=f"expected kg from 0 to 5 (the UR5e's rated payload), got {mass!r}")
        mass = 0.0
    if not (isinstance(cog, (list, tuple)) and len(cog) == 3 and all(isinstance(c, (int, float)) for c in cog)):
        p.add(field="safety.payload.cog", what=f"expected [x, y, z] in m in tool0, got {cog!r}")
        cog = [0.0, 0.0, 0.0]
    planes = []
    for i, pl in enumerate(data.get("planes", []) or []):
        where = f"safety.planes[{i}]"
        if isinstance(pl, dict) and pl.get("at") is not None:   # a plane of the stage's own geometry
            if pl["at"] != "dancer_zone":
                p.add(field=f"{where}.at", what=f"expected dancer_zone, got {pl['at']!r}")
                continue
            from .stage import DEFAULT_STAGE

            point, normal = DEFAULT_STAGE.dancer_plane()
            pl = {"restrict": "trigger_reduced", **pl, "point": list(point), "normal": list(normal)}
        if not isinstance(pl, dict) or not {"point", "normal"} <= set(pl):
            p.add(field=where, what="expected {name, point: [x, y, z] m, normal: [x, y, z], restrict: tool|tool_and_elbow|trigger_reduced}")
            continue
        n = np.asarray(pl["normal"], dtype=float)
        if n.shape != (3,) or not np.linalg.norm(n) > 0:
            p.add(field=f"{where}.normal", what="expected a non-zero [x, y, z]")
            continue
        restrict = pl.get("restrict", "tool_and_elbow")
        if restrict not in ("tool", "tool_and_elbow", "trigger_reduced"):
            p.add(field=f"{where}.restrict", what=f"expected tool, tool_and_elbow or trigger_reduced, got {restrict!r}")
            continue
        planes.append(Plane(str(pl.get("name", f"plane {i}")), tuple(float(x) for x in pl["point"]),
                            tuple(float(x) for x in n / np.linalg.norm(n)), restrict))
    if reduced is None and any(pl.restrict == "trigger_reduced" for pl in planes):
        p.add(field="safety.reduced", what="missing, but a plane triggers reduced mode; give the reduced limit set")
    cone = None
    if data.get("tool_orientation") is not None:
        to = data["tool_orientation"]
        axis = np.asarray(to.get("axis", []), dtype=float) if isinstance(to, dict) else np.zeros(0)
        angle = to.get("angle") if isinstance(to, dict) else None
        if axis.shape != (3,) or not np.linalg.norm(axis) > 0:
            p.add(field="safety.tool_orientation.axis", what="expected a non-zero [x, y, z] in base (the cone's axis)")
        elif isinstance(angle, bool) or not isinstance(angle, (int, float)) or not 0 < angle <= 180:
            p.add(field="safety.tool_orientation.angle", what=f"expected the cone's half-angle in ° (0, 180], got {angle!r}")
        else:
            cone = (tuple(float(x) for x in axis / np.linalg.norm(axis)), math.radians(float(angle)))
    ranges = _joint_ranges(p, data.get("joint_position"))
    decide(p, UserError)
    return SafetyConfig(name=str(data.get("name", Path(source).stem)), source=str(data.get("source", "")),
                        normal=normal, reduced=reduced, payload=Payload(float(mass), tuple(float(c) for c in cog)),
                        tcp=tuple(float(c) for c in data.get("tcp", [0.0, 0.0, 0.0])), planes=tuple(planes),
                        tool_cone=cone, joint_position=ranges)


def _joint_ranges(p: Problems, data) -> tuple:
    """``joint_position: [[min, max] °] × 6`` (Joint Limits > Position Range, within ±360°) in rad;
    no block: ±2π for every joint."""
    if data is None:
        return FULL_RANGE
    ok = isinstance(data, (list, tuple)) and len(data) == 6
    ranges = []
    for r in data if ok else ():
        good = (isinstance(r, (list, tuple)) and len(r) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in r)
                and -360 <= r[0] < r[1] <= 360)
        if not good:
            ok = False
            break
        ranges.append((math.radians(float(r[0])), math.radians(float(r[1]))))
    if not ok:
        p.add(field="safety.joint_position", what="expected six [min, max] ranges in °, each within "
              f"[-360, 360] with min < max (base, shoulder, elbow, wrist 1, wrist 2, wrist 3), got {data!r}")
        return FULL_RANGE
    return tuple(ranges)


def shipped_safety_configs() -> list[str]:
    """The names of the shipped configurations (``arm/safety_configs/*.yaml``)."""
    return sorted(f.stem for f in CONFIG_DIR.glob("*.yaml"))


def is_shipped_name(name_or_path) -> bool:
    """True when ``name_or_path`` names a shipped configuration: a bare name (no suffix, no folder)
    with a file in ``arm/safety_configs``. A bare name wins over a file of that name in the current
    folder (give ``./stage`` for that one)."""
    text = str(name_or_path)
    return (bool(text) and Path(text).name == text and not Path(text).suffix
            and text not in (".", "..") and (CONFIG_DIR / f"{text}.yaml").is_file())


def safety_config_path(name_or_path) -> Path:
    """The file a ``--safety`` value means: the shipped one of that name, or the path itself when
    something is there (a file, or a folder or an unreadable file that the reading then names);
    otherwise a UserError that says which of the two it is not."""
    text = str(name_or_path)
    if is_shipped_name(text):
        return CONFIG_DIR / f"{text}.yaml"
    path = Path(text)
    try:
        there = path.exists() or path.is_symlink()
    except OSError:          # a folder on the way that cannot be searched: the reading names it
        there = True
    if there:
        return path
    shipped = ", ".join(shipped_safety_configs())
    if path.suffix or path.name != text:
        raise UserError(f"safety configuration {text!r}: no such file; give the path of a YAML file with a "
                        f"safety: block, or a shipped name ({shipped})")
    raise UserError(f"safety configuration {text!r}: neither a shipped name nor a file; use one of {shipped} "
                    "or a YAML file's path")


def load_safety_config(name_or_path) -> SafetyConfig:
    """A shipped configuration by name (``stage``) or a YAML file of the artist's own (any name:
    :func:`safety_config_path`). A file that cannot be read, is not UTF-8 YAML, holds no mapping or
    not a safety configuration: a UserError naming the file (and the field)."""
    from ..core.files import read_text_bounded
    from ..core.limits import MAX_TEXT_BYTES
    from ..core.safeyaml import YamlError, load_yaml

    path = safety_config_path(name_or_path)
    try:   # read once per version of the file: the design panel asks on every slider move
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    except OSError:
        key = None   # read_text_bounded says what is wrong with the path
    if key in _LOADED:
        return _LOADED[key]
    text = read_text_bounded(path, MAX_TEXT_BYTES, "safety configuration (a YAML file)")
    try:
        data = load_yaml(text, f"{path} (a safety configuration)")
    except YamlError as e:
        raise UserError(str(e)) from None
    config = parse_safety_config(data, str(path))
    if key is not None:
        if len(_LOADED) >= 32:
            _LOADED.clear()
        _LOADED[key] = config   # frozen: safe to hand out again
    return config


_LOADED: dict = {}
