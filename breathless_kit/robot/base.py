"""The robot interface shared by the simulated UR5e and the ur_rtde driver.

Get one with :func:`breathless_kit.robot.connect`: ``connect("sim")`` for
rehearsal, ``connect("ur:HOST")`` for the arm (or the controller emulator). Code
that drives a robot (notebooks, the show runner) differs between the two by that
argument only.

Trajectories are data: ``t`` shape (N,) in seconds, ``q`` shape (N, 6) in radians,
controller joint order, sampled at the robot's period ``robot.dt`` (0.002 s).

Operations (all blocking; each raises a :class:`RobotFault` subclass on a fault)::

    robot.state()                       -> RobotState (q, qd, tcp_force, modes, timestamp)
    robot.move_to(q)                    -> StreamStats   safe jerk-limited transition
    robot.move_to_start(t, q)           -> StreamStats   ... arriving with the stream's velocity
    robot.play(t, q, lookahead=0.2, gain=1000, stop=None, on_sample=None) -> StreamStats
    robot.stop()                        decelerate to rest
    robot.teach(seconds)                -> (t, q)        compliant, recorded at 500 Hz
    robot.force_hold(seconds, damping=0.2)               damped force mode
    robot.tug_of_war(seconds, dampings=(...))            force mode, damping stepped down
    robot.wait_for_tap(threshold=20.0, window=10, timeout=None) -> TapEvent
    robot.recover()                     -> list[str]     the steps taken (also logged)
    robot.resume(t, q, index)           safe transition to q[index], then play the rest
    robot.close()

``play`` streams through the safety governor (:class:`breathless_kit.safety.Governor`):
a command that would break the profile raises ``GovernorFault``; the robot first sends
the fault's jerk-limited stop ramp, then re-raises it. ``stop`` is an event-like object
(``is_set()``) or a callable returning True to end the stream early with a safe stop.
``on_sample(i, t_i, q_i)`` is called for every sample sent. After ``wait_for_tap``,
``robot.tap_trace`` holds the forces it watched: (t (M,) s, f (M, 3) N).

Fault injection (rehearsal): ``SimRobot.inject(kind, at_time)`` with kind
``protective_stop | emergency_stop | disconnect | timeout`` at a controller time; against
the controller emulator, its handle's ``inject(...)`` (protective_stop, emergency_stop,
drop, stall). ``SimRobot.push/bump/guide`` script the dancer's forces and hand-guiding.

Faults: :class:`ProtectiveStop` (the controller stopped the arm; call ``recover()``),
:class:`EmergencyStop` (a person must release it first), :class:`ConnectionLost`,
:class:`RobotTimeout` (the controller stopped answering), each
carrying ``.stats`` (what was streamed before it) when raised during a stream.
"""
from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import UserError
from ..ur5e import JOINT_NAMES

log = logging.getLogger("breathless_kit.robot")

RATE = 500.0
"""Streaming rate of the UR e-Series controller, Hz."""
DT = 1.0 / RATE

ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_MODE_EMERGENCY_STOP = 7

START_TOLERANCE = 0.02
"""Largest |q_now − q[0]| per joint (rad) at which ``play`` starts without ``move_to``."""


class RobotFault(UserError):
    """The robot or the link to it failed; ``recover()`` may bring it back."""

    def __init__(self, message: str, stats: "StreamStats | None" = None):
        super().__init__(message)
        self.stats = stats


class ProtectiveStop(RobotFault):
    """The controller is in protective stop (limits, a collision, an injected fault)."""


class EmergencyStop(RobotFault):
    """The emergency stop is pressed; a person must release it before recovery."""


class ConnectionLost(RobotFault):
    """The RTDE connection dropped."""


class RobotTimeout(RobotFault):
    """The controller stopped answering (no fresh state within the timeout)."""


class NotInRemoteControl(UserError):
    """The teach pendant is in local mode: switch it to remote control."""


class NotListening(UserError):
    """Nothing accepts connections at the robot's address."""


class NotAnswering(UserError):
    """Something accepts connections but does not speak RTDE in time."""


@dataclass
class RobotState:
    """A snapshot of the controller.

    q, qd : shape (6,), rad and rad/s; tcp_force : shape (6,), N and N·m (fx fy fz tx ty tz);
    robot_mode / safety_mode : UR codes (7 RUNNING; 1 NORMAL, 3 PROTECTIVE_STOP);
    timestamp : controller time, s.
    """

    q: np.ndarray
    qd: np.ndarray
    tcp_force: np.ndarray
    robot_mode: int
    safety_mode: int
    timestamp: float

    @property
    def protective_stop(self) -> bool:
        return self.safety_mode == SAFETY_MODE_PROTECTIVE_STOP


