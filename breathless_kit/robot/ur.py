"""The real arm (or the controller emulator) through ur_rtde 1.6.5: ``connect("ur:HOST")``.

- streaming: servoJ at 500 Hz paced by ``initPeriod``/``waitPeriod``, every sample through
  the safety governor (``check_chunk`` on blocks of 50, 0.1 s, before they go out); lookahead
  and gain per call (0.2 s / 1000 for motifs, lower gains for replayed recordings); the
  state is checked every 20 ms (link, freshness, protective/emergency stop);
- stopping: the safety layer's jerk-limited ramp, then ``servoStop``;
- teach mode: ``teachMode`` and a recording of every 500 Hz controller sample, read from an RTDE
  connection of its own (:mod:`.samples`: polling ``RTDEReceiveInterface`` keeps only the newest
  package and loses samples whenever this process runs late), stamped with the controller
  timestamp and lasting that many seconds of controller time;
- force mode: ``forceModeSetDamping`` then ``forceMode`` every cycle, ``forceModeStop``;
- teach, force mode and the tap wait (the same recording) end early on :meth:`~Robot.request_stop`
  (checked every :data:`POLL_S`): ``endTeachMode`` / ``forceModeStop`` go out at once, the tap wait returns None;
- watchdog (``watchdog=F`` Hz, default :data:`~breathless_kit.arm.controller.WATCHDOG_HZ`; 0 turns it
  off): ``setWatchdog(F)``
  after every script upload, fed by :class:`_Feeder` — a thread whose only job that is, started
  before the first ``setWatchdog`` and running until the robot is closed: it sends
  ``kickWatchdog`` whenever no other command went out for :data:`FEED_S` (idle, planning in the
  parent, between blocks, recording, recovering), so the controller stops the program only
  when this process is really gone. Every write to the control interface goes through one
  lock (``_io``): a kick never lands between a command and the script reading it. The GIL:
  ur_rtde's calls release it while they run, the lock is held only around one call, and in
  the driver process every thread runs at real-time priority (:mod:`.realtime`) so a thread
  holding the GIL is never preempted by ordinary work, with ur_rtde's own receive threads one
  step higher (a call spinning in ur_rtde for fresh data never starves the thread that brings
  it); heavy work (plans, lint, retiming) never runs in the driver. In your own process
  (``process=False``) the same feeder runs at your process's priority, beside your work;
- a program stop nobody asked for (the watchdog, the pendant) is :class:`~.base.ProgramStopped`:
  seen at the next state check, recovered like the other faults (re-upload, re-arm);
- recovery (:mod:`breathless_kit.robot.recovery`, part of this backend): dashboard ``unlock protective stop`` and
  ``close safety popup``, re-upload the control script, or (link lost or stale)
  ``disconnect()`` and fresh interface objects — never ``reconnect()`` while the client
  believes it is connected. Every step is logged.

Before any ur_rtde constructor runs, :func:`breathless_kit.robot.probe.probe` checks the
controller with Python timeouts (those constructors block holding the GIL).
"""
from __future__ import annotations

import threading
import time

import numpy as np

from ..arm.controller import RATE, WATCHDOG_HZ
from .base import (DT, SERVO_STOP_DECELERATION, ConnectionLost, EmergencyStop, ProgramStopped, ProtectiveStop,
                   Robot, RobotFault, RobotState, RobotTimeout, StreamStats, TapEvent, check_force_section,
                   period_stats, servo_stop_rate, stop_requested)
from .probe import probe
from .realtime import streaming
from .recovery import _RETIRED, URRecovery, _rtde
from .tap import TRACE_S, ForceTrace, TapDetector

