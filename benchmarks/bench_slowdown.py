"""The lint's slow-down before the geometric limits (issue 22): what it costs.

Ten minutes (``BENCH_FULL=1``: an hour) of the dance phrase of ``bench_controller_limits`` at
500 Hz, linted in chunks as ``breathless lint`` does, under the kit's ``stage`` configuration (the
baseline, measured in the same run: no planes, cone or ranges, so neither the geometric check nor
its slow-down runs) and under the same configuration with a tool-and-elbow plane, a tool plane, a
tool cone and a joint range — far enough that the phrase meets none of them, the cost of looking.
The geometric limits without the slow-down check are measured too (``Linter._slowdown`` turned
off), and the runs alternate (three rounds, the best of each kept) so a burst of load elsewhere
falls on all alike. Figures: seconds and ratios; and what the screen saves
(:func:`breathless_kit.safety.approach.approach`'s exact rates on every sample)."""
from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np


def run():
    from benchmarks.bench_controller_limits import _motion
    from breathless_kit.arm.safety_config import Plane
    from breathless_kit.safety.approach import approach
    from breathless_kit.safety.controller_limits import get_safety
    from breathless_kit.safety.lint import CHUNK, Linter

    seconds = 3600.0 if os.environ.get("BENCH_FULL") else 600.0
    t, q = _motion(seconds)
    stage = get_safety("stage")
    walled = dataclasses.replace(
        stage, name="stage + geometry",
        planes=(Plane("back", (-1.5, 0.0, 0.0), (-1.0, 0.0, 0.0), "tool_and_elbow"),
                Plane("ceiling", (0.0, 0.0, 1.6), (0.0, 0.0, 1.0), "tool")),
        tool_cone=((0.0, 0.0, -1.0), math.radians(175)),
        joint_position=((-2 * math.pi, 2 * math.pi),) * 5 + ((-math.radians(355), math.radians(355)),))

    def lint(safety):
        linter = Linter("stage", safety=safety, hints=False)
        for i in range(0, t.size, CHUNK):
            linter.feed(t[i:i + CHUNK], q[i:i + CHUNK])
        return linter.finish()

    def timed(fn):
        t0 = time.perf_counter()
        out = fn()
        return out, time.perf_counter() - t0

    def plain(self, *args, **kwargs):               # the geometric limits alone, no slow-down check
        return None

    def lint_without(safety):
        keep = Linter._slowdown
        Linter._slowdown = plain
        try:
            return lint(safety)
        finally:
            Linter._slowdown = keep

    lint(walled)                                     # warm-up: imports, the bounds' constants
    base = geo = slow = math.inf
    for _ in range(3):                               # alternating, the best of three each
        rb, s = timed(lambda: lint(stage))
        base = min(base, s)
        _, s = timed(lambda: lint_without(walled))
        geo = min(geo, s)
        rs, s = timed(lambda: lint(walled))
        slow = min(slow, s)

    def unscreened():
        n = 0
        for i in range(0, t.size, CHUNK):
            tt, qq = t[i:i + CHUNK], q[i:i + CHUNK]
            n += len(approach(qq, np.gradient(qq, tt, axis=0, edge_order=2), walled))
        return n

    _, exact = timed(unscreened)
    print(f"   {seconds:.0f} s at 500 Hz ({t.size} samples)")
    print(f"   lint under stage (baseline): {base:.2f} s ({len(rb.findings)} finding(s))")
    print(f"   + two planes, a cone, a joint range, without the slow-down check: {geo:.2f} s (×{geo / base:.2f})")
    print(f"   + the slow-down check: {slow:.2f} s (×{slow / base:.2f} of the baseline, ×{slow / geo:.2f} of the "
          f"geometry alone; {len(rs.findings)} finding(s))")
    print(f"   its exact rates on every sample, unscreened (what the screen saves): {exact:.2f} s "
          f"(×{exact / base:.2f} of the baseline)")
