"""The simulated UR5e: ``connect("sim")``. Kinematic, deterministic for a seed, fast.

The model, per 2 ms controller step:

- **servo tracking** — servoJ targets are followed with the command's own speed plus a
  pull on the error left with time constant ``tau = lookahead · 300 / gain`` s (0.06 s at
  the performance's 0.2 s / 1000), the law the controller emulator uses too;
- **limits** — |q| beyond ±2π or |q̇| beyond π rad/s puts the controller in protective
  stop, as the real one would: the arm halts and :class:`ProtectiveStop` is raised until
  :meth:`SimRobot.recover`;
- **force sensor** — a slowly drifting bias, Gaussian noise (``force_noise`` N), plus
  scripted :meth:`~SimRobot.push` and :meth:`~SimRobot.bump` events (controller time);
- **hand-guiding** — in :meth:`~SimRobot.teach` the arm follows a scripted gesture
  (:meth:`~SimRobot.guide`), shifted to start where the arm is;
- **faults** — :meth:`~SimRobot.inject` ``"protective_stop"``, ``"emergency_stop"``,
  ``"disconnect"`` or ``"timeout"`` at a controller time (an emergency stop needs
  :meth:`~SimRobot.release_emergency_stop` by a person before ``recover()``), and
  ``"driver_crash"``: the driver process the sim runs in aborts (SIGABRT, or SIGKILL for
  odd fault ids), as ur_rtde can; the fault raised carries ``injected`` and ``fault_id``;
- **the dancer** — ``dancer=SimDancer(seed)`` plays her part: she guides the arm in
  :meth:`~SimRobot.teach` and pushes it in :meth:`~SimRobot.wait_for_tap` (only when
  nothing else is scripted for that section); :class:`ScriptedDancer` does exactly what a
  script says (a :func:`hand_guiding` gesture, bumps and a push at given times), the
  posing dancer (:mod:`.posing_dancer`) poses and taps;
- **the pendant's speed slider** — ``speed_slider=F`` (or :meth:`~SimRobot.set_speed_slider`), 0–1:
  below 1 the servo law runs slowed as the emulator's does (:func:`servo_slowed`), the arm lags a
  stream and the kit waits for it (:meth:`~breathless_kit.robot.base.Robot.arrive`), as on the arm;
- **the arm outlives the process** — with ``arm_file=PATH`` the actual pose and the
  controller clock are kept in a small memory-mapped file after every controller block
  (:func:`read_arm` reads it), so a restarted process finds the arm where it was.

Everything rehearsal-only is an option of ``connect("sim", dancer=..., faults=[(t, kind), …],
realtime=..., t0=..., arm_file=..., speed_slider=...)``: callers differ between rehearsal and stage by the robot
string alone.

``realtime=False`` (default) runs as fast as numpy allows, in vectorised blocks through
the governor's ``check_chunk``; ``realtime=True`` paces the controller clock to the wall.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..arm import ur5e
from ..arm.controller import WATCHDOG_HZ
from ..core.errors import UserError
from .base import (
    DT,
    REST_SPEED,
    ROBOT_MODE_RUNNING,
    SAFETY_MODE_EMERGENCY_STOP,
    SAFETY_MODE_NORMAL,
    SAFETY_MODE_PROTECTIVE_STOP,
    ConnectionLost,
    EmergencyStop,
    ProtectiveStop,
    Robot,
    RobotState,
    RobotTimeout,
    StreamStats,
    TapEvent,
    check_force_section,
    servo_stop_rate,
    stop_requested,
    wall_sleep_until,
)
from .emulator.motion import decelerate, servo_time_constant, servo_velocity
from .tap import TRACE_S, ForceTrace, TapDetector, bump_profile, push_profile

FAULT_KINDS = ("protective_stop", "emergency_stop", "disconnect", "timeout", "driver_crash")
BLOCK = 1000          # samples per vectorised block in fast mode (2 s: the show clock, and a crash
#                       rehearsed on it, moves in steps of 2 s of show, not 10)
REALTIME_BLOCK = 10   # samples per block when paced to the wall clock (20 ms)
TREMOR_RAD = 2e-3     # amplitude of the scripted hand's 6–9 Hz tremor while guiding, rad
COMPLIANCE = np.array([[0, 4, 0], [0, 0, -4], [3, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]) * 1e-3
"""Force mode: joint acceleration (rad/s²) per N of (fx, fy, fz), a crude stand-in."""


def servo_tau(lookahead: float, gain: float) -> float:
    """Time constant (s) of the servoJ error pull: the emulator's own law (lookahead · 300 / gain)."""
    return servo_time_constant(lookahead, gain)


