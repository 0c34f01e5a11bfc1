"""The dashboard server's text protocol (port 29999): one request line, one reply line.

:func:`reply` is pure apart from the controller it acts on (the caller holds
``controller.lock``). Replies the ur_rtde client compares exactly are spelled as
the controller spells them (``Starting program``, ``Stopped``, …).
"""
from __future__ import annotations

from . import state as st

GREETING = "Connected: Universal Robots Dashboard Server"
POLYSCOPE_VERSION = "URSoftware 5.15.0.0 (Nov 01 2023)"
SERIAL_NUMBER = "20235500001"
PROGRAM_FILE = "rtde_control.urp"


def reply(controller: st.Controller, line: str) -> tuple[str, bool]:
    """Answer one dashboard request. Returns (reply line, keep the connection open)."""
    req = line.strip()
    low = req.lower()
    c = controller
    if low == "polyscopeversion":
        return POLYSCOPE_VERSION, True
    if low == "version":
        return "5.15.0.0", True
    if low == "get serial number":
        return SERIAL_NUMBER, True
    if low == "get robot model":
        return "UR5", True
    if low == "is in remote control":
        return ("true" if c.remote_control else "false"), True
    if low == "power on":
        c.power_on()
        return "Powering on", True
    if low == "power off":
        c.power_off()
        return "Powering off", True
    if low == "brake release":
        c.brake_release()
        return "Brake releasing", True
    if low == "unlock protective stop":
        c.unlock_protective_stop()
        return "Protective stop releasing", True
    if low == "close safety popup":
        return "closing safety popup", True
    if low == "close popup":
        return "closing popup", True
    if low.startswith("popup "):
        return "showing popup", True
    if low == "restart safety":
        c.clear()
        return "Restarting safety", True
    if low == "play":
        return ("Starting program" if c.play() else "Failed to execute: play"), True
    if low == "stop":
        c.stop_program()
        return "Stopped", True
    if low == "pause":
        return "Pausing program", True
    if low.startswith("load "):
        return f"Loading program: {req[5:].strip()}", True
    if low == "get loaded program":
        return f"Loaded program: {PROGRAM_FILE}", True
    if low == "programstate":
        running = c.runtime_state == st.PLAYING
        return f"{'PLAYING' if running else 'STOPPED'} {PROGRAM_FILE}", True
    if low == "running":
        return f"Program running: {'true' if c.runtime_state == st.PLAYING else 'false'}", True
    if low == "isprogramsaved":
        return f"true {PROGRAM_FILE}", True
    if low == "robotmode":
        return f"Robotmode: {st.ROBOT_MODE_NAMES.get(c.robot_mode, 'RUNNING')}", True
    if low == "safetystatus":
        return f"Safetystatus: {st.SAFETY_NAMES.get(c.safety_mode, 'NORMAL')}", True
    if low == "safetymode":
        return f"Safetymode: {st.SAFETY_NAMES.get(c.safety_mode, 'NORMAL')}", True
    if low.startswith("addtolog "):
        return "Added log message", True
    if low in ("quit", "exit"):
        return "Disconnected", False
    if low == "shutdown":
        return "Shutting down", False
    return f"could not understand: '{req}'", True
