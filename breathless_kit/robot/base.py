"""The robot interface shared by the simulated UR5e and the ur_rtde driver.

Get one with :func:`breathless_kit.robot.connect`: ``connect("sim")`` for
rehearsal, ``connect("ur:HOST")`` for the arm (or the controller emulator). Code
that drives a robot (notebooks, the show runner) differs between the two by that
argument only.

Trajectories are data: ``t`` shape (N,) in seconds, ``q`` shape (N, 6) in radians,
controller joint order, sampled at the robot's period ``robot.dt`` (0.002 s).

Operations (all blocking; each raises a :class:`RobotFault` subclass on a fault)::

    robot.state()                       -> RobotState (q, qd, tcp_force, modes, timestamp)
    robot.move_to(q)                    -> StreamStats   safe jerk-limited transition; returns when the
                                                         measured arm is there, at rest (:meth:`Robot.arrive`)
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

A lagging arm: the controller slows the arm by itself (its stopping-time/-distance scaling, the
slow-down before planes and ranges, the pendant's speed slider: RTDE ``speed_scaling`` ×
``target_speed_fraction``), so a servoJ stream falls behind its timeline. Every stream whose
commands end at rest (``move_to``, ``play``) waits, where it ran, until the measured arm has arrived
(:meth:`Robot.arrive`), bounded by :func:`arrival_bound`; a stream ending moving cannot wait (the
next one continues its commands).

``play`` streams through the safety governor (:class:`breathless_kit.safety.Governor`):
a command that would break the profile raises ``GovernorFault``; the robot first sends
the fault's jerk-limited stop ramp, then re-raises it. ``stop`` is an event-like object
(``is_set()``) or a callable returning True to end the stream early with a safe stop.
``on_sample(i, t_i, q_i)`` is called for every sample sent — or, when it has a ``block`` attribute,
``on_sample.block(i0, i1, t, q)`` once per block sent (samples ``i0`` … ``i1 − 1`` of ``t``, ``q``):
a fast simulation sends thousands of samples at once, and one call per block keeps the callback's
Python cost off every 2 ms sample (:func:`sample_hook`). After ``wait_for_tap``,
``robot.tap_trace`` holds the forces it watched: (t (M,) s, f (M, 3) N).

    robot.request_stop()                from any thread: the stream now playing ramps to rest at once;
                                        a teach, force-mode or tap section ends within a period or so
                                        (teach returns the recording so far, force mode ends with the
                                        arm at rest, wait_for_tap returns None)

``connect("ur:HOST")`` (and the real-time sim) runs the backend in a supervised driver
process (:mod:`breathless_kit.robot.driver`): the same interface; a dead driver raises
:class:`DriverCrash` and ``recover()`` starts a new one.

The hooks a driver process (or any caller streaming a trajectory still arriving) uses are
public: :meth:`Robot.stream` (the governed stream, ``from_start=False`` continuing the commands
sent), :attr:`Robot.stop_flag` (what :meth:`Robot.request_stop` sets), :meth:`Robot.motion_state`
(where a transition starts and how the last commands moved), :meth:`Robot.watch_tap` (a tap
watch whose :class:`TapEvent` carries its force trace) and ``teach(seconds, on_samples=…)``.

Rehearsal scripting lives in the simulated robot, as options of ``connect("sim", …)``:
``dancer=SimDancer(seed)`` (she guides teach sections and pushes at tap cues),
``faults=[(controller_time_s, kind), …]`` with kind ``protective_stop | emergency_stop |
disconnect | timeout | driver_crash``, ``t0``, ``arm_file``; in process, ``SimRobot.inject``,
``push``, ``bump``, ``guide`` too. Against the controller emulator, its handle's
``inject(...)`` (protective_stop, emergency_stop, drop, stall).

Faults: one base class, :class:`RobotFault`, whose ``kind`` names it —
:class:`ProtectiveStop` (the controller stopped the arm; call ``recover()``),
:class:`EmergencyStop` (a person must release it first), :class:`ConnectionLost`,
:class:`RobotTimeout` (the controller stopped answering), :class:`DriverCrash` (the driver
process died), :class:`ProgramStopped` (the controller stopped the program unasked: its
watchdog, the pendant), :class:`GovernorStop` (the safety governor refused a command; also a
``GovernorFault``), each carrying ``.stats`` (what was streamed before it) when raised
during a stream.
"""
from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..arm.controller import (  # noqa: F401 - the robot layer's names for the controller's facts
    DT,
    PROTECTIVE_DECELERATION,
    RATE,
    ROBOT_MODE_RUNNING,
    SAFETY_MODE_EMERGENCY_STOP,
    SAFETY_MODE_NORMAL,
    SAFETY_MODE_PROTECTIVE_STOP,
)
from ..core.errors import UserError
from ..motion.trajectory import resample
from ..safety.governor import GovernorFault
from ..arm.ur5e import JOINT_NAMES

