"""The UR e-Series controller's facts, in one place: what the kit streams at and what the
controller answers with.

- The real-time interface runs at **500 Hz**: servoJ targets and RTDE state every
  ``DT`` = 2 ms (``RATE``). Every ``(t, q)`` the kit streams is sampled on that grid.
- The RTDE ``robot_mode``, ``safety_mode`` and ``runtime_state`` codes, as ur_rtde 1.6.5 and
  the controller report them (the emulator answers with the same numbers).
- servoJ's accepted ranges: lookahead 0.03–0.2 s, gain 100–2000 (:func:`check_servo`).
- The kit arms the controller's watchdog at ``WATCHDOG_HZ``: if the laptop sends nothing for
  one period, the controller stops the program and the arm brakes to rest.
"""
from __future__ import annotations

RATE = 500.0
"""Streaming rate of the UR e-Series controller, Hz."""
DT = 1.0 / RATE
"""The controller's period, s (0.002)."""

# robot_mode
ROBOT_MODE_POWER_OFF, ROBOT_MODE_IDLE, ROBOT_MODE_RUNNING = 3, 5, 7
ROBOT_MODE_NAMES = {ROBOT_MODE_POWER_OFF: "POWER_OFF", ROBOT_MODE_IDLE: "IDLE", ROBOT_MODE_RUNNING: "RUNNING"}
# safety_mode
SAFETY_MODE_NORMAL, SAFETY_MODE_REDUCED, SAFETY_MODE_PROTECTIVE_STOP, SAFETY_MODE_EMERGENCY_STOP = 1, 2, 3, 7
SAFETY_MODE_NAMES = {SAFETY_MODE_NORMAL: "NORMAL", SAFETY_MODE_REDUCED: "REDUCED",
                     SAFETY_MODE_PROTECTIVE_STOP: "PROTECTIVE_STOP", SAFETY_MODE_EMERGENCY_STOP: "ROBOT_EMERGENCY_STOP"}
SAFETY_STATUS_BITS = {SAFETY_MODE_NORMAL: 1 << 0, SAFETY_MODE_REDUCED: 1 << 1, SAFETY_MODE_PROTECTIVE_STOP: 1 << 2,
                      SAFETY_MODE_EMERGENCY_STOP: 1 << 7}
"""Bit of RTDE ``safety_status_bits`` set in each safety mode."""
# runtime_state
RUNTIME_STOPPING, RUNTIME_STOPPED, RUNTIME_PLAYING = 0, 1, 2

SERVO_LOOKAHEAD = (0.03, 0.2)
"""servoJ ``lookahead_time`` the controller accepts, s."""
SERVO_GAIN = (100.0, 2000.0)
"""servoJ ``gain`` the controller accepts."""

WATCHDOG_HZ = 10.0
"""The rate the kit arms the controller's watchdog at: silent for 0.1 s, the program stops."""

PROTECTIVE_DECELERATION = 20.0
"""rad/s² on the fastest joint: how hard the arm brakes in a protective stop (every joint
slowing in proportion, so the arm stops along its path). The kit's model of the UR5e's braking,
used by the stopping time/distance checks and by the emulator."""
PROGRAM_STOP_DECELERATION = PROTECTIVE_DECELERATION / 4
"""rad/s² on the fastest joint when the program stops (dashboard stop, the watchdog)."""


def check_servo(lookahead, gain, prefix: str = "--"):
    """servoJ's ranges: lookahead 0.03–0.2 s, gain 100–2000; a UserError naming the flag otherwise."""
    from ..core.options import check_range

    if lookahead is not None:
        check_range(f"{prefix}lookahead", lookahead, *SERVO_LOOKAHEAD, "s")
    if gain is not None:
        check_range(f"{prefix}gain", gain, *SERVO_GAIN)
