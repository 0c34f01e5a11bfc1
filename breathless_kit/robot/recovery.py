"""Recovery of a UR controller after a protective stop, a stall or a dropped link.

The steps, each logged (``robot.log``) and returned:

1. wait until the controller answers RTDE again with data (the probe, up to
   ``timeout`` s) — ur_rtde's ``disconnect()`` and constructors block on a stalled one;
2. if the link is dead or stale: ``disconnect()`` the old interfaces (kept alive
   afterwards: their destructors can block) and open a fresh receive interface —
   never ``reconnect()`` while the client believes it is connected;
3. dashboard ``unlock protective stop`` (repeated: the controller refuses it for a
   moment after the stop), then ``close safety popup``;
4. the control script: re-upload it (``reuploadScript``) on a live control interface,
   or open a fresh control interface, whose constructor uploads it;
5. wait until the client sees the program running, ``servoStop`` (the next servoJ
   starts from where the arm is, not from a stale target),
   check the state, reset the governor. Resuming goes through ``robot.move_to`` (a safe
   transition from wherever the arm stopped).

This module is part of the UR backend: :class:`URRecovery` is a base of
:class:`~breathless_kit.robot.ur.URRobot` (``robot.recover()``), and it owns the ur_rtde
import and the interfaces retired after a lost link. It does not import the backend.
"""
from __future__ import annotations

import time

from .base import (
    SERVO_STOP_DECELERATION,
    ConnectionLost,
    EmergencyStop,
    NotAnswering,
    ProtectiveStop,
    RobotFault,
    RobotTimeout,
)
from .probe import probe, probe_rtde


_RETIRED: list = []
"""Interfaces replaced after a lost link. ur_rtde's destructor of an interface whose
link dropped can block for good, so the old objects are disconnected and kept here."""


def _rtde():
    try:
        import dashboard_client
        import rtde_control
        import rtde_receive
    except ImportError:
        raise RobotFault("the ur_rtde client is not installed: pip install ur-rtde==1.6.5 (or `make setup`)") from None
    return rtde_control, rtde_receive, dashboard_client


def _disconnect(obj):
    if obj is None:
        return
    try:
        obj.disconnect()
    except RuntimeError:
        pass
    _RETIRED.append(obj)


def _live(robot) -> bool:
    """Both interfaces connected and the data fresh."""
    if robot.c is None or robot.r is None or not (robot.c.isConnected() and robot.r.isConnected()):
        return False
    try:
        robot._fresh()
        time.sleep(0.02)
        robot._fresh()
    except RobotTimeout:
        return False
    return True


class URRecovery:
    """The recovery half of the UR backend (a base of ``URRobot``)."""

    def recover(self) -> list[str]:
        """Bring the controller back after a protective stop, a stall or a dropped link; the steps
        taken (see the module docstring), each logged."""
        return recover_ur(self)


def recover_ur(robot, timeout: float = 6.0) -> list[str]:
    """Recover ``robot`` (a :class:`~breathless_kit.robot.ur.URRobot`); returns the steps taken."""
    _, _, dashboard_client = _rtde()
    steps = []

    def step(s):
        steps.append(s)
        robot.note(f"recover: {s}")

    deadline = time.monotonic() + timeout
    while True:
        try:
            probe_rtde(robot.host, min(1.0, robot.probe_timeout))
            break
        except NotAnswering as e:
            if time.monotonic() > deadline:
                raise RobotTimeout(f"{robot.host}: still not answering after {timeout:g} s ({e}); "
                                   "try recover() again later") from None
            time.sleep(0.1)
    step("controller answers RTDE")

    live = _live(robot)
    if not live:
        _disconnect(robot.c)
        _disconnect(robot.r)
        robot.c = None
        robot.r = None
        step("disconnect()")
        robot._open_receive()
        step("fresh RTDE receive interface")

    def dash(command: str, call):
        for attempt in (0, 1):
            try:
                if robot.dash is None or not robot.dash.isConnected() or attempt:
                    if robot.dash is not None:
                        try:
                            robot.dash.disconnect()
                        except RuntimeError:
                            pass
                    probe(robot.host, robot.probe_timeout)
                    robot.dash = dashboard_client.DashboardClient(robot.host)
                    robot.dash.connect()
                    step("dashboard reconnected")
                call(robot.dash)
                step(f"dashboard: {command}")
                return
            except RuntimeError as e:
                if attempt:
                    raise ConnectionLost(f"{robot.host}: the dashboard server does not answer {command!r} "
                                         f"({e}); check the controller") from None

    time.sleep(0.01)             # a fresh sample, not the one from before the fault
    r = robot.r
    if r.isEmergencyStopped():
        raise EmergencyStop(f"{robot.host}: emergency stop pressed; release it on the pendant, then recover()")
    while r.isProtectiveStopped():
        dash("unlock protective stop", lambda d: d.unlockProtectiveStop())
        settle = time.monotonic() + 0.5
        while r.isProtectiveStopped() and time.monotonic() < settle:
            time.sleep(0.01)
        if time.monotonic() > deadline + 6.0:
            raise ProtectiveStop(f"{robot.host}: the protective stop does not release; check the arm and "
                                 "the pendant, then recover() again")
    dash("close safety popup", lambda d: d.closeSafetyPopup())

    if robot.c is not None and robot.c.isConnected():
        if not robot.c.isProgramRunning():
            if robot._write(robot.c.reuploadScript):
                step("re-uploaded the control script")
            else:
                _disconnect(robot.c)
                robot.c = None
                step("disconnect() (control)")
    if robot.c is None:
        robot._open_control()
        step("fresh RTDE control interface (control script uploaded)")
    # "ready" means ready to stream: the client refuses commands until its own data say
    # the uploaded program runs, which can lag the upload on a loaded machine
    settle = time.monotonic() + 3.0
    while not robot.c.isProgramRunning():
        if time.monotonic() > settle:
            raise RobotTimeout(f"{robot.host}: the control script does not start after the upload; "
                               "check the pendant (remote control, program state), then recover() again")
        time.sleep(0.01)
    step("control script running")
    if not robot._write(robot.c.servoStop, SERVO_STOP_DECELERATION):  # leave servo mode: the next stream starts from the arm, not an old target
        robot._diagnose("servoStop")
    step("servoStop")
    robot._forget_motion()
    if robot.watchdog:
        robot._arm_watchdog()
        step(f"watchdog {robot.watchdog:g} Hz")
    robot._check()
    step("ready")
    return steps