def servo_filter(q_cmd: np.ndarray, q0: np.ndarray, cmd0: np.ndarray, tau: float, dt: float = DT) -> np.ndarray:
    """The servoJ tracking law over a block, in closed form (no Python loop).

    Each step the joints move by the command's own step plus a pull, with time constant
    τ, on the error left before that step:
    ``q̇[k] = (u[k] − u[k−1]) / dt + (u[k−1] − q[k−1]) / τ``. The error e = u − q then
    decays geometrically, ``e[k] = (1 − dt/τ) e[k−1]``, whatever the commands do.

    q_cmd : (N, 6) rad targets u; q0 : (6,) rad joints before them; cmd0 : (6,) the target
    before them. Returns q : (N, 6) rad.
    """
    q_cmd = np.asarray(q_cmd, dtype=float)
    decay = (1.0 - dt / tau) ** np.arange(1, len(q_cmd) + 1)
    return q_cmd - decay[:, None] * (np.asarray(cmd0, dtype=float) - np.asarray(q0, dtype=float))[None, :]


def servo_slowed(q_cmd: np.ndarray, q0: np.ndarray, cmd0: np.ndarray, tau: float, factor: float,
                 dt: float = DT) -> np.ndarray:
    """The servoJ law with the pendant's speed slider at ``factor`` < 1, as the controller emulator runs
    it (its :func:`~.emulator.motion.servo_velocity`, clipped, then slowed): per step
    ``q̇[k] = factor · clip((u[k] − u[k−1]) / dt + (u[k−1] − q[k−1]) / τ, ±π)``. The arm falls
    behind its commands (the pull makes up part of the slowing) and catches up when they stop. The clip
    leaves no closed form: a loop (only a rehearsal with the slider down runs it).

    Same arguments as :func:`servo_filter`; returns q : (N, 6) rad."""
    q_cmd = np.asarray(q_cmd, dtype=float)
    out = np.empty_like(q_cmd)
    q, u_prev = np.array(q0, dtype=float), np.array(cmd0, dtype=float)
    vmax = np.asarray(ur5e.VELOCITY_LIMIT)
    for k in range(len(q_cmd)):
        u = q_cmd[k]
        q = q + dt * factor * np.clip(servo_velocity(q, u_prev, (u - u_prev) / dt, tau), -vmax, vmax)
        out[k] = q
        u_prev = u
    return out


