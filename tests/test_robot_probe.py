"""Probing a controller before ur_rtde touches it, and the robot string."""
import socket
import struct
import threading
import time

import pytest

from breathless_kit.cli import main
from breathless_kit.core.errors import UserError
from breathless_kit.robot import (
    NotAnswering,
    NotInRemoteControl,
    NotListening,
    connect,
    parse_robot,
)
from breathless_kit.robot.probe import probe


def test_nothing_listening_is_a_clear_error_at_once():
    t0 = time.monotonic()
    with pytest.raises(NotListening, match="nothing listening"):
        connect("ur:127.0.0.63", probe_timeout=1.0)   # no test file listens here (.61 is test_robot_watchdog's, maybe beside it under xdist)
    assert time.monotonic() - t0 < 1.0


class SilentServer:
    """Accepts connections on RTDE's port and never says a word."""

    def __init__(self, host):
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, 30004))
        self.sock.listen(4)
        self.conns = []
        self.thread = threading.Thread(target=self._accept, daemon=True)
        self.thread.start()

    def _accept(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


def test_a_port_that_never_answers_times_out_and_python_stays_responsive():
    server = SilentServer("127.0.0.62")
    ticks = []
    running = threading.Event()
    running.set()

    def ticker():
        while running.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.01)

    th = threading.Thread(target=ticker, daemon=True)
    th.start()
    try:
        t0 = time.monotonic()
        with pytest.raises(NotAnswering, match="does not answer the RTDE version request"):
            connect("ur:127.0.0.62", probe_timeout=1.0)
        waited = time.monotonic() - t0
        assert 0.9 <= waited < 3.0
        # the other thread kept running during the wait: no gap longer than 0.2 s
        during = [x for x in ticks if t0 <= x <= t0 + waited]
        assert len(during) > 30
        assert max(b - a for a, b in zip(during, during[1:])) < 0.2
        assert len(server.conns) >= 1
    finally:
        running.clear()
        server.close()


def test_robot_strings():
    assert parse_robot("sim") == ("sim", None)
    assert parse_robot("ur:192.168.1.10") == ("ur", "192.168.1.10")
    for bad, words in [("ur:", "address"), ("ur5", "'sim'"), ("ur:10.0.0.1:30004", "without a port"),
                       ("ur:bad host", "not a host")]:
        with pytest.raises(UserError, match=words):
            parse_robot(bad)
    with pytest.raises(UserError, match="unknown option"):
        connect("sim", speed=3)


def test_cli_bad_robot_string_exits_2(tmp_path, capsys):
    assert main(["teach", "--robot", "kuka", "--seconds", "1", "-o", str(tmp_path / "r.txt")]) == 2
    assert "ur:HOST" in capsys.readouterr().err
    assert not (tmp_path / "r.txt").exists()


class TinyController:
    """Just enough RTDE (V, O, S, U) and dashboard to reach the remote-control question."""

    def __init__(self, host, remote: str | None):
        self.socks = []
        for port, handler in ((30004, self._rtde), (29999, self._dashboard)):
            if port == 29999 and remote is None:
                continue
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((host, port))
            s.listen(2)
            self.socks.append(s)
            threading.Thread(target=self._serve, args=(s, handler), daemon=True).start()
        self.remote = remote

    def _serve(self, s, handler):
        while True:
            try:
                conn, _ = s.accept()
            except OSError:
                return
            threading.Thread(target=handler, args=(conn,), daemon=True).start()

    @staticmethod
    def _rtde(conn):
        def send(kind, payload=b""):
            conn.sendall(struct.pack(">HB", 3 + len(payload), ord(kind)) + payload)

        try:
            while True:
                head = conn.recv(3)
                if len(head) < 3:
                    return
                size, kind = struct.unpack(">HB", head)
                body = conn.recv(size - 3) if size > 3 else b""
                kind = chr(kind)
                if kind == "V":
                    send("V", b"\x01")
                elif kind == "O":
                    send("O", b"\x01DOUBLE")
                elif kind == "S":
                    send("S", b"\x01")
                    send("U", b"\x01" + struct.pack(">d", 1.0))
                elif kind == "P":
                    send("P", b"\x01")
        except OSError:
            pass

    def _dashboard(self, conn):
        f = conn.makefile("rwb")
        f.write(b"Connected: Universal Robots Dashboard Server\n")
        f.flush()
        for line in f:
            if line.strip() == b"is in remote control":
                f.write(self.remote.encode() + b"\n")
                f.flush()

    def close(self):
        for s in self.socks:
            s.close()


def test_local_mode_is_not_in_remote_control_and_a_missing_dashboard_is_named():
    ctl = TinyController("127.0.0.65", remote="false")
    try:
        with pytest.raises(NotInRemoteControl, match="Remote Control"):
            connect("ur:127.0.0.65", probe_timeout=1.0)
    finally:
        ctl.close()
    ctl = TinyController("127.0.0.66", remote=None)
    try:
        with pytest.raises(NotListening, match="29999.*dashboard"):
            probe("127.0.0.66", timeout=0.5)
        assert probe("127.0.0.66", timeout=0.5, check_remote=False)["remote_control"]
    finally:
        ctl.close()
