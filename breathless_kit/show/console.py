"""The operator console: ``breathless show SHEET --robot sim|ur:HOST [--display PORT]``.

One operator runs the show from a terminal. On a terminal single keys act at once::

    space | Enter        GO: start the show / the next cue (ends an open cue)
    h                    HOLD the arm where it is (GO continues from there)
    s  /  b              skip to the next cue / back to the previous one
    q                    STOP the show — after a confirmation (y); Ctrl-C stops at once
    ?                    print the current and next cue

and typed commands still work: any other key starts one (``goto 5``), ``:`` types one
that begins with a key letter (``:skip 3``, ``:status``); Enter sends it, Esc drops it.
Without a terminal (a pipe, a test, a foot pedal that types) commands are read line by
line::

    go | g | <Enter>     start the show / the next cue (ends an open cue)
    hold | h             hold the arm where it is (go continues from there)
    skip [N] | s [N]     skip N cues (default 1; negative goes back)
    back | b             back one cue
    goto N               go to cue N (as numbered on the display, from 1)
    stop | q             stop the show (the state is kept: run again to resume)
    status              print the current and next cue

The runner runs in a thread; the console prints each cue as it starts. At the end of the
input the console waits for the show to finish. SIGTERM (a service manager, ``kill``) stops
the show as Ctrl-C does — the arm comes to rest on its ramp, the state is kept — and the
command exits 143 (128 + SIGTERM), as a shell reports a command ended by that signal.
"""
from __future__ import annotations

import re
import signal
import sys
import threading

from .state import Phase

SAID = (Phase.ENTRY, Phase.WAITING, Phase.HELD, Phase.DONE, Phase.STOPPED, Phase.FAULT, Phase.BLOCKED)
"""The phases the console prints a line for (each cue's entry, every wait, hold, fault and the end)."""

HELP = "commands: go (Enter), hold, skip [N], back, goto N, status, stop"
KEYS_HELP = ("keys: space GO · h HOLD · s skip · b back · q stop (asks) · ? status · "
             "type a command (goto 5, :skip 3) and Enter")
COMMANDS = """on a terminal, single keys act at once:
  space | Enter        GO
  h                    HOLD
  s / b                skip to the next cue / back one
  q                    stop (asks to confirm with y; Ctrl-C stops at once)
  ?                    status
  (any other key starts a typed command; ':' types one that begins with a key letter)

operator commands (typed, or one a line from a pipe, then Enter):
  go | g | <Enter>     start the show / the next cue (ends an open cue)
  hold | h             hold the arm where it is (go continues from there)
  skip [N] | s [N]     skip N cues (default 1; negative goes back)
  back | b             back one cue
  goto N               go to cue N (as numbered on the display, from 1)
  status | ?           print the current and next cue
  stop | q             stop the show (the state is kept: run again to resume)"""

KEYS = {" ": ("go", None), "\r": ("go", None), "\n": ("go", None), "h": ("hold", None), "s": ("skip", 1),
        "b": ("skip", -1), "?": ("status", None), "q": ("confirm", None)}
"""Single keys on a terminal → commands (``confirm``: ask before stopping)."""


def parse_command(line: str):
    """``"skip -2"`` → ``("skip", -2)``; ``"goto 5"`` → ``("goto", 4)`` (0-based); ValueError otherwise."""
    words = line.strip().lower().split()
    if not words:
        return ("go", None)
    word, rest = words[0], words[1:]
    if word in ("go", "g"):
        return ("go", None)
    if word in ("hold", "h", "pause"):
        return ("hold", None)
    if word in ("stop", "q", "quit"):
        return ("stop", None)
    if word in ("status", "?"):
        return ("status", None)
    if word in ("back", "b") and not rest:
        return ("skip", -1)
    if word in ("skip", "s", "goto") and rest and not re.fullmatch(r"[+-]?\d+", rest[0]):
        raise ValueError(f"{word} {rest[0]}: give a whole number, e.g. 'skip 2', 'skip -1' or 'goto 5'")
    if word in ("skip", "s"):
        return ("skip", int(rest[0]) if rest else 1)
    if word == "goto" and rest:
        n = int(rest[0])
        if n < 1:
            raise ValueError("cue numbers start at 1")
        return ("goto", n - 1)
    raise ValueError(HELP)


