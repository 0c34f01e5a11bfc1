"""Run ``breathless`` commands the way a careless or hostile user would, and check how they end.

:func:`run` calls the CLI's ``main()`` in-process (fast: the fuzz suite runs hundreds of
commands) with standard output and error captured, a wall-clock budget enforced by
SIGALRM (a hang fails the test instead of stalling it) and, optionally, the peak of
Python-tracked memory (``tracemalloc``; numpy reports its buffers to it). Any exception
that escapes ``main()`` is a traceback the user would have seen. :func:`run_process`
is the real exit path: a subprocess whose peak resident memory (``VmHWM``) is
reported by the small driver below.

``BREATHLESS_FUZZ=long`` (``make fuzz``) raises the number of generated examples.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc
import traceback
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LONG = os.environ.get("BREATHLESS_FUZZ") == "long"
EXAMPLES = 400 if LONG else 25
"""Hypothesis examples per strategy (``make fuzz`` runs sixteen times more)."""
TIME_BUDGET_S = 60 if LONG else 30
"""A command on one input file must end within this (a hang detector, not a speed goal)."""
MEMORY_BUDGET_MB = 500


class Hung(Exception):
    pass


@dataclass
class Outcome:
    argv: list
    code: int | None
    out: str
    err: str
    seconds: float
    peak_mb: float | None = None
    crash: str | None = None       # the traceback, when an exception escaped main()

    def describe(self) -> str:
        return (f"breathless {' '.join(map(str, self.argv))[:300]}\n  exit {self.code} in {self.seconds:.2f} s"
                + (f", peak {self.peak_mb:.0f} MB" if self.peak_mb is not None else "")
                + f"\n  stderr: {self.err[-800:]}\n  stdout: {self.out[-300:]}"
                + (f"\n  CRASH:\n{self.crash}" if self.crash else ""))


def _alarm(signum, frame):
    raise Hung()


def run(argv, budget_s: float = TIME_BUDGET_S, memory: bool = False, stdin: str = "") -> Outcome:
    """``main(argv)`` in-process; see the module docstring."""
    from breathless_kit.cli import main

    argv = [str(a) for a in argv]
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, budget_s)
    code, crash = None, None
    if memory:
        tracemalloc.start()
    t0 = time.perf_counter()
    old_stdin = sys.stdin
    try:
        sys.stdin = io.StringIO(stdin)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except SystemExit as e:         # argparse usage errors
        code = e.code if isinstance(e.code, int) else 2
    except Hung:
        crash = f"no answer within {budget_s} s"
    except BaseException:           # noqa: BLE001 — exactly what the user must never see
        crash = traceback.format_exc()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        sys.stdin = old_stdin
        seconds = time.perf_counter() - t0
        peak = None
        if memory:
            peak = tracemalloc.get_traced_memory()[1] / 1e6
            tracemalloc.stop()
    return Outcome(argv, code, out.getvalue(), err.getvalue(), seconds, peak, crash)


# Peak resident memory of this process image: VmHWM (ru_maxrss is not usable here: Linux carries
# the forking parent's peak over into the child, so it would report pytest's own size).
DRIVER = """
import json, sys
from breathless_kit.cli import main
try:
    code = main(sys.argv[2:])
finally:
    hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0].split()[1]
    with open(sys.argv[1], "w") as f:
        json.dump({"maxrss_mb": int(hwm) / 1024}, f)
sys.exit(code)
"""


def run_process(argv, tmp: Path, timeout: float = 120.0) -> Outcome:
    """The real exit path in a subprocess; ``peak_mb`` is its peak resident memory."""
    stats = tmp / f"rss-{time.monotonic_ns()}.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", DRIVER, str(stats), *map(str, argv)], capture_output=True,
                       text=True, timeout=timeout, env=env, cwd=ROOT)
    peak = json.loads(stats.read_text())["maxrss_mb"] if stats.exists() else None
    return Outcome(list(argv), r.returncode, r.stdout, r.stderr, time.perf_counter() - t0, peak,
                   r.stderr if "Traceback" in r.stderr else None)


def assert_refused(o: Outcome, *fragments, outputs=()):
    """Exit 2, a message naming what it must (file, field, fix), no traceback, no output file."""
    assert o.crash is None, o.describe()
    assert o.code == 2, o.describe()
    assert "Traceback" not in o.err and "Traceback" not in o.out, o.describe()
    assert o.err.strip(), o.describe()
    assert len(o.err) < 20_000, f"a {len(o.err)}-character message (input pasted whole?)\n" + o.describe()
    for f in fragments:
        assert str(f) in o.err, f"{f!r} not in the message\n" + o.describe()
    for p in outputs:
        assert not Path(p).exists(), f"{p} written although the command failed\n" + o.describe()
        stale = list(Path(p).parent.glob(f".{Path(p).name}.*.tmp")) if Path(p).parent.exists() else []
        assert not stale, f"stale temporary files {stale}\n" + o.describe()


def assert_ended_cleanly(o: Outcome, outputs=(), allowed=(0, 1, 2)):
    """Any clean ending: exit 0/1 (a verdict) or 2 (a refusal with a message), never a traceback;
    outputs exist only after success."""
    assert o.crash is None, o.describe()
    assert o.code in allowed, o.describe()
    assert "Traceback" not in o.err, o.describe()
    if o.code == 2:
        assert o.err.strip(), o.describe()
        for p in outputs:
            assert not Path(p).exists(), f"{p} written although the command failed\n" + o.describe()