log = logging.getLogger("breathless_kit.robot")


START_TOLERANCE = 0.02
"""Largest |q_now − q[0]| per joint (rad) at which ``play`` starts without ``move_to``."""
ARRIVE_TOLERANCE = 1e-3
"""Largest |measured q − last command| per joint (rad) at which the arm has arrived: where
:meth:`Robot.move_to` (and any stream ending at rest) returns (≈ 1 mm at the UR5e's reach)."""
REST_SPEED = 0.01
"""Joint speed (rad/s) below which commands have come to rest (a stream ending slower waits for the
arm) and the measured arm is at rest."""
SERVO_STOP_DECELERATION = 4.0
"""rad/s²: servoStop's deceleration for an arm already at (or near) rest (after the stop ramp)."""
MIN_SCALING = 0.05
"""The speed factor the arrival bound assumes at the least: with the pendant's slider (or the
controller's own scaling) below 5 % the arm is as good as held, and the wait ends in a fault within
twenty times the figure at full speed instead of waiting for ever."""



def sample_hook(on_sample):
    """``on_sample`` as a block callback ``(i0, i1, t, q)``: its own ``block`` when it has one, else a
    loop calling it for each sample ``i0`` … ``i1 − 1`` (see the module: ``on_sample``)."""
    if on_sample is None:
        return None
    block = getattr(on_sample, "block", None)
    if block is not None:
        return block

    def each(i0, i1, t, q):
        for i in range(i0, i1):
            on_sample(i, t[i], q[i])
    return each


class RobotFault(UserError):
    """The robot or the link to it failed; ``recover()`` may bring it back.

    Every robot fault is one of these: ``kind`` names it in show logs and reports
    (``"protective_stop"``, ``"disconnect"``, …); ``stats`` is what was streamed before it;
    ``injected`` / ``fault_id`` say whether a rehearsal scripted it (and which one).
    Faults cross the driver process boundary whole (they pickle with their fields).
    """

    kind = "fault"

    def __init__(self, message: str, stats: "StreamStats | None" = None):
        Exception.__init__(self, message)     # not super(): GovernorStop's other base wants other arguments
        self.message = message
        self.stats = stats
        self.injected = False
        self.fault_id = None

    def __reduce__(self):
        return _rebuild_fault, (type(self), self.message, self.__dict__.copy())


def _rebuild_fault(cls, message, fields):
    e = cls.__new__(cls)
    Exception.__init__(e, message)
    e.__dict__.update(fields)
    return e


class ProtectiveStop(RobotFault):
    """The controller is in protective stop (limits, a collision, an injected fault)."""

    kind = "protective_stop"


class EmergencyStop(RobotFault):
    """The emergency stop is pressed; a person must release it before recovery."""

    kind = "emergency_stop"


class ConnectionLost(RobotFault):
    """The RTDE connection dropped."""

    kind = "disconnect"


class RobotTimeout(RobotFault):
    """The controller stopped answering (no fresh state within the timeout)."""

    kind = "timeout"


class ProgramStopped(RobotFault):
    """The controller stopped the control program without being asked (its watchdog, a stop from the
    pendant or the dashboard): the arm braked to rest; ``recover()`` uploads the program again."""

    kind = "program_stop"


class DriverCrash(RobotFault):
    """The driver process died (ur_rtde aborted, a segfault, a kill); ``recover()`` starts a new one."""

    kind = "driver_crash"


