"""The emulator's network side: RTDE (30004), dashboard (29999), script ports
(30001–30003) and a side channel for fault injection (:data:`SIDE_PORT`).

Threads: one acceptor per port, one reader per connection, one stepping thread
that advances the :class:`~.state.Controller` every 2 ms against absolute
deadlines and sends each started RTDE connection its output recipes (packed with
precomputed structs, sent without blocking: a client that stops reading loses
packages, as with the real controller).

Side channel: JSON lines on ``HOST:SIDE_PORT``; requests ``{"op": "inject",
"kind": "protective_stop" | "emergency_stop" | "drop" | "stall" | "push" |
"guide" | "local_mode" | "reduced_input", ...}``, ``{"op": "clear"}``, ``{"op": "status"}``, ``{"op": "flush"}`` (the event log
is on disk when the reply comes); one JSON reply each.
"""
from __future__ import annotations

import json
import socket
import threading
import time

from . import dashboard, rtde
from .events import EventLog
from .session import RtdeSession
from .script import command_name, decode_args, parse_program, program_complete
from .state import Controller, _Shifted

RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORTS = 30004, 29999, (30001, 30002, 30003)
SIDE_PORT = 30999
FAULTS = ("protective_stop", "emergency_stop", "drop", "stall", "push", "guide", "local_mode", "reduced_input")


