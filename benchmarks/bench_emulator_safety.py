"""The emulated controller's period with a safety configuration enforced.

One in-process :class:`~breathless_kit.robot.emulator.state.Controller` servoing a shoulder_pan
swing, stepped as fast as it goes (CPU time per period): without a configuration (the baseline, measured in the same
run), with the kit's ``stage`` configuration (momentum, power, speeds, torques, the stopping
limits' scaling) and with ``stage`` plus two planes, a tool cone and a joint range (the
geometric limits' slow-down). Figures: µs per period, the ratio against the baseline and the
share of the controller's 2 ms period. Goal: well under the period (≤ 0.5 ms with everything on).
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from breathless_kit.arm import ur5e
from breathless_kit.arm.controller import DT
from breathless_kit.arm.safety_config import Plane, load_safety_config
from breathless_kit.core.ci import shorten
from breathless_kit.robot.emulator.state import Controller


def _per_step(safety, n):
    box = {}
    c = Controller(safety=safety, ft_noise=0.0, clock=lambda: box["c"].time)   # stepped faster than real time:
    box["c"] = c                                                                # its speeds measured on its own clock
    c.mode, c.servo["q"] = "servo", c.q.copy()
    q0 = np.array(ur5e.HOME)
    t0 = time.process_time()            # CPU time: the other processes on a busy machine do not count
    for i in range(n):
        q = q0.copy()
        q[0] += 0.3 * math.sin(2 * math.pi * i / n)
        s = c.servo
        s["ff"], s["fresh"], s["q"] = (q - s["q"]) / DT, True, q
        c.step()
    assert c.safety_mode == 1, "the benchmark's swing must not protective-stop"
    return (time.process_time() - t0) / n


def run():
    n = shorten(3000, 600)
    stage = load_safety_config("stage")
    box = replace(stage, planes=(Plane("back", (-0.5, 0.0, 0.0), (-1.0, 0.0, 0.0), "tool_and_elbow"),
                                 Plane("floor", (0.0, 0.0, 0.0), (0.0, 0.0, -1.0), "tool")),
                  tool_cone=((0.0, 0.0, -1.0), math.radians(60)),
                  joint_position=((-2 * math.pi, 2 * math.pi),) * 5 + ((-math.pi, math.pi),))
    base = _per_step(None, n)
    for name, safety in (("no configuration", None), ("stage", stage), ("stage + planes, cone, range", box)):
        us = (base if safety is None else _per_step(safety, n)) * 1e6
        print(f"   {name:30s} {us:7.1f} µs/period  ×{us / (base * 1e6):5.2f}  {us / (DT * 1e6) * 100:5.1f} % of the period")


if __name__ == "__main__":
    run()
