"""What the lint passes under a controller configuration streams through the emulator configured
the same way (``--safety``) with no protective stop; what it refuses for one of the controller's
limits, far enough past it, makes the emulated controller stop — through the real ur_rtde client.

Generated motions: a shoulder_pan swing out from HOME and back, rest to rest, of a generated peak
speed, direction and length (each starts where the last ended; after a stop the arm creeps home).
Under a configuration with a 60 mm/s tool speed limit (the kit keeps 50 mm/s of tolerance, so it
allows itself 10 mm/s), each is linted; lint-clean ones must stream without a stop, and ones
whose tool speed is over five times the controller's own limit (so that a busy machine that
streams them at a fifth of their speed still crosses it) must be stopped. The band between —
refused by the lint, not yet over the controller's limit — is the margin the lint keeps:
measured, it is the controller's tolerance itself, 50 mm/s of the 60 (the lint passes swings up
to 10 mm/s at the tool; the emulator, measuring the real arm over 20 ms windows, stops those
above 60 mm/s). The test prints the figures of every example. Lean in ``make test`` (the two
explicit examples and one generated); ``BREATHLESS_FUZZ=long`` generates 30.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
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


def swing(peak, seconds, rate=500.0):
    """shoulder_pan out from HOME and back, rest to rest, its speed peaking at ``peak`` rad/s (signed)."""
    t = np.arange(int(seconds * rate) + 1) / rate
    q = np.tile(ur5e.HOME, (t.size, 1))
    q[:, 0] += peak * seconds / np.pi * (1 - np.cos(2 * np.pi * t / seconds)) / 2
    return t, q


def creep_home(robot):
    """Back to HOME at under 4 mm/s of tool speed, when the arm is not there (after a stop mid-swing;
    before every swing, which starts at HOME): the transition the robot would plan at the stage
    profile's pace is itself far over a 60 mm/s limit."""
    q0 = np.asarray(robot.state().q, dtype=float)
    d = float(np.abs(ur5e.HOME - q0).max())
    if d < 1e-5:
        return
    seconds = max(1.0, d * np.pi / 2 / 0.004)
    t = np.arange(int(seconds * 500) + 1) / 500.0
    s = (1 - np.cos(np.pi * t / seconds)) / 2
    robot.play(t, q0 + s[:, None] * (ur5e.HOME - q0))


@pytest.fixture(scope="module")
def emulator(tmp_path_factory):
    path = tmp_path_factory.mktemp("safety") / "tool60.yaml"
    path.write_text(CONFIG)
    with start_emulator("127.0.0.160", safety=path) as emu:
        yield emu, load_safety_config(path), path


def test_the_lint_passes_only_what_the_controller_lets_through(emulator):
    emu, config, _ = emulator
    seen = []

    @settings(max_examples=30 if LONG else 1, deadline=None, derandomize=True,
              phases=(Phase.explicit, Phase.generate), suppress_health_check=list(HealthCheck))
    @given(peak=st.floats(0.005, 1.2), sign=st.sampled_from([1.0, -1.0]), seconds=st.floats(1.5, 2.5))
    @example(peak=0.01, sign=1.0, seconds=2.0)     # passes: ~7 mm/s at the tool
    @example(peak=1.0, sign=-1.0, seconds=2.0)     # far over: the controller stops it
    def one(peak, sign, seconds):
        t, q = swing(sign * peak, seconds)
        tool = float(controller_quantities(t, q, config)["tool_speed"].max())
        rep = lint(t, q, "stage", safety=config, hints=False)
        refused = {f.kind for f in rep.findings if f.limit_set}
        if not refused:
            verdict = "passed"
        elif tool > 5 * config.normal.tool_speed:
            verdict = "refused, far over"
        else:
            seen.append((peak, seconds, tool, "refused, within the band the lint keeps"))
            return                            # not streamed: the controller may or may not stop it
        assert rep.ok or verdict != "passed"
        robot = connect(f"ur:{emu.host}")
        try:
            creep_home(robot)
            before = len(emu.events("fault", "protective_stop"))
            if verdict == "passed":
                robot.play(t, q)
                assert len(emu.events("fault", "protective_stop")) == before, (peak, seconds, tool)
            else:
                with pytest.raises(ProtectiveStop):
                    robot.play(t, q)
                stops = emu.events("fault", "protective_stop")[before:]
                assert stops and "tool speed" in stops[-1]["args"]["reason"]
                robot.recover()               # the operator's unlock, then back home slowly
                creep_home(robot)
                assert len(emu.events("fault", "protective_stop")) == before + len(stops)
        finally:
            robot.close()
        seen.append((peak, seconds, tool, verdict))

    one()
    for peak, seconds, tool, verdict in seen:
        print(f"peak {peak:.3f} rad/s over {seconds:.2f} s: tool {tool * 1000:.1f} mm/s — {verdict}")
    passed = [tool for _, _, tool, v in seen if v == "passed"]
    stopped = [tool for _, _, tool, v in seen if v == "refused, far over"]
    assert passed and stopped
    margin = config.normal.tool_speed - config.normal.margin("tool_speed")
    print(f"the lint keeps {margin * 1000:.0f} mm/s of the {config.normal.tool_speed * 1000:.0f} mm/s limit: "
          f"fastest passed {max(passed) * 1000:.1f} mm/s, slowest stopped {min(stopped) * 1000:.1f} mm/s")
    assert max(passed) <= config.normal.margin("tool_speed") + 1e-9