class GovernorStop(RobotFault, GovernorFault):
    """The safety governor refused a command; the robot sent the fault's stop ramp first.

    A robot fault like the others, and still the safety layer's ``GovernorFault``
    (``finding``, ``ramp``, ``accepted``, ``index``)."""

    kind = "governor"

    def __init__(self, message: str, stats=None):
        RobotFault.__init__(self, message, stats)

    @classmethod
    def of(cls, fault: GovernorFault) -> "GovernorStop":
        if isinstance(fault, RobotFault):
            return fault
        e = cls(str(fault), getattr(fault, "stats", None))
        e.finding, e.ramp, e.accepted, e.index = fault.finding, fault.ramp, fault.accepted, fault.index
        return e


FAULT_KINDS = {c.kind: c for c in (ProtectiveStop, EmergencyStop, ConnectionLost, RobotTimeout, DriverCrash,
                                   GovernorStop, ProgramStopped)}
"""Robot fault classes by ``kind``."""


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
    profile_ms: dict | None = field(default=None, repr=False)
    """Where the periods went (a backend that streams one sample a period: the UR's
    :func:`~breathless_kit.robot.ur.period_profile`): per part p50/p99/max (ms) and count."""
    arrival_s: float = 0.0
    """Controller seconds from the last command sent to the measured arm's arrival there (a stream
    ending at rest: :meth:`Robot.arrive`); 0 when the arm kept up or the stream ended moving."""
    lag_rad: float = 0.0
    """The largest |measured q − last command| per joint (rad) when the last command went out: how far
    a lagging arm was behind the stream's end."""

    def to_dict(self) -> dict:
        """The stats JSON of ``breathless play --stats`` (without the arrays and the profile)."""
        d = asdict(self)
        d.pop("q_sent")
        d.pop("stopped_early")
        d.pop("profile_ms")
        d.pop("arrival_s")
        d.pop("lag_rad")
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
    """A watch for a tap: controller time ``t`` (s) of the tap (None: no tap before the timeout or a
    stop), the moving average (N) that fired, how long the wait took, and ``trace``: the forces
    watched, (t (M,) s, f (M, 3) N) — also ``robot.tap_trace`` after :meth:`Robot.wait_for_tap`."""

    t: float | None
    force: float
    waited_s: float
    trace: tuple | None = field(default=None, repr=False)

    @property
    def tapped(self) -> bool:
        return self.t is not None