FORCE_SELECTION = [1, 1, 1, 0, 0, 0]     # compliant in x, y, z; rigid in rotation
FORCE_LIMITS = [0.25, 0.25, 0.25, 0.3, 0.3, 0.3]   # m/s on compliant axes, m / rad deviation otherwise
CHECK_EVERY = 10                          # samples between state checks in a stream (20 ms)
CHECK_PHASE = 5
"""A stream's state check runs once ``k`` samples are sent with ``k % CHECK_EVERY == CHECK_PHASE``:
half-way between the governor's checks (k a multiple of GOVERN_EVERY), never in the same period."""
GOVERN_EVERY = 50
"""Samples per governor check in a stream (0.1 s: a check costs about the same for 10 samples
or 50, so one in fifty periods carries it instead of one in ten)."""
PROBE_TIMEOUT_S = 2.0
"""How long the probe waits for each answer of the controller (s)."""
POLL_S = 0.0004
"""A teach, force-mode or tap section waits at most this long (s) for samples between two looks at
the stop request."""
FEED_S = 0.005
"""The feeder kicks the watchdog when no command went out for this long (s): 20 feeds per 100 ms period."""


_GOVERNOR, _STATE = 1, 2
PROFILE_PARTS = ("servoJ", "hook", "feed", "governor", "state", "wake")
"""The parts of a streamed period that :func:`period_profile` times."""


def period_profile(stamps, marks, extra, dt: float = DT, fed=None) -> dict:
    """Where a stream's periods went: p50/p99/max (ms) and count of each part, over the periods it ran in.

    ``stamps`` (N,) s: each period's start (after ``initPeriod``); ``marks`` (N, 3) s: after servoJ,
    after the sample hook (the driver's progress report and state publication), after the period's
    other work (the governor's check or the state check, ``extra`` (N,) = _GOVERNOR / _STATE); ``wake``:
    how late the next period began — its start minus this one's deadline (start + dt, or the end of
    the work if that came later): the sleep's wake-up and the GIL, the part a bare loop has too.
    ``fed`` (N,) s: of a governor's period, the part spent waiting for the samples it checks (the
    trajectory arrives from the driver's parent in blocks): ``feed``, taken out of ``governor``."""
    stamps, marks, extra = np.asarray(stamps), np.asarray(marks), np.asarray(extra)
    if stamps.size < 2:
        return {}
    fed = np.zeros(stamps.size) if fed is None else np.asarray(fed)
    parts = {"servoJ": marks[:, 0] - stamps, "hook": marks[:, 1] - marks[:, 0]}
    other = marks[:, 2] - marks[:, 1]
    gov = extra == _GOVERNOR
    parts["feed"], parts["governor"], parts["state"] = fed[gov], other[gov] - fed[gov], other[extra == _STATE]
    parts["wake"] = stamps[1:] - np.maximum(stamps[:-1] + dt, marks[:-1, 2])
    out = {}
    for name in PROFILE_PARTS:
        ms = np.asarray(parts[name]) * 1e3
        if ms.size:
            out[name] = {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)),
                         "max": float(ms.max()), "n": int(ms.size)}
    return out


class _Feeder:
    """The watchdog's feeder: a daemon thread that sends ``kickWatchdog`` whenever the control
    interface has been silent for :data:`FEED_S`; see the module docstring. ``gap_max_s`` is the
    longest silence it saw between two writes (any command or kick) since the last arming."""

    def __init__(self, robot: "URRobot"):
        self.robot = robot
        self.gap_max_s = 0.0
        self._halt = threading.Event()
        self.thread = threading.Thread(target=self._run, name="watchdog-feeder", daemon=True)
        self.thread.start()

    def halt(self):
        self._halt.set()
        if self.thread is not threading.current_thread():
            self.thread.join(1.0)

    def _run(self):
        """Wakes when the interface will have been silent for FEED_S (not on a fixed tick: while a
        stream writes every period it wakes once per FEED_S, not twice, and takes the GIL that much
        less often), kicks if nothing else went out meanwhile."""
        r = self.robot
        wait = FEED_S / 2
        while not self._halt.wait(wait):
            c = r.c
            silent = time.monotonic() - r._wrote
            if c is None or silent < FEED_S:
                wait = FEED_S / 2 if c is None else max(FEED_S - silent, FEED_S / 10)
                continue
            wait = FEED_S
            with r._io:
                if r.c is not c or self._halt.is_set():
                    continue
                self.gap_max_s = max(self.gap_max_s, time.monotonic() - r._wrote)
                try:
                    c.kickWatchdog()          # releases the GIL while it sends
                except RuntimeError:          # the link is gone: the next state check says so
                    pass
                r._wrote = time.monotonic()


