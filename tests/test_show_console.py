"""The operator console under a real pseudo-terminal: single keys act at once, typed commands still work."""
import fcntl
import os
import re
import select
import signal
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest
from pythonosc.udp_client import SimpleUDPClient

from breathless_kit.show.console import KeyReader
from breathless_kit.show.state import load_state, read_log

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "media" / "show" / "short"


class Terminal:
    """``breathless ARGS`` on the slave side of a pty (its controlling terminal); we type on the master."""

    def __init__(self, args, sigint_inherited=False):
        self.master, slave = os.openpty()
        self.cooked = termios.tcgetattr(slave)[3] & (termios.ECHO | termios.ICANON)
        env = {**os.environ, "SDL_AUDIODRIVER": "dummy", "PYTHONPATH": str(ROOT), "TERM": "xterm"}

        def own_terminal():
            os.setsid()
            fcntl.ioctl(0, termios.TIOCSCTTY, 0)
            if sigint_inherited:   # what a supervisor or a blocking thread may hand down through exec
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})

        self.proc = subprocess.Popen([sys.executable, "-m", "breathless_kit.cli", *args], stdin=slave, stdout=slave,
                                     stderr=slave, env=env, preexec_fn=own_terminal, close_fds=True)
        os.close(slave)
        self.text = ""

    def read(self, seconds=0.1):
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return self.text
            ready, _, _ = select.select([self.master], [], [], left)
            if ready:
                try:
                    self.text += os.read(self.master, 4096).decode(errors="replace")
                except OSError:      # the child closed the terminal
                    return self.text

    def expect(self, needle, seconds=20.0, after=0):
        end = time.monotonic() + seconds
        while needle not in self.text[after:]:
            if time.monotonic() > end:
                raise AssertionError(f"{needle!r} not seen; the terminal shows:\n{self.text[-2000:]}")
            self.read(0.05)
        return self.text.index(needle, after) + len(needle)

    def type(self, keys):
        os.write(self.master, keys.encode())

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)
        os.close(self.master)


@pytest.fixture
def terminal(tmp_path):
    made = []

    def start(*extra, **options):
        made.append(Terminal(["show", str(SHORT), "--robot", "sim", "--state", str(tmp_path / "state.json"),
                              "--no-audio", *extra], **options))
        return made[-1]

    yield start
    for t in made:
        t.close()


def test_single_keys_and_typed_commands_under_a_pty(terminal, tmp_path):
    t = terminal()
    at = t.expect("keys: space GO")
    at = t.expect("[waiting] cue 1/7 Tap to begin", after=0)
    t.type("goto 4")                                  # 'g' is no key: it starts a typed command
    at = t.expect(": goto 4", after=at)
    assert "> goto" not in t.read(0.3)[at:]           # nothing happens before Enter
    t.type("\r")
    at = t.expect("> goto 4", after=at)
    at = t.expect("] cue 4/7 Morning coffee", after=at)        # [entry] or [waiting]: at cue 4, not moving
    t.type(" ")                                       # space: GO
    at = t.expect("> go", after=at)
    time.sleep(1.0)
    t.type("h")                                       # h: HOLD at once (no Enter)
    at = t.expect("> hold", after=at)
    at = t.expect("[held] cue 4/7", after=at)
    t.type(" ")                                       # GO continues
    at = t.expect("> go", after=at)
    t.type("s")                                       # s: skip to the next cue
    at = t.expect("> skip 1", after=at)
    at = t.expect("cue 5/7 Coffee break", after=at)
    t.type("b")                                       # b: back one
    at = t.expect("> skip -1", after=at)
    at = t.expect("cue 4/7 Morning coffee", after=at)
    t.type(":status\r")                               # ':' types a command that begins with a key letter
    at = t.expect("cue 4/7 Morning coffee", after=at)
    t.type("q")                                       # q asks first …
    at = t.expect("stop the show? y = stop", after=at)
    t.type("n")
    at = t.expect("stop cancelled", after=at)
    assert load_state(tmp_path / "state.json").phase not in ("stopped", "done")
    t.type("q")                                       # … and stops on y
    at = t.expect("stop the show?", after=at)
    t.type("y")
    at = t.expect("> stop", after=at)
    t.expect("show stopped at cue 4", after=at)
    assert t.proc.wait(20) == 0
    log = read_log(tmp_path / "show.jsonl")
    assert [(e["command"], e.get("arg")) for e in log if e["event"] == "command"] == [
        ("goto", 3), ("go", None), ("hold", None), ("go", None), ("skip", 1), ("skip", -1), ("stop", None)]
    assert load_state(tmp_path / "state.json").phase == "stopped"


