"""What the lint passes under a controller configuration streams through the emulator configured
the same way (``--safety``) with no protective stop; what it refuses for one of the controller's
limits, far enough past it, makes the emulated controller stop — through the real ur_rtde client.

Generated motions: a shoulder_pan swing from HOME, rest to rest, its speed a raised cosine of a
generated peak, and a generated elbow bend (the arm's reach, so the tool's speed per rad/s).
Under a configuration with a 60 mm/s tool speed limit (the kit keeps 50 mm/s of tolerance, so it
allows itself 10 mm/s), each is linted; lint-clean ones must stream without a stop, and ones
whose tool speed is over five times the controller's own limit (so that a busy machine that
streams them at a fifth of their speed still crosses it) must be stopped. The band between —
refused by the lint, not yet over the controller's limit — is the margin the lint keeps:
measured, it is the controller's tolerance itself, 50 mm/s of the 60 (the lint passes swings up
to 10 mm/s at the tool; the emulator, measuring the real arm over 20 ms windows, stops those
above 60 mm/s). The test prints the figures of every example. Lean in ``make test`` (the two
explicit examples and two generated); ``BREATHLESS_FUZZ=long`` generates 30.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from breathless_kit.arm import ur5e
from breathless_kit.arm.safety_config import load_safety_config
from breathless_kit.robot import ProtectiveStop, connect
from breathless_kit.robot.emulator.process import start_emulator
from breathless_kit.safety import lint
from breathless_kit.safety.controller_limits import controller_quantities
from fuzz_support import LONG

pytestmark = pytest.mark.emulator

CONFIG = """safety:
  name: tool 60 mm/s
  normal:  {power: 300, momentum: 25, stopping_time: 400, stopping_distance: 500,
            tool_speed: 60, tool_force: 150, elbow_speed: 1500, elbow_force: 150}
  reduced: {power: 200, momentum: 10, stopping_time: 300, stopping_distance: 300,
            tool_speed: 60, tool_force: 120, elbow_speed: 750, elbow_force: 120}
"""


def swing(peak, elbow, seconds=2.0, rate=500.0):
    t = np.arange(int(seconds * rate) + 1) / rate
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 2] = elbow
    q[:, 0] += peak * (t - seconds / (2 * np.pi) * np.sin(2 * np.pi * t / seconds)) / 2
    return t, q


@pytest.fixture(scope="module")
def emulator(tmp_path_factory):
    path = tmp_path_factory.mktemp("safety") / "tool60.yaml"
    path.write_text(CONFIG)
    with start_emulator("127.0.0.160", safety=path) as emu:
        yield emu, load_safety_config(path), path


def test_the_lint_passes_only_what_the_controller_lets_through(emulator):
    emu, config, _ = emulator
    seen = []

    @settings(max_examples=30 if LONG else 2, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(peak=st.floats(0.005, 1.2), elbow=st.floats(0.6, 2.2))
    @example(peak=0.02, elbow=ur5e.HOME[2])     # passes: ~7 mm/s at the tool
    @example(peak=1.0, elbow=0.8)               # far over: the controller stops it
    def one(peak, elbow):
        t, q = swing(peak, elbow)
        tool = float(controller_quantities(t, q, config)["tool_speed"].max())
        rep = lint(t, q, "stage", safety=config, hints=False)
        refused = {f.kind for f in rep.findings if f.limit_set}
        if not refused:
            verdict = "passed"
        elif tool > 5 * config.normal.tool_speed:
            verdict = "refused, far over"
        else:
            seen.append((peak, elbow, tool, "refused, within the band the lint keeps"))
            return                            # not streamed: the controller may or may not stop it
        assert rep.ok or verdict != "passed"
        emu.clear()
        robot = connect(f"ur:{emu.host}")
        try:
            before = len(emu.events("fault", "protective_stop"))
            robot.move_to_start(t, q)
            if verdict == "passed":
                robot.play(t, q)
                assert len(emu.events("fault", "protective_stop")) == before, (peak, elbow, tool)
            else:
                with pytest.raises(ProtectiveStop):
                    robot.play(t, q)
                stops = emu.events("fault", "protective_stop")[before:]
                assert stops and "tool speed" in stops[-1]["args"]["reason"]
                robot.recover()               # the operator's unlock, before the next example
        finally:
            robot.close()
        seen.append((peak, elbow, tool, verdict))

    one()
    for peak, elbow, tool, verdict in seen:
        print(f"peak {peak:.3f} rad/s, elbow {elbow:.2f} rad: tool {tool * 1000:.1f} mm/s — {verdict}")
    passed = [tool for _, _, tool, v in seen if v == "passed"]
    stopped = [tool for _, _, tool, v in seen if v == "refused, far over"]
    assert passed and stopped
    margin = config.normal.tool_speed - config.normal.margin("tool_speed")
    print(f"the lint keeps {margin * 1000:.0f} mm/s of the {config.normal.tool_speed * 1000:.0f} mm/s limit: "
          f"fastest passed {max(passed) * 1000:.1f} mm/s, slowest stopped {min(stopped) * 1000:.1f} mm/s")
    assert max(passed) <= config.normal.margin("tool_speed") + 1e-9
