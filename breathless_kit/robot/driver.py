"""The driver process: the robot backend in a process of its own, supervised by :class:`DriverRobot`.

ur_rtde 1.6.5 can abort its whole process (SIGABRT inside ``servoJ`` when the link drops
mid-call). So ``connect("ur:HOST")`` (and ``connect("sim", realtime=True)``, or any
robot with ``process=True``) runs the backend — the ur_rtde client, its 500 Hz
``initPeriod``/``waitPeriod`` loop and the safety governor — in a child process, and hands
back a :class:`DriverRobot`: the same :class:`~breathless_kit.robot.base.Robot` interface,
whose process (the show runner, a notebook kernel) survives the driver.

The channel (see :func:`driver_main`):

- a duplex pipe carrying one message type, :class:`Msg` (a kind, a body, the backend's new
  log lines, the hold latency), both ways. Requests are explicit: ``stream`` (a ``play`` or
  a transition planned here, in the parent), ``block`` (more of a stream), ``close`` and
  ``call`` of one of :data:`REQUESTS` (the backend's public methods the parent may ask for;
  anything else is refused). ``play`` sends the trajectory ahead in blocks
  (:data:`AHEAD_S` beyond what the driver reports as sent); the driver governs and streams
  it and reports progress (samples sent) every few periods, then the stream's
  :class:`~breathless_kit.robot.base.StreamStats` or the fault, whole (faults pickle);
- a small shared-memory block the driver rewrites every few periods: the robot state
  (q, qd, TCP force, modes, controller time, the fault in force), so ``state()`` never
  waits for the driver; and the stop request: :meth:`DriverRobot.request_stop` writes its
  time stamp there from any thread, the driver's stream checks it every period and
  starts the jerk-limited ramp in the next (``hold_latency_s`` = request → first ramp
  sample, both on the system-wide monotonic clock).

Supervision: every wait on the driver watches its end of the channel (closed by the kernel
when the process dies) and the process itself, so a dead
driver (SIGABRT, SIGSEGV, SIGKILL) is seen at once (within :data:`WATCH_S`) and raises
:class:`~breathless_kit.robot.base.DriverCrash` (``robot.last_crash`` says how it died and
when it was seen). A driver that dies while nothing is asked of it (the arm idle, the show
waiting for GO) is seen by a watcher thread sleeping on the process (a pidfd): it notes the
death in ``robot.log`` and, no call being in progress, starts a new driver and recovers at
once, so the next call finds a live one. ``recover()`` starts a new driver process — a new ur_rtde client
that connects, uploads the control script and recovers the controller through the
dashboard as after any fault (the sim: a new simulated controller where the arm was) —
and the caller resumes through a safe transition from the measured pose, as after any
fault. The UR backend arms the controller's watchdog (:data:`WATCHDOG_HZ`) and its own feeder
thread keeps it fed from before the arming to the close (:class:`~breathless_kit.robot.ur.URRobot`),
whatever the parent does, so the controller stops the program — and the arm decelerates to
rest by itself — only when the driver is really gone. Nothing heavy runs here: transitions
are planned and trajectories linted in the parent; the driver streams, governs and feeds, and
for a UR backend it runs at real-time priority (:mod:`.realtime`; the GIL argument is there).
The driver ends with its parent: a closed pipe stops the arm and ends the process.

``BREATHLESS_DRIVER_START_DELAY_S`` (tests only) keeps a new driver busy in Python for that
long between connecting (the watchdog armed) and its first answer.
"""
from __future__ import annotations

import mmap
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
import weakref
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait

import numpy as np

from ..arm.controller import WATCHDOG_HZ
from ..core.errors import UserError
from .base import DT, FAULT_KINDS, DriverCrash, Robot, RobotFault, RobotState, StreamStats, sample_hook

__all__ = ["DriverRobot", "Msg", "REQUESTS", "WATCHDOG_HZ", "driver_main"]

REQUESTS = frozenset({"stop", "force_hold", "tug_of_war", "watch_tap", "recover", "motion_state", "arm_now",
                      "push", "bump", "guide", "inject", "release_emergency_stop", "set_speed_slider"})
