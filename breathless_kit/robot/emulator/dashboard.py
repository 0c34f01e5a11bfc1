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


# Requests answered with a fixed line (and, where named, a Controller method called first).
FIXED = {
    "polyscopeversion": (POLYSCOPE_VERSION, None),
    "version": ("5.15.0.0", None),
    "get serial number": (SERIAL_NUMBER, None),
    "get robot model": ("UR5", None),
    "power on": ("Powering on", "power_on"),
    "power off": ("Powering off", "power_off"),
    "brake release": ("Brake releasing", "brake_release"),
    "unlock protective stop": ("Protective stop releasing", "unlock_protective_stop"),
    "close safety popup": ("closing safety popup", None),
    "close popup": ("closing popup", None),
    "restart safety": ("Restarting safety", "clear"),
    "stop": ("Stopped", "stop_program"),
    "pause": ("Pausing program", None),
    "get loaded program": (f"Loaded program: {PROGRAM_FILE}", None),
    "isprogramsaved": (f"true {PROGRAM_FILE}", None),
}
CLOSING = {"quit": "Disconnected", "exit": "Disconnected", "shutdown": "Shutting down"}
PREFIXED = {"popup ": "showing popup", "addtolog ": "Added log message"}


def reply(controller: st.Controller, line: str) -> tuple[str, bool]:
    """Answer one dashboard request. Returns (reply line, keep the connection open)."""
    req = line.strip()
    low = req.lower()
    c = controller
    if low in FIXED:
        text, action = FIXED[low]
        if action:
            getattr(c, action)()
        return text, True
    if low in CLOSING:
        return CLOSING[low], False
    for prefix, text in PREFIXED.items():
        if low.startswith(prefix):
            return text, True
    running = c.runtime_state == st.PLAYING
    if low == "is in remote control":
        return ("true" if c.remote_control else "false"), True
    if low == "play":
        return ("Starting program" if c.play() else "Failed to execute: play"), True
    if low.startswith("load "):
        return f"Loading program: {req[5:].strip()}", True
    if low == "programstate":
        return f"{'PLAYING' if running else 'STOPPED'} {PROGRAM_FILE}", True
    if low == "running":
        return f"Program running: {'true' if running else 'false'}", True
    if low == "robotmode":
        return f"Robotmode: {st.ROBOT_MODE_NAMES.get(c.robot_mode, 'RUNNING')}", True
    if low in ("safetystatus", "safetymode"):
        label = "Safetystatus" if low == "safetystatus" else "Safetymode"
        return f"{label}: {st.SAFETY_NAMES.get(c.shown_safety_mode, 'NORMAL')}", True
    return f"could not understand: '{req}'", True