def hand_guiding(seconds: float = 8.0, seed: int = 0, amplitude: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """A scripted gesture for teach mode: (t (N,), dq (N, 6)) rad offsets from the start pose.

    Slow sweeps (0.1–0.4 Hz) on the big joints with a smooth fade in and out, a 6–9 Hz
    hand tremor of a few milliradians, and a hold at the start and the end.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds + DT / 2, DT)
    env = np.clip(np.minimum(t - 0.5, seconds - 0.5 - t) / 1.0, 0, 1)
    env = env * env * (3 - 2 * env)
    scale = amplitude * np.array([1.0, 0.6, 0.8, 0.7, 0.5, 0.8])
    dq = np.zeros((t.size, 6))
    for j in range(6):
        for _ in range(2):
            f = rng.uniform(0.1, 0.4)
            dq[:, j] += scale[j] / 2 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        dq[:, j] += TREMOR_RAD * np.sin(2 * np.pi * rng.uniform(6, 9) * t)
    dq = env[:, None] * dq
    return t, dq - dq[0]


class SimRobot(Robot):
    """A simulated UR5e behind the :class:`~breathless_kit.robot.base.Robot` interface."""

    name = "sim"

    def __init__(self, profile="stage", q0=None, realtime: bool = False, seed: int = 0, force_noise: float = 0.5,
                 dancer=None, faults=(), t0: float = 0.0, arm_file=None, speed_slider: float = 1.0):
        super().__init__(profile)
        self.speed_slider = 1.0
        self.set_speed_slider(speed_slider)
        self.realtime = bool(realtime)
        self.rng = np.random.default_rng(seed)
        self.force_noise = float(force_noise)
        self.time = float(t0)
        self.q = np.array(ur5e.HOME if q0 is None else q0, dtype=float).reshape(6)
        self.qd = np.zeros(6)
        self.cmd = self.q.copy()          # last servo target (the controller's target_q)
        self.cmd_hist = np.tile(self.q, (3, 1))
        self.tau = servo_tau(0.2, 1000)
        self.safety_mode = SAFETY_MODE_NORMAL
        self.link = "ok"                  # ok | disconnect | timeout
        self.faults: list[tuple[float, str]] = []
        self.events: list[tuple[float, float, np.ndarray]] = []   # (start, end, (N,)->(N,3))
        self.gesture = None
        self.ft_zero = np.zeros(3)
        self.bias = self.rng.normal(0, 3.0, 3)
        self.damping_log: list[tuple[float, float]] = []
        self.done = 0                     # samples of the last controller block that ran (read after a fault)
        self.tap_trace = (np.zeros(0), np.zeros((0, 3)))
        self._anchor = None               # (wall, controller time) pairing for realtime pacing
        self.dancer = dancer
        self.fired: list[int] = []        # ids of the scripted faults that have happened
        self._fault_id = None             # the scripted fault now in force (for the fault raised)
        self.on_advance = None            # called after every controller block (the driver publishes)
        self._arm = _ArmFile(arm_file) if arm_file is not None else None
        for k, fault in enumerate(faults):     # one already due happens at the first controller step
            at, kind = max(float(fault[0]), self.time + DT), fault[1]
            if kind not in FAULT_KINDS:
                raise UserError(f"connect('sim', faults=...): unknown fault {kind!r}; use {', '.join(FAULT_KINDS)}")
            self.inject(kind, at, fault_id=fault[2] if len(fault) > 2 else k)
        if self._arm is not None:
            self._arm.write(self.q, self.time)

    @property
    def idle_publish_s(self) -> float | None:
        """How often a driver process publishes this robot's state while idle (s; None: the driver's own
        rate). A fast simulation's state changes only when it advances, and it publishes then."""
        return None if self.realtime else 0.25

    @property
    def stream_block(self) -> int:
        """Samples per controller block of a stream."""
        return REALTIME_BLOCK if self.realtime else BLOCK

    @classmethod
    def restart_options(cls, options, q, t, fired):
        """A new simulated controller where the arm was, its clock running on, and only the
        scripted faults still to come (a real arm and controller outlive their driver)."""
        out = dict(options)
        faults = [(f[0], f[1], f[2] if len(f) > 2 else k) for k, f in enumerate(options.get("faults", ()))]
        out.update(q0=list(q), t0=float(t), faults=[f for f in faults if f[2] not in set(fired)])
        return out

    # -- scripting ----------------------------------------------------------------------
    def inject(self, kind: str, at_time: float | None = None, fault_id=None):
        """Schedule a fault at controller time ``at_time`` (s; default now)."""
        if kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault {kind!r}; use one of {', '.join(FAULT_KINDS)}")
        at = self.time if at_time is None else float(at_time)
        if at <= self.time:
            self._trigger(kind, fault_id)
        else:
            self.faults.append((at, kind, fault_id))
            self.faults.sort(key=lambda f: f[0])

    def set_speed_slider(self, fraction: float):
        """The pendant's speed slider (RTDE ``target_speed_fraction``), 0–1: below 1 the arm follows its
        servo commands that much slower (:func:`servo_slowed`) and lags a stream, as on the arm."""
        try:
            f = float(fraction)
        except (TypeError, ValueError):
            f = float("nan")
        if not (math.isfinite(f) and 0.0 <= f <= 1.0):
            raise UserError(f"speed_slider: give a fraction from 0 to 1 (the pendant's speed slider), got {fraction!r}")
        self.speed_slider = f

    def push(self, at: float, peak: float = 40.0, rise: float = 0.01, hold: float = 0.4, direction=(1, 0, 0)):
        """A firm push starting at controller time ``at`` (s)."""
        d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self._add_event(at, at + 2 * rise + hold, lambda t: push_profile(t, at, peak, rise, hold)[:, None] * d)

    def bump(self, at: float, peak: float = 60.0, duration: float = 0.006, direction=(0, 1, 0)):
        """An accidental bump (a short impulse) at controller time ``at`` (s)."""
        d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self._add_event(at, at + duration, lambda t: bump_profile(t, at, peak, duration)[:, None] * d)

    def guide(self, t, dq):
        """Script the hand-guiding of the next :meth:`teach`: offsets dq (N, 6) rad at t (N,) s."""
        self.gesture = (np.asarray(t, dtype=float), np.asarray(dq, dtype=float))

    def _add_event(self, start, end, fn):
        self.events.append((float(start), float(end), fn))

    # -- the controller -----------------------------------------------------------------
    def _check_link(self):
        fault = None
        if self.link == "disconnect":
            fault = ConnectionLost("sim: the RTDE connection dropped; call robot.recover()")
        elif self.link == "timeout":
            fault = RobotTimeout("sim: the controller stopped answering (no fresh state); call robot.recover()")
        elif self.safety_mode == SAFETY_MODE_EMERGENCY_STOP:
            fault = EmergencyStop("sim: emergency stop pressed; release it (robot.release_emergency_stop()), "
                                  "then robot.recover()")
        elif self.safety_mode == SAFETY_MODE_PROTECTIVE_STOP:
            fault = ProtectiveStop("sim: the robot is in protective stop; call robot.recover()")
        if fault is not None:
            fault.injected, fault.fault_id = self._fault_id is not None, self._fault_id
            raise fault

    def _trigger(self, kind, fault_id=None):
        if kind == "driver_crash":
            self._crash(fault_id)
            return
        if fault_id is not None:
            self.fired.append(fault_id)
            self._fault_id = fault_id
        self._settle()
        if kind == "protective_stop":
            self.safety_mode = SAFETY_MODE_PROTECTIVE_STOP
        elif kind == "emergency_stop":
            self.safety_mode = SAFETY_MODE_EMERGENCY_STOP
        else:
            self.link = kind
        self.note(f"fault at t={self.time:.3f} s: {kind}")

    def _settle(self):
        """The arm halted where it is (a fault, the end of teach or force mode, recovery): the servo
        target is the arm itself, and the next stream starts a new governor from rest."""
        self.qd = np.zeros(6)
        self.cmd = self.q.copy()
        self.cmd_hist = np.tile(self.q, (3, 1))
        self._forget_motion(history=False)

    def forces(self, times: np.ndarray) -> np.ndarray:
        """Sensor reading (N, 3) in N at controller ``times`` (N,), zeroing applied."""
        f = np.tile(self.bias - self.ft_zero, (times.size, 1))
        f += self.rng.normal(0.0, self.force_noise, (times.size, 3))
        for start, end, fn in self.events:
            if times.size and end >= times[0] and start <= times[-1]:
                f += fn(times)
        return f

    def _advance(self, targets: np.ndarray, track: bool = True) -> tuple[int, np.ndarray]:
        """Step the controller through ``targets`` (N, 6): servo targets, or (teach) the arm itself.

        Returns (samples done, actual q (n, 6)); raises the fault that cut the block short.
        """
        n = len(targets)
        times = self.time + DT * np.arange(1, n + 1)
        cut, fault = n, None
        if self.faults and self.faults[0][0] <= times[-1]:
            cut = int(np.searchsorted(times, self.faults[0][0]))
            fault = self.faults[0][1]
        if not track:
            q = targets[:cut]
        elif self.speed_slider < 1.0:
            q = servo_slowed(targets[:cut], self.q, self.cmd, self.tau, self.speed_slider)
        else:
            q = servo_filter(targets[:cut], self.q, self.cmd, self.tau)
        if cut:
            prev = np.vstack([self.q, q[:-1]])
            bad = (np.abs(q) > ur5e.POSITION_LIMIT).any(axis=1) | (np.abs(q - prev) / DT > ur5e.VELOCITY_LIMIT * 1.02).any(axis=1)
            if bad.any():
                cut, fault = int(np.argmax(bad)), "limit"
                q = q[:cut]
        if cut:
            prev_q = self.q if cut == 1 else q[-2]
            self.qd = (q[-1] - prev_q) / DT
            self.q = q[-1].copy()
            if track:
                self.cmd_hist = np.vstack([self.cmd_hist, targets[:cut]])[-3:]
                self.cmd = self.cmd_hist[-1].copy()
        self.done = cut                   # samples of this block that ran (read after a fault)
        self.time += cut * DT
        if self.realtime:
            now = time.perf_counter()
            if self._anchor is None or now - (self._anchor[0] + self.time - self._anchor[1]) > 0.1:
                self._anchor = (now, self.time)       # first block, or fell behind: pace from here
            wall_sleep_until(self._anchor[0] + self.time - self._anchor[1])
        if fault == "limit":
            j = int(np.argmax(np.abs(targets[cut]) > ur5e.POSITION_LIMIT)) if cut < n else 0
            self._trigger("protective_stop")
            raise ProtectiveStop(f"sim: joint limit reached at t={self.time:.3f} s (joint {ur5e.JOINT_NAMES[j]} "
                                 "position or speed); the controller stopped the arm: call robot.recover()")
        if self.on_advance is not None:
            self.on_advance()
        if self._arm is not None:
            self._arm.write(self.q, self.time)
        if fault:
            _, _, fid = self.faults.pop(0)
            self._trigger(fault, fid)
            self._check_link()
        return cut, q

    def _crash(self, fault_id):
        """The driver process dies here, as ur_rtde's abort would take it (only inside a driver)."""
        import os
        import signal

        if not self.in_driver:
            raise ValueError("driver_crash: only a simulated robot in a driver process can crash it "
                             "(connect('sim', process=True, ...))")
        self.note(f"fault at t={self.time:.3f} s: driver_crash")
        if fault_id is not None:
            self.fired.append(fault_id)
        if self.on_advance is not None:
            self.on_advance(crash_id=-1 if fault_id is None else fault_id)
        os.kill(os.getpid(), signal.SIGKILL if (fault_id or 0) % 2 else signal.SIGABRT)

    def _hold(self, seconds: float):
        """Keep servoing the last target for ``seconds`` (the arm settles)."""
        n = int(round(seconds / DT))
        block = REALTIME_BLOCK if self.realtime else BLOCK
        for i in range(0, n, block):
            self._advance(np.tile(self.cmd, (min(block, n - i), 1)))

    # -- the interface ------------------------------------------------------------------
    def state(self) -> RobotState:
        self._check_link()
        f = self.forces(np.array([self.time]))[0]
        return RobotState(self.q.copy(), self.qd.copy(), np.concatenate([f, np.zeros(3)]), ROBOT_MODE_RUNNING,
                          int(self.safety_mode), float(self.time))

    def _start_q(self):
        return self.cmd

    def arm_now(self):
        """The simulated arm (no force reading: the sensor's noise stream stays as it was)."""
        self._check_link()
        return self.q.copy(), self.qd.copy(), float(self.time), self.speed_slider

    def _idle(self, seconds: float):
        """The controller runs on with the last target held (paced to the wall when real-time)."""
        self._hold(max(seconds, DT))

    def _command_rates(self):
        h = self.cmd_hist
        return (h[-1] - h[-2]) / DT, (h[-1] - 2 * h[-2] + h[-3]) / DT ** 2

    def _stream(self, t, q, lookahead, gain, stop, on_sample) -> StreamStats:
        from ..safety import GovernorFault

        self._check_link()
        self.tau = servo_tau(lookahead, gain)
        gov = self._governor()
        block = REALTIME_BLOCK if self.realtime else BLOCK
        block_hook = getattr(on_sample, "block", None)   # one call per block (fast: 1000 samples)
        sent, err, stats = [], 0.0, StreamStats()
        i = 0
        try:
            while i < len(q):
                if stop_requested(stop):
                    stats.stopped_early = True
                    break
                chunk = q[i:i + block]
                try:
                    out = gov.check_chunk(chunk)
                except GovernorFault as e:
                    ok = int(e.accepted)
                    if ok:
                        done, qa = self._advance(chunk[:ok])
                        sent.append(chunk[:ok])
                    self._send_ramp(np.asarray(e.ramp, dtype=float))
                    self._forget_motion(history=False)
                    e.stats = self._finish(stats, sent, err)
                    raise
                try:
                    done, qa = self._advance(out)
                except (ProtectiveStop, EmergencyStop, ConnectionLost, RobotTimeout):
                    sent.append(out[:self.done])
                    raise
                sent.append(out)
                if done:
                    err = max(err, float(np.abs(qa - out[:done]).max()))
                if block_hook is not None and done:
                    block_hook(i, i + done, t, q)
                elif on_sample is not None:
                    for k in range(done):
                        on_sample(i + k, t[i + k], out[k])
                i += done
        except (ProtectiveStop, EmergencyStop, ConnectionLost, RobotTimeout) as e:
            self._forget_motion(history=False)
            e.stats = self._finish(stats, sent, err)
            raise
        if stats.stopped_early:
            self.stop()
        return self._finish(stats, sent, err)

    def _finish(self, stats, sent, err):
        q_sent = np.vstack(sent) if sent else np.zeros((0, 6))
        stats.samples_sent = len(q_sent)
        stats.duration_s = len(q_sent) * DT
        nominal = DT * 1e3 if len(q_sent) else 0.0
        stats.period_ms = {"p50": nominal, "p99": nominal, "max": nominal}
        stats.max_tracking_error_rad = err
        stats.q_sent = q_sent
        return stats

    def _send_ramp(self, ramp):
        if len(ramp):
            self._advance(ramp)
        self.note(f"governor fault: sent a {len(ramp) * DT:.2f} s stop ramp")

    def stop(self):
        """Decelerate from the current command with the safety layer's jerk-limited ramp."""
        from ..safety import stop_ramp

        self._check_link()
        h = self.cmd_hist
        qd = (h[-1] - h[-2]) / DT
        qdd = (h[-1] - 2 * h[-2] + h[-3]) / DT ** 2
        if np.abs(qd).max() > 1e-9 or np.abs(qdd).max() > 1e-9:
            _, ramp = stop_ramp(h[-1], qd, qdd, self.profile)
            self._ramp_started()
            self._advance(np.asarray(ramp, dtype=float)[1:])
        if self.speed_slider < 1.0 and np.abs(self.qd).max() > REST_SPEED:
            self._brake()            # the slowed arm still moving behind its commands: servoStop brakes it
        else:
            self._hold(min(1.0, 6 * self.tau))
        self.cmd_hist = np.tile(self.cmd, (3, 1))
        self._forget_motion(history=False)
        self.note("stopped")

    def _brake(self):
        """servoStop on an arm still moving: it decelerates where it is (every joint in proportion, at
        :func:`~.base.servo_stop_rate`, as the UR backend asks) and holds there."""
        rate = servo_stop_rate(float(np.abs(self.qd).max()), WATCHDOG_HZ)
        q, qd, path = self.q.copy(), self.qd.copy(), []
        while np.any(qd):
            qd = decelerate(qd, rate, DT)
            q = q + qd * DT
            path.append(q)
        if path:
            self._advance(np.array(path), track=False)
        self._settle()

    def teach(self, seconds: float, on_samples=None):
        """Teach mode for ``seconds``: the arm follows the scripted hand; returns (t, q) at 500 Hz.

        t starts at 0 (controller time since the recording began); q is (N, 6) rad.
        ``on_samples(stamps, q)`` receives each block as it is recorded (controller time).
        """
        self._check_link()
        self.note(f"teach mode for {seconds:g} s")
        n = int(round(seconds / DT))
        tt = DT * np.arange(1, n + 1)
        if self.gesture is None and self.dancer is not None:
            self.dancer.before("teach", self, seconds)
        if self.gesture is not None:
            gt, gq = self.gesture
            dq = np.column_stack([np.interp(tt, gt, gq[:, j] - gq[0, j]) for j in range(6)])
        else:
            dq = np.zeros((n, 6))
        arm = self.q + dq + self.rng.normal(0, 2e-5, (n, 6))
        recorded = [np.array([self.q])]
        block = REALTIME_BLOCK if self.realtime else BLOCK
        self.stop_flag.clear()
        if on_samples is not None:
            on_samples(np.array([self.time]), recorded[0])
        try:
            for i in range(0, n, block):
                if self._section_stopped("teach"):
                    break
                _, qa = self._advance(arm[i:i + block], track=False)
                recorded.append(qa)
                if on_samples is not None:
                    on_samples(self.time - DT * np.arange(len(qa) - 1, -1, -1), qa)
        finally:
            self._settle()
            self.gesture = None
            self.note("end teach mode")
        q = np.vstack(recorded)
        return DT * np.arange(len(q)), q

    def _force_section(self, seconds: float, dampings) -> tuple[np.ndarray, np.ndarray]:
        dampings = check_force_section(seconds, dampings)
        self._check_link()
        self.ft_zero = self.bias.copy()  # as on the arm: zero the sensor before force mode
        self.note("zero force sensor")
        n = int(round(seconds / DT))
        steps = np.array_split(np.arange(n), len(dampings))
        q, v = self.q.copy(), np.zeros(6)
        out = [q.copy()]
        self.stop_flag.clear()
        stopped = False
        for damping, idx in zip(dampings, steps):
            if stopped:
                break
            self.damping_log.append((self.time, float(damping)))
            self.note(f"force mode damping {damping:g}")
            if not idx.size:
                continue
            times = self.time + DT * np.arange(1, idx.size + 1)
            f = self.forces(times)
            keep = (1.0 - damping) ** (DT / 0.01)      # damping 1 stops within one 10 ms step
            arm = np.empty((idx.size, 6))
            for k in range(idx.size):
                v = keep * v + DT * COMPLIANCE @ f[k]
                q = q + DT * v
                arm[k] = q
            for i in range(0, idx.size, self.stream_block):
                if self._section_stopped("force mode"):
                    stopped = True
                    break
                _, qa = self._advance(arm[i:i + self.stream_block], track=False)
                out.append(qa)
        self._settle()
        self.note("force mode stop")
        q = np.vstack(out)
        return DT * np.arange(len(q)), q

    def force_hold(self, seconds: float, damping: float = 0.2):
        """Damped force mode for ``seconds``: compliant to pushes, settling by ``damping`` (0–1).
        Returns (t, q) of the arm during the section."""
        return self._force_section(seconds, [damping])

    def tug_of_war(self, seconds: float, dampings=(0.2, 0.1, 0.05, 0.02)):
        """Force mode with the damping stepped down through ``dampings`` in equal parts."""
        return self._force_section(seconds, list(dampings))

    def watch_tap(self, threshold: float = 20.0, window: int = 10, timeout: float | None = None) -> TapEvent:
        """Zero the sensor, take a baseline, hold still until a push; the TapEvent (``t`` None on timeout)."""
        self._check_link()
        self.ft_zero = self.bias.copy()
        self.note("zero force sensor")
        if self.dancer is not None and not any(end > self.time for _, end, _ in self.events):
            self.dancer.before("wait_for_tap", self, math.inf if timeout is None else float(timeout))
        det = TapDetector(window, threshold)
        t0 = self.time
        limit = math.inf if timeout is None else float(timeout)
        block = REALTIME_BLOCK if self.realtime else 25
        ring = ForceTrace(TRACE_S)      # the newest TRACE_S seconds: bounded however long the wait
        self.tap_trace = (np.zeros(0), np.zeros((0, 3)))
        self.stop_flag.clear()
        trace = ring.arrays

        try:
            while self.time - t0 < limit:
                if self._section_stopped("wait_for_tap"):
                    return TapEvent(None, det.average, float(self.time - t0), trace())
                self._advance(np.tile(self.cmd, (block, 1)))
                times = self.time - DT * np.arange(block - 1, -1, -1)
                forces = self.forces(times)
                for i, (tk, fk) in enumerate(zip(times, forces)):
                    if det.update(fk):
                        ring.extend(times[:i + 1], forces[:i + 1])
                        self.note(f"tap at t={tk:.3f} s ({det.average:.1f} N)")
                        return TapEvent(float(tk), det.average, float(tk - t0), trace())
                ring.extend(times, forces)
                if timeout is None and not any(end > self.time for _, end, _ in self.events):
                    raise RobotTimeout("sim: wait_for_tap without a timeout and no scripted push to come "
                                       "would wait forever; give a timeout or script robot.push(...)")
            return TapEvent(None, det.average, float(self.time - t0), trace())
        finally:
            self.tap_trace = trace()

    def release_emergency_stop(self):
        """A person twists the e-stop button out (the arm stays stopped until recover())."""
        if self.safety_mode == SAFETY_MODE_EMERGENCY_STOP:
            self.safety_mode = SAFETY_MODE_PROTECTIVE_STOP
            self.note("emergency stop released")

    def recover(self) -> list[str]:
        """Clear a protective stop / lost link the way the UR driver does; returns the steps."""
        if self.safety_mode == SAFETY_MODE_EMERGENCY_STOP:
            raise EmergencyStop("sim: emergency stop pressed; release it (robot.release_emergency_stop()) first")
        steps = []
        if self.safety_mode == SAFETY_MODE_PROTECTIVE_STOP:
            steps += ["dashboard: unlock protective stop", "dashboard: close safety popup"]
            self.safety_mode = SAFETY_MODE_NORMAL
        if self.link != "ok":
            steps += ["disconnect()", "fresh RTDE interfaces"]
            self.link = "ok"
        steps.append("re-upload control script")
        self._settle()
        self._fault_id = None
        for s in steps:
            self.note(f"recover: {s}")
        return steps


