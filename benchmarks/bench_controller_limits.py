"""The controller's limits in the lint (issue 22): an hour at 500 Hz.

One hour (``BENCH_FULL=1``; else 10 min) of a dance phrase at the stage profile's pace — every
joint a few sinusoids, the arm moving throughout — linted in chunks as ``breathless lint``
does: the plain kinematic lint (``safety=None``, the baseline measured in the same run), the lint
with the controller's checks under the kit's ``stage`` configuration (the default), the same
under a tight configuration that the motion often reaches (so the exact pass runs where the
bounds cannot clear a sample), and the full Newton–Euler pass over every sample
(:func:`~breathless_kit.safety.controller_limits.controller_quantities`, what the lint would cost
without the bounds-first screen). Figures: seconds, ratios to the baseline, the share of samples
that needed the exact pass; and the governor's cost per command with and without the
controller's checks. Goal: the 8-hour show's whole lint stays under 15 s: the sample show
``media/show/workday`` (8 h at 500 Hz, 14.4 M samples) linted as ``breathless lint
media/show/workday`` does (compile and lint), and without the controller's checks (the baseline,
same run) against the shipped ``stage`` and ``ur_default`` configurations, CPU seconds, the
chunks fed in turn (see :func:`_workday`).
"""
from __future__ import annotations

import os
import time

import numpy as np


def _motion(seconds: float):
    rng = np.random.default_rng(3)
    t = np.arange(int(seconds * 500) + 1) / 500.0
    q = np.tile(np.array([0.0, -1.6, 1.2, -1.2, -1.57, 0.0]), (t.size, 1))
    for j in range(6):
        for _ in range(2):
            f = rng.uniform(0.05, 0.3)
            q[:, j] += 0.6 / (2 * np.pi * f) * 0.5 * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3))
    return t, q


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _workday(sheet="media/show/workday"):
    """The whole 8-hour show's lint, with and without the controller's checks.

    First as the user runs it (``lint_sheet``: compile and lint, the default ``stage``
    configuration), wall and CPU. Then the ratio, fairly on a shared machine: the show compiled
    once, its 20 s chunks fed in turn to three linters (no controller checks — the baseline —,
    ``stage``, ``ur_default``), the order rotating chunk by chunk, each linter's CPU time summed
    (so a burst of load elsewhere falls on all three alike)."""
    from pathlib import Path

    from breathless_kit.safety.lint import Linter
    from breathless_kit.show.compile import _cue_causes, compile_show, lint_sheet, load_sheet

    if not Path(sheet).is_dir():
        print(f"   8-hour show: {sheet} not found (run from the repository)")
        return
    c0, w0 = time.process_time(), time.perf_counter()
    report = lint_sheet(sheet, "stage")
    print(f"   8-hour show {sheet}, `breathless lint` as the user runs it (--safety stage, the default): "
          f"{time.perf_counter() - w0:.1f} s wall, {time.process_time() - c0:.1f} s CPU (goal < 15 s); "
          f"{'clean' if report.ok else 'NOT clean'}")
    c0 = time.process_time()
    show = compile_show(load_sheet(sheet), "stage", safety="stage")
    compile_cpu = time.process_time() - c0
    names = (None, "stage", "ur_default")
    start = show.plans[0].entry[1][0]
    linters = [Linter("stage", safety=s, start=start, causes=_cue_causes(show)) for s in names]
    cpu = [0.0] * 3
    for k, (t, q) in enumerate(show.chunks(20.0)):
        for i in ((k + r) % 3 for r in range(3)):
            c0 = time.process_time()
            linters[i].feed(t, q)
            cpu[i] += time.process_time() - c0
    reports = []
    for i, linter in enumerate(linters):
        c0 = time.process_time()
        reports.append(linter.finish())
        cpu[i] += time.process_time() - c0
    print(f"   its compile: {compile_cpu:.1f} s CPU; its lint, chunks in turn: without the controller's checks "
          f"{cpu[0]:.1f} s CPU (baseline), whole lint {compile_cpu + cpu[0]:.1f} s")
    for i in (1, 2):
        print(f"   + controller checks, --safety {names[i]}: lint {cpu[i]:.1f} s CPU (×{cpu[i] / cpu[0]:.2f} of the "
              f"baseline), whole lint {compile_cpu + cpu[i]:.1f} s (×{(compile_cpu + cpu[i]) / (compile_cpu + cpu[0]):.2f}); "
              f"{'clean' if reports[i].ok else 'NOT clean'} (goal < 15 s)")


def run():
    from breathless_kit.arm.safety_config import parse_safety_config
    from breathless_kit.safety.controller_limits import controller_quantities, get_safety
    from breathless_kit.safety.governor import Governor
    from breathless_kit.safety.lint import CHUNK, Linter

    seconds = 3600.0 if os.environ.get("BENCH_FULL") else 600.0
    t, q = _motion(seconds)
    lim = dict(power=60, momentum=7, stopping_time=300, stopping_distance=300, tool_speed=800, tool_force=150,
               elbow_speed=800, elbow_force=150)
    tight = parse_safety_config({"safety": {"name": "tight", "normal": lim, "reduced": lim}})

    def lint(safety):
        linter = Linter("stage", safety=safety, hints=False)
        for i in range(0, t.size, CHUNK):
            linter.feed(t[i:i + CHUNK], q[i:i + CHUNK])
        return linter.finish(), linter.controller

    lint("stage")                                   # warm-up: imports, the bounds' constants
    (_, _), base = _timed(lambda: lint(None))
    (rs, cs), stage = _timed(lambda: lint("stage"))
    (rt, ct), tightened = _timed(lambda: lint(tight))
    cfg = get_safety("stage")
    n_full = min(t.size, 500 * 120)                 # the full pass over 2 min, scaled to the hour
    _, full = _timed(lambda: controller_quantities(t[:n_full], q[:n_full], cfg))
    full *= t.size / n_full
    print(f"   {seconds:.0f} s at 500 Hz ({t.size} samples)")
    print(f"   plain kinematic lint (baseline): {base:.2f} s")
    print(f"   + controller checks, stage config: {stage:.2f} s (×{stage / base:.2f} of the baseline; "
          f"exact pass on {cs.exact / max(cs.screened, 1):.1%} of samples; {len(rs.findings)} finding(s))")
    print(f"   + controller checks, tight config: {tightened:.2f} s (×{tightened / base:.2f}; exact pass on "
          f"{ct.exact / max(ct.screened, 1):.1%} of samples; {len(rt.findings)} finding(s))")
    print(f"   full Newton–Euler on every sample (no screen): {full:.2f} s (×{full / base:.2f} of the baseline)")
    n = 2000
    for safety in (None, "stage"):
        g = Governor("stage", q0=q[0], qd0=(q[1] - q[0]) * 500, safety=safety)
        _, s = _timed(lambda: [g.step(q[k]) for k in range(1, n)])
        print(f"   governor per command, safety={safety}: {s / n * 1e6:.0f} µs")
    _workday()
