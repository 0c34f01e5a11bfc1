"""The emulator as a process: several at once, SIGTERM, bad input, side-channel faults."""
import json
import signal
import socket
import struct
import subprocess
import sys
import time

import pytest

from breathless_kit.cli import main
from breathless_kit.core.errors import UserError
from breathless_kit.robot.emulator import rtde
from breathless_kit.robot.emulator.process import ports_answer, spawn_emulator, start_emulator
from emulator_support import control, receive, wait_until


def test_two_emulators_at_once(tmp_path):
    with start_emulator("127.0.0.22", log=tmp_path / "a.jsonl") as a, \
            start_emulator("127.0.0.23", log=tmp_path / "b.jsonl") as b:
        with receive(a.host) as ra, receive(b.host) as rb, control(b.host) as cb:
            q = rb.getActualQ()
            assert cb.moveJ([q[0] - 0.2, *q[1:]], 1.5, 3.0)
            # there, as the receive session reports it (its packages may trail the control interface's
            # "done" by one or two on a busy machine: 2.4e-7 rad short once in CI)
            assert wait_until(lambda: abs(rb.getActualQ()[0] - (q[0] - 0.2)) <= 1e-9, timeout=1.0), \
                rb.getActualQ()[0] - (q[0] - 0.2)
            assert ra.getActualQ()[0] == pytest.approx(q[0], abs=1e-12)  # the other arm did not move
        assert a.events("command") == []
        assert [e["name"] for e in b.events("command") if e["name"] != "clear"] == ["moveJ"]


def test_sigterm_ends_cleanly_and_a_taken_address_is_reported(tmp_path):
    log = tmp_path / "events.jsonl"
    handle = spawn_emulator("127.0.0.24", log=log)
    try:
        with pytest.raises(UserError, match="127.0.0.24.*(already answers|cannot listen)"):
            spawn_emulator("127.0.0.24", log=tmp_path / "second.jsonl")
        with receive(handle.host) as r:
            assert r.getRobotMode() == 7
            handle.process.send_signal(signal.SIGTERM)
            assert handle.process.wait(5) == 0
    finally:
        handle.terminate()
    assert handle.events("emulator")[-1]["name"] == "stop"
    assert not ports_answer("127.0.0.24", timeout=0.2)


def _rtde_exchange(sock, kind, payload=b""):
    sock.sendall(rtde.message(kind, payload))
    size, got = struct.unpack(">HB", sock.recv(3))
    body = b""
    while len(body) < size - 3:
        body += sock.recv(size - 3 - len(body))
    assert got == kind
    return body


def test_malformed_rtde_input_does_not_crash(tmp_path):
    with start_emulator("127.0.0.25", log=tmp_path / "events.jsonl") as emu:
        # a frame whose size is below its own header: that connection is dropped
        with socket.create_connection((emu.host, 30004), timeout=2) as s:
            s.sendall(b"\x00\x01U\xff\xff")
            assert s.recv(10) == b""
        # garbage inside well-formed frames: answered or logged, the connection stays
        with socket.create_connection((emu.host, 30004), timeout=2) as s:
            assert _rtde_exchange(s, ord("V"), b"\x00\x02") == b"\x01"
            s.sendall(rtde.message(ord("U"), b"\x07\x00\x00"))  # no such input recipe
            s.sendall(rtde.message(ord("O"), b"\x01"))  # too short for a frequency
            s.sendall(rtde.message(ord("Z"), b"junk"))  # unknown type
            reply = _rtde_exchange(s, ord("I"), b"input_int_register_0,actual_banana")
            assert reply[0] == 0 and reply[1:] == b"INT32,NOT_FOUND"
            assert _rtde_exchange(s, ord("v")) == struct.pack(">IIII", 5, 15, 0, 0)
        # the side channel answers bad requests with an error, not a crash
        with pytest.raises(RuntimeError, match="unknown fault"):
            emu.request({"op": "inject", "kind": "meteor"})
        assert emu.running()
        with receive(emu.host) as r:
            assert r.getSafetyMode() == 1
        malformed = {e["name"] for e in emu.events("malformed")}
        assert {"frame", "data_package", "setup_outputs", "unknown_type"} <= malformed


def test_stall_and_drop(tmp_path):
    with start_emulator("127.0.0.26", log=tmp_path / "events.jsonl") as emu:
        with receive(emu.host) as r:
            emu.inject("stall")
            time.sleep(0.05)
            frozen = r.getTimestamp()
            time.sleep(0.3)
            assert r.getTimestamp() == frozen and r.isConnected()  # connection kept, no data
            emu.clear()
            assert wait_until(lambda: r.getTimestamp() > frozen + 0.3)  # controller time ran on
            emu.inject("drop", seconds=30)
            assert wait_until(lambda: not r.isConnected(), timeout=3)
            assert _refused(emu.host)  # the link stays down
            emu.clear()
        assert emu.status()["sessions"] == 0
        with receive(emu.host) as r:  # a fresh client connects again
            assert r.isConnected() and r.getRobotMode() == 7
            emu.inject("protective_stop", after=0.3)  # scheduled from the side
            time.sleep(0.1)
            assert not r.isProtectiveStopped()
            assert wait_until(r.isProtectiveStopped, timeout=2)


def _refused(host):
    """True when the RTDE port accepts and closes at once (a dropped link)."""
    with socket.create_connection((host, 30004), timeout=1) as s:
        s.sendall(rtde.message(ord("V"), b"\x00\x02"))
        try:
            return s.recv(8) == b""
        except ConnectionResetError:
            return True


def test_cli_rejects_a_non_loopback_host(capsys):
    for host in ("10.1.2.3", "127.example.org", "127.0.0.300"):
        assert main(["emulator", "--host", host]) == 2
        assert "loopback" in capsys.readouterr().err
    assert main(["emulator", "--host", "127.0.0.29", "--side-port", "30004"]) == 2
    assert "--side-port 30004" in capsys.readouterr().err


def test_an_unwritable_log_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="cannot write the event log"):
        spawn_emulator("127.0.0.29", log=tmp_path / "missing" / "events.jsonl")


def test_module_entry_point_serves_and_stops(tmp_path):
    log = tmp_path / "events.jsonl"
    p = subprocess.Popen([sys.executable, "-m", "breathless_kit.robot.emulator", "--host", "127.0.0.27",
                          "--log", str(log)], stdout=subprocess.PIPE, text=True)
    try:
        assert "emulator on 127.0.0.27" in p.stdout.readline()
        assert wait_until(lambda: ports_answer("127.0.0.27"), timeout=10)
        with socket.create_connection(("127.0.0.27", 29999), timeout=2) as s:
            f = s.makefile("rw")
            assert f.readline().strip() == "Connected: Universal Robots Dashboard Server"
            f.write("robotmode\n")
            f.flush()
            assert f.readline().strip() == "Robotmode: RUNNING"
        p.send_signal(signal.SIGINT)
        assert p.wait(5) == 0
    finally:
        p.kill()
        p.wait()
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert [e["name"] for e in events if e["kind"] == "dashboard"] == ["robotmode"]