class SimDancer:
    """The dancer's part on the simulated robot (``connect("sim", dancer=SimDancer(seed))``).

    Teach: she guides the arm through a gesture (the sim's scripted hand-guiding). Tap cue:
    a firm push a few seconds in. Force hold and tug of war need nothing of her: the robot
    zeroes its sensor first, so the arm only yields to real pushes.
    """

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def before(self, kind: str, robot: "SimRobot", seconds: float):
        if kind == "teach":
            robot.guide(*hand_guiding(seconds, seed=int(self.rng.integers(1 << 30)), amplitude=0.25))
        elif kind == "wait_for_tap":
            robot.push(at=robot.time + float(self.rng.uniform(1.0, min(6.0, max(1.5, seconds / 3)))))


class ScriptedDancer:
    """A dancer who does exactly what the script says (``connect("sim", dancer=ScriptedDancer(…))``).

    In each teach mode she guides the arm along :func:`hand_guiding` (``seed``, ``amplitude``
    rad); at each tap cue she gives the arm her ``touches``, ``(what, after, peak)``: ``"bump"``
    (an accidental knock) or ``"push"`` (the firm push that is the cue), ``after`` s once the
    wait began, ``peak`` N. The CLI's ``teach`` and notebook 04 use her; on the real arm the
    dancer is there herself and ``connect("ur:…")`` has no use for her.
    """

    TOUCHES = ("bump", "push")

    def __init__(self, seed: int = 0, amplitude: float = 0.35, touches=()):
        self.seed, self.amplitude = int(seed), float(amplitude)
        self.touches = [(str(w), float(a), float(p)) for w, a, p in touches]
        for what, after, peak in self.touches:
            if what not in self.TOUCHES or not (math.isfinite(after) and after >= 0 and math.isfinite(peak)):
                raise UserError(f"ScriptedDancer touches: ({what!r}, {after:g}, {peak:g}) is not a touch; give "
                                "(\"bump\" or \"push\", seconds after the wait began ≥ 0, peak N)")

    def before(self, kind: str, robot: "SimRobot", seconds: float):
        if kind == "teach":
            robot.guide(*hand_guiding(seconds, seed=self.seed, amplitude=self.amplitude))
        elif kind == "wait_for_tap":
            for what, after, peak in self.touches:
                (robot.bump if what == "bump" else robot.push)(robot.time + after, peak=peak)


class _ArmFile:
    """The arm's pose and clock in a memory-mapped file, double-buffered: two slots, then the slot
    number (one aligned 8-byte store switches to the new pose), so a process killed mid-write
    leaves the previous pose whole. A write costs microseconds."""

    def __init__(self, path):
        from pathlib import Path

        path = Path(path)
        try:      # the same file across processes: never a moment without a whole pose in it
            mem = np.load(path, mmap_mode="r+")
            assert mem.shape == (3, 7) and mem.dtype == np.float64
        except (OSError, ValueError, AssertionError):
            mem = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(3, 7))
        self.mem, self.count = mem, 0

    def write(self, q, t):
        self.count += 1
        slot = 1 + self.count % 2
        self.mem[slot, :6] = q
        self.mem[slot, 6] = t
        self.mem[0, 0] = slot


def read_arm(path) -> tuple[list, float] | None:
    """``(q (6 floats, rad), controller time s)`` kept in an ``arm_file``, or None."""
    try:
        mem = np.load(path, mmap_mode="r")
        slot = int(mem[0, 0])
        return ([float(x) for x in mem[slot, :6]], float(mem[slot, 6])) if slot in (1, 2) else None
    except (OSError, ValueError, IndexError):
        return None