@dataclass
class StreamStats:
    """What one stream did: the figures of ``breathless play --stats``.

    ``period_ms`` holds p50/p99/max of the wall-clock period between samples (for the
    fast simulation: the nominal period); a deadline miss is a period over 1.5 × dt.
    ``q_sent`` (N, 6) are the commands actually sent after the governor.
    """

    samples_sent: int = 0
    duration_s: float = 0.0
    period_ms: dict = field(default_factory=lambda: {"p50": 0.0, "p99": 0.0, "max": 0.0})
    deadline_misses: int = 0
    max_tracking_error_rad: float = 0.0
    stopped_early: bool = False
    q_sent: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """The stats JSON of ``breathless play --stats`` (without the arrays)."""
        d = asdict(self)
        d.pop("q_sent")
        d.pop("stopped_early")
        return d


def period_stats(periods_s: np.ndarray, dt: float = DT) -> tuple[dict, int]:
    """p50/p99/max (ms) of measured periods (s, shape (M,)) and the count over 1.5·dt."""
    periods_s = np.asarray(periods_s, dtype=float)
    if periods_s.size == 0:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0}, 0
    ms = periods_s * 1e3
    figures = {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}
    return figures, int(np.count_nonzero(periods_s > 1.5 * dt))


@dataclass
class TapEvent:
    """A detected tap: controller time ``t`` (s), the moving average (N) that fired."""

    t: float
    force: float
    waited_s: float


def stop_requested(stop) -> bool:
    """True when ``stop`` (None, an event with ``is_set()`` or a callable) asks to stop."""
    if stop is None:
        return False
    if hasattr(stop, "is_set"):
        return bool(stop.is_set())
    return bool(stop())


def check_force_section(seconds: float, dampings) -> list[float]:
    """The dampings of a force-mode section as floats; :class:`UserError` before anything is sent
    when ``seconds`` is negative or not a number, or a damping is outside 0–1 (the controller's range)."""
    import math

    try:
        ok = math.isfinite(float(seconds)) and float(seconds) >= 0
        values = [float(d) for d in dampings]
    except (TypeError, ValueError):
        raise UserError(f"force mode: seconds and dampings must be numbers, got {seconds!r}, {dampings!r}") from None
    if not ok:
        raise UserError(f"force mode: seconds must be a number, 0 or more, got {seconds!r}")
    if not values:
        raise UserError("force mode: give at least one damping (0–1, the performance used 0.2)")
    for d in values:
        if not (math.isfinite(d) and 0.0 <= d <= 1.0):
            raise UserError(f"force mode: damping {d:g} is outside 0–1 (0 = free, 1 = rigid; the performance "
                            "used 0.2)")
    return values


