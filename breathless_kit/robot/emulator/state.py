"""The emulated UR5e controller: registers, the control script's loop, the arm at 500 Hz.

:class:`Controller` is plain data plus :meth:`Controller.step` (advance one period
of ``dt`` = 0.002 s). It is not thread-safe by itself: the server holds
``controller.lock`` around every call. Joint arrays are shape (6,) in rad, rad/s.

The control script (``rtde_control``) is emulated the way the uploaded program
runs: once per period it reads the command register; real-time commands are
applied at once with the status register left at 1 (ready); any other command
runs once, sets the status to 2 (done) when finished — a blocking moveJ or a
stop only when the arm has arrived or stopped — and waits for command 0 to set
the status back to 1.

Limits as on the controller: a joint beyond ±2π or a commanded speed above
π rad/s raises a protective stop. With a safety configuration (``safety``, a
:class:`~breathless_kit.arm.safety_config.SafetyConfig`; ``breathless emulator --safety``) it
enforces the limit set in force (normal, or reduced past a trigger plane or on the reduced
input: :meth:`Controller._mode`), the limit itself being the trip point (the kit keeps the
controller's tolerance inside it):

- measured over :data:`SAFETY_WINDOW` periods (the wall clock's span, or the controller clock's
  when the loop catches up on lost periods), every :data:`SAFETY_EVERY` periods: momentum, power, tool and elbow speed, each joint's speed and torque (rated) — beyond:
  a protective stop;
- the speed scaling (RTDE ``speed_scaling``) for the stopping time and distance, applied to
  moveJ (its clock slows), servoJ and speedJ alike: the largest factor with which a protective
  stop (react for one period, then every joint slowing in proportion at
  :data:`PROTECTIVE_DECELERATION`) ends within both limits. The scaling cannot brake harder than
  the arm does: when the arm is already faster than that allows (a switch into the reduced set
  at speed) a protective stop names the stopping time or distance;
- the geometric limits, the UR manual's way ("the joint position limits, the safety planes and
  the tool orientation limits take the expected stopping distance into account, i.e. the robot
  motion will slow down before the limit is reached"): the safety planes (``tool``: the TCP with
  its configured offset; ``tool_and_elbow``: the elbow too; restricted side
  ``(x − point)·normal > 0``), the tool orientation cone and the joint position ranges
  (:mod:`breathless_kit.arm.safety_geometry`). The arm heading for one is scaled so that the same
  braking would stop it short of the limit; held within :data:`LIMIT_REACHED` of it (or found
  beyond it) while its program still drives it on — it would cross — the controller
  protective-stops it, naming the plane (UR's CB3 manual: program execution is aborted when the
  TCP is about to cross a plane). Moving back out from beyond a limit (after a recovery) is
  allowed. A plane or a cone is checked in moveJ, servoJ and speedJ, not in teach/force mode.

The speed slider (``RTDEIOInterface.setSpeedSlider``; RTDE ``target_speed_fraction``, 1.0 until
set) multiplies the nominal speeds before the controller's own scaling (``speed_scaling``, which
it does not include): a moveJ's clock runs at the product; a servoJ stream lags (its servo pull
makes up part of the slowing).

Every stop logs ``fault``/``protective_stop`` with ``reason`` and, for a configured limit,
``limit``, ``value``, ``limit_value``, ``unit`` and ``limit_set`` (and ``name``/``point``/``joint``);
RTDE then shows ``safety_mode`` and ``safety_status`` 3 (PROTECTIVE_STOP) with bit 2 of
``safety_status_bits``, the dashboard ``Safetystatus: PROTECTIVE_STOP``, until ``unlock
protective stop``. While the reduced set is in force they show 2 (REDUCED), bit 1, ``REDUCED``.

The watchdog, as ``../shared/docs/ur-controller-protocol.md`` ("Watchdog, and a client
that vanishes") describes the controller: ``setWatchdog(f)`` (command 35, action
``"stop"``) arms it; from then on every RTDE input package that writes the command
register (every command, and ``kickWatchdog()``, which writes command 0) feeds it
(:meth:`Controller.feed_watchdog`). When no such update has come for ``1/f`` s while the
program plays, the controller stops the program — a program stop, not a protective stop:
``runtime_state`` becomes STOPPED, servoing, force and teach mode end, the arm
decelerates to rest at :data:`PROGRAM_STOP_DECELERATION` on its fastest joint and holds,
the watchdog is removed, and the client's next command fails until the script is uploaded
again. The event log gets ``watchdog``/``stop`` (with the silence measured) and then
``watchdog``/``at_rest`` when the arm has stopped. Each uploaded program starts fresh, as on
the controller: no watchdog of an earlier program or client carries over; it is armed again
by the new program's own ``setWatchdog``. ``watchdog_gap_max`` (the emulator's ``status()``:
``watchdog_gap_max_s``) is the longest silence between two feeds since the last arming —
what a client that feeds "often enough" really left the controller.

What the arm does when its client vanishes in the middle of a servoJ stream: no new target
arrives, so the servo law loses its feed-forward and pulls the arm in to the last target
with the servo time constant (``lookahead · 300 / gain``, 0.06 s for the kit's motifs) —
it decelerates to rest at the last target, which is where the doc says a watchdog-less
controller leaves it. With the watchdog, the program stop ``1/f`` s later brakes whatever
motion is left (at most :data:`PROGRAM_STOP_DECELERATION`) and ends servo mode, so the
arm holds there even if the stale target would have moved it again; a new client then
finds the program stopped and uploads the script afresh.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from ...arm import ur5e
from ...arm.braking import braking_distance, braking_scale, stopping_time, stopping_time_scale
from ...arm.controller import (  # the controller's facts have one home; the emulator's short names
    DT,
    PROGRAM_STOP_DECELERATION,
    PROTECTIVE_DECELERATION,
    ROBOT_MODE_IDLE as IDLE,
    ROBOT_MODE_NAMES,
    ROBOT_MODE_POWER_OFF as POWER_OFF,
    ROBOT_MODE_RUNNING as RUNNING,
    RUNTIME_PLAYING as PLAYING,
    RUNTIME_STOPPED as STOPPED,
    RUNTIME_STOPPING as STOPPING,
    SAFETY_MODE_EMERGENCY_STOP as ROBOT_EMERGENCY_STOP,
    SAFETY_MODE_NAMES as SAFETY_NAMES,
    SAFETY_MODE_NORMAL as NORMAL,
    SAFETY_MODE_PROTECTIVE_STOP as PROTECTIVE_STOP,
    SAFETY_MODE_REDUCED as REDUCED,
    SAFETY_STATUS_BITS as SAFETY_BITS,
)
from . import motion
from .script import REALTIME, STOP_SCRIPT, Program, command_name, decode_args

N_REGISTERS = 48
SAFETY_WINDOW = 10
"""Periods (20 ms of the wall clock) over which the emulated safety system measures speeds."""
SAFETY_EVERY = 5
"""Periods between two of those measurements (10 ms: every period lies in two windows). The
Newton–Euler pass behind them is most of a period's work (``benchmarks/bench_emulator_safety.py``):
measured every period, a configured emulator on a busy machine used more than its period."""

LIMIT_REACHED = {"m": 0.001, "rad": math.radians(0.1)}
"""How close (m; rad for the tool cone and the joint ranges) the slowed arm may come to a geometric
limit while its program still drives it on: closer, the controller stops it (it would cross)."""

FT_BIAS = np.array([1.5, -0.8, 2.0, 0.05, -0.02, 0.01])  # N, Nm: what zeroFtSensor removes


class Controller:
    """State of one emulated controller. ``on_event(dict)`` receives what should be logged."""

    def __init__(self, q0=None, dt: float = DT, seed: int = 0, ft_noise: float = 0.2, on_event=None,
                 safety=None, clock=None):
        self.lock = threading.RLock()
        self.dt = dt
        self.ticks = 0
        self.q = np.array(ur5e.HOME if q0 is None else q0, float)
        self.qd = np.zeros(6)
        self.qdd = np.zeros(6)
        self.q_target = self.q.copy()
        self.in_int = [0] * N_REGISTERS
        self.in_double = [0.0] * N_REGISTERS
        self.out_int = [0] * N_REGISTERS
        self.out_double = [0.0] * N_REGISTERS
        self.runtime_state = STOPPED
        self.robot_mode = RUNNING
        self.safety_mode = NORMAL
        self.remote_control = True  # the teach pendant's remote/local switch
        self.program: Program | None = None
        self.mode = "idle"  # idle | move | servo | speed | stop | teach | force
        self.move: motion.MoveJ | None = None
        self.move_t = 0.0
        self.move_async = False
        self.blocking = False  # a command waits for its motion before reporting done
        self.executing = False
        self.servo = {"q": self.q.copy(), "fresh": False, "ff": np.zeros(6), "tau": 0.1}
        self.servo_packages = 0  # servoJ data packages received since the script last read one
        self.speed_target = np.zeros(6)
        self.speed_accel = 0.5
        self.stop_rate = 2.0
        self.in_force_mode = False
        self.damping = 0.025
        self.async_count = 0
        self.async_op = 0
        self.external_wrench = np.zeros(6)
        self.push_until = -1.0
        self.guide_qd = np.zeros(6)
        self.guide_until = -1.0
        self.ft_zero = np.zeros(6)
        self.ft_noise = ft_noise
        self.rng = np.random.default_rng(seed)
        self.on_event = on_event or (lambda event: None)
        self.counts: dict[str, int] = {}
        self.watchdog_hz = 0.0     # 0: no watchdog armed
        self.last_input = 0.0      # controller time of the last input package with the command register
        self.watchdog_braking = False
        self.watchdog_gap_max = 0.0   # longest silence between two feeds (s) since the watchdog was armed
        self._pose_key, self._pose = None, ()
        self.safety = safety        # a SafetyConfig: the pendant's limits, enforced (None: joint limits only)
        self.limit_set = "normal"   # the limit set in force: the reduced input or a trigger plane (_mode)
        self.reduced_input = False  # the configurable safety input wired to Reduced Mode (side channel)
        self.speed_scaling = 1.0    # < 1 while the stopping time/distance limits slow the arm
        self.slowed_periods = 0     # periods the controller's own scaling has slowed the arm (status())
        self.slowed_s = 0.0         # the timeline those periods cost: Σ (1 − speed_scaling)·dt, s
        self.speed_slider = 1.0     # the pendant's speed slider (RTDE target_speed_fraction; RTDEIO setSpeedSlider)
        self.clock = clock or time.perf_counter   # the wall clock the safety checks measure against
        self._recent = [None] * (SAFETY_WINDOW + 1)       # (wall time, controller time, q) of the last periods
        self.momentum_measured = 0.0   # kg·m/s over the safety window (RTDE actual_momentum)
        self._geometric = False        # the configuration has planes, a tool cone or joint ranges
        self._watch_key, self._watch_now = None, None
        if safety is not None:
            from ...arm.safety_geometry import margins

            self._geometric = bool(margins(self.q[None], safety))
        self._triggers = safety is not None and any(p.restrict == "trigger_reduced" for p in safety.planes)

    # ----- time and registers ------------------------------------------------------
    @property
    def time(self) -> float:
        """Controller time (s) since start."""
        return self.ticks * self.dt

    @property
    def offset(self) -> int:
        return self.program.int_offset if self.program else 0

    @property
    def float_offset(self) -> int:
        return self.program.float_offset if self.program else 0

    def read_int(self, i: int) -> int:
        return self.in_int[i + self.offset]

    def read_double(self, i: int) -> float:
        return self.in_double[i + self.float_offset]

    def _write_int(self, i: int, value: int):
        self.out_int[i + self.offset] = int(value)

    def decode_command(self, ints=None, doubles=None) -> tuple[int, str, dict]:
        """The command now in the input registers: (id, name, args)."""
        cmd = self.read_int(0)
        rel_i = _Shifted(self.in_int if ints is None else ints, self.offset)
        rel_d = _Shifted(self.in_double if doubles is None else doubles, self.float_offset)
        return cmd, command_name(cmd), decode_args(cmd, rel_i, rel_d)

    # ----- programs and dashboard ------------------------------------------------
    def load_program(self, program: Program):
        """A program arrived on a script port: the rtde_control script starts playing."""
        self.program = program
        if not program.is_rtde_control:
            return
        if self.safety_mode != NORMAL or self.robot_mode != RUNNING:
            self.on_event({"kind": "script", "name": "refused",
                           "args": {"reason": f"robot {ROBOT_MODE_NAMES.get(self.robot_mode)}, "
                                              f"safety {SAFETY_NAMES.get(self.safety_mode)}"}})
            return
        self.runtime_state = PLAYING
        self.executing = False
        self.blocking = False
        self.watchdog_hz = 0.0     # each program starts fresh: no watchdog until it arms its own
        self.last_input = self.time
        self.servo_packages = 0  # packages sent to a stopped program are no targets of this one
        self._signal_async(-1)
        self._write_int(0, 1)

    def play(self) -> bool:
        """Dashboard ``play``: restart the last program; False if none or not allowed."""
        if self.program is None or self.safety_mode != NORMAL or self.robot_mode != RUNNING:
            return False
        self.load_program(self.program)
        return self.runtime_state == PLAYING

    def stop_program(self):
        """Dashboard ``stop``, command 255 or the watchdog: the program ends, the arm brakes."""
        self.runtime_state = STOPPED
        self.executing = False
        self.blocking = False
        self.in_force_mode = False
        self.watchdog_hz = 0.0     # all watchdogs are removed when the program stops
        if self.mode not in ("idle", "stop"):
            self._begin_stop(PROGRAM_STOP_DECELERATION)

    def feed_watchdog(self):
        """An RTDE input package wrote the command register (a command, or kickWatchdog)."""
        if self.watchdog_hz > 0 and self.runtime_state == PLAYING:
            self.watchdog_gap_max = max(self.watchdog_gap_max, self.time - self.last_input)
        self.last_input = self.time

    def watchdog_gap(self) -> float:
        """The longest silence between feeds since the watchdog was armed, the current one included (s)."""
        now = self.time - self.last_input if self.watchdog_hz > 0 and self.runtime_state == PLAYING else 0.0
        return max(self.watchdog_gap_max, now)

    def _check_watchdog(self):
        if self.watchdog_hz <= 0 or self.runtime_state != PLAYING:
            return
        silence = self.time - self.last_input
        if silence >= 1.0 / self.watchdog_hz - 1e-9:      # one period without an update (floats: ±1e-9 s)
            self.on_event({"kind": "watchdog", "name": "stop",
                           "args": {"min_frequency": self.watchdog_hz, "silence_s": round(silence, 6),
                                    "qd_max": float(np.abs(self.qd).max()), "mode": self.mode}})
            self.watchdog_gap_max = max(self.watchdog_gap_max, silence)
            self.stop_program()
            if self.mode == "stop":
                self.watchdog_braking = True
            else:
                self.on_event({"kind": "watchdog", "name": "at_rest", "args": {"q": self.q.tolist()}})

    def power_on(self):
        if self.safety_mode != ROBOT_EMERGENCY_STOP and self.robot_mode == POWER_OFF:
            self.robot_mode = IDLE

    def brake_release(self):
        if self.safety_mode != ROBOT_EMERGENCY_STOP and self.robot_mode in (POWER_OFF, IDLE):
            self.robot_mode = RUNNING

    def power_off(self):
        self.stop_program()
        self.robot_mode = POWER_OFF
        self.mode, self.qd = "idle", np.zeros(6)

    # ----- faults ------------------------------------------------------------------
    def protective_stop(self, reason: str = "injected", **detail):
        """Safety mode PROTECTIVE_STOP, the program stops, the arm brakes at
        :data:`PROTECTIVE_DECELERATION`. ``detail`` (a limit's ``limit``, ``value``, ``limit_value``,
        ``unit``, …) goes into the event's args beside ``reason``."""
        if self.safety_mode == NORMAL:
            self.safety_mode = PROTECTIVE_STOP
            self.on_event({"kind": "fault", "name": "protective_stop", "args": {"reason": reason, **detail}})
        self.stop_program()
        self._begin_stop(PROTECTIVE_DECELERATION)

    def _limit_stop(self, limit: str, value: float, limit_value: float, unit: str, reason: str, **detail):
        """A protective stop for a configured limit: the event names it, its value and unit, the
        limit and the limit set in force."""
        self.protective_stop(reason, limit=limit, value=float(value), limit_value=float(limit_value), unit=unit,
                             limit_set=self.limit_set, **detail)

    def emergency_stop(self):
        self.safety_mode = ROBOT_EMERGENCY_STOP
        self.on_event({"kind": "fault", "name": "emergency_stop", "args": {}})
        self.stop_program()
        self.mode, self.qd, self.qdd = "idle", np.zeros(6), np.zeros(6)
        self.robot_mode = POWER_OFF

    def unlock_protective_stop(self) -> bool:
        if self.safety_mode != PROTECTIVE_STOP:
            return False
        self.safety_mode = NORMAL
        return True

    def clear(self):
        """Release every fault (the side channel's ``clear``): normal, powered, brakes off,
        in remote control."""
        self.safety_mode = NORMAL
        self.robot_mode = RUNNING
        self.remote_control = True

    def push(self, wrench, seconds: float):
        """An external wrench (6,) in N/Nm on the tool for ``seconds``."""
        self.external_wrench = np.asarray(wrench, float).reshape(6)
        self.push_until = self.time + float(seconds)

    def guide(self, qd, seconds: float):
        """Hand-guiding: joint speeds (6,) rad/s applied in teach or force mode for ``seconds``."""
        self.guide_qd = np.asarray(qd, float).reshape(6)
        self.guide_until = self.time + float(seconds)

    # ----- the script loop -------------------------------------------------------------
    def _signal_async(self, value: int):
        self.async_count = (self.async_count + 1) % 128
        if value == 0:
            self.async_op = (self.async_op + 1) % 128
        reg = self.async_count * 65536 + self.async_op * 16777216
        if value >= 0:
            reg += min(value, 32767) + 32768
        self._write_int(2, reg)

    def _script_tick(self):
        if self.runtime_state != PLAYING:
            return
        if self.blocking:
            if self.mode in ("idle", "teach", "force"):
                self.blocking = False
                self._write_int(0, 2)
            return
        cmd = self.read_int(0)
        if cmd in REALTIME:
            self._process(cmd)
            self._write_int(0, 1)
        elif cmd == 0:
            self.executing = False
            self._write_int(0, 1)
        else:
            if not self.executing:
                self._process(cmd)
                if cmd == STOP_SCRIPT:
                    return
                if not self.blocking:
                    self._write_int(0, 2)
            self.executing = True

    def _process(self, cmd: int):
        self.counts[command_name(cmd)] = self.counts.get(command_name(cmd), 0) + 1
        _, _, args = self.decode_command()
        if cmd == 1:  # moveJ
            self._stop_async_move()
            self.move = motion.MoveJ(self.q.copy(), args["q"], args["speed"], args["acceleration"])
            self.move_t, self.mode = 0.0, "move"
            self.move_async = args["async"] == 1
            if self.move_async:
                self._signal_async(0)
            else:
                self.blocking = True
            self._check_limits(np.asarray(args["q"]), "moveJ target")
        elif cmd == 6:  # forceMode
            self.in_force_mode = True
            self.mode = "force"
        elif cmd == 7:  # forceModeStop
            self.in_force_mode = False
            self._begin_stop(10.0)
            self.blocking = True
        elif cmd == 8:  # zeroFtSensor
            self.ft_zero = self._raw_wrench(noise=False)
        elif cmd == 9:  # speedJ
            self.mode = "speed"
            self.speed_target = np.asarray(args["qd"], float)
            self.speed_accel = args["acceleration"]
        elif cmd == 11:  # servoJ
            s = self.servo
            q_cmd = np.asarray(args["q"], float)
            if self.mode != "servo":
                self.mode, s["q"] = "servo", self.q.copy()
            # the command's own speed: each target is ``time`` after the one before, and
            # ``servo_packages`` targets arrived since the last read (late or bunched packets
            # do not change it); an unchanged register re-read each period is no new target
            if np.any(q_cmd != s["q"]):
                period = max(args["time"], self.dt) * max(1, self.servo_packages)
                s["ff"], s["fresh"] = (q_cmd - s["q"]) / period, True
                s["q"] = q_cmd
            self.servo_packages = 0
            s["tau"] = motion.servo_time_constant(args["lookahead_time"], args["gain"])
        elif cmd in (15, 16, 33, 34):  # speedStop, servoStop, stopL, stopJ
            self._stop_async_move()
            self._begin_stop(args["deceleration"])
            self.blocking = not (cmd in (33, 34) and args.get("async") == 1)
        elif cmd == 18:  # teachMode
            self.mode = "teach"
        elif cmd == 19:  # endTeachMode: brake whatever the hand left moving
            self._begin_stop(PROTECTIVE_DECELERATION)
        elif cmd == 35:  # setWatchdog: rtde_set_watchdog(..., f, "stop")
            self.watchdog_hz = max(float(args["min_frequency"]), 0.0)
            self.last_input = self.time
            self.watchdog_gap_max = 0.0
        elif cmd == 20:  # forceModeSetDamping
            self.damping = min(max(args["damping"], 0.0), 1.0)
        elif cmd == STOP_SCRIPT:
            self.stop_program()

    def _stop_async_move(self):
        if self.mode == "move" and self.move_async:
            self._signal_async(-1)
        self.move_async = False

    def _begin_stop(self, rate: float):
        self.stop_rate = max(float(rate), 0.01)
        self.mode = "stop"

    # ----- the arm -------------------------------------------------------------------------
    def _raw_wrench(self, noise: bool = True) -> np.ndarray:
        w = FT_BIAS.copy()
        if self.time < self.push_until:
            w += self.external_wrench
        if noise and self.ft_noise > 0:
            w += self.rng.normal(0.0, self.ft_noise, 6) * np.array([1, 1, 1, 0.02, 0.02, 0.02])
        return w

    def _check_limits(self, q, what: str) -> bool:
        bad = np.abs(q) > ur5e.POSITION_LIMIT + 1e-9
        if np.any(bad):
            j = int(np.argmax(bad))
            self._limit_stop("joint_position", abs(q[j]), ur5e.POSITION_LIMIT[j], "rad",
                             f"{what}: {ur5e.JOINT_NAMES[j]} at {q[j]:.3f} rad beyond ±2π", joint=ur5e.JOINT_NAMES[j])
            return False
        return True

    def _stopping_scale(self, qd) -> float:
        """The controller's own slow-down that keeps a protective stop from ``qd`` within the
        configured stopping time and distance (the kit's braking model,
        :func:`breathless_kit.safety.controller_limits.stopping`): the largest ``s ≤ 1`` with
        ``DT + s·w/a ≤ T`` and ``s·v·DT + s²·v·w/(2a) ≤ D`` (``w`` the fastest joint, ``v`` the fastest
        watched point: tool, flange, elbow)."""
        if self.safety is None or not np.any(qd):
            return 1.0
        from ...arm.safety_geometry import point_speed

        lim = self.safety.limits(self.limit_set)
        w = float(np.abs(qd).max())
        scale = min(1.0, stopping_time_scale(w, lim.stopping_time, self.dt))
        v = point_speed(self._watch(), qd)
        return max(min(scale, _braking_fit(v, lim.stopping_distance, w, self.dt)), 0.0)

    def _stopping(self, qd) -> tuple[float, float]:
        """``(time s, distance m)`` of a protective stop from ``qd`` (the model of :meth:`_stopping_scale`)."""
        from ...arm.safety_geometry import point_speed

        w = float(np.abs(qd).max())
        v = point_speed(self._watch(), qd)
        return stopping_time(w, self.dt), braking_distance(v, w, self.dt)

    def _approach_scale(self, qd) -> float | None:
        """The slow-down before the geometric limits (planes, tool cone, joint ranges): the largest
        ``s ≤ 1`` such that a protective stop from ``s·qd`` ends short of each limit the motion heads
        for (the braking model of :meth:`_stopping_scale`, with the margin's own rate along ``qd``).
        A limit the arm is within :data:`LIMIT_REACHED` of — or beyond — while its program still
        drives it on: a protective stop naming the limit, and None. The lint predicts this slow-down
        on every sample (:mod:`breathless_kit.safety.approach`, the same margins, rates and braking)."""
        if not self._geometric or not np.any(qd):
            return 1.0
        from ...arm.safety_geometry import rates

        w = float(np.abs(qd).max())
        scale = 1.0
        for limit, g, rate in rates(self._watch(), self.safety, qd):   # rate < 0: heading for it
            if rate >= 0:
                continue
            if g <= LIMIT_REACHED[limit.unit]:
                self._geometric_stop(limit, g, -rate)
                return None
            scale = min(scale, _braking_fit(-rate, g, w, self.dt))
        return scale

    def _watch(self):
        """The watched points and their Jacobians at the arm's pose (computed once per pose)."""
        from ...arm.safety_geometry import watch

        key = self.q.tobytes()
        if self._watch_key != key:
            self._watch_key, self._watch_now = key, watch(self.q, self.safety.tcp)
        return self._watch_now

    def _geometric_stop(self, limit, margin: float, rate: float):
        where = "beyond" if margin < 0 else "at" if margin == 0 else "short of"
        if limit.unit == "m":
            size, speed = f"{abs(margin) * 1000:.1f} mm", f"{rate:.3f} m/s"
        else:
            size, speed = f"{math.degrees(abs(margin)):.2f}°", f"{math.degrees(rate):.1f} °/s"
        if limit.kind == "plane":
            what = f"safety plane {limit.name!r}: the {limit.point} is {size} {where} it"
        elif limit.kind == "tool_orientation":
            what = f"tool orientation: the tool axis is {size} {where} the edge of its cone"
        else:
            what = f"joint position: {limit.name} is {size} {where} the end of its configured range"
        self._limit_stop(limit.kind, -margin, 0.0, limit.unit,
                         f"{what} while the motion still heads for it at {speed} (before the controller's "
                         "slow-down): it would cross",
                         name=limit.name, point=limit.point, speed_scaling=self.speed_scaling)

    def _governed(self, qd) -> float | None:
        """The factor on the period's nominal joint speeds ``qd``: the speed slider (RTDE
        ``target_speed_fraction``) times the controller's own scaling (``speed_scaling``, set here),
        the stopping limits' and the geometric limits' slow-down, and no sharper a slow-down than
        the arm can brake (the fastest joint loses at most ``PROTECTIVE_DECELERATION·DT`` per period);
        when the slow-down lifts, the scaling rises by no more than that either.
        Where even that leaves a protective stop longer than the stopping time or distance limit
        (the arm already faster than the limit set in force allows, e.g. just after a switch to the
        reduced set), a protective stop naming the limit, and None."""
        slider = self.speed_slider
        scale = self._limiter(qd * slider)
        if scale is None:
            return None
        self.speed_scaling = scale
        if scale < 1.0:
            self.slowed_periods += 1
            self.slowed_s += (1.0 - scale) * self.dt
        return slider * scale

    def _limiter(self, qd) -> float | None:
        """The controller's own scaling of ``qd`` (the slider's already applied): see :meth:`_governed`."""
        if self.safety is None:
            return 1.0
        approach = self._approach_scale(qd)
        if approach is None:
            return None
        stop = self._stopping_scale(qd)
        scale = min(stop, approach)
        w, w_now = float(np.abs(qd).max()), float(np.abs(self.qd).max())
        if w > 0:
            # the scaling lifts as smoothly as it falls: the arm catches up with its lag at the same rate
            scale = min(scale, self.speed_scaling + PROTECTIVE_DECELERATION * self.dt / w)
            scale = max(scale, min(1.0, (w_now - PROTECTIVE_DECELERATION * self.dt) / w))
        if scale > stop * (1 + 1e-6) + 1e-12:
            lim = self.safety.limits(self.limit_set)
            t_stop, d_stop = self._stopping(qd * scale)
            fastest = {"joint": ur5e.JOINT_NAMES[int(np.argmax(np.abs(qd)))], "joint_speed": w * scale}
            if d_stop > lim.stopping_distance:
                self._limit_stop("stopping_distance", d_stop, lim.stopping_distance, "m",
                                 f"stopping distance {d_stop * 1000:.0f} mm above the {self.limit_set} limit "
                                 f"{lim.stopping_distance * 1000:g} mm: the arm is faster than it can brake within it", **fastest)
            else:
                self._limit_stop("stopping_time", t_stop, lim.stopping_time, "s",
                                 f"stopping time {t_stop * 1000:.0f} ms above the {self.limit_set} limit "
                                 f"{lim.stopping_time * 1000:g} ms: the arm is faster than it can brake within it", **fastest)
            return None
        return scale

    def _mode(self) -> str:
        """The limit set in force now: reduced while the reduced input is high or the TCP is past a
        ``trigger_reduced`` plane; back on the normal side, the reduced set holds within 20 mm of
        the plane (UR e-Series manual, "Modes": no flicker at the plane)."""
        if self.safety is None:
            return "normal"
        planes = [p for p in self.safety.planes if p.restrict == "trigger_reduced"]
        beyond = -math.inf
        if planes:
            from ...safety.modes import tool_position

            x = tool_position(self.q[None], self.safety.tcp)[0]
            beyond = max(float((x - np.asarray(p.point)) @ np.asarray(p.normal)) for p in planes)
        keep = self.limit_set == "reduced" and beyond > -0.020
        self.limit_set = "reduced" if self.reduced_input or beyond > 0 or keep else "normal"
        return self.limit_set

    def _check_safety(self) -> bool:
        """The configured limits on the arm's motion: a protective stop, with the limit named, when
        momentum, power, tool or elbow speed or a joint torque goes beyond it.

        Like the real safety system, it measures the arm against real time over a short detection
        window (:data:`SAFETY_WINDOW` periods of the wall clock, ``clock``): the emulator's loop may
        lose periods on a busy machine, and the arm's speed in its own lagging time would then be
        no speed the arm had. Each half of the window takes the longer of its wall-clock and
        controller-clock spans: when the loop catches up on lost periods in a burst, the wall clock's
        span is the short one."""
        now = self.clock()
        self._recent = self._recent[1:] + [(now, self.time, self.q.copy())]
        if (self.safety is None or self.mode not in ("move", "servo", "speed") or self._recent[0] is None
                or self.ticks % SAFETY_EVERY):
            return True
        (w0, c0, q0), (wm, cm, qm), (w1, c1, q1) = self._recent[0], self._recent[SAFETY_WINDOW // 2], self._recent[-1]
        # the longer of the two clocks' spans: a loop that lost periods (the controller's clock slow)
        # or one catching up on them (a burst of periods in little wall time) overstates no speed
        t0, tm, t1 = 0.0, max(wm - w0, cm - c0), max(wm - w0, cm - c0) + max(w1 - wm, c1 - cm)
        if tm <= 0 or t1 - tm <= 0:
            return True
        qd = ((q1 - q0) / (t1 - t0))[None]
        qdd = (((q1 - qm) / (t1 - tm) - (qm - q0) / (tm - t0)) / ((t1 - t0) / 2))[None]
        from ...arm import dynamics

        lim = self.safety.limits(self._mode())
        got = dynamics.measures(self.q[None], qd, qdd, self.safety.payload, self.safety.tcp)
        self.momentum_measured = float(got["momentum"][0])
        measured = (("momentum", self.momentum_measured, lim.momentum, "kg·m/s"),
                    ("power", float(got["power"][0]), lim.power, "W"),
                    ("tool speed", float(got["tool"][0]), lim.tool_speed, "m/s"),
                    ("elbow speed", float(got["elbow"][0]), lim.elbow_speed, "m/s"))
        for name, value, limit, unit in measured:
            if value > limit:
                self._limit_stop(name.replace(" ", "_"), value, limit, unit,
                                 f"{name} {value:.3g} {unit} above the {self.limit_set} limit {limit:g} {unit}")
                return False
        over = np.abs(qd[0]) / np.asarray(lim.joint_speed)
        if np.any(over > 1.0 + 1e-9):      # (a joint held at the hardware's π rad/s measures π + rounding)
            j = int(np.argmax(over))
            self._limit_stop("joint_speed", abs(qd[0, j]), lim.joint_speed[j], "rad/s",
                             f"joint speed: {ur5e.JOINT_NAMES[j]} {math.degrees(abs(qd[0, j])):.1f} °/s above the "
                             f"{self.limit_set} limit {math.degrees(lim.joint_speed[j]):g} °/s", joint=ur5e.JOINT_NAMES[j])
            return False
        tau = got["torque"][0]
        if np.any(np.abs(tau) > ur5e.EFFORT_LIMIT):
            j = int(np.argmax(np.abs(tau) / ur5e.EFFORT_LIMIT))
            self._limit_stop("joint_torque", abs(tau[j]), ur5e.EFFORT_LIMIT[j], "N·m",
                             f"joint torque: {ur5e.JOINT_NAMES[j]} {abs(tau[j]):.1f} N·m above its rated "
                             f"{ur5e.EFFORT_LIMIT[j]:g} N·m", joint=ur5e.JOINT_NAMES[j])
            return False
        return True

    def step(self):
        """Advance one period: the script reads its registers, then the arm moves."""
        self.ticks += 1
        self._check_watchdog()
        self._script_tick()
        dt, qd_prev = self.dt, self.qd
        mode = self.mode
        if mode == "move":
            # the controller's scaling slows the move along its own path: its clock runs at ``scale``
            scale = self._governed(self.move.at(self.move_t + dt)[1])
            if scale is None:
                return
            self.move_t += dt * scale
            q, qd, _ = self.move.at(self.move_t)
            self.q_target = self.move.q1
            if self.move_t >= self.move.duration:
                self.mode = "idle"
                if self.move_async:
                    self.move_async = False
                    self._signal_async(-1)
            self.q, self.qd = q, qd * scale
        elif mode == "servo":
            s = self.servo
            ff = s["ff"] if s["fresh"] else np.zeros(6)
            s["fresh"] = False
            # the pull acts on the error left before this command's own step (no overshoot)
            self.q_target = s["q"]
            if np.any(np.abs(ff) > ur5e.VELOCITY_LIMIT * 1.02):
                j = int(np.argmax(np.abs(ff)))
                self._limit_stop("joint_speed", abs(ff[j]), ur5e.VELOCITY_LIMIT[j], "rad/s",
                                 f"servoJ: the targets ask {ur5e.JOINT_NAMES[j]} for {abs(ff[j]):.2f} rad/s, above π rad/s",
                                 joint=ur5e.JOINT_NAMES[j])
                return
            qd = np.clip(motion.servo_velocity(self.q, s["q"] - ff * dt, ff, s["tau"]),
                         -ur5e.VELOCITY_LIMIT, ur5e.VELOCITY_LIMIT)
            scale = self._governed(qd)
            if scale is None:
                return
            self.qd = qd * scale
            self.q = self.q + self.qd * dt
        elif mode == "speed":
            qd = np.clip(motion.accelerate_towards(self.qd, self.speed_target, self.speed_accel, dt),
                         -ur5e.VELOCITY_LIMIT, ur5e.VELOCITY_LIMIT)
            scale = self._governed(qd)
            if scale is None:
                return
            self.qd = qd * scale
            self.q = self.q + self.qd * dt
        elif mode == "stop":
            self.qd = motion.decelerate(self.qd, self.stop_rate, dt)
            self.q = self.q + self.qd * dt
            if not np.any(self.qd):
                self.mode = "idle"
                if self.watchdog_braking:
                    self.watchdog_braking = False
                    self.on_event({"kind": "watchdog", "name": "at_rest", "args": {"q": self.q.tolist()}})
        elif mode in ("teach", "force"):
            guided = self.time < self.guide_until
            qd = self.guide_qd if guided else np.zeros(6)
            if mode == "force":
                qd = qd * (1.0 - self.damping)
            self.qd = qd
            self.q = self.q + qd * dt
        else:
            self.qd = np.zeros(6)
        if mode not in ("move", "servo"):
            self.q_target = self.q
        self.qdd = (self.qd - qd_prev) / dt
        if mode not in ("move", "servo", "speed"):
            self.speed_scaling = 1.0
        if self._triggers and self.safety_mode == NORMAL:
            self._mode()                   # a trigger plane switches the set wherever the arm is, at rest too
        if mode == "idle":
            self._recent = [None] * (SAFETY_WINDOW + 1)
        elif self._check_limits(self.q, "joint position"):
            self._check_safety()

    # ----- what RTDE sends --------------------------------------------------------------
    @property
    def shown_safety_mode(self) -> int:
        """The safety mode the controller shows (RTDE, dashboard): REDUCED while the reduced limit set
        is in force; otherwise the mode itself (``safety_mode`` stays NORMAL for what it allows)."""
        return REDUCED if self.safety_mode == NORMAL and self.limit_set == "reduced" else self.safety_mode

    def snapshot(self) -> dict:
        """Output variables by RTDE name, each a tuple of its values."""
        key = self.q.tobytes()
        if key != self._pose_key:  # forward kinematics only when the arm moved
            self._pose_key, self._pose = key, motion.tcp_pose_of(self.q)
        pose = self._pose
        raw = self._raw_wrench()
        force = tuple(raw - self.ft_zero)
        playing = self.runtime_state == PLAYING
        powered = self.robot_mode != POWER_OFF
        return {
            "timestamp": (self.time,),
            "actual_q": tuple(self.q), "actual_qd": tuple(self.qd), "actual_qdd": tuple(self.qdd),
            "target_q": tuple(self.q_target), "target_qd": tuple(self.qd), "target_qdd": tuple(self.qdd),
            "actual_TCP_pose": pose, "target_TCP_pose": pose,
            "actual_TCP_force": force, "ft_raw_wrench": tuple(raw),
            "joint_temperatures": (32.0,) * 6, "actual_joint_voltage": (48.0,) * 6,
            "robot_mode": (self.robot_mode,), "safety_mode": (self.shown_safety_mode,),
            "safety_status": (self.shown_safety_mode,),
            "joint_mode": (253 if powered else 236,) * 6,
            "runtime_state": (self.runtime_state,),
            "robot_status_bits": ((1 if powered else 0) | (2 if playing else 0),),
            "safety_status_bits": (SAFETY_BITS.get(self.shown_safety_mode, 0),),
            "speed_scaling": (self.speed_scaling,), "target_speed_fraction": (self.speed_slider,),
            "actual_momentum": (self.momentum_measured if self.mode in ("move", "servo", "speed") else 0.0,),
            "actual_main_voltage": (48.0,), "actual_robot_voltage": (48.0 if powered else 0.0,),
            "actual_tool_accelerometer": (0.0, 0.0, 9.81),
            "tcp_force_scalar": (float(np.linalg.norm(force[:3])),),
        }


def _braking_fit(rate: float, room: float, w: float, dt: float) -> float:
    """The largest ``s`` in [0, 1] with ``s·rate·dt + s²·rate·w/(2a) ≤ room``: a point approaching at
    ``s·rate`` keeps going for one period, then slows in step with the fastest joint (``s·w`` rad/s,
    braking at ``a`` = PROTECTIVE_DECELERATION) and stops within ``room`` — the kit's braking model,
    :func:`breathless_kit.arm.braking.braking_scale` (the lint predicts this slow-down with it)."""
    return min(1.0, braking_scale(rate, room, w, dt))


class _Shifted:
    """Register list read by relative index (the script's offset added)."""

    def __init__(self, regs, offset):
        self.regs, self.offset = regs, offset

    def __getitem__(self, i):
        return self.regs[i + self.offset]