class Emulator:
    """One emulated controller listening on ``host`` (a loopback address)."""

    def __init__(self, host: str = "127.0.0.1", log_path=None, side_port: int = SIDE_PORT, seed: int = 0,
                 safety=None):
        self.host, self.side_port = host, side_port
        self.controller = Controller(seed=seed, safety=safety)
        self.log = EventLog(log_path, clock=lambda: self.controller.time)
        self.controller.on_event = self.log.emit
        self.sessions: list[RtdeSession] = []
        self.line_sockets: list[socket.socket] = []  # dashboard + script connections
        self.listeners: list[socket.socket] = []
        self.stopping = threading.Event()
        self.stalled = False
        self.refuse_until = 0.0
        self.session_count = 0
        self.received: dict[str, int] = {}
        self.servoj_last = None
        self.overruns = 0
        self.lock = threading.Lock()

    # ----- lifecycle -----------------------------------------------------------------
    def start(self):
        """Bind every port (raises OSError if one is taken) and start the threads."""
        ports = [(RTDE_PORT, self._rtde_client), (DASHBOARD_PORT, self._dashboard_client)]
        ports += [(p, self._script_client) for p in SCRIPT_PORTS]
        ports.append((self.side_port, self._side_client))
        for port, handler in ports:
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((self.host, port))
            except OSError:
                s.close()
                self.shutdown()
                raise
            s.listen(8)
            self.listeners.append(s)
            threading.Thread(target=self._accept, args=(s, handler), daemon=True,
                             name=f"emulator-accept-{port}").start()
        threading.Thread(target=self._step_loop, daemon=True, name="emulator-step").start()
        self.log.emit({"kind": "emulator", "name": "start", "args": {"host": self.host}})

    def shutdown(self):
        if self.stopping.is_set():
            return
        self.stopping.set()
        for s in self.listeners:
            s.close()
        for session in list(self.sessions):
            session.close()
        for s in list(self.line_sockets):
            _close(s)
        self.log.emit({"kind": "emulator", "name": "stop", "args": {}})
        self.log.close()

    def _accept(self, listener, handler):
        while not self.stopping.is_set():
            try:
                sock, _ = listener.accept()
            except OSError:
                return
            if handler != self._side_client and time.monotonic() < self.refuse_until:
                _close(sock)  # a dropped link stays down for the injected time
                continue
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            threading.Thread(target=handler, args=(sock,), daemon=True).start()

    def forget(self, session):
        with self.lock:
            if session in self.sessions:
                self.sessions.remove(session)

    # ----- the 500 Hz loop --------------------------------------------------------------
    def _step_loop(self):
        c = self.controller
        period = c.dt
        deadline = time.perf_counter()
        while not self.stopping.is_set():
            deadline += period
            delay = deadline - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            elif delay < -10 * period:
                self.overruns += 1
                deadline = time.perf_counter()
            with c.lock:
                try:
                    c.step()
                except Exception as e:  # noqa: BLE001 - log, stop the arm, keep serving
                    self.log.emit({"kind": "error", "name": "step", "args": {"error": f"{type(e).__name__}: {e}"}})
                    c.protective_stop(f"emulator error: {e}")
                ticks = c.ticks
                with self.lock:
                    sessions = [s for s in self.sessions if s.started and s.outputs]
                if not sessions or self.stalled:
                    continue
                snap = c.snapshot()
                packets = [(s, [r.pack(self._values(r, snap)) for r in s.outputs if ticks % r.every == 0])
                           for s in sessions]
            for session, batch in packets:
                for packet in batch:
                    session.send_data(packet)

    def _values(self, recipe, snap):
        """Flat field values of an output recipe (getters compiled once per recipe)."""
        getters = getattr(recipe, "getters", None)
        if getters is None:
            getters = recipe.getters = [_getter(self.controller, n, k, snap) for n, k in
                                        zip(recipe.names, recipe.types)]
        out = []
        for get in getters:
            out.extend(get(snap))
        return out

    def apply_inputs(self, values: dict, session: int):
        """An input data package: write the registers, log the command it carries."""
        c = self.controller
        with c.lock:
            for name, value in values.items():
                if name.startswith("input_int_register_"):
                    c.in_int[int(name[19:])] = int(value)
                elif name.startswith("input_double_register_"):
                    c.in_double[int(name[22:])] = float(value)
            if values.get("speed_slider_mask") == 1 and "speed_slider_fraction" in values:
                c.speed_slider = min(max(float(values["speed_slider_fraction"]), 0.0), 1.0)   # RTDEIO setSpeedSlider
            cmd_reg = f"input_int_register_{c.offset}"
            if cmd_reg not in values:
                return
            cmd = int(values[cmd_reg])
            c.feed_watchdog()
            if cmd == 11:
                c.servo_packages += 1
            args = decode_args(cmd, _Shifted(c.in_int, c.offset), _Shifted(c.in_double, c.float_offset))
            t = c.time
            name = command_name(cmd)
            n = self.received[name] = self.received.get(name, 0) + 1
            if cmd == 11:
                self.servoj_last = args["q"]
            self.log.emit({"kind": "command", "id": cmd, "name": name, "seq": n, "args": args,
                           "session": session, "t": round(t, 6)})

    # ----- connections -------------------------------------------------------------------
    def _rtde_client(self, sock):
        with self.lock:
            self.session_count += 1
            session = RtdeSession(self, sock, self.session_count)
            self.sessions.append(session)
        session.run()

    def _dashboard_client(self, sock):
        self.line_sockets.append(sock)
        try:
            sock.sendall((dashboard.GREETING + "\n").encode())
            for raw in sock.makefile("rb"):
                line = raw.decode("utf-8", errors="replace").strip()
                if not line:
                    continue
                with self.controller.lock:
                    answer, keep = dashboard.reply(self.controller, line)
                self.log.emit({"kind": "dashboard", "name": line, "args": {"reply": answer}})
                sock.sendall((answer + "\n").encode())
                if not keep:
                    break
        except (OSError, ValueError):
            pass
        finally:
            self._drop_line(sock)

    def _script_client(self, sock):
        self.line_sockets.append(sock)
        port = sock.getsockname()[1]
        text = ""
        try:
            while True:
                data = sock.recv(1 << 16)
                if not data:
                    break
                text += data.decode("utf-8", errors="replace")
                if program_complete(text):
                    self._run_program(text, port)
                    text = ""
        except OSError:
            pass
        finally:
            if text.strip():
                self._run_program(text, port)
            self._drop_line(sock)

    def _run_program(self, text, port):
        program = parse_program(text)
        with self.controller.lock:
            self.controller.load_program(program)
        self.log.emit({"kind": "script", "name": program.name or "lines",
                       "args": {"port": port, "bytes": len(text), "int_offset": program.int_offset,
                                "float_offset": program.float_offset,
                                "upper_range": program.upper_range}})

    def _drop_line(self, sock):
        if sock in self.line_sockets:
            self.line_sockets.remove(sock)
        _close(sock)

    # ----- side channel ------------------------------------------------------------------
    def _side_client(self, sock):
        try:
            for raw in sock.makefile("rb"):
                try:
                    request = json.loads(raw)
                    answer = self.side_request(request)
                except Exception as e:  # noqa: BLE001 - every bad request gets an answer
                    answer = {"ok": False, "error": f"{type(e).__name__}: {e}"}
                sock.sendall((json.dumps(answer) + "\n").encode())
        except OSError:
            pass
        finally:
            _close(sock)

    def side_request(self, request: dict) -> dict:
        op = request.get("op")
        c = self.controller
        if op == "status":
            return {"ok": True, **self.status()}
        if op == "flush":
            return {"ok": self.log.flush()}
        if op == "clear":
            with c.lock:
                c.clear()
                c.reduced_input = False
                c._mode()
                self.stalled = False
                self.refuse_until = 0.0
            self.log.emit({"kind": "fault", "name": "clear", "args": {}})
            return {"ok": True}
        if op != "inject":
            raise ValueError(f"unknown op {op!r}: use inject, clear or status")
        kind = request.get("kind")
        if kind not in FAULTS:
            raise ValueError(f"unknown fault {kind!r}: use {', '.join(FAULTS)}")
        if kind == "reduced_input" and c.safety is not None and c.safety.reduced is None:
            raise ValueError(f"reduced_input: the safety configuration {c.safety.name!r} has no reduced limit set")
        after = float(request.get("after", 0.0))
        if after > 0:
            later = {k: v for k, v in request.items() if k != "after"}
            timer = threading.Timer(after, self.side_request, args=(later,))
            timer.daemon = True
            timer.start()
            return {"ok": True, "scheduled": after}
        self.log.emit({"kind": "inject", "name": kind,
                       "args": {k: v for k, v in request.items() if k not in ("op", "kind")}})
        with c.lock:
            if kind == "protective_stop":
                c.protective_stop(request.get("reason", "injected"))
            elif kind == "emergency_stop":
                c.emergency_stop()
            elif kind == "stall":
                self.stalled = True
            elif kind == "push":
                c.push(request.get("wrench", [0, 0, -30, 0, 0, 0]), request.get("seconds", 0.3))
            elif kind == "guide":
                c.guide(request["qd"], request.get("seconds", 1.0))
            elif kind == "local_mode":
                c.remote_control = False
            elif kind == "reduced_input":   # the configurable safety input wired to "Reduced Mode"
                c.reduced_input = bool(request.get("on", True))
                c._mode()
        if kind == "drop":
            self.refuse_until = time.monotonic() + float(request.get("seconds", 0.0))
            with self.lock:
                sessions = list(self.sessions)
            for session in sessions:
                session.close()
            for s in list(self.line_sockets):
                _close(s)
        return {"ok": True}

    def status(self) -> dict:
        c = self.controller
        with c.lock:
            return {
                "time": c.time, "q": c.q.tolist(), "qd": c.qd.tolist(), "mode": c.mode,
                "runtime_state": c.runtime_state, "robot_mode": c.robot_mode,
                "safety_mode": c.safety_mode, "limit_set": c.limit_set, "damping": c.damping,
                "in_force_mode": c.in_force_mode,
                "program": c.program.name if c.program else None,
                "int_offset": c.offset, "stalled": self.stalled, "sessions": len(self.sessions),
                "received": dict(self.received), "servoj_last": self.servoj_last,
                "overruns": self.overruns, "watchdog_hz": c.watchdog_hz, "slowed_periods": c.slowed_periods,
                "slowed_s": round(c.slowed_s, 9),
                "watchdog_gap_max_s": round(c.watchdog_gap(), 6), "input_int": list(c.in_int), "input_double": list(c.in_double),
            }


def _getter(c: Controller, name: str, kind: str, snap: dict):
    """A function snapshot -> tuple of values for one output variable."""
    if name in snap:
        return lambda s: s[name]
    for prefix, regs in (("output_int_register_", c.out_int), ("output_double_register_", c.out_double),
                         ("input_int_register_", c.in_int), ("input_double_register_", c.in_double)):
        if name.startswith(prefix):
            i = int(name[len(prefix):])
            return lambda s: (regs[i],)
    width = rtde.TYPE_WIDTH.get(kind, 1)
    zero = (0.0,) * width if kind in ("DOUBLE", "VECTOR3D", "VECTOR6D") else (False,) if kind == "BOOL" \
        else (0,) * width
    return lambda s: zero


def _close(sock):
    try:
        sock.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    sock.close()