def check_trajectory(t, q) -> tuple[np.ndarray, np.ndarray]:
    """Validate a ``(t, q)`` stream: shapes, finite values, uniform period dt."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (t.size, 6):
        raise UserError(f"trajectory: q must have shape ({t.size}, 6) to match t, got {q.shape}")
    if t.size < 1:
        raise UserError("trajectory: no samples to play")
    if not (np.isfinite(t).all() and np.isfinite(q).all()):
        raise UserError("trajectory: NaN or infinite values; clean the recording first")
    if t.size > 1:
        dt = np.diff(t)
        if np.max(np.abs(dt - DT)) > 1e-4:
            raise UserError(f"trajectory: samples must be {DT * 1e3:g} ms apart (500 Hz), got periods "
                            f"{dt.min() * 1e3:.3g}–{dt.max() * 1e3:.3g} ms; resample or clean it first")
    return t, q


class Robot:
    """The interface; see the module docstring. Backends implement the ``_`` hooks."""

    dt = DT
    name = "robot"

    def __init__(self, profile="stage"):
        self.profile = profile
        self.log: list[str] = []

    # -- what a backend provides ---------------------------------------------------------
    def state(self) -> RobotState:
        raise NotImplementedError

    def _stream(self, t, q, lookahead, gain, stop, on_sample) -> StreamStats:
        raise NotImplementedError

    def _start_q(self) -> np.ndarray:
        """Where a new stream must begin: the controller's current target (6,) rad."""
        return self.state().q

    def stop(self):
        raise NotImplementedError

    def teach(self, seconds: float):
        raise NotImplementedError

    def force_hold(self, seconds: float, damping: float = 0.2):
        raise NotImplementedError

    def tug_of_war(self, seconds: float, dampings=(0.2, 0.1, 0.05, 0.02)):
        raise NotImplementedError

    def wait_for_tap(self, threshold: float = 20.0, window: int = 10, timeout: float | None = None) -> TapEvent:
        raise NotImplementedError

    def recover(self) -> list[str]:
        raise NotImplementedError

    def close(self):
        pass

    # -- shared logic --------------------------------------------------------------------
    def note(self, message: str):
        """Log one step (kept in ``robot.log`` and sent to the ``breathless_kit.robot`` logger)."""
        self.log.append(message)
        log.info("%s: %s", self.name, message)

    def play(self, t, q, lookahead: float = 0.2, gain: float = 1000, stop=None, on_sample=None) -> StreamStats:
        """Stream ``(t, q)`` (500 Hz) with servoJ through the governor; see the module docstring.

        The arm must already be at ``q[0]`` (within :data:`START_TOLERANCE` of the last
        command), moving as the trajectory starts: use :meth:`move_to_start` first. A
        trajectory cut into chunks plays seamlessly chunk after chunk.
        """
        from ..options import check_servo

        check_servo(lookahead, gain, prefix="")   # before anything is sent
        t, q = check_trajectory(t, q)
        here = self._start_q()
        gap = np.abs(q[0] - here)
        if gap.max() > START_TOLERANCE:
            j = int(gap.argmax())
            raise UserError(f"play: the trajectory starts {gap[j]:.3f} rad away from the arm on joint "
                            f"{JOINT_NAMES[j]}; "
                            "call robot.move_to_start(t, q) first")
        return self._stream(t, q, lookahead, gain, stop, on_sample)

    def move_to(self, q_target, qd_target=None, qdd_target=None, lookahead: float = 0.1,
                gain: float = 600) -> StreamStats:
        """Go to ``q_target`` (6,) rad through the safety layer's jerk-limited transition.

        With ``qd_target`` / ``qdd_target`` (rad/s, rad/s²) the arm arrives moving, ready for
        a stream whose first sample is ``q_target``: the transition's last sample is left
        for that stream to send. :meth:`move_to_start` works them out for a trajectory.
        """
        from ..options import check_servo
        from ..safety import transition

        check_servo(lookahead, gain, prefix="")
        q_target = np.asarray(q_target, dtype=float).reshape(6)
        moving = qd_target is not None and np.abs(qd_target).max() > 1e-9
        s = self.state()
        q_from = self._start_q()
        if not moving and np.abs(q_target - q_from).max() < 1e-6 and np.abs(s.qd).max() < 1e-6:
            return StreamStats()
        qd_from, qdd_from = self._command_rates()
        t, q = transition(q_from, q_target, qd_from=qd_from, qdd_from=qdd_from, profile=self.profile,
                          qd_to=qd_target, qdd_to=qdd_target)
        t, q = _to_rate(t, q)
        q = q[1:-1] if moving else q[1:]
        self.note(f"move_to: {t[-1]:.2f} s transition" + (" (arriving moving)" if moving else ""))
        if not len(q):
            return StreamStats()
        return self._stream(t[:len(q)], q, lookahead, gain, None, None)

    def move_to_start(self, t, q, **options) -> StreamStats:
        """:meth:`move_to` the first sample of ``(t, q)`` with its velocity and acceleration."""
        t, q = check_trajectory(t, q)
        qd, qdd = start_rates(q)
        return self.move_to(q[0], qd, qdd, **options)

    def _command_rates(self) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration (6,) of the last commands sent (zeros at rest)."""
        return np.zeros(6), np.zeros(6)

    def resume(self, t, q, index: int, lookahead: float = 0.2, gain: float = 1000, stop=None,
               on_sample=None) -> StreamStats:
        """Continue a trajectory from sample ``index`` after a fault: transition there, then play."""
        t, q = check_trajectory(t, q)
        index = int(np.clip(index, 0, t.size - 1))
        self.move_to_start(t[index:], q[index:])
        return self.play(t[index:], q[index:], lookahead, gain, stop, on_sample)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start_rates(q, dt: float = DT) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (6,) rad/s and acceleration (6,) rad/s² at the start of a (N, 6) stream."""
    q = np.asarray(q, dtype=float)
    if len(q) < 3:
        return np.zeros(6), np.zeros(6)
    return (q[1] - q[0]) / dt, (q[2] - 2 * q[1] + q[0]) / dt ** 2


def _to_rate(t, q) -> tuple[np.ndarray, np.ndarray]:
    """Resample a ``(t, q)`` transition to the robot period (it is usually already at it)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    if t.size > 1 and np.max(np.abs(np.diff(t) - DT)) <= 1e-6:
        return t, q
    tn = np.arange(0.0, t[-1] - t[0] + DT / 2, DT) + t[0]
    if tn[-1] < t[-1] - 1e-9:
        tn = np.append(tn, tn[-1] + DT)
    qn = np.column_stack([np.interp(tn, t, q[:, j]) for j in range(6)])
    return tn, qn


def wall_sleep_until(deadline: float):
    """Sleep until ``time.perf_counter()`` reaches ``deadline`` (coarse sleep, then spin)."""
    while True:
        left = deadline - time.perf_counter()
        if left <= 0:
            return
        time.sleep(left - 0.0005 if left > 0.001 else 0)