"""The backend methods a parent may ask the driver for (``Msg("call", (name, args, kwargs))``)."""
START_DELAY_ENV = "BREATHLESS_DRIVER_START_DELAY_S"
AHEAD_S = 4.0
"""How far ahead of the driver's progress the trajectory is sent (s): how long the parent (an ordinary
process: a busy kernel, a lint) may go unscheduled before the stream runs dry. At 0.5 s, the watchdog
bench at load average 18 on two cores saw the driver wait up to 0.8 s for its next block (the period
profile's ``feed``); the driver holds the whole trajectory's array anyway (48 B a sample)."""
WATCH_S = 0.02
"""Longest wait (s) between checks of the driver process while a request runs."""
IDLE_S = 0.004
"""The idle driver publishes the state this often (s); the watchdog has its own feeder."""
PROGRESS_S = DT
"""Shortest interval (s) between two progress messages of a stream to the parent."""
REPORT_EVERY, REPORT_PHASE = 10, 3
"""A stream reports its progress and publishes the state once ``k`` samples are sent with
``k % REPORT_EVERY == REPORT_PHASE``: never in a period that also carries the backend's governor
or state check (the UR backend's fall on k ≡ 0 and 5 mod 10), so no period carries two."""
START_TIMEOUT_S = 60.0
FRESH_STOP_S = 0.05
"""A stop stamp younger than this (s) when a stream starts is a request for it, not a leftover."""
MESSAGE = 1000
"""Largest trajectory block per message (samples: 48 kB), or the backend's own block when larger (a fast
simulation takes 1000 samples at once: one message for each)."""

# shared-memory layout (float64 slots)
_SEQ, _Q, _QD, _F, _RMODE, _SMODE, _TS, _FAULT, _HOLD, _CRASH, _SIZE = 0, 1, 7, 13, 19, 20, 21, 22, 23, 24, 32
_KINDS = sorted(FAULT_KINDS)


@dataclass
class Msg:
    """The one message type of the driver channel, both ways.

    ``kind``: requests ``open`` (body: robot, profile, options), ``call`` (name, args, kwargs),
    ``stream`` (t, first block, n, lookahead, gain, from_start), ``block`` (more samples),
    ``teach`` (seconds), ``close``; replies ``hello`` (name, dt, block, priority), ``progress`` /
    ``need`` (samples sent), ``samples`` (a teach recording's new (stamps, q), as recorded),
    ``ok`` (the result), ``err`` (the exception, whole). ``notes``: the backend's new log lines;
    ``hold_latency_s``: the request's stop latency (None: no ramp)."""

    kind: str
    body: object = None
    notes: list = field(default_factory=list)
    hold_latency_s: float | None = None


# --- the parent side ----------------------------------------------------------------------