class StopFlag:
    """An event with the time it was set (``perf_counter()``): a request to stop the stream."""

    def __init__(self):
        self._event = threading.Event()
        self.stamp = 0.0

    def set(self, stamp: float):
        self.stamp = stamp
        self._event.set()

    def clear(self):
        self._event.clear()

    def is_set(self) -> bool:
        return self._event.is_set()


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
    in_driver = False
    """True when a driver process opened this backend (:func:`~breathless_kit.robot.backends.open_backend`)."""

    def __init__(self, profile="stage"):
        self.profile = profile
        self.log: list[str] = []
        self._hist = None          # the last three commands sent, (3, 6) rad; None: none since a stop
        self._gov = None           # the governor of the current run of commands (None: make a new one)
        self.stop_flag = StopFlag()
        """The stop request :meth:`request_stop` sets and every stream checks each period (the driver
        process puts one in shared memory here, so its parent's request reaches the stream at once)."""
        self.hold_latency_s = None
        """Seconds from the last :meth:`request_stop` to the first sample of its ramp (None: no ramp)."""
        self.tap_waited_s = 0.0
        """How long the last :meth:`wait_for_tap` waited (s of controller time), tap or not."""

    # -- the command history and the governor (owned here, for every backend) ---------------
    def _remember(self, sent):
        """Keep the last three commands sent (for stops and transitions that continue them)."""
        sent = np.asarray(sent, dtype=float).reshape(-1, 6)
        if len(sent) == 0:
            return
        base = self._hist if self._hist is not None else np.tile(sent[0], (3, 1))
        self._hist = np.vstack([base, sent])[-3:]

    def _command_rates(self) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration (6,) of the last commands sent (zeros at rest)."""
        h = self._hist
        if h is None:
            return np.zeros(6), np.zeros(6)
        return (h[-1] - h[-2]) / DT, (h[-1] - 2 * h[-2] + h[-3]) / DT ** 2

    def _governor(self):
        """The governor of this run of commands, made from where the commands are (and their rates)."""
        from ..safety import Governor

        if self._gov is None:
            qd, qdd = self._command_rates()
            self._gov = Governor(profile=self.profile, q0=np.array(self._start_q(), dtype=float), dt=DT,
                                 qd0=qd, qdd0=qdd)
        return self._gov

    def _forget_motion(self, history: bool = True):
        """A run of commands ended (a stop, a fault, teach or force mode): a new governor next time,
        and (``history``) no command rates to continue."""
        self._gov = None
        if history:
            self._hist = None

    # -- stopping from any thread ---------------------------------------------------------
    def request_stop(self):
        """Ask the stream now playing to end with its jerk-limited stop, from any thread, at once.

        Returns immediately; the stream sees it within one period (2 ms on the arm; one
        block in the fast simulation). :attr:`hold_latency_s` then tells how long it took to
        the first sample of the ramp."""
        self.stop_flag.set(time.perf_counter())

    def _stop_flag(self, stop):
        """``stop`` (None, an event or a callable) joined with :meth:`request_stop`."""
        asked = self.stop_flag
        return lambda: asked.is_set() or stop_requested(stop)

    def _section_stopped(self, what: str) -> bool:
        """In a teach, force-mode or tap section: True (and noted) when :meth:`request_stop` asked to end
        it; the section then ends as it would at its time (teach/force mode off, the arm at rest)."""
        if not self.stop_flag.is_set():
            return False
        self._ramp_started()
        self.note(f"{what}: ended early (stop requested)")
        return True

    def _ramp_started(self):
        """The first sample of a stop ramp went out: the latency of the request that caused it."""
        if self.stop_flag.is_set():
            self.hold_latency_s = time.perf_counter() - self.stop_flag.stamp
        self.stop_flag.clear()

    # -- what a backend provides ---------------------------------------------------------
    def state(self) -> RobotState:
        raise NotImplementedError

    def _stream(self, t, q, lookahead, gain, stop, on_sample) -> StreamStats:
        raise NotImplementedError

    def _start_q(self) -> np.ndarray:
        """Where a new stream must begin: the controller's current target (6,) rad."""
        return self.state().q

    def motion_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where a new run of commands starts and how the last ones moved: (q (6,) rad, qd (6,) rad/s,
        qdd (6,) rad/s²) — what :meth:`move_to` plans a transition from (in the driver's parent)."""
        return (np.array(self._start_q(), dtype=float), *self._command_rates())

    def stop(self):
        raise NotImplementedError

    def teach(self, seconds: float, on_samples=None):
        """Teach mode for ``seconds``: (t (M,) s from 0, q (M, 6) rad); ``on_samples(stamps, q)``
        receives the samples as they are recorded (controller time), so a caller keeps them even
        if the robot fails before the end."""
        raise NotImplementedError

    def force_hold(self, seconds: float, damping: float = 0.2):
        raise NotImplementedError

    def tug_of_war(self, seconds: float, dampings=(0.2, 0.1, 0.05, 0.02)):
        raise NotImplementedError

    def wait_for_tap(self, threshold: float = 20.0, window: int = 10, timeout: float | None = None):
        """Zero the sensor, baseline, then wait for a push: the :class:`TapEvent`, or None (no tap
        before ``timeout``, or :meth:`request_stop`). The forces watched are kept in ``robot.tap_trace``
        (the newest :data:`~.tap.TRACE_S` seconds), how long it waited in ``robot.tap_waited_s`` (s)."""
        watch = self.watch_tap(threshold, window, timeout)
        self.tap_trace = watch.trace if watch.trace is not None else (np.zeros(0), np.zeros((0, 3)))
        self.tap_waited_s = watch.waited_s
        return watch if watch.tapped else None

    def watch_tap(self, threshold: float = 20.0, window: int = 10, timeout: float | None = None) -> TapEvent:
        """:meth:`wait_for_tap`'s body (the backends'): always a TapEvent, ``t`` None when none came."""
        raise NotImplementedError

    def recover(self) -> list[str]:
        raise NotImplementedError

    def close(self):
        pass

    def kick(self):
        """Tell the controller this client is alive (its watchdog); a no-op where there is none."""

    realtime_driver = False
    """True: a driver process running this backend asks for real-time priority (:mod:`.realtime`)."""

    on_advance = None
    """Called after every controller block by a backend that steps its own controller (the sim):
    the driver process publishes the state there."""

    @classmethod
    def restart_options(cls, options: dict, q, t: float, fired) -> dict:
        """The options for a new backend after its driver process died (``q`` the arm's last
        published pose, ``t`` the controller time, ``fired`` the ids of scripted faults that
        happened). A real controller keeps its own state: the same options."""
        return dict(options)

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
        t, q = check_trajectory(t, q)
        self.stop_flag.clear()
        return self.stream(t, q, lookahead, gain, stop, on_sample)

    def stream(self, t, q, lookahead: float = 0.2, gain: float = 1000, stop=None, on_sample=None,
               from_start: bool = True) -> StreamStats:
        """The streaming hook: a validated ``(t, q)`` through the governor at 500 Hz. ``q`` may be
        anything sliced like an (N, 6) array (the driver process streams a trajectory that is still
        arriving). ``from_start``: the arm must be at ``q[0]`` (:meth:`play`); False continues the
        commands sent so far (a transition planned by :meth:`move_to`)."""
        from ..arm.controller import check_servo

        check_servo(lookahead, gain, prefix="")   # before anything is sent
        if not from_start:
            return self._governed(t, q, lookahead, gain, self._stop_flag(stop), on_sample)
        here = self._start_q()
        gap = np.abs(q[0] - here)
        if gap.max() > START_TOLERANCE:
            j = int(gap.argmax())
            raise UserError(f"play: the trajectory starts {gap[j]:.3f} rad away from the arm on joint "
                            f"{JOINT_NAMES[j]}; "
                            "call robot.move_to_start(t, q) first")
        return self._governed(t, q, lookahead, gain, self._stop_flag(stop), on_sample)

    def _governed(self, t, q, lookahead, gain, stop, on_sample) -> StreamStats:
        try:
            stats = self._stream(t, q, lookahead, gain, stop, on_sample)
            return stats if stats.stopped_early else self.arrive(stats, lookahead, gain, stop)
        except GovernorFault as e:
            raise GovernorStop.of(e) from None
        except (RobotFault, UserError):
            raise
        except Exception:
            # anything else inside the stream (a caller's on_sample that raised, a full disk while
            # saving): the arm still comes to rest on the jerk-limited ramp before the error goes up
            try:
                self.stop()
            except Exception:  # noqa: BLE001 - the original error is the one to report
                pass
            raise

    # -- a lagging arm: waiting for it at the end of a stream ----------------------------------
    def arm_now(self) -> tuple[np.ndarray, np.ndarray, float, float]:
        """The measured arm for :meth:`arrive`: (q (6,) rad, qd (6,) rad/s, controller time s, speed
        factor) — the factor the controller applies to the commanded speeds now (RTDE
        ``speed_scaling`` × ``target_speed_fraction``: its own limiter times the pendant's slider;
        1 where nothing slows the arm). Raises the typed fault in force (a protective stop, …)."""
        s = self.state()
        return s.q, s.qd, s.timestamp, 1.0

    def _idle(self, seconds: float):
        """Let ``seconds`` pass with the last command held (the controller keeps servoing it)."""
        time.sleep(seconds)

    def arrive(self, stats: StreamStats, lookahead: float = 0.1, gain: float = 600, stop=None) -> StreamStats:
        """After a stream: when its commands ended at rest (below :data:`REST_SPEED`), wait until the
        measured arm has arrived at the last one — within :data:`ARRIVE_TOLERANCE` per joint and at
        rest — however long the controller's scaling makes a lagging arm take, but no longer than
        :func:`arrival_bound` (then the arm is braked and a :class:`RobotFault` says why). The wait
        runs where the stream ran (the driver process): :meth:`request_stop` (and ``stop``) end it
        at once with :meth:`stop` (``stats.stopped_early``), and a fault meanwhile is raised as in the
        stream. A stream ending moving returns at once (the next one continues the commands; a
        lagging arm then lags it: ``stats.lag_rad``). Sets ``stats.arrival_s`` and ``stats.lag_rad``."""
        from .emulator.motion import servo_time_constant

        stop = self._stop_flag(stop)
        try:
            rate, _ = self._command_rates()
            target = np.array(self._start_q(), dtype=float)
            q, qd, t0, factor = self.arm_now()
            stats.lag_rad = float(np.abs(target - q).max())
            if np.abs(rate).max() > REST_SPEED:
                if stats.lag_rad > ARRIVE_TOLERANCE:
                    self.note(f"stream ended moving {stats.lag_rad:.3f} rad behind its last command (speed factor "
                              f"{factor:.2f}): the next stream starts behind")
                return stats
            tau = servo_time_constant(lookahead, gain)
            behind = path_behind(stats.q_sent, q)
            slowest, now = max(factor, MIN_SCALING), t0
            while not arrived(q, qd, target):
                if stop():
                    self._ramp_started()
                    self.stop()
                    stats.stopped_early = True
                    self.note(f"arrival: stopped (stop requested) {np.abs(target - q).max():.3f} rad short, "
                              f"after {now - t0:.2f} s of waiting")
                    return stats
                slowest = min(slowest, max(factor, MIN_SCALING))
                bound = arrival_bound(behind, stats.lag_rad, tau, slowest)
                if now - t0 > bound:
                    gap = np.abs(target - q)
                    j = int(gap.argmax())
                    self.stop()
                    raise RobotFault(f"{self.name}: the arm did not arrive within {bound:.2f} s (the bound at speed "
                                     f"factor {slowest:.2f}): {gap[j]:.3f} rad short on {JOINT_NAMES[j]}, moving "
                                     f"{np.abs(qd).max():.3f} rad/s, speed factor now {factor:.2f} (the pendant's "
                                     "speed slider × the controller's scaling); braked to rest; check the arm and the "
                                     "slider, then robot.recover() and move_to again")
                self._idle(DT)
                q, qd, now, factor = self.arm_now()
            stats.arrival_s = float(now - t0)
            if stats.arrival_s > 10 * DT:
                self.note(f"arrival: the arm arrived {stats.arrival_s:.2f} s after the last command "
                          f"({stats.lag_rad:.3f} rad behind it then)")
            return stats
        except RobotFault as e:
            self._forget_motion()
            if e.stats is None:
                e.stats = stats
            raise

    def move_to(self, q_target, qd_target=None, qdd_target=None, lookahead: float = 0.1,
                gain: float = 600) -> StreamStats:
        """Go to ``q_target`` (6,) rad through the safety layer's jerk-limited transition.

        Returns when the measured arm has arrived (:meth:`arrive`: within :data:`ARRIVE_TOLERANCE`,
        at rest), however much the controller's speed scaling or the pendant's slider slows it,
        within a bound from the transition and the scaling; :meth:`request_stop` ends the wait at
        once. With ``qd_target`` / ``qdd_target`` (rad/s, rad/s²) the arm arrives moving, ready for
        a stream whose first sample is ``q_target``: the transition's last sample is left
        for that stream to send, and it returns when the rest is sent (a moving arm cannot wait;
        an arrival speed below :data:`REST_SPEED` counts as rest and waits).
        :meth:`move_to_start` works them out for a trajectory.
        """
        from ..arm.controller import check_servo
        from ..safety import transition

        check_servo(lookahead, gain, prefix="")
        self.stop_flag.clear()
        q_target = np.asarray(q_target, dtype=float).reshape(6)
        moving = qd_target is not None and np.abs(qd_target).max() > 1e-9
        s = self.state()
        q_from = self._start_q()
        if not moving and np.abs(q_target - q_from).max() < 1e-6 and arrived(s.q, s.qd, q_target):
            return StreamStats()
        qd_from, qdd_from = self._command_rates()
        t, q = transition(q_from, q_target, qd_from=qd_from, qdd_from=qdd_from, profile=self.profile,
                          qd_to=qd_target, qdd_to=qdd_target)
        t, q = resample(t, q, RATE)   # a transition is usually already on the grid
        q = q[1:-1] if moving else q[1:]
        self.note(f"move_to: {t[-1]:.2f} s transition" + (" (arriving moving)" if moving else ""))
        if not len(q):
            if moving:
                return StreamStats()
            t, q = np.zeros(1), np.array(q_from, dtype=float).reshape(1, 6)   # already commanded there: the
        return self.stream(t[:len(q)], q, lookahead, gain, from_start=False)   # one sample waits for the arm

    def move_to_start(self, t, q, **options) -> StreamStats:
        """:meth:`move_to` the first sample of ``(t, q)`` with its velocity and acceleration."""
        t, q = check_trajectory(t, q)
        qd, qdd = start_rates(q)
        return self.move_to(q[0], qd, qdd, **options)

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


def servo_stop_rate(speed: float, watchdog_hz: float) -> float:
    """servoStop's deceleration (rad/s²) for an arm whose fastest joint moves at ``speed`` rad/s:
    :data:`SERVO_STOP_DECELERATION` near rest (after the stop ramp); an arm still moving (lagging its
    commands: the controller's scaling, the pendant's slider) brakes within half the watchdog's
    period — servoStop blocks the control interface until the arm is at rest and nothing feeds the
    watchdog meanwhile — at most :data:`~breathless_kit.arm.controller.PROTECTIVE_DECELERATION`, the
    arm's own hardest. ``watchdog_hz`` 0: no watchdog, the gentle rate."""
    if not watchdog_hz:
        return SERVO_STOP_DECELERATION
    return float(min(max(SERVO_STOP_DECELERATION, float(speed) * 2 * watchdog_hz), PROTECTIVE_DECELERATION))


def arrived(q, qd, target, tolerance: float = ARRIVE_TOLERANCE) -> bool:
    """The measured arm (q (6,) rad, qd (6,) rad/s) is at ``target`` (6,) within ``tolerance`` per
    joint and at rest (below :data:`REST_SPEED`)."""
    return bool(np.abs(np.asarray(target) - np.asarray(q)).max() <= tolerance and np.abs(qd).max() <= REST_SPEED)


def path_behind(q_sent, q, block: int = 65536) -> float:
    """Seconds of the commanded path (q_sent (N, 6) rad, 500 Hz) still ahead of the measured arm ``q``:
    from the sent sample nearest it to the last. A path that passes the same pose twice (within
    :data:`ARRIVE_TOLERANCE` of the nearest) counts from the later pass. In blocks: bounded memory
    over an hour's stream."""
    if q_sent is None or not len(q_sent):
        return 0.0
    q = np.asarray(q, dtype=float)
    n = len(q_sent)

    def gaps(end):
        return np.abs(np.asarray(q_sent[max(0, end - block):end], dtype=float) - q).max(axis=1)

    nearest = min(float(gaps(end).min()) for end in range(n, 0, -block))
    for end in range(n, 0, -block):
        near = np.flatnonzero(gaps(end) <= nearest + ARRIVE_TOLERANCE)
        if near.size:
            return (n - 1 - (max(0, end - block) + int(near[-1]))) * DT
    return 0.0


def arrival_bound(behind_s: float, lag_rad: float, tau: float, factor: float) -> float:
    """How long (s, controller time) :meth:`Robot.arrive` waits at most for a lagging arm.

    Scaled by ``factor`` (the controller's speed scaling × the slider), the arm covers what is left of
    the commanded path (``behind_s`` of it at full speed) in ``behind_s / factor``, then closes the
    servo's error (``lag_rad`` at most) with the servo's time constant stretched the same way,
    ``tau / factor``, down to :data:`ARRIVE_TOLERANCE`: ``(tau / factor)·(1 + ln(lag / tolerance))``.
    The bound is twice that (a real controller's filter is not this first-order model, and its
    scaling varies along the way: ``factor`` is the lowest seen) plus one state-check period (10 dt)."""
    settle = (tau / factor) * (1.0 + math.log(max(lag_rad / ARRIVE_TOLERANCE, 1.0)))
    return 2.0 * (behind_s / factor + settle) + 10 * DT


def start_rates(q, dt: float = DT) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (6,) rad/s and acceleration (6,) rad/s² at the start of a (N, 6) stream."""
    q = np.asarray(q, dtype=float)
    if len(q) < 3:
        return np.zeros(6), np.zeros(6)
    return (q[1] - q[0]) / dt, (q[2] - 2 * q[1] + q[0]) / dt ** 2


def wall_sleep_until(deadline: float):
    """Sleep until ``time.perf_counter()`` reaches ``deadline`` (coarse sleep, then spin)."""
    while True:
        left = deadline - time.perf_counter()
        if left <= 0:
            return
        time.sleep(left - 0.0005 if left > 0.001 else 0)