def describe(status: dict) -> str:
    cur, nxt = status.get("current"), status.get("next")
    if cur is None:   # past the last cue
        return f"[{status['phase']}] after the last cue ({status['cues']} of {status['cues']})"
    line = f"[{status['phase']}] cue {cur['number']}/{status['cues']} {cur['label']}"
    if cur.get("mode") == "reduced":   # the controller's reduced limit set (show/reduced.py)
        line += " [reduced]"
    if cur and cur.get("notes"):
        line += f" — {cur['notes']}"
    if nxt:
        line += f" | next: {nxt['number']} {nxt['label']}" + (" [reduced]" if nxt.get("mode") == "reduced" else "")
    return line + f" | {status.get('countdown', '')}"


class KeyReader:
    """Single keys and typed commands from a terminal: an explicit state machine over key presses.

    :meth:`feed` takes one character and returns a command ``(name, arg)``, or None while a
    command is being typed or confirmed; ``echo`` is what to show for it. States: ``"keys"``
    (a key acts at once), ``"typing"`` (a command line is being typed), ``"confirm"`` (q
    asked whether to stop).
    """

    def __init__(self):
        self.state, self.buffer, self.echo = "keys", "", ""

    def feed(self, ch: str):
        self.echo = ""
        if self.state == "confirm":
            self.state = "keys"
            if ch in "yY":
                return ("stop", None)
            self.echo = "stop cancelled: the show goes on\n"
            return None
        if self.state == "keys":
            if ch in KEYS:
                name, arg = KEYS[ch]
                if name == "confirm":
                    self.state = "confirm"
                    self.echo = "stop the show? y = stop, any other key = go on "
                    return None
                return (name, arg)
            if ch == ":" or ch.isprintable():
                self.state, self.buffer = "typing", "" if ch == ":" else ch
                self.echo = ": " + self.buffer
            return None
        # typing
        if ch in "\r\n":
            line, self.state, self.buffer = self.buffer, "keys", ""
            self.echo = "\n"
            return ("line", line)
        if ch == "\x1b":
            self.state, self.buffer, self.echo = "keys", "", " (dropped)\n"
        elif ch in "\x7f\x08":
            if self.buffer:
                self.buffer, self.echo = self.buffer[:-1], "\b \b"
            else:
                self.state = "keys"
        elif ch.isprintable():
            self.buffer += ch
            self.echo = ch
        return None


def run_console(runner, lines=None, out=None, display=None, keys=None) -> int:
    """Drive ``runner`` from ``lines`` (default: standard input) until the show ends or stops.

    ``keys`` (default: standard input is a terminal) reads single keys instead of lines."""
    out = out or sys.stdout
    keys = (lines is None and sys.stdin.isatty()) if keys is None else keys
    before_int = _ctrl_c_answers() if threading.current_thread() is threading.main_thread() else None
    lines = sys.stdin if lines is None else lines
    result = {}
    printing = threading.RLock()   # re-entrant: a signal may interrupt the main thread inside say()

    def say(text):
        with printing:
            print(text, file=out, flush=True)

    finished = threading.Event()   # waited on after a signal: a Thread.join() a signal interrupted
                                   # can report the thread ended while it still runs (CPython 3.11)

    def work():
        try:
            result["state"] = runner.run()
        except BaseException as e:  # noqa: BLE001 - reported on the console thread
            result["error"] = e
        finally:
            finished.set()

    seen = {}

    def on_status(status):
        key = (status["cue"], status["phase"])
        if key != seen.get("key") and status["phase"] in SAID:
            seen["key"] = key
            say(describe(status))

    runner.on_status = on_status
    thread = threading.Thread(target=work, name="show-runner", daemon=True)
    thread.start()
    if display is not None:
        say(f"cue display: {display.url}   lighting: {display.url}lighting")
    say(KEYS_HELP if keys else HELP)

    def send(name, arg) -> bool:
        """Apply one command; True when the console should stop reading."""
        if name == "status":
            say(describe(runner.status()))
            return False
        runner.command(name, arg)
        shown = "" if arg is None else " " + str(arg + 1 if name == "goto" else arg)
        say(f"> {name}{shown}")
        return name == "stop"

    def apply(line) -> bool:
        try:
            name, arg = parse_command(line)
        except ValueError as e:
            say(f"? {e}")
            return False
        return send(name, arg)

    class Terminated(Exception):
        """SIGTERM arrived (raised in the main thread by the handler below)."""

    def on_term(signum, frame):
        raise Terminated

    in_main = threading.current_thread() is threading.main_thread()
    before = signal.signal(signal.SIGTERM, on_term) if in_main else None
    stopped_by = None
    try:
        if keys:
            _read_keys(sys.stdin if lines is sys.stdin else lines, thread, send, apply, out, printing)
        else:
            for line in _lines_while(lines, thread):
                if not thread.is_alive() or apply(line):
                    break
            else:   # the end of the input: nobody can say GO any more, so a show waiting for it stops
                idle = 0  # (seen waiting, with no command left to apply, for a second: not a GO in flight)
                while thread.is_alive():
                    waiting = runner.phase in (Phase.WAITING, Phase.HELD) and runner.commands.empty()
                    idle = idle + 1 if waiting else 0
                    if idle >= 5:
                        say("end of input while the show waits for GO: stopping")
                        send("stop", None)
                        break
                    thread.join(0.2)
        thread.join()
    except (KeyboardInterrupt, Terminated) as e:   # stop now (the arm comes to rest on its ramp), then say so
        stopped_by = "SIGTERM" if isinstance(e, Terminated) else "Ctrl-C"
        if in_main:   # a second SIGTERM while the arm ramps down is the same request
            signal.signal(signal.SIGTERM, lambda signum, frame: None)
        say(f"\n{stopped_by}: stopping the show")
        runner.command("stop")
        finished.wait(30)
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, before)
            _ctrl_c_restore(before_int)
    if "error" in result:
        raise result["error"]
    say(final_line(result.get("state"), len(runner.show.plans)))
    return 128 + signal.SIGTERM if stopped_by == "SIGTERM" else 0