class DriverRobot(Robot):
    """A robot backend in a supervised driver process; see the module docstring.

    ``robot`` is the robot string (``"sim"`` / ``"ur:HOST"``); ``options`` go to the backend.
    The simulated robot's scripting (``push``, ``bump``, ``guide``, ``inject``,
    ``release_emergency_stop``) has methods here too; a backend without them refuses them.
    """

    def __init__(self, robot: str, profile="stage", **options):
        super().__init__(profile)
        self.robot = self.name = robot
        self.options = dict(options)
        self._shm_fd = os.memfd_create("breathless-driver-state")
        os.ftruncate(self._shm_fd, _SIZE * 8)
        self._map = mmap.mmap(self._shm_fd, _SIZE * 8)
        self._shm = np.frombuffer(self._map, dtype=np.float64)
        self._lock = threading.RLock()
        self._send_lock = threading.Lock()
        self._proc = self._conn = None
        self.stop_flag = _SharedStop(self._shm)
        self._fired: set = set()
        self._closing = False
        self._raised_for = None     # the pid of the dead driver whose DriverCrash went to a caller
        self._busy = 0              # requests in flight (a callback of a stream may ask for the state)
        self.last_crash: dict | None = None
        self.tap_trace = (np.zeros(0), np.zeros((0, 3)))
        self.restarts = 0
        self._preflight()
        self._spawn()

    def _preflight(self):
        """The backend's checks that need no process of its own (the UR probe: a wrong address is told
        at once, not after a driver process has started on a busy machine)."""
        from .backends import backend_class

        check = getattr(backend_class(self.robot), "preflight", None)
        if check is not None:
            from ..core.options import parse_robot

            check(parse_robot(self.robot)[1], **self.options)

    # -- process ----------------------------------------------------------------------------
    def _spawn(self):
        """Start a driver process (a fresh interpreter running :func:`_child`) and wait for its hello."""
        ours, theirs = socket.socketpair()
        self._shm[_CRASH] = -2.0
        self._shm[_HOLD] = 0.0
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
        from .backends import backend_class
        from .realtime import boot_code

        realtime = getattr(backend_class(self.robot), "realtime_driver", False)
        code = boot_code(realtime) + "from breathless_kit.robot.driver import _child; _child()"
        proc = subprocess.Popen([sys.executable, "-c", code, str(theirs.fileno()), str(self._shm_fd)],
                                pass_fds=(theirs.fileno(), self._shm_fd), env=env, stdin=subprocess.DEVNULL)
        theirs.close()
        self._proc, self._conn = proc, Connection(ours.detach())
        self._send(Msg("open", (self.robot, self.profile, self.options)))
        hello = self._wait_reply(timeout=START_TIMEOUT_S)
        self.name, self.dt, self._block = hello["name"], hello["dt"], hello["block"]
        self.note(f"driver process {proc.pid} started ({self.name}, {hello['priority']})")
        threading.Thread(target=_watch, args=(weakref.ref(self), proc), name=f"driver-watch-{proc.pid}",
                         daemon=True).start()

    def _driver_died(self, proc, seen: float):
        """``proc`` ended (the watcher saw it, or a call found it dead before asking anything). Unless
        a request in flight already raised DriverCrash for it (its caller recovers, as before), the
        death is noted and a new driver is started and the controller recovered (as :meth:`recover`
        does), so the next call finds a live driver."""
        with self._lock:                         # a call in progress sees the death within WATCH_S
            if proc is not self._proc or self._closing or self._busy or self._raised_for == proc.pid:
                return                           # replaced, closed, or its caller recovers
            self._crashed(seen, raised=False)
            self.note("driver watcher: no call in progress; starting a new driver and recovering")
            try:
                self.recover()
            except Exception as e:  # noqa: BLE001 - the next call raises DriverCrash and the caller recovers
                self.note(f"driver watcher: recovery failed ({str(e).splitlines()[0]})")

    def _live(self):
        """Before a request: a driver found dead (idle until now) is replaced first; DriverCrash when
        a request in flight saw it die (the caller recovers) or no new one starts."""
        if self._dead():
            if not self._busy:   # inside a request (a stream's callback) the request's caller recovers
                self._driver_died(self._proc, time.perf_counter())
            if self._dead():
                raise self._crashed(time.perf_counter())

    def _dead(self) -> bool:
        return self._proc is None or self._proc.poll() is not None

    def _crashed(self, when: float, raised: bool = True) -> DriverCrash:
        """The driver is gone: a DriverCrash saying how (and the injected fault behind it, if any);
        ``raised``: it goes to a caller (who recovers), not to the watcher."""
        try:
            code = self._proc.wait(1.0)
        except subprocess.TimeoutExpired:    # its end of the channel closed, the process lingers: end it
            self._proc.kill()
            code = self._proc.wait(2.0)
        how = (signal.Signals(-code).name if code is not None and code < 0 else f"exit status {code}")
        crash_id = int(self._shm[_CRASH])
        self.last_crash = {"pid": self._proc.pid, "how": how, "seen_s": time.perf_counter() - when}
        if raised:
            self._raised_for = self._proc.pid
        e = DriverCrash(f"{self.name}: the driver process died ({how}); robot.recover() starts a new one")
        e.how = how
        if crash_id >= 0:
            e.injected, e.fault_id = True, crash_id
            self._fired.add(crash_id)
        self.note(f"driver process {self._proc.pid} died ({how})")
        return e

    def _wait_reply(self, timeout=None, progress=None, samples=None, idle=None):
        """The driver's next final reply; ``progress(k, need)`` for stream progress on the way,
        ``samples(stamps, q)`` for a recording's; ``idle()`` every :data:`WATCH_S` without a message
        (a stream's end waiting for a lagging arm sends none)."""
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            t0 = time.perf_counter()
            ready = wait([self._conn], WATCH_S)       # a dead driver's end closes: readable at once
            if not ready:
                if idle is not None:
                    idle()
                if self._proc.poll() is not None:
                    raise self._crashed(t0)
                if end is not None and time.monotonic() > end:
                    self._proc.kill()
                    raise DriverCrash(f"{self.robot}: the driver process does not answer "
                                      f"(no reply in {timeout:g} s); robot.recover() starts a new one")
                continue
            try:
                msg = self._conn.recv()
            except (EOFError, OSError):
                msg = None
            if msg is None:
                raise self._crashed(t0)
            if msg.kind in ("progress", "need"):
                if progress is not None:
                    progress(msg.body, msg.kind == "need")
                continue
            if msg.kind == "samples":
                if samples is not None:
                    samples(*msg.body)
                continue
            self.log.extend(msg.notes)
            if msg.hold_latency_s is not None:
                self.hold_latency_s = msg.hold_latency_s
            if msg.kind in ("ok", "hello"):
                return msg.body
            err = msg.body
            if isinstance(err, RobotFault) and err.fault_id is not None:
                self._fired.add(err.fault_id)
            raise err

    def _await(self, **kw):
        """:meth:`_wait_reply`, through a KeyboardInterrupt (Jupyter's stop button): the stream is asked
        to ramp to rest, its reply is waited for (the channel stays in step), then the interrupt goes on."""
        try:
            return self._wait_reply(**kw)
        except KeyboardInterrupt:
            self.request_stop()
            while True:
                try:
                    self._wait_reply(**kw)
                    break
                except KeyboardInterrupt:
                    continue
                except (RobotFault, UserError):
                    break
            raise

    def _send(self, msg: Msg):
        try:
            with self._send_lock:
                self._conn.send(msg)
        except (BrokenPipeError, EOFError, OSError):
            raise self._crashed(time.perf_counter()) from None

    def _call(self, name, *args, **kwargs):
        with self._lock:
            self._live()
            self._busy += 1
            try:
                self._send(Msg("call", (name, args, kwargs)))
                return self._await()
            finally:
                self._busy -= 1

    # -- state, from shared memory ----------------------------------------------------------------
    def state(self) -> RobotState:
        self._live()
        s = self._shm
        for _ in range(100):
            seq = s[_SEQ]
            snap = s.copy()
            if seq == s[_SEQ] and int(seq) % 2 == 0:
                break
            time.sleep(0)
        fault = int(snap[_FAULT])
        if fault >= 0:
            cls = FAULT_KINDS[_KINDS[fault]]
            raise cls(f"{self.name}: {cls.__doc__.splitlines()[0]} (reported by the driver); call robot.recover()")
        return RobotState(snap[_Q:_Q + 6].copy(), snap[_QD:_QD + 6].copy(), snap[_F:_F + 6].copy(),
                          int(snap[_RMODE]), int(snap[_SMODE]), float(snap[_TS]))

    # -- stopping from another process ----------------------------------------------------------------
    def request_stop(self):
        """As :meth:`Robot.request_stop`; a stamp already set (by the OSC gate, when the datagram arrived)
        stands, so the hold latency is counted from the first request."""
        if not self.stop_flag.is_set():
            super().request_stop()

    def stop_channel(self) -> tuple[int, int]:
        """``(memfd, byte offset)`` of the stop stamp: a process of the show's own (the OSC gate) may write
        a ``CLOCK_MONOTONIC`` time there (one native float64, > 0) to start the stream's jerk-limited
        ramp within a period, whatever this process is doing. The stamp is cleared when a stream starts."""
        return self._shm_fd, _HOLD * 8

    # -- streaming ----------------------------------------------------------------------------------
    def stream(self, t, q, lookahead: float = 0.2, gain: float = 1000, stop=None, on_sample=None,
               from_start: bool = True) -> StreamStats:
        """The driver streams ``(t, q)`` (sent ahead in blocks) through its governor; see :meth:`Robot.stream`."""
        from ..arm.controller import check_servo

        check_servo(lookahead, gain, prefix="")
        with self._lock:
            self._live()
            self._busy += 1
            try:
                return self._stream_locked(t, q, (lookahead, gain, bool(from_start)), stop, on_sample)
            finally:
                self._busy -= 1

    def _stream_locked(self, t, q, params, stop, on_sample):
        """:meth:`_stream_remote`'s body, under ``self._lock``, counted as a request in flight."""
        from .base import stop_requested

        self._clear_stale_stop()
        n = len(q)
        ahead = int(AHEAD_S / DT) + 2 * self._block
        sent = min(n, ahead)
        self._send(Msg("stream", (t, q[:sent], n, *params)))
        done = [0]
        # the rest goes from a sender thread: this thread keeps reading the driver's reports, so
        # neither end can block the other with both sending (socket buffers are small)
        outbox: queue.Queue = queue.Queue()
        courier = threading.Thread(target=self._courier, args=(outbox,), name="driver-blocks", daemon=True)
        courier.start()

        failed = []    # an exception in on_sample: the stream ramps to rest, its reply is read, then it goes up
        hook = sample_hook(on_sample)

        def progress(k, need=False, more=True):
            nonlocal sent
            if need:
                k = max(done[0], k - ahead)
            if hook is not None and not failed and min(k, n) > done[0]:
                try:
                    hook(done[0], min(k, n), t, q)
                except Exception as e:  # noqa: BLE001 - raised after the driver's reply (channel in step)
                    failed.append(e)
                    self.request_stop()
            done[0] = max(done[0], k)
            if stop is not None and not self.stop_flag.is_set() and stop_requested(stop):
                self.request_stop()
            while more and sent < n and k + ahead > sent:   # in messages of at most MESSAGE samples
                upto = min(n, k + ahead + self._block, sent + max(MESSAGE, self._block))
                outbox.put(q[sent:upto])
                sent = upto

        def idle():        # the stream's end waits for the arm (Robot.arrive): the caller's stop still counts
            if stop is not None and not self.stop_flag.is_set() and stop_requested(stop):
                self.request_stop()

        try:
            out = self._await(progress=progress, idle=idle)
        except RobotFault as e:
            if e.stats is not None:
                progress(e.stats.samples_sent, more=False)
            else:                # the driver died: what it reported sent (at most a few periods short)
                e.stats = StreamStats(samples_sent=done[0])
            raise
        finally:
            while True:              # what was not sent is not needed; wait for the one in flight
                try:
                    outbox.get_nowait()
                except queue.Empty:
                    break
            outbox.put(None)
            courier.join(10.0)
        progress(out.samples_sent, more=False)
        if failed:
            raise failed[0]
        return out

    def _courier(self, outbox):
        while True:
            block = outbox.get()
            if block is None:
                return
            try:
                with self._send_lock:
                    self._conn.send(Msg("block", block))
            except OSError:              # the driver is gone; the reading side says so
                return

    # move_to (Robot's) plans the transition here, in the parent, and streams it with from_start=False

    def _clear_stale_stop(self):
        """Before a stream: forget a stop request no stream took up — unless it is fresh (the OSC gate's
        HOLD of a moment ago, its command still on the way: the new stream stops at once)."""
        if self.stop_flag.is_set() and time.perf_counter() - self.stop_flag.stamp > FRESH_STOP_S:
            self.stop_flag.clear()

    def stop(self):
        return self._call("stop")

    def teach(self, seconds: float, on_samples=None):
        """Teach mode in the driver; the samples come back as they are recorded (``on_samples``), so
        a driver that dies mid-recording loses none of them."""
        with self._lock:
            self._live()
            self._busy += 1
            try:
                self._send(Msg("teach", float(seconds)))
                return self._await(samples=on_samples)
            finally:
                self._busy -= 1

    def force_hold(self, seconds: float, damping: float = 0.2):
        return self._call("force_hold", seconds, damping)

    def tug_of_war(self, seconds: float, dampings=(0.2, 0.1, 0.05, 0.02)):
        return self._call("tug_of_war", seconds, dampings)

    def watch_tap(self, threshold: float = 20.0, window: int = 10, timeout: float | None = None):
        return self._call("watch_tap", threshold, window, timeout)

    def motion_state(self):
        return self._call("motion_state")

    def arm_now(self):
        """The backend's measured arm and speed factor (the driver reads them from the controller)."""
        return self._call("arm_now")

    def _start_q(self):
        return self.motion_state()[0]

    def _command_rates(self):
        return self.motion_state()[1:]

    # the simulated robot's scripting (a backend without it refuses)
    def push(self, *args, **kwargs):
        return self._call("push", *args, **kwargs)

    def bump(self, *args, **kwargs):
        return self._call("bump", *args, **kwargs)

    def guide(self, *args, **kwargs):
        return self._call("guide", *args, **kwargs)

    def inject(self, *args, **kwargs):
        return self._call("inject", *args, **kwargs)

    def release_emergency_stop(self):
        return self._call("release_emergency_stop")

    def set_speed_slider(self, fraction: float):
        return self._call("set_speed_slider", fraction)

    # -- supervision ------------------------------------------------------------------------------
    def recover(self) -> list[str]:
        """Recover the controller; a dead driver is replaced by a new process first."""
        with self._lock:
            steps = []
            if self._dead():
                if self.last_crash is None:
                    self._crashed(time.perf_counter())
                how = self.last_crash["how"]
                self._restart()
                steps.append(f"driver process died ({how}): started a new one (pid {self._proc.pid})")
                self.note(f"recover: {steps[0]}")      # the parent's own step; the driver logs its own
            steps += self._call("recover")
            return steps

    def _restart(self):
        from .backends import backend_class

        last = self._shm.copy()
        self.options = backend_class(self.robot).restart_options(self.options, q=last[_Q:_Q + 6].tolist(),
                                                                   t=float(last[_TS]), fired=self._fired)
        self._conn.close()
        self.restarts += 1
        self._spawn()

    def kill(self, sig=signal.SIGKILL):
        """Kill the driver process (tests and rehearsals: what ur_rtde's abort does)."""
        os.kill(self._proc.pid, sig)

    @property
    def pid(self) -> int:
        return self._proc.pid

    def close(self):
        with self._lock:
            if self._proc is None:
                return
            self._closing = True
            if not self._dead():
                try:
                    self._send(Msg("close"))
                    self._wait_reply(timeout=10.0)
                except (RobotFault, UserError):
                    pass
            try:
                self._proc.wait(5.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(2.0)
            self._conn.close()
            self._proc = None
            os.close(self._shm_fd)

    def __del__(self):
        self._closing = True
        proc = self.__dict__.get("_proc")
        if proc is not None and proc.poll() is None:
            proc.kill()


def _watch(robot_ref, proc):
    """A driver process's watcher (a daemon thread): sleeps until ``proc`` ends — on a pidfd, no
    polling — then tells its robot (held weakly: an unclosed robot is still collected, killing its
    driver). The robot decides whether the end was expected (:meth:`DriverRobot._driver_died`)."""
    import select

    try:
        fd = os.pidfd_open(proc.pid)
    except (AttributeError, OSError):      # no pidfd (an old kernel): wait on the process itself
        fd = None
    try:
        if fd is not None:
            select.select([fd], [], [])
        else:
            proc.wait()
    finally:
        if fd is not None:
            os.close(fd)
    seen = time.perf_counter()
    robot = robot_ref()
    if robot is not None:
        robot._driver_died(proc, seen)


# --- the child side ------------------------------------------------------------------------------

class _SharedStop:
    """The stop request in the shared block (set by the parent from any thread, seen by the driver)."""

    def __init__(self, shm):
        self.shm = shm

    def set(self, stamp: float):
        self.shm[_HOLD] = stamp

    def clear(self):
        self.shm[_HOLD] = 0.0

    def is_set(self) -> bool:
        return self.shm[_HOLD] > 0.0

    @property
    def stamp(self) -> float:
        return self.shm[_HOLD]


class _Feed:
    """The trajectory as it arrives from the parent in blocks; sliced like an array (waits for data)."""

    def __init__(self, conn, first, n):
        self.conn, self.n = conn, int(n)
        self.q = np.empty((self.n, 6))
        self.have = len(first)
        self.q[:self.have] = first
        self.need = None

    def __len__(self):
        return self.n

    def __getitem__(self, index):
        stop = index.stop if isinstance(index, slice) else index + 1
        need = min(self.n, self.n if stop is None else (stop if stop >= 0 else self.n + stop))
        if self.have < need and self.need is not None:
            self.need(need)                 # starving: ask (progress reports may not have asked yet)
        while self.have < need:
            self._take(self.conn.recv())    # EOFError: the parent is gone (the stream ends, the arm stops)
        return self.q[index]

    def drain(self):
        """Take every block already sent. Called before each progress report, so the parent, which
        may be blocked sending a block, is never left waiting while the driver waits on it (no deadlock)."""
        while self.have < self.n and self.conn.poll(0):
            self._take(self.conn.recv())

    def _take(self, msg):
        if msg.kind != "block":
            raise RuntimeError(f"driver: expected a trajectory block, got {msg.kind!r}")
        block = np.asarray(msg.body, dtype=float)
        self.q[self.have:self.have + len(block)] = block
        self.have += len(block)


def _publish(shm, backend):
    """Write the backend's state (or the fault in force) into the shared block (seqlock)."""
    try:
        s = backend.state()
        fault = -1
    except RobotFault as e:
        s, fault = None, _KINDS.index(e.kind) if e.kind in _KINDS else _KINDS.index("disconnect")
    except Exception:  # noqa: BLE001 - the client itself failed: the link is as good as lost
        s, fault = None, _KINDS.index("disconnect")
    shm[_SEQ] += 1
    if s is not None:
        shm[_Q:_Q + 6] = s.q
        shm[_QD:_QD + 6] = s.qd
        shm[_F:_F + 6] = s.tcp_force
        shm[_RMODE] = s.robot_mode
        shm[_SMODE] = s.safety_mode
        shm[_TS] = s.timestamp
    shm[_FAULT] = fault
    shm[_SEQ] += 1


def _wire(obj):
    """An exception as it can cross the pipe (faults whole; anything else as a RobotFault)."""
    import pickle

    try:
        pickle.dumps(obj)
        return obj
    except Exception:  # noqa: BLE001 - an unpicklable error still reaches the parent, as text
        return RobotFault(f"driver: {type(obj).__name__}: {obj}")


def _child():
    """The driver process's entry: ``python -c … CONN_FD STATE_FD`` (see :meth:`DriverRobot._spawn`)."""
    conn = Connection(int(sys.argv[1]))
    fd = int(sys.argv[2])
    shm = np.frombuffer(mmap.mmap(fd, _SIZE * 8), dtype=np.float64)
    try:
        msg = conn.recv()
    except EOFError:
        return
    robot, profile, options = msg.body
    try:
        driver_main(conn, shm, robot, profile, options)
    except (BrokenPipeError, ConnectionResetError, EOFError):
        return   # the parent went away (stopped, killed): nobody is left to tell


def driver_main(conn, shm, robot: str, profile: str, options: dict):
    """The driver process: open the backend, then serve requests until ``close`` or the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # an interrupt is the parent's to handle (it stops us)
    from .backends import backend_class, open_backend
    from .realtime import DRIVER_PRIORITY, make_realtime

    try:      # first, so that every thread of the process (ur_rtde's, the feeder) inherits it
        cls = backend_class(robot)      # its modules and the governor's imported at the starting priority
        from .. import safety  # noqa: F401 - (realtime.boot_code), not at the driver's own
        priority = make_realtime(DRIVER_PRIORITY) if cls.realtime_driver else "normal priority"
        backend = open_backend(robot, profile, in_driver=True, **options)
    except Exception as e:  # noqa: BLE001 - the parent raises it
        conn.send(Msg("err", _wire(e)))
        return
    delay = float(os.environ.get(START_DELAY_ENV) or 0.0)
    end = time.perf_counter() + delay
    while time.perf_counter() < end:       # tests: busy in Python (the GIL held) between connect and hello
        pass
    sent_notes = [0]
    idle = float(getattr(backend, "idle_publish_s", None) or IDLE_S)   # a fast sim's state stands still when idle

    def notes():
        new = backend.log[sent_notes[0]:]
        sent_notes[0] = len(backend.log)
        return list(new)

    def on_advance(crash_id=None):
        if crash_id is not None:
            shm[_CRASH] = crash_id
        _publish(shm, backend)

    backend.on_advance = on_advance
    backend.stop_flag = _SharedStop(shm)
    _publish(shm, backend)
    conn.send(Msg("hello", {"name": backend.name, "dt": backend.dt, "priority": priority,
                            "block": int(getattr(backend, "stream_block", 10))}, notes()))
    try:
        while True:
            if not conn.poll(idle):
                _publish(shm, backend)
                continue
            msg = conn.recv()
            if msg.kind == "close":
                backend.close()
                conn.send(Msg("ok", None, notes()))
                return
            if msg.kind == "block":       # the rest of a stream that ended early (a stop, a fault): dropped
                continue
            backend.hold_latency_s = None
            try:
                if msg.kind == "stream":
                    result = _serve_stream(conn, shm, backend, *msg.body)
                elif msg.kind == "teach":
                    result = backend.teach(msg.body, on_samples=lambda ts, q: conn.send(Msg("samples", (ts, q))))
                elif msg.kind == "call":
                    name, args, kwargs = msg.body
                    if name not in REQUESTS or not callable(getattr(backend, name, None)):
                        raise UserError(f"{backend.name}: {name}() is not offered by this robot")
                    result = getattr(backend, name)(*args, **kwargs)
                else:
                    raise RuntimeError(f"driver: unknown request {msg.kind!r}")
                _publish(shm, backend)
                conn.send(Msg("ok", result, notes(), backend.hold_latency_s))
            except (EOFError, BrokenPipeError):
                raise
            except BaseException as e:  # noqa: BLE001 - every failure goes back to the parent
                _publish(shm, backend)
                conn.send(Msg("err", _wire(e), notes(), backend.hold_latency_s))
    except (EOFError, BrokenPipeError, OSError):     # the parent is gone: stop the arm, end
        try:
            backend.stop()
        except Exception:  # noqa: BLE001
            pass
        backend.close()


def _serve_stream(conn, shm, backend, t, first, n, lookahead, gain, from_start):
    """One stream: the trajectory arrives in blocks while it streams; progress goes back."""
    feed = _Feed(conn, first, n)
    feed.need = lambda upto: conn.send(Msg("need", upto))
    last = [time.perf_counter()]

    def report(k):
        now = time.perf_counter()
        if now - last[0] >= PROGRESS_S or k == n:
            feed.drain()
            conn.send(Msg("progress", k))
            last[0] = now
            _publish(shm, backend)

    def on_sample(i, _t, _q):           # a backend that sends one sample a period (UR)
        k = i + 1
        if k % REPORT_EVERY == REPORT_PHASE or k == n:
            report(k)

    def on_block(_i0, k, _t, _q):       # one that sends blocks (the sim): samples up to k sent
        report(k)

    on_sample.block = on_block       # a backend that sends blocks reports once per block

    return backend.stream(np.asarray(t, dtype=float), feed, lookahead, gain, None, on_sample, from_start=from_start)
