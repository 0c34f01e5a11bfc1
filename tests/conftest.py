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
# - the longest files go first (LONGEST_FIRST), so no worker is left with a long file at the end
#   while the other idles. A file not named there keeps its place (a name that no longer
#   exists is harmless).
# Without xdist (``pytest tests/test_x.py``) nothing changes but the order of the files.
LONGEST_FIRST = [
    # Measured with --durations on a shared two-core machine (see the Makefile's `test`); a
    # name is a test file's or JUPYTERLAB_GROUP (the files on the session's JupyterLab).
    "test_samples_workday.py",
    "jupyterlab",
    "test_robot_watchdog.py",
    "test_samples.py",
    "test_robot_outlive.py",
]
JUPYTERLAB_GROUP = "jupyterlab"


def pytest_collection_modifyitems(config, items):
    by_file: dict = {}
    for item in items:
        by_file.setdefault(item.path, []).append(item)
    unit = {path: JUPYTERLAB_GROUP if any("jupyterlab" in it.fixturenames for it in its) else path.name
            for path, its in by_file.items()}
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    order = sorted(by_file, key=lambda path: rank.get(unit[path], len(rank)))   # stable: the rest keep their order
    items[:] = [it for path in order for it in by_file[path]]
    for path, its in by_file.items():
        group = unit[path] if unit[path] == JUPYTERLAB_GROUP else f"file:{path.name}"
        for it in its:
            if next(it.iter_markers("xdist_group"), None) is None:
                it.add_marker(_pytest.mark.xdist_group(group))


# -- What the emulator saw, beside a failed robot test -----------------------------------------
# A robot test that fails on a loaded CI machine is read from its report alone: when a test (or its
# fixture) fails and holds an emulator (any fixture value that is an EmulatorHandle), the report
# gets the emulator's last events other than the command log and RTDE's setup (its watchdog's stops with the
# silence it measured, faults, program starts and stops) and its status; and of a robot fixture
# value with a ``log``, that log's last lines (the driver's notes).
EMULATOR_EVENTS_SHOWN = 40


@_pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if not report.failed:
        return
    from breathless_kit.robot.emulator.process import EmulatorHandle

    values = getattr(item, "funcargs", {}) or {}
    for name, value in values.items():
        if isinstance(value, EmulatorHandle):
            try:
                events = [e for e in value.events() if e.get("kind") not in ("command", "rtde")]
                status = value.status() if value.running() else {"running": False}
            except Exception as e:  # noqa: BLE001 - a report must not fail on its appendix
                report.sections.append((f"emulator {name}", f"(could not read it: {type(e).__name__}: {e})"))
                continue
            lines = [f"{e.get('t')} {e.get('kind')}/{e.get('name')} {str(e.get('args', {}))[:200]}"
                     for e in events[-EMULATOR_EVENTS_SHOWN:]]
            keep = {k: status.get(k) for k in ("time", "runtime_state", "safety_mode", "robot_mode",
                                               "watchdog_gap_max_s", "overruns", "received") if k in status}
            report.sections.append((f"emulator {name} ({value.host}) at {call.when}",
                                    "\n".join(lines + [f"status: {keep}"])))
        elif isinstance(getattr(value, "log", None), list) and value.log:
            report.sections.append((f"{name}.log at {call.when}", "\n".join(map(str, value.log[-20:]))))