def test_osc_cue_then_ctrl_c_stops_the_show_and_gives_the_terminal_back(terminal, tmp_path):
    t = terminal("--osc-in", "127.0.0.1:0")
    at = t.expect("[waiting] cue 1/7 Tap to begin")
    port = int(re.search(r"OSC in: udp 127\.0\.0\.1:(\d+)", t.text).group(1))
    secret = tmp_path / "osc.secret"                  # made by the console in its state folder, 0600
    assert f"signed with {secret}" in t.text and secret.stat().st_mode & 0o777 == 0o600
    qlab = SimpleUDPClient("127.0.0.1", port)
    qlab.send_message("/breathless/goto", 2)          # unsigned: the gate drops it, nothing happens
    t.read(0.5)
    assert "cue 2/7" not in t.text[at:]
    # the cue comes from QLab's script cue this time: `breathless osc-send PORT goto 2 --secret FILE`
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for args in (["goto", "2"], ["go"]):
        r = subprocess.run([sys.executable, "-m", "breathless_kit.cli", "osc-send", str(port), *args,
                            "--secret", str(secret)], capture_output=True, text=True, env=env, timeout=60)
        assert r.returncode == 0 and r.stdout.startswith(f"sent /breathless/{args[0]}"), r.stderr
        if args[0] == "goto":
            at = t.expect("] cue 2/7 Alarm", after=at)
    time.sleep(1.0)
    t.type("\x03")                                    # Ctrl-C on the terminal: SIGINT to the console
    at = t.expect("Ctrl-C: stopping the show", after=at)
    t.expect("show stopped at cue 2", seconds=5, after=at)
    assert t.proc.wait(20) == 0
    assert termios.tcgetattr(t.master)[3] & (termios.ECHO | termios.ICANON) == t.cooked != 0   # echo, lines back
    assert load_state(tmp_path / "state.json").phase == "stopped"


def test_ctrl_c_stops_the_show_even_when_the_console_inherited_sigint_ignored_and_blocked(terminal, tmp_path):
    """A parent may start the console with SIGINT ignored (a background job, a supervisor) or blocked
    (spawned from a thread that blocks it — a pytest worker after a show's threads, in our own CI):
    both pass through exec, and Ctrl-C on its terminal would do nothing. The console takes it back."""
    t = terminal(sigint_inherited=True)
    at = t.expect("[waiting] cue 1/7 Tap to begin")
    status = Path(f"/proc/{t.proc.pid}/status").read_text()
    blocked = int(re.search(r"SigBlk:\s*([0-9a-f]+)", status).group(1), 16)
    assert not blocked & (1 << (signal.SIGINT - 1))                 # unblocked in the console's main thread
    t.type("\x03")
    at = t.expect("Ctrl-C: stopping the show", after=at)
    assert t.proc.wait(20) == 0
    assert load_state(tmp_path / "state.json").phase == "stopped"


def test_sigterm_mid_cue_stops_the_show_by_its_ramp_and_exits_143(terminal, tmp_path):
    """``kill PID`` (a service manager, a script) is Ctrl-C's stop: the arm comes to rest, the state
    is kept, the terminal is given back, and the exit status says which signal ended it."""
    import signal

    t = terminal("--log", str(tmp_path / "show.jsonl"))
    at = t.expect("[waiting] cue 1/7 Tap to begin")
    t.type("goto 2\r")
    at = t.expect("] cue 2/7 Alarm", after=at)
    t.type(" ")                                       # GO: cue 2 moves the arm
    at = t.expect("> go", after=at)
    at = t.expect("[entry] cue 2/7", after=at)        # the arm moves to the cue's start
    t.proc.send_signal(signal.SIGTERM)
    at = t.expect("SIGTERM: stopping the show", after=at)
    t.expect("show stopped at cue 2", seconds=10, after=at)
    assert t.proc.wait(20) == 128 + signal.SIGTERM
    assert termios.tcgetattr(t.master)[3] & (termios.ECHO | termios.ICANON) == t.cooked != 0
    assert load_state(tmp_path / "state.json").phase == "stopped"
    log = read_log(tmp_path / "show.jsonl")
    assert [e["command"] for e in log if e["event"] == "command"][-1] == "stop"
    assert log[-1]["event"] == "show_end" and log[-1]["phase"] == "stopped"

def test_key_reader_states():
    r = KeyReader()
    assert [r.feed(c) for c in " hsb?"] == [("go", None), ("hold", None), ("skip", 1), ("skip", -1), ("status", None)]
    assert r.feed("q") is None and r.state == "confirm" and r.feed("x") is None and r.state == "keys"
    assert [r.feed(c) for c in "goto 55"][-1] is None and r.buffer == "goto 55"
    assert r.feed("\x7f") is None and r.buffer == "goto 5" and r.feed("\r") == ("line", "goto 5")
    assert [r.feed(c) for c in ":skip 3\x1b"][-1] is None and r.state == "keys" and r.buffer == ""
    assert r.feed("q") is None and r.feed("y") == ("stop", None)


def test_the_console_reading_a_pipe_ends_with_the_show_without_another_line():
    """A STOP over OSC (or the last cue) ends the show while the pipe stays open: the console's reader
    notices within its 0.2 s poll instead of blocking on the next line; a line never ended is cut."""
    import threading

    from breathless_kit.show.console import _lines_while

    r, w = os.pipe()
    running = threading.Event()
    running.set()

    class Show:
        is_alive = staticmethod(running.is_set)

    got = []
    with os.fdopen(r) as stream:
        def read():
            for line in _lines_while(stream, Show, longest=16):
                got.append(line)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        os.write(w, b"hold\nskip 2\n" + b"x" * 20)
        end = time.monotonic() + 5
        while len(got) < 3 and time.monotonic() < end:
            time.sleep(0.01)
        running.clear()                          # the show ended; the writer keeps the pipe open
        reader.join(2)
        alive = reader.is_alive()
        os.close(w)
    assert not alive
    assert got == ["hold\n", "skip 2\n", "x" * 16 + "\n", "xxxx\n"]