def _ctrl_c_answers():
    """Make Ctrl-C reach this (main) thread as KeyboardInterrupt, whatever the console inherited: a
    parent may start it with SIGINT ignored (a shell's background job, a supervisor) or blocked (a
    process spawned from a thread that blocks it — the show's own threads do, :mod:`.live`), and both
    pass through exec. Returns what to restore."""
    handler = signal.getsignal(signal.SIGINT)
    if handler in (signal.SIG_IGN, signal.SIG_DFL, None):
        signal.signal(signal.SIGINT, signal.default_int_handler)
    blocked = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    return handler, signal.SIGINT in blocked


def _ctrl_c_restore(before):
    handler, blocked = before
    if handler in (signal.SIG_IGN, signal.SIG_DFL):
        signal.signal(signal.SIGINT, handler)
    if blocked:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def final_line(state, cues: int) -> str:
    """The console's last line: how the show ended, at which cue (from 1, as the sheet counts), and
    the show time played (``done after all 5 cues; 62.0 s of show``)."""
    if state is None:
        return "show ended before it started"
    played = f"{state.show_time:.1f} s of show"
    if state.phase == Phase.DONE or state.cue >= cues:
        return f"show {state.phase} after all {cues} cues; {played}"
    return f"show {state.phase} at cue {state.cue + 1} of {cues}; {played}"


def _lines_while(stream, thread, longest: int = 4096):
    """The lines of ``stream`` while the show runs (``thread`` alive). From a pipe or a file the
    console then ends with the show — a STOP over OSC or the panel, the last cue — without
    waiting for one more line; a line longer than ``longest`` bytes is handed on cut (and refused)."""
    import os
    import select

    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):   # a list of lines, a StringIO
        yield from stream
        return
    buf = b""
    while thread.is_alive():
        if not select.select([fd], [], [], 0.2)[0]:
            continue
        data = os.read(fd, 4096)
        if not data:                                # the end of the input
            break
        buf += data
        while b"\n" in buf or len(buf) > longest:
            line, sep, rest = buf.partition(b"\n")
            if not sep:
                line, rest = buf[:longest], buf[longest:]
            buf = rest
            yield line.decode(errors="replace") + "\n"
    if buf.strip():
        yield buf.decode(errors="replace") + "\n"


def _read_keys(stream, thread, send, apply, out, printing):
    """Read single keys from the terminal ``stream`` (cbreak mode, restored on the way out)."""
    import os
    import select
    import termios
    import tty

    fd = stream.fileno()
    saved = termios.tcgetattr(fd)
    reader = KeyReader()
    try:
        tty.setcbreak(fd)              # keys without Enter, no echo; Ctrl-C still interrupts
        while thread.is_alive():
            ready, _, _ = select.select([fd], [], [], 0.2)
            if not ready:
                continue
            data = os.read(fd, 64)
            if not data:               # the terminal closed: wait for the show, as at the end of input
                break
            for ch in data.decode(errors="replace"):
                if ch == "\x04":      # Ctrl-D: end of input
                    return
                command = reader.feed(ch)
                if reader.echo:
                    with printing:
                        out.write(reader.echo)
                        out.flush()
                if command is None:
                    continue
                name, arg = command
                if (apply(arg) if name == "line" else send(name, arg)):
                    return
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
