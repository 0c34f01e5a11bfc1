"""Run the emulator in a subprocess, for tests, benchmarks and notebooks.

::

    with start_emulator("127.0.0.21") as emu:       # returns once every port answers
        r = rtde_receive.RTDEReceiveInterface(emu.host)
        emu.inject("protective_stop")                # also emergency_stop, drop, stall,
        emu.clear()                                  #   push (wrench, seconds), guide (qd, seconds)
        emu.status()["safety_mode"]                  # the emulator's own view
        emu.events(kind="command", name="servoJ")    # the decoded command log

The emulator must live in another process than the ur_rtde client: the client's
constructors hold the GIL while they wait for the controller. On exit the process
gets SIGTERM (then SIGKILL after 5 s).
"""
from __future__ import annotations

import contextlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ...core.errors import UserError
from .server import DASHBOARD_PORT, FAULTS, RTDE_PORT, SCRIPT_PORTS, SIDE_PORT

PORTS = (RTDE_PORT, DASHBOARD_PORT, *SCRIPT_PORTS)


class EmulatorHandle:
    """A running emulator process: its address, its log and the side channel."""

    def __init__(self, host: str, log: Path, process: subprocess.Popen, side_port: int = SIDE_PORT):
        self.host, self.log, self.process, self.side_port = host, Path(log), process, side_port

    @property
    def pid(self) -> int:
        return self.process.pid

    def request(self, request: dict, timeout: float = 2.0) -> dict:
        """One side-channel request; raises RuntimeError when the emulator refuses it."""
        with socket.create_connection((self.host, self.side_port), timeout=timeout) as s:
            s.sendall((json.dumps(request) + "\n").encode())
            reply = s.makefile("rb").readline()
        if not reply:
            raise RuntimeError(f"emulator on {self.host} closed the side channel")
        answer = json.loads(reply)
        if not answer.get("ok"):
            raise RuntimeError(f"emulator on {self.host}: {answer.get('error')}")
        return answer

    def inject(self, kind: str, after: float = 0.0, **options) -> None:
        """Inject a fault, now or ``after`` seconds from now (returns at once):

        - ``protective_stop``: safety mode 3, the script stops; dashboard
          ``unlock protective stop`` (or :meth:`clear`) releases it;
        - ``emergency_stop``: safety mode 7, robot powered off; only :meth:`clear` releases it;
        - ``drop``: close every RTDE, dashboard and script connection; with ``seconds=S``
          new connections are refused for S seconds (or until :meth:`clear`);
        - ``stall``: keep the connections, send no data packages until :meth:`clear`;
        - ``push``: an external ``wrench`` (6,) in N/Nm on the F/T sensor for ``seconds``;
        - ``guide``: hand-guiding joint speeds ``qd`` (6,) rad/s for ``seconds`` (teach/force mode);
        - ``local_mode``: the pendant is switched to local control (dashboard
          ``is in remote control`` answers ``false``) until :meth:`clear`;
        - ``reduced_input``: the configurable safety input wired to Reduced Mode goes high
          (``on=False``: low again): with ``--safety`` the emulator checks the configuration's
          reduced limit set from that moment (at once: the real controller's 500 ms grace is not
          emulated) until it goes low or :meth:`clear`. RTDE's ``safety_mode`` reads REDUCED (2, bit 1
          of ``safety_status_bits``) meanwhile, the dashboard ``Safetystatus: REDUCED``.
        """
        if kind not in FAULTS:
            raise ValueError(f"unknown fault {kind!r}: use one of {', '.join(FAULTS)}")
        self.request({"op": "inject", "kind": kind, "after": after, **options})

    def clear(self) -> None:
        """Release every fault: safety normal, powered, brakes released, stream resumed."""
        self.request({"op": "clear"})

    def status(self) -> dict:
        """The emulator's state: time, q, qd, mode, runtime/robot/safety modes, damping,
        counts of received commands by name (``received``), ``servoj_last``, ``slowed_periods`` (periods
        the controller's own scaling, RTDE ``speed_scaling`` < 1, has slowed the arm since it started)
        and ``slowed_s`` (the timeline they cost, Σ (1 − speed_scaling)·dt) …"""
        return self.request({"op": "status"})

    def events(self, kind: str | None = None, name: str | None = None) -> list[dict]:
        """Events logged so far, each a dict (``kind``, ``name``, ``args``, ``ts`` wall time,
        ``t`` controller time; commands also ``id``, ``seq`` and ``session``)."""
        if self.running():
            with contextlib.suppress(OSError, RuntimeError):
                self.request({"op": "flush"})
        if not self.log.exists():
            return []
        out = []
        with open(self.log) as f:
            for line in f:
                if not line.endswith("\n"):
                    break
                event = json.loads(line)
                if (kind is None or event.get("kind") == kind) and (name is None or event.get("name") == name):
                    out.append(event)
        return out

    def wait_for_event(self, kind=None, name=None, count: int = 1, timeout: float = 5.0) -> list[dict]:
        """Wait until ``count`` matching events are in the log; raise TimeoutError otherwise."""
        end = time.monotonic() + timeout
        while True:
            found = self.events(kind, name)
            if len(found) >= count:
                return found
            if time.monotonic() > end:
                raise TimeoutError(f"{len(found)} of {count} {kind or ''} {name or ''} events after {timeout} s")
            time.sleep(0.02)

    def running(self) -> bool:
        return self.process.poll() is None

    def terminate(self, timeout: float = 5.0) -> int:
        """SIGTERM, wait; SIGKILL if it does not end. Returns the exit status."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout)
        return self.process.returncode


def ports_answer(host: str, ports=PORTS, timeout: float = 0.2) -> bool:
    """True when every port on ``host`` accepts a TCP connection."""
    for port in ports:
        try:
            with socket.create_connection((host, port), timeout=timeout):
                pass
        except OSError:
            return False
    return True


def spawn_emulator(host: str = "127.0.0.1", log=None, side_port: int = SIDE_PORT,
                   timeout: float = 15.0, safety=None) -> EmulatorHandle:
    """Start the emulator process and return once its ports answer (see :func:`start_emulator`)."""
    if log is None:
        fd, log = tempfile.mkstemp(prefix=f"emulator-{host}-", suffix=".jsonl")
        os.close(fd)
    if ports_answer(host, (RTDE_PORT,), timeout=0.2):
        raise UserError(f"{host}:{RTDE_PORT} already answers (another emulator or controller): "
                        "pick another 127.0.0.X")
    from ..realtime import boot_code

    boot = boot_code() + ("import runpy\nrunpy.run_module('breathless_kit.robot.emulator', "
                                           "run_name='__main__', alter_sys=True)\n")
    cmd = [sys.executable, "-c", boot, "--host", host, "--log", str(log),
           "--side-port", str(side_port), "--exit-with-parent"] + (["--safety", str(safety)] if safety else [])
    errors = tempfile.TemporaryFile()  # a file, not a pipe: a long run must never block on it
    process = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=errors)
    handle = EmulatorHandle(host, log, process, side_port)
    end = time.monotonic() + timeout
    # the process prints one line once every port listens
    ready, _, _ = select.select([process.stdout], [], [], timeout)
    line = process.stdout.readline() if ready else b""
    process.stdout.close()
    if not line:
        try:  # stdout closed: the process is ending
            code = process.wait(max(0.5, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            code = None
        if code is None:
            handle.terminate()
            raise UserError(f"emulator on {host} did not start within {timeout:g} s")
        errors.seek(0)
        err = errors.read().decode(errors="replace").strip().splitlines()
        raise UserError(f"emulator on {host} exited with status {code}: {err[-1] if err else 'no message'}")
    while not ports_answer(host, (*PORTS, side_port)):
        if time.monotonic() > end:
            handle.terminate()
            raise UserError(f"emulator on {host} did not answer on its ports within {timeout:g} s")
        time.sleep(0.02)
    return handle


@contextlib.contextmanager
def start_emulator(host: str = "127.0.0.1", log=None, side_port: int = SIDE_PORT, timeout: float = 15.0,
                   safety=None):
    """Run an emulator on ``host`` (127.0.0.X) in a subprocess for the ``with`` block.

    ``log``: path of the JSON-lines event log (default: a temporary file, readable as
    ``handle.log`` inside the block and removed after it). Yields an
    :class:`EmulatorHandle`; SIGTERM on exit.
    """
    handle = spawn_emulator(host, log, side_port, timeout, safety)
    try:
        yield handle
    finally:
        handle.terminate()
        if log is None:
            handle.log.unlink(missing_ok=True)
