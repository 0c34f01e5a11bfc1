"""The operator console: ``breathless show SHEET --robot sim|ur:HOST [--display PORT]``.

One operator runs the show from a terminal. Commands are read line by line (so a test,
or a foot pedal that types, can drive it)::

    go | g | <Enter>     start the show / the next cue (ends an open cue)
    hold | h             hold the arm where it is (go continues from there)
    skip [N] | s [N]     skip N cues (default 1; negative goes back)
    goto N               go to cue N (as numbered on the display, from 1)
    stop | q             stop the show (the state is kept: run again to resume)
    status              print the current and next cue

The runner runs in a thread; the console prints each cue as it starts. At the end of the
input the console waits for the show to finish.
"""
from __future__ import annotations

import re
import sys
import threading

from ..errors import UserError

HELP = "commands: go (Enter), hold, skip [N], goto N, status, stop"
COMMANDS = """operator commands (type one a line, then Enter):
  go | g | <Enter>     start the show / the next cue (ends an open cue)
  hold | h             hold the arm where it is (go continues from there)
  skip [N] | s [N]     skip N cues (default 1; negative goes back)
  goto N               go to cue N (as numbered on the display, from 1)
  status | ?           print the current and next cue
  stop | q             stop the show (the state is kept: run again to resume)"""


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
    line = f"[{status['phase']}] cue {cur['number']}/{status['cues']} {cur['label']}" if cur else "[—]"
    if cur and cur.get("notes"):
        line += f" — {cur['notes']}"
    if nxt:
        line += f" | next: {nxt['number']} {nxt['label']}"
    return line + f" | {status.get('countdown', '')}"


def run_console(runner, lines=None, out=None, display=None) -> int:
    """Drive ``runner`` from ``lines`` (default: standard input) until the show ends or stops."""
    out = out or sys.stdout
    lines = sys.stdin if lines is None else lines
    result = {}

    def work():
        try:
            result["state"] = runner.run()
        except BaseException as e:  # noqa: BLE001 - reported on the console thread
            result["error"] = e

    seen = {}

    def on_status(status):
        key = (status["cue"], status["phase"])
        if key != seen.get("key") and status["phase"] in ("entry", "waiting", "held", "done", "stopped", "fault"):
            seen["key"] = key
            print(describe(status), file=out, flush=True)

    runner.on_status = on_status
    thread = threading.Thread(target=work, name="show-runner", daemon=True)
    thread.start()
    if display is not None:
        print(f"cue display: {display.url}   lighting: {display.url}lighting", file=out, flush=True)
    print(HELP, file=out, flush=True)
    for line in lines:
        if not thread.is_alive():
            break
        try:
            name, arg = parse_command(line)
        except ValueError as e:
            print(f"? {e}", file=out, flush=True)
            continue
        if name == "status":
            print(describe(runner.status()), file=out, flush=True)
            continue
        runner.command(name, arg)
        print(f"> {name}{'' if arg is None else ' ' + str(arg)}", file=out, flush=True)
        if name == "stop":
            break
    thread.join()
    if "error" in result:
        if isinstance(result["error"], UserError):
            raise result["error"]
        raise result["error"]
    st = result.get("state")
    print(f"show {st.phase if st else '?'} at cue {st.cue + 1 if st else '?'}; "
          f"{st.show_time if st else 0:.1f} s of show", file=out, flush=True)
    return 0
