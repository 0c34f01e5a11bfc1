"""Real-time scheduling for the processes that stand for hardware: the driver and the emulator.

On a busy laptop (a browser, JupyterLab, the music, a lint of the whole show) an ordinary
process can wait tens of milliseconds for a core; a controller's watchdog allows 100 ms and
a servo stream 2 ms. Linux's ``SCHED_FIFO`` runs a thread before every ordinary one, so the
driver (which only streams, governs and feeds the watchdog: nothing heavy runs there) and
the controller emulator ask for it. It needs ``CAP_SYS_NICE`` (root, or ``setcap`` /
``ulimit -r``); without it they run at normal priority and say so. Neither process starts
children (a child would inherit the policy; ``SCHED_RESET_ON_FORK`` cannot be used, as it
resets threads too); the kernel's real-time throttling (95 % of a core at most) keeps a
runaway thread from freezing the machine.

A whole process, not a single thread, is raised: Python threads share one interpreter lock
(the GIL), and a real-time thread waiting for a lock held by an ordinary thread that a busy
machine has preempted waits with it (priority inversion). With every thread of the process
at the same real-time priority, the holder is never preempted by ordinary work and hands
the lock over within the interpreter's switch interval (:data:`SWITCH_S`). ur_rtde's own receive
threads run one step higher (:data:`RECEIVE_PRIORITY`), and the thread streaming servoJ higher
still while it streams (:data:`STREAM_PRIORITY`, :func:`streaming`): a thread that spins in
ur_rtde for fresh data is always below the threads that bring it, and the 500 Hz loop, which never
spins there, is woken at its deadline ahead of their polling; the watchdog's feeder, the one other
Python thread, goes up with it (it shares the GIL: left below, it could hold the lock while the
receive threads preempt it).
"""
from __future__ import annotations

import contextlib
import os
import sys

DRIVER_PRIORITY = 20
"""SCHED_FIFO priority of the driver process (1–99; ur_rtde's own default for its threads is higher)."""
RECEIVE_PRIORITY = 25
"""ur_rtde's own (C++) threads in a real-time driver: above the driver's Python threads, which may
spin inside ur_rtde waiting for the data those threads bring (``sendCommand`` polls the script's
status without sleeping; threads of one ``SCHED_FIFO`` priority never preempt each other)."""
STREAM_PRIORITY = 26
"""The thread streaming servoJ, while it streams: above ur_rtde's receive threads (:data:`RECEIVE_PRIORITY`).
Those threads poll their sockets every 0.1 ms (10,000 wake-ups a second each); below them the stream's
wake-up at each period's deadline waited behind theirs — p50 +20 µs and p99 +5–8 % against a bare loop
on two cores. A stream never waits on them (``servoJ`` is a real-time command: ur_rtde sends it without
polling the script's status), so above them it cannot starve them; every other call (a command that
waits for the script's status) runs at :data:`DRIVER_PRIORITY` again (:func:`streaming`)."""
EMULATOR_PRIORITY = 30
"""The emulated controller runs above its client, as a real controller does not share the laptop."""
BOOT_PRIORITY = 1
"""SCHED_FIFO priority of a driver or emulator process while it starts (imports), below every running one."""
SWITCH_S = 0.001
"""Interpreter switch interval in a real-time process (s; Python's default is 5 ms)."""
ENV_OFF = "BREATHLESS_NO_REALTIME"
"""Set (to anything) to keep the driver and the emulator at normal priority."""


def make_realtime(priority: int) -> str:
    """Raise the calling thread — and every thread it starts afterwards, which inherit it: call it first
    thing in a process's main thread — to ``SCHED_FIFO`` ``priority``; returns a line for the log."""
    if os.environ.get(ENV_OFF):
        return f"normal priority ({ENV_OFF} is set)"
    sys.setswitchinterval(SWITCH_S)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (AttributeError, PermissionError, OSError) as e:
        reason = getattr(e, "strerror", None) or str(e)
        return (f"normal priority: real-time scheduling refused ({reason}); a loaded machine can delay this "
                "process (run as root or grant CAP_SYS_NICE)")
    return f"real-time priority (SCHED_FIFO {int(priority)})"


@contextlib.contextmanager
def streaming(*companions: int | None):
    """Run the block (a servoJ loop) at :data:`STREAM_PRIORITY` in a real-time process, then at the
    priority before it; nothing in an ordinary process. The calling thread is raised, and the threads
    ``companions`` (native ids; None is skipped) with it: the watchdog's feeder, the one other Python
    thread of the driver. Left below, the feeder could take the GIL from the stream (the switch
    interval hands it over in the middle of the governor's check), then be preempted by the receive
    threads or other real-time work while holding it — and the stream, above them, would wait on a
    thread below them (priority inversion: one run under foreign real-time load saw the governor's
    periods take 178 ms at the median). The feeder never spins in ur_rtde during a stream (no command
    waits for the script's status then), so up there it cannot starve the receive threads."""
    if not is_realtime():
        yield
        return
    raised = []
    for tid in (0, *(c for c in companions if c is not None)):
        try:
            before = os.sched_getparam(tid).sched_priority
            if os.sched_getscheduler(tid) == os.SCHED_FIFO and before < STREAM_PRIORITY:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(STREAM_PRIORITY))
                raised.append((tid, before))
        except OSError:      # refused, or the thread ended meanwhile: it stays where it was
            continue
    try:
        yield
    finally:
        for tid, before in raised:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(before))
            except OSError:  # the thread ended meanwhile; never masks the block's own error
                pass


def boot_code(wanted: bool = True) -> str:
    """Python source that raises a new process to ``SCHED_FIFO`` :data:`BOOT_PRIORITY` as its very
    first statement, before it imports anything: a process at normal priority on a loaded machine
    takes seconds to import numpy and the kit (one start of the emulator passed 15 s beside CPU
    hogs). The lowest real-time priority, not the process's own: the imports run before every
    ordinary process yet never hold a core from a driver or emulator already running (a start at
    their own priority starved a live driver's watchdog feeder past 100 ms on two cores);
    :func:`make_realtime` raises it afterwards. Empty when not ``wanted`` or :data:`ENV_OFF` is set;
    refused (no CAP_SYS_NICE) it does nothing."""
    if not wanted or os.environ.get(ENV_OFF):
        return ""
    return ("import os\ntry:\n    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(%d))\n"
            "except (AttributeError, OSError):\n    pass\n" % BOOT_PRIORITY)


def raise_native_threads(priority: int) -> int:
    """Raise this process's real-time threads that Python did not start (ur_rtde's receive threads) to
    ``priority``; returns how many. A no-op in an ordinary process."""
    import threading

    if not is_realtime():
        return 0
    ours = {t.native_id for t in threading.enumerate()}
    raised = 0
    for name in os.listdir("/proc/self/task"):
        tid = int(name)
        if tid in ours:
            continue
        try:
            if os.sched_getscheduler(tid) == os.SCHED_FIFO and os.sched_getparam(tid).sched_priority < priority:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(int(priority)))
                raised += 1
        except OSError:          # the thread ended meanwhile
            continue
    return raised


def is_realtime() -> bool:
    try:
        return os.sched_getscheduler(0) == os.SCHED_FIFO
    except (AttributeError, OSError):
        return False