class URRobot(URRecovery, Robot):
    """A UR e-Series controller at ``host``; see the module docstring."""

    name = "ur"
    realtime_driver = True     # it only streams, governs and feeds the watchdog

    @classmethod
    def preflight(cls, host: str, probe_timeout: float = PROBE_TIMEOUT_S, **_options):
        """Before a driver process starts for ``host``: the probe, from the caller's process (a wrong
        address or a controller in local mode is told at once, without starting a process)."""
        probe(host, float(probe_timeout))

    def __init__(self, host: str, profile="stage", probe_timeout: float = PROBE_TIMEOUT_S, stale_timeout: float = 0.25,
                 upper_range_registers: bool = False, rt_priority: int = 0, watchdog: float = WATCHDOG_HZ):
        super().__init__(profile)
        self.host = host
        self.name = f"ur:{host}"
        self.probe_timeout = float(probe_timeout)
        self.stale_timeout = float(stale_timeout)
        self.upper_range_registers = bool(upper_range_registers)
        self.rt_priority = int(rt_priority)   # ur_rtde's receive threads (needs root; 0 = normal)
        self.watchdog = float(watchdog)   # Hz; 0: the controller does not watch this client
        self.c = self.r = self.dash = None
        self._io = threading.Lock()       # every write to the control interface (commands, kicks)
        self._wrote = time.monotonic()    # when the last one went out
        self._feeder = None
        self._stopping = False            # the program is being stopped on purpose (close)
        self.tap_trace = (np.zeros(0), np.zeros((0, 3)))
        self._offset = None
        self.section_stopped = False      # the last force section ended early (request_stop)
        self._idled = 0                   # polls of the arrival wait (Robot.arrive), for publishing the state
        self._open()

    # -- connection ---------------------------------------------------------------------
    def _open(self):
        """Probe, then dashboard, receive and control interfaces (the control script uploads)."""
        self._open_receive()
        self._open_control()
        self.note("connected: dashboard, RTDE receive, RTDE control (script uploaded)")

    def _open_receive(self):
        _, rtde_receive, dashboard_client = _rtde()
        info = probe(self.host, self.probe_timeout)
        self.note(f"probe ok ({info['rtde_s'] * 1e3:.1f} ms RTDE round trip)")
        try:
            if self.dash is None:
                self.dash = dashboard_client.DashboardClient(self.host)
                self.dash.connect()
            self.r = rtde_receive.RTDEReceiveInterface(self.host, RATE, [], False, self.upper_range_registers,
                                                       self.rt_priority)
        except RuntimeError as e:
            raise ConnectionLost(f"{self.host}: ur_rtde could not connect ({e}); check the controller") from None
        self._offset = None

    def _open_control(self):
        rtde_control, _, _ = _rtde()
        flags = rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT
        if self.upper_range_registers:
            flags |= rtde_control.RTDEControlInterface.FLAG_UPPER_RANGE_REGISTERS
        probe(self.host, self.probe_timeout, check_remote=False)
        try:
            self.c = rtde_control.RTDEControlInterface(self.host, RATE, flags, 50002, self.rt_priority)
        except RuntimeError as e:
            raise ConnectionLost(f"{self.host}: ur_rtde could not start the control script ({e}); check the "
                                 "controller and that no other program holds its RTDE registers") from None
        self._forget_motion()
        from .realtime import RECEIVE_PRIORITY, raise_native_threads

        raise_native_threads(RECEIVE_PRIORITY)     # in a real-time driver: ur_rtde's threads above ours
        if self.watchdog:
            self._arm_watchdog()

    def _arm_watchdog(self):
        """``setWatchdog``: the controller stops the program when no input update comes for 1/F s.
        The feeder runs before the watchdog is armed: there is no instant of the armed program unfed."""
        if self._feeder is None:
            self._feeder = _Feeder(self)
        self._feeder.gap_max_s = 0.0
        self._call("setWatchdog", self.c.setWatchdog, self.watchdog)
        self.note(f"watchdog: the controller stops the program after {1e3 / self.watchdog:.0f} ms of silence "
                  f"(fed every {FEED_S * 1e3:.0f} ms of silence by the feeder thread)")

    def _feeder_tid(self) -> int | None:
        """The feeder thread's native id (it goes up with a stream: :func:`.realtime.streaming`)."""
        return self._feeder.thread.native_id if self._feeder is not None else None

    @property
    def feed_gap_max_s(self) -> float:
        """The longest silence (s) the feeder saw between two writes since the watchdog was armed."""
        return self._feeder.gap_max_s if self._feeder is not None else 0.0

    def _write(self, fn, *args):
        """One write to the control interface, under ``_io`` (the feeder's kicks never land inside)."""
        with self._io:
            try:
                return fn(*args)
            finally:
                self._wrote = time.monotonic()

    def kick(self):
        """Feed the watchdog now (the feeder does it by itself whenever the interface is silent)."""
        if self.watchdog and self.c is not None:
            try:
                self._write(self.c.kickWatchdog)
            except RuntimeError:
                pass

    def _drop(self):
        for obj in (self.c, self.r):
            if obj is not None:
                try:
                    obj.disconnect()
                except RuntimeError:
                    pass
                _RETIRED.append(obj)
        if self.dash is not None:
            try:
                self.dash.disconnect()
            except RuntimeError:
                pass
        self.c = self.r = self.dash = None

    def close(self):
        self._stopping = True
        if self._feeder is not None:
            self._feeder.halt()
            self._feeder = None
        if self.c is not None:
            try:
                self._write(self.c.servoStop)
                self._write(self.c.stopScript)
            except RuntimeError:
                pass
        self._drop()
        self.note("closed")

    # -- faults -------------------------------------------------------------------------
    def _fresh(self) -> float:
        """Controller timestamp; RobotTimeout when the data is ``stale_timeout`` s old.

        Stale means: the timestamp has not changed for ``stale_timeout`` of wall time, or it
        advanced that much less than the wall clock since the previous call (the last
        samples before a stall arrive just after one call and look new at the next).
        """
        ts = self.r.getTimestamp()
        now = time.monotonic()
        if self._offset is None:
            self._offset = (now, ts, now)       # (wall at last call, ts at last call, wall ts changed)
            return ts
        wall0, ts0, changed = self._offset
        behind = (now - wall0) - (ts - ts0)
        if ts != ts0:
            changed = now
        self._offset = (now, ts, changed)
        stale = max(now - changed, behind if ts != ts0 else 0.0)
        if stale > self.stale_timeout:
            raise RobotTimeout(f"{self.host}: no fresh controller state for {stale:.2f} s; call robot.recover()")
        return ts

    def _check(self):
        if self.c is None or self.r is None:
            raise ConnectionLost(f"{self.host}: not connected; call robot.recover()")
        if not self.r.isConnected() or not self.c.isConnected():
            raise ConnectionLost(f"{self.host}: the RTDE connection dropped; call robot.recover()")
        self._fresh()
        if self.r.isEmergencyStopped():
            raise EmergencyStop(f"{self.host}: emergency stop pressed; release it on the pendant, then recover()")
        if self.r.isProtectiveStopped():
            raise ProtectiveStop(f"{self.host}: the robot is in protective stop; call robot.recover()")
        if not self.c.isProgramRunning() and not self._stopping:
            fed = (f"; the longest silence this client's feeder saw: {self.feed_gap_max_s * 1e3:.0f} ms of the "
                   f"watchdog's {1e3 / self.watchdog:.0f}") if self.watchdog else ""
            raise ProgramStopped(f"{self.host}: the controller stopped the control program (runtime state "
                                 f"{self.r.getRuntimeState()}: its watchdog, or a stop on the pendant or the "
                                 f"dashboard){fed}; the arm braked to rest; call robot.recover()")

    def _diagnose(self, what: str):
        """A command was refused: raise the fault behind it (fresh data first)."""
        time.sleep(0.01)
        self._check()
        r = self.r
        raise RobotFault(f"{self.host}: the controller refused {what} (safety mode {r.getSafetyMode()}, "
                         f"runtime state {r.getRuntimeState()}); call robot.recover()")

    def _call(self, what: str, fn, *args):
        """Run one ur_rtde command; turn False or a RuntimeError into the fault behind it."""
        try:
            ok = self._write(fn, *args)
        except RuntimeError as e:
            time.sleep(0.01)
            self._check()
            raise RobotFault(f"{self.host}: {what} failed ({e})") from None
        if ok is False:
            self._diagnose(what)
        return ok

    # -- state --------------------------------------------------------------------------
    def state(self) -> RobotState:
        self._check()
        r = self.r
        return RobotState(np.array(r.getActualQ()), np.array(r.getActualQd()), np.array(r.getActualTCPForce()),
                          int(r.getRobotMode()), int(r.getSafetyMode()), float(r.getTimestamp()))

    def _start_q(self):
        self._check()
        return self._hist[-1].copy() if self._hist is not None else np.array(self.r.getTargetQ())

    def arm_now(self):
        """The measured arm and the speed factor: RTDE ``speed_scaling`` (the controller's own limiter)
        × ``target_speed_fraction`` (the pendant's slider), as the controller reports them."""
        self._check()
        r = self.r
        return (np.array(r.getActualQ()), np.array(r.getActualQd()), float(r.getTimestamp()),
                float(r.getSpeedScaling()) * float(r.getTargetSpeedFraction()))

    def _idle(self, seconds: float):
        """The last command held (the control script keeps servoing it; the feeder feeds the watchdog);
        in a driver process the state is published every :data:`CHECK_EVERY` periods meanwhile."""
        time.sleep(seconds)
        self._idled += 1
        if self.on_advance is not None and self._idled % CHECK_EVERY == 0:
            self.on_advance()

    # -- streaming ----------------------------------------------------------------------
    def _stream(self, t, q, lookahead, gain, stop, on_sample) -> StreamStats:
        """servoJ every 2 ms. The governor checks each block of :data:`GOVERN_EVERY` samples
        (vectorised) before any of it is sent; a refused command ends the block at the accepted
        prefix, then the fault's ramp goes out. The state is checked every :data:`CHECK_EVERY`
        samples. Each piece of work runs in the slack of one period (after its servoJ, before its
        ``waitPeriod``), and no two in the same one: the governor's check (0.2 ms warm, up to
        2 ms with the caches cold on a busy machine) in the period that sends a block's last
        sample, the state check :data:`CHECK_PHASE` periods later; the per-sample work is the
        servoJ alone. Garbage collection pauses while streaming."""
        import gc

        from ..safety import GovernorFault

        self._check()
        gov = self._governor()
        c, r, io = self.c, self.r, self._io
        stop = stop if callable(stop) else (lambda: stop_requested(stop))
        n = len(q)
        sent = np.empty((n, 6))
        stamps = np.empty(n)
        marks = np.zeros((n, 3))     # per period: after servoJ, after the sample hook, after the period's work
        extra = np.zeros(n, dtype=np.int8)   # the period's work: _GOVERNOR, _STATE or none
        fed = np.zeros(n)            # of a governor's period: the wait for its samples to arrive
        clock = time.perf_counter
        stats = StreamStats()
        err, k, fault = 0.0, 0, None

        def governed(b0):
            """The governed samples from ``b0`` (and the fault that cut them short, if any); the time
            spent waiting for them (a trajectory still arriving from the driver's parent) goes to ``fed``."""
            t0 = clock()
            chunk = q[b0:b0 + GOVERN_EVERY]
            if b0:
                fed[b0 - 1] = clock() - t0
            try:
                return gov.check_chunk(chunk), None
            except GovernorFault as e:
                return chunk[:e.accepted], e

        def check_state():
            nonlocal err
            self._check()      # and the tracking error: actual against the target the controller tracks
            err = max(err, float(np.abs(np.array(r.getActualQ()) - np.array(r.getTargetQ())).max()))

        collecting = gc.isenabled()
        gc.disable()
        try:
            with streaming(self._feeder_tid()):    # above ur_rtde's polling threads while servoJ streams
                block, fault = governed(0) if n else (q[:0], None)
                j = 0
                while j < len(block):
                    start = c.initPeriod()
                    stamps[k] = clock()
                    qk = block[j]
                    sent[k] = qk
                    with io:
                        ok = c.servoJ(qk.tolist(), 0.0, 0.0, DT, lookahead, gain)
                        self._wrote = time.monotonic()
                    marks[k, 0] = clock()
                    if not ok:
                        self._diagnose("servoJ")
                    if on_sample is not None:
                        on_sample(k, t[k], qk)
                    marks[k, 1] = clock()
                    k += 1
                    j += 1
                    if k < n and fault is None and stop():      # checked every period: a hold starts its
                        stats.stopped_early = True              # ramp in the next one
                        marks[k - 1, 2] = clock()
                        c.waitPeriod(start)
                        break
                    if j == len(block) and fault is None and k < n:
                        block, fault = governed(k)
                        j = 0
                        extra[k - 1] = _GOVERNOR
                    elif k % CHECK_EVERY == CHECK_PHASE:
                        check_state()
                        extra[k - 1] = _STATE
                    marks[k - 1, 2] = clock()
                    c.waitPeriod(start)
                if fault is not None:
                    self._remember(sent[:k])          # the ramp continues the last commands sent
                    self._send_ramp(np.asarray(fault.ramp, dtype=float), lookahead, gain)
                    self._forget_motion(history=False)
                    fault.stats = self._finish(stats, sent[:k], stamps[:k], err, remember=False)
                    raise fault
        except RobotFault as e:
            self._forget_motion()
            e.stats = self._finish(stats, sent[:k], stamps[:k], err)
            e.stats.profile_ms = period_profile(stamps[:k], marks[:k], extra[:k], fed=fed[:k])
            if isinstance(e, ProgramStopped) and k:     # the watchdog's silence may be this stream's own
                longest = max(e.stats.period_ms["max"], (clock() - stamps[k - 1]) * 1e3)   # the last one: to now
                said, sep, advice = e.message.partition("; the arm braked")     # the figure before the advice
                e.message = f"{said} (this stream's longest period: {longest:.0f} ms, {k} samples sent){sep}{advice}"
                e.args = (e.message,)
            raise
        except BaseException as e:  # the owner went away or interrupted: a stop continues what was sent
            if not isinstance(e, GovernorFault):
                self._remember(sent[:k])
                self._forget_motion(history=False)
            raise
        finally:
            if collecting:
                gc.enable()
        stats.profile_ms = period_profile(stamps[:k], marks[:k], extra[:k], fed=fed[:k])
        if stats.stopped_early:
            self._remember(sent[:k])
            self.stop()
            return self._finish(stats, sent[:k], stamps[:k], err, remember=False)
        return self._finish(stats, sent[:k], stamps[:k], err)

    def _finish(self, stats, sent, stamps, err, remember=True):
        if remember:
            self._remember(sent)
        stats.samples_sent = len(sent)
        stats.duration_s = float(stamps[-1] - stamps[0] + DT) if len(stamps) else 0.0
        stats.period_ms, stats.deadline_misses = period_stats(np.diff(stamps))
        stats.max_tracking_error_rad = err
        stats.q_sent = np.array(sent)
        return stats

    def _send_ramp(self, ramp, lookahead=0.1, gain=600):
        c = self.c
        self._ramp_started()
        with streaming(self._feeder_tid()):
            for qk in ramp:
                start = c.initPeriod()
                self._write(c.servoJ, list(map(float, qk)), 0.0, 0.0, DT, lookahead, gain)
                c.waitPeriod(start)
        self._remember(ramp)
        self.note(f"governor fault: sent a {len(ramp) * DT:.2f} s stop ramp")

    def stop(self):
        """Decelerate from the last commands with the safety layer's ramp, then servoStop."""
        from ..safety import stop_ramp

        self._check()
        h = self._hist
        if h is not None:
            qd = (h[-1] - h[-2]) / DT
            qdd = (h[-1] - 2 * h[-2] + h[-3]) / DT ** 2
            if np.abs(qd).max() > 1e-9 or np.abs(qdd).max() > 1e-9:
                _, ramp = stop_ramp(h[-1], qd, qdd, self.profile)
                self._send_ramp(np.asarray(ramp, dtype=float)[1:])
        rate = self._brake_rate()
        self._call("servoStop", self.c.servoStop, rate)
        self._forget_motion()
        self.note("stopped (servoStop)" if rate == SERVO_STOP_DECELERATION else
                  f"stopped (servoStop at {rate:.1f} rad/s²: the arm was still moving, behind its commands)")

    def _brake_rate(self) -> float:
        """servoStop's deceleration for the arm as measured now (:func:`~.base.servo_stop_rate`)."""
        return servo_stop_rate(float(np.abs(self.r.getActualQd()).max()), self.watchdog)

    # -- compliant sections -------------------------------------------------------------
    def _record(self, seconds: float, each=None, until=None, what="recording", on_samples=None, trace=None):
        """Every controller sample of ``seconds`` of controller time: (times (M,) s, q (M, 6) rad, f (M, 6)).

        The samples come from a connection of their own (:class:`~.samples.SampleReader`): every
        package the controller sends, in order, each q and force with its own stamp, however late
        this process runs (polling ur_rtde's receive interface keeps only the newest). The section
        lasts ``seconds`` of controller time from its first sample (``round(seconds / DT) + 1``
        samples), so a busy machine never shortens it. ``each(stamp)`` runs once per read that
        brought new samples (the newest stamp: force mode is renewed every cycle, not once per
        queued package); ``until(stamp, force)`` True ends early at that sample, and so does
        :meth:`request_stop` (checked every :data:`POLL_S`). ``on_samples(stamps, q)`` receives
        the samples every 20 ms as they are recorded. No package for ``stale_timeout`` (a stalled
        controller): RobotTimeout. ``trace`` (a :class:`~.tap.ForceTrace`): the forces go there, a
        ring, and nothing else is kept (the tap wait: bounded however long it lasts); the arrays
        returned are then empty.
        """
        from .samples import SampleReader

        periods = round(float(seconds) / DT) if np.isfinite(seconds) else None
        ts, qs, fs = [], [], []
        told, told_chunk, first, kept = 0, 0, None, 0
        with SampleReader(self.host, self.probe_timeout) as reader:
            done = False
            while not done:
                if self._section_stopped(what):
                    self.section_stopped = True
                    break
                stamps, q, f = reader.read(POLL_S)
                if not stamps.size:
                    silent = time.monotonic() - reader.last_arrival
                    if silent > self.stale_timeout:
                        raise RobotTimeout(f"{self.host}: no fresh controller state for {silent:.2f} s "
                                           f"({what}); call robot.recover()")
                    continue
                if first is None:
                    first = stamps[0]
                if periods is not None:
                    inside = int(np.searchsorted(np.round((stamps - first) / DT), periods, side="right"))
                    done = inside < stamps.size
                    stamps, q, f = stamps[:inside], q[:inside], f[:inside]
                if until is not None:
                    for i in range(stamps.size):
                        if until(float(stamps[i]), f[i]):
                            stamps, q, f = stamps[:i + 1], q[:i + 1], f[:i + 1]
                            done = True
                            break
                if stamps.size and trace is not None:
                    trace.extend(stamps, f)
                elif stamps.size:
                    ts.append(stamps)
                    qs.append(q)
                    fs.append(f)
                    kept += stamps.size
                    if each is not None and not done:
                        each(float(stamps[-1]))
                if on_samples is not None and kept - told >= CHECK_EVERY:
                    on_samples(np.concatenate(ts[told_chunk:]), np.vstack(qs[told_chunk:]))
                    told, told_chunk = kept, len(ts)
        if on_samples is not None and kept > told:
            on_samples(np.concatenate(ts[told_chunk:]), np.vstack(qs[told_chunk:]))
        if not ts:
            return np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6))
        return np.concatenate(ts), np.vstack(qs), np.vstack(fs)

    def teach(self, seconds: float, on_samples=None):
        """Teach mode for ``seconds``: (t (M,) s from 0, controller-stamped; q (M, 6) rad);
        ``on_samples(stamps, q)`` receives them as they are recorded (controller time)."""
        self._check()
        self.stop_flag.clear()
        self._call("teachMode", self.c.teachMode)
        self.note(f"teach mode for {seconds:g} s")
        try:
            ts, q, _ = self._record(seconds, what="teach", on_samples=on_samples)
        finally:
            self._call("endTeachMode", self.c.endTeachMode)
            self._forget_motion()
            self.note("end teach mode")
        return (ts - ts[0] if ts.size else ts), q

    def _force_section(self, seconds: float, dampings):
        dampings = check_force_section(seconds, dampings)
        self._check()
        c = self.c
        frame = [0.0] * 6
        parts = []
        self._call("zeroFtSensor", c.zeroFtSensor)  # force mode acts on what the sensor reads
        self.note("zero force sensor")
        self.stop_flag.clear()
        self.section_stopped = False
        for damping in dampings:
            if self.section_stopped:
                break
            self._call("forceModeSetDamping", c.forceModeSetDamping, float(damping))
            self.note(f"force mode damping {damping:g}")

            def each(_stamp):
                self._write(c.forceMode, frame, FORCE_SELECTION, [0.0] * 6, 2, FORCE_LIMITS)

            parts.append(self._record(seconds / len(dampings), each, what="force mode")[:2])
        self._call("forceModeStop", c.forceModeStop)
        self._forget_motion()
        self.note("force mode stop")
        ts = np.concatenate([p[0] for p in parts])
        q = np.vstack([p[1] for p in parts])
        return (ts - ts[0] if ts.size else ts), q

    def force_hold(self, seconds: float, damping: float = 0.2):
        """Damped force mode (compliant in x, y, z) for ``seconds``; returns (t, q) recorded."""
        return self._force_section(seconds, [damping])

    def tug_of_war(self, seconds: float, dampings=(0.2, 0.1, 0.05, 0.02)):
        """Force mode with the damping stepped down through ``dampings`` in equal parts."""
        return self._force_section(seconds, list(dampings))

    def watch_tap(self, threshold: float = 20.0, window: int = 10, timeout: float | None = None) -> TapEvent:
        """Zero the sensor, baseline, then wait for a push; the TapEvent (controller time; ``t`` None
        when none came), with the forces seen: ``trace`` = (t (M,) s, f (M, 3) N), the newest
        :data:`~.tap.TRACE_S` seconds of them (a ring: bounded however long the wait)."""
        self._check()
        self._call("zeroFtSensor", self.c.zeroFtSensor)
        self.note("zero force sensor")
        self.stop_flag.clear()
        time.sleep(0.005)              # let the zeroed readings arrive
        det = TapDetector(window, threshold)
        fired = []

        def until(stamp, force):
            if det.update(force):
                fired.append(stamp)
                return True
            return False

        trace = ForceTrace(TRACE_S)
        self._record(1e9 if timeout is None else float(timeout), until=until, what="wait_for_tap", trace=trace)
        first = trace.first_t
        if not fired:
            waited = trace.last_t - first + DT if trace.total else 0.0
            return TapEvent(None, det.average, float(waited), trace.arrays())
        self.note(f"tap at t={fired[0]:.3f} s ({det.average:.1f} N)")
        return TapEvent(float(fired[0]), det.average, float(fired[0] - first + DT), trace.arrays())
