"""``connect(robot="sim" | "ur:HOST", profile="stage", **options) -> Robot``: the one seam.

Rehearsal and the real arm differ by the ``robot`` string only. Options go to the
backend: :class:`~breathless_kit.robot.sim.SimRobot` (``q0``, ``realtime``, ``seed``,
``force_noise``) or :class:`~breathless_kit.robot.ur.URRobot` (``probe_timeout``,
``stale_timeout``, ``upper_range_registers``, ``rt_priority``).
"""
from __future__ import annotations

import inspect
import re

from ..errors import UserError
from .base import Robot

_HOST = re.compile(r"^[A-Za-z0-9.\-]+$|^\[?[0-9A-Fa-f:]+\]?$")


def parse_robot(robot: str) -> tuple[str, str | None]:
    """``"sim"`` → ("sim", None); ``"ur:HOST"`` → ("ur", HOST); a clear UserError otherwise."""
    s = str(robot).strip()
    if s.lower() == "sim":
        return "sim", None
    if s.lower().startswith("ur:"):
        host = s[3:].strip()
        if not host:
            raise UserError("--robot ur:HOST: give the controller's address, e.g. ur:192.168.1.10")
        if ":" in host and host.count(":") == 1:
            raise UserError(f"--robot {s}: give the address without a port (the UR ports are fixed), e.g. ur:{host.split(':')[0]}")
        if not _HOST.match(host):
            raise UserError(f"--robot {s}: {host!r} is not a host name or IP address")
        return "ur", host.strip("[]")
    raise UserError(f"--robot {s!r}: use 'sim' (the simulated UR5e) or 'ur:HOST' (a UR controller, e.g. ur:192.168.1.10)")


def connect(robot="sim", profile="stage", **options) -> Robot:
    """Open a robot; see the module docstring. A ``Robot`` given is returned unchanged."""
    if isinstance(robot, Robot):
        return robot
    kind, host = parse_robot(robot)
    if kind == "sim":
        from .sim import SimRobot as cls
        args = ()
    else:
        from .ur import URRobot as cls
        args = (host,)
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self", "host", "profile"}
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise UserError(f"connect({robot!r}): unknown option(s) {', '.join(unknown)}; "
                        f"this robot accepts {', '.join(sorted(accepted))}")
    return cls(*args, profile=profile, **options)
