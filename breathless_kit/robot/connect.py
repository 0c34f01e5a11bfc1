"""``connect(robot="sim" | "ur:HOST", profile="stage", **options) -> Robot``: the one seam.

Rehearsal and the real arm differ by the ``robot`` string only. Options go to the
backend: :class:`~breathless_kit.robot.sim.SimRobot` (``q0``, ``realtime``, ``seed``,
``force_noise``, and the rehearsal's scripting: ``dancer``, ``faults``, ``t0``,
``arm_file``, ``speed_slider``) or :class:`~breathless_kit.robot.ur.URRobot` (``probe_timeout``,
``stale_timeout``, ``upper_range_registers``, ``rt_priority``). ``process`` chooses
whether the backend runs in a supervised driver process (:mod:`.driver`).

The simulation's stand-ins for the stage (:data:`STAND_INS`: the ``dancer`` who guides,
bumps, pushes and taps the arm, and ``realtime`` pacing) are accepted for every robot, so a
caller — a CLI, the live show, a notebook — reads the same for ``"sim"`` and ``"ur:HOST"``:
a backend that has the real thing (a real arm: the dancer is there, the clock is the wall's)
needs neither and is not given them; ``realtime=False`` it refuses (nothing makes a real arm
run faster than real time). Nothing else tells a caller which backend it has.
"""
from __future__ import annotations

from ..core.errors import UserError
from ..core.options import parse_robot
from .backends import _accepted, backend_class, open_backend
from .base import Robot

STAND_INS = ("dancer", "realtime")
"""Options the simulated robot needs to stand in for the stage and a real arm does not (see the module doc)."""


def backend_options(robot: str, **options) -> dict:
    """The options ``connect(robot, …)`` gives its backend: checked (a clear UserError on an unknown
    one), the stand-ins a real arm does not need left out. A CLI calls it before anything loads."""
    cls = backend_class(robot)
    accepted = _accepted(cls) - {"watchdog"}
    out = dict(options)
    for name in STAND_INS:
        if name in out and name not in accepted:
            if name == "realtime" and not out[name]:
                raise UserError(f"{robot}: a real arm runs in real time; --fast (realtime=False) is for the "
                                "simulated robot (sim) only")
            del out[name]      # the real dancer, the wall clock: the stage has them
    unknown = sorted(set(out) - accepted)
    if unknown:
        raise UserError(f"connect({robot!r}): unknown option(s) {', '.join(unknown)}; "
                        f"this robot accepts {', '.join(sorted(accepted | {'process'}))}")
    return out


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
    options = backend_options(robot, **options)
    if process is None:
        process = kind == "ur" or bool(options.get("realtime"))
    if process:
        from .driver import DriverRobot
        return DriverRobot(robot, profile=profile, **options)
    if any(f[1] == "driver_crash" for f in options.get("faults", ())):
        raise UserError(f"connect({robot!r}): a driver_crash fault needs the driver process; "
                        "pass process=True")
    return open_backend(robot, profile, **options)
