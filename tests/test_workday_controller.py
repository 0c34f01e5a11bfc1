"""The 8-hour sample show under the kit's default controller configuration (``stage``): its three
fastest cues, as the show plays them, stream through the emulator configured the same way
(``--safety stage``) with no protective stop — the real ur_rtde client, the robot's own lint and
governor. (The whole show's lint under the configuration is ``breathless lint media/show/workday``,
clean; its ``rehearse --fast`` passes.)"""
from __future__ import annotations

import numpy as np
import pytest

from breathless_kit.arm.controller import RATE
from breathless_kit.robot import connect
from breathless_kit.robot.emulator.process import start_emulator
from breathless_kit.safety import lint
from breathless_kit.safety.controller_limits import controller_quantities, get_safety
from breathless_kit.safety.retime import stop_along_path
from breathless_kit.show.compile import compile_show, load_sheet

pytestmark = pytest.mark.emulator

WINDOW = 3.0
"""Seconds of each cue streamed: from 1 s before its fastest moment, brought to rest at the end."""


def fastest_cues(show, n=3):
    """``[(label, t, q)]``: the ``n`` cues (distinct motifs) whose bodies reach the highest tool speed
    (ranked on joint speeds at 50 Hz, then measured at 500 Hz around their fastest moment)."""
    ranked = []
    for plan in show.plans:
        if plan.cue.material.loaded is None or plan.body_duration < WINDOW:
            continue
        tt = np.arange(0.0, plan.body_duration, 0.02)
        w = np.abs(np.diff(plan.body(tt), axis=0)).max(axis=1) / 0.02
        k = int(np.argmax(w))
        ranked.append((float(w[k]), plan, float(tt[k])))
    ranked.sort(key=lambda x: -x[0])
    out, motifs = [], set()
    for _, plan, t_fast in ranked:
        name = plan.cue.material.motif
        if name in motifs:
            continue
        motifs.add(name)
        t0 = min(max(t_fast - 1.0, 0.0), plan.body_duration - WINDOW)
        t = np.arange(int(WINDOW * RATE) + 1) / RATE
        q = stop_along_path(plan.body(t0 + t), t.size)
        out.append((f"cue {plan.cue.label} ({name}) at {t0:.1f} s", t, q))
        if len(out) == n:
            break
    return out


def test_the_fastest_workday_cues_raise_no_protective_stop():
    show = compile_show(load_sheet("media/show/workday"))
    cues = fastest_cues(show)
    assert len(cues) == 3
    cfg = get_safety("stage")
    for label, t, q in cues:
        rep = lint(t, q, "stage", safety=cfg, hints=False)
        assert rep.ok, (label, rep.summary())
        got = controller_quantities(t, q, cfg)
        print(f"{label}: tool {got['tool_speed'].max():.2f} m/s, momentum {got['momentum'].max():.1f} kg·m/s, "
              f"power {got['power'].max():.0f} W, stopping distance {got['stopping_distance'].max() * 1000:.0f} mm")
    with start_emulator("127.0.0.161", safety="stage") as emu:
        robot = connect(f"ur:{emu.host}")
        try:
            for label, t, q in cues:
                robot.move_to_start(t, q)
                robot.play(t, q)
                assert not emu.events("fault", "protective_stop"), label
        finally:
            robot.close()
        assert not emu.events("fault", "protective_stop")
