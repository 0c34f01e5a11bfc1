"""``connect(robot="sim" | "ur:HOST", profile="stage", **options) -> Robot``: the one seam.

Rehearsal and the real arm differ by the ``robot`` string only. Options go to the
backend: :class:`~breathless_kit.robot.sim.SimRobot` (``q0``, ``realtime``, ``seed``,
``force_noise``, and the rehearsal's scripting: ``dancer``, ``faults``, ``t0``,
``arm_file``) or :class:`~breathless_kit.robot.ur.URRobot` (``probe_timeout``,
``stale_timeout``, ``upper_range_registers``, ``rt_priority``). ``process`` chooses
whether the backend runs in a supervised driver process (:mod:`.driver`).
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


def backend_class(robot: str):
    """The backend class behind a robot string (:class:`SimRobot` or :class:`URRobot`)."""
    kind, _ = parse_robot(robot)
    if kind == "sim":
        from .sim import SimRobot
        return SimRobot
    from .ur import URRobot
    return URRobot


def _accepted(cls) -> set:
    return set(inspect.signature(cls.__init__).parameters) - {"self", "host", "profile"}


def open_backend(robot: str, profile="stage", in_driver: bool = False, **options) -> Robot:
    """The backend itself, in this process (the driver process calls this; so does ``process=False``)."""
    kind, host = parse_robot(robot)
    cls = backend_class(robot)
    if in_driver and "watchdog" in _accepted(cls):
        from .driver import WATCHDOG_HZ
        options.setdefault("watchdog", WATCHDOG_HZ)
    return cls(*(() if kind == "sim" else (host,)), profile=profile, **options)


def connect(robot="sim", profile="stage", process=None, **options) -> Robot:
    """Open a robot; see the module docstring. A ``Robot`` given is returned unchanged.

    ``process``: run the backend in a supervised driver process
    (:mod:`breathless_kit.robot.driver`). Default: yes for ``ur:HOST`` and the real-time
    simulation; the fast simulation stays in this process (tests, quick previews) unless
    ``process=True``.
    """
    if isinstance(robot, Robot):
        return robot
    kind, host = parse_robot(robot)
    cls = backend_class(robot)
    accepted = _accepted(cls) - {"watchdog"}
    unknown = sorted(set(options) - accepted)
    if unknown:
        raise UserError(f"connect({robot!r}): unknown option(s) {', '.join(unknown)}; "
                        f"this robot accepts {', '.join(sorted(accepted | {'process'}))}")
    if process is None:
        process = kind == "ur" or bool(options.get("realtime"))
    if process:
        from .driver import DriverRobot
        return DriverRobot(robot, profile=profile, **options)
    if any(f[1] == "driver_crash" for f in options.get("faults", ())):
        raise UserError(f"connect({robot!r}): a driver_crash fault needs the driver process; "
                        "pass process=True")
    return open_backend(robot, profile, **options)
