"""Shared test settings: tests never need a display, a network, a robot or a person."""
import os

os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

# Ctrl-C and the stop button are tested as users press them (SIGINT to a console, a kernel's
# interrupt): a suite started as a background job of a non-interactive shell inherits SIGINT
# ignored (POSIX), which its subprocesses inherit too; give it back Python's handler.
import signal as _signal

if _signal.getsignal(_signal.SIGINT) in (_signal.SIG_IGN, None):
    _signal.signal(_signal.SIGINT, _signal.default_int_handler)

# Paths in the tests (``motifs/``, ``media/``) are relative to the repository root.
from pathlib import Path as _Path

os.chdir(_Path(__file__).resolve().parents[1])


import pytest as _pytest


@_pytest.fixture(scope="session")
def jupyterlab():
    """One real JupyterLab server (and headless Chromium) for the session: see jupyter_support."""
    from jupyter_support import JupyterLab

    lab = JupyterLab()
    try:
        yield lab
    finally:
        lab.close()


# The sample shows' songs are rendered by `make setup`, not kept in git; a test run without it
# renders them here first (a few seconds, once). Under xdist the controller loads this file
# before it starts the workers, so only it renders (workers would write the same files at once).
from breathless_kit.show.samples import ensure_music as _ensure_music

if "PYTEST_XDIST_WORKER" not in os.environ:
    _ensure_music("media/show")


# -- Two workers (pytest-xdist, `make test`: -n 2 --dist loadgroup) ---------------------------
# Much of the suite's wall time is waiting (emulator processes, JupyterLab, Chromium, a driver's
# restarts), so two workers overlap much of it even on two cores. What may run side by side:
# - one test file is one unit of work, on one worker: its module fixtures start once, and the
#   emulators a file starts on its own loopback addresses (127.0.0.x, one set per file) never
#   meet a second copy of themselves;
# - every file that uses the session's JupyterLab (the ``jupyterlab`` fixture) is one unit: one
#   server and one Chromium for all of them, as in a run without workers;
# - every file that starts a controller emulator is one unit (CONTROLLER_GROUP): never two
#   emulators and their real-time drivers at once, one per worker;
# - the longest files go first (LONGEST_FIRST), so no worker is left with a long file at the end
#   while the other idles. A file not named there keeps its place (a name that no longer
#   exists is harmless).
# Without xdist (``pytest tests/test_x.py``) nothing changes but the order of the files.
JUPYTERLAB_GROUP = "jupyterlab"
CONTROLLER_GROUP = "controller"
"""The files that start a controller emulator (its process, or the ``emulator`` marker) run one after
another, on one worker. An emulator and the ur_rtde driver beside it run at real-time priority and
take about 0.7 of a core between them (the emulator's 500 Hz loop; ur_rtde's receive threads, each
polling its socket every 0.1 ms): two such pairs at once, one per worker, kept two cores' real-time
share near full, and the kernel then runs ordinary work ahead of them for a while (a driver's
watchdog feeder went unscheduled for 100 ms and the emulator stopped the program). A show has one
driver and its controller is another machine; the test machine must not stand for two of each."""

LONGEST_FIRST = [
    # Measured with --durations on a shared two-core machine (see the Makefile's `test`); a
    # name is a test file's, JUPYTERLAB_GROUP (the files on the session's JupyterLab) or
    # CONTROLLER_GROUP (the files that start an emulator).
    CONTROLLER_GROUP,
    "test_samples_workday.py",
    JUPYTERLAB_GROUP,
    "test_samples.py",
]


def _starts_an_emulator(path, its) -> bool:
    text = path.read_text(encoding="utf-8")
    return ("start_emulator(" in text or "spawn_emulator(" in text
            or any(next(it.iter_markers("emulator"), None) is not None for it in its))


def pytest_collection_modifyitems(config, items):
    by_file: dict = {}
    for item in items:
        by_file.setdefault(item.path, []).append(item)
    unit = {path: JUPYTERLAB_GROUP if any("jupyterlab" in it.fixturenames for it in its)
            else CONTROLLER_GROUP if _starts_an_emulator(path, its) else path.name
            for path, its in by_file.items()}
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    order = sorted(by_file, key=lambda path: rank.get(unit[path], len(rank)))   # stable: the rest keep their order
    items[:] = [it for path in order for it in by_file[path]]
    for path, its in by_file.items():
        group = unit[path] if unit[path] in (JUPYTERLAB_GROUP, CONTROLLER_GROUP) else f"file:{path.name}"
        for it in its:
            if next(it.iter_markers("xdist_group"), None) is None:
                it.add_marker(_pytest.mark.xdist_group(group))


# -- What the emulator saw, beside a failed robot test -----------------------------------------
# A robot test that fails on a loaded CI machine is read from its report alone: when a test (or its
# fixture) fails and holds an emulator (any fixture value that is an EmulatorHandle), the report
# gets the emulator's last events other than the command log and RTDE's setup (its watchdog's stops with the
# silence it measured, faults, program starts and stops) and its status; of a robot fixture value
# with a ``log``, that log's last lines (the driver's notes); of a robot fault carrying the stream it
# cut short, that stream's periods and their profile (where a stall went).
EMULATOR_EVENTS_SHOWN = 40


@_pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if not report.failed:
        return
    from breathless_kit.robot.emulator.process import EmulatorHandle

    stats = getattr(getattr(call.excinfo, "value", None), "stats", None)
    if stats is not None and getattr(stats, "samples_sent", 0):
        report.sections.append((f"the faulted stream at {call.when}",
                                f"samples sent {stats.samples_sent}, periods (ms) {stats.period_ms}, deadline "
                                f"misses {stats.deadline_misses}, profile (ms) {stats.profile_ms}"))
    values = getattr(item, "funcargs", {}) or {}
    for name, value in values.items():
        if isinstance(value, EmulatorHandle):
            try:
                every = value.events()
                events = [e for e in every if e.get("kind") not in ("command", "rtde")]
                status = value.status() if value.running() else {"running": False}
            except Exception as e:  # noqa: BLE001 - a report must not fail on its appendix
                report.sections.append((f"emulator {name}", f"(could not read it: {type(e).__name__}: {e})"))
                continue
            lines = [f"t {e.get('t')} (wall {e.get('ts')}) {e.get('kind')}/{e.get('name')} "
                     f"{str(e.get('args', {}))[:200]}" for e in events[-EMULATOR_EVENTS_SHOWN:]]
            for stop in (e for e in events if e.get("kind") == "watchdog" and e.get("name") == "stop"):
                # the last inputs before it, controller time against wall time (who went quiet?)
                before = [e for e in every if e.get("kind") == "command" and e.get("t", 0) <= stop["t"]][-6:]
                lines += [f"  before the stop at t {stop['t']}: t {e.get('t')} (wall {e.get('ts')}) "
                          f"{e.get('name')} #{e.get('seq')}" for e in before]
            keep = {k: status.get(k) for k in ("time", "runtime_state", "safety_mode", "robot_mode",
                                               "watchdog_gap_max_s", "overruns", "received") if k in status}
            report.sections.append((f"emulator {name} ({value.host}) at {call.when}",
                                    "\n".join(lines + [f"status: {keep}"])))
        elif isinstance(getattr(value, "log", None), list) and value.log:
            report.sections.append((f"{name}.log at {call.when}", "\n".join(map(str, value.log[-20:]))))
