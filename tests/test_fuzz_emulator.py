"""Nothing moves before a refusal (issue 11 §2), seen from the controller.

The real ur_rtde client drives the controller emulator (another process, JSON-lines
event log). Every usage error of ``play``, ``replay``, ``teach`` and ``show`` against
``ur:HOST`` must end with exit 2 and leave no motion command — and no connection — in
the emulator's log. A valid ``play`` on the same emulator is the control: its servoJ
stream is in the log, so an empty log means "nothing moved", not "nothing logged".
"""
from __future__ import annotations

import pytest

from breathless_kit.robot.emulator.process import start_emulator
from fuzz_support import ROOT, assert_refused, run

pytestmark = pytest.mark.emulator
HOST = "127.0.0.111"
MOTION = {"servoJ", "moveJ", "moveL", "speedJ", "servoL", "servoC", "speedL", "teachMode", "forceMode",
          "jogStart", "moveUntilContact"}


def test_no_motion_command_before_a_usage_error(tmp_path):
    motif = ROOT / "motifs" / "waving.yaml"
    sheet = ROOT / "media" / "show" / "short"
    rec = tmp_path / "rec.txt"
    rec.write_text("".join(f"{k * 0.002:.3f} 3.14159 -1.9 1 -0.65 -1.5708 0\n" for k in range(200)))
    robot = ["--robot", f"ur:{HOST}"]
    refusals = [
        (["play", motif, *robot, "--lookahead", "5"], "--lookahead"),
        (["play", motif, *robot, "--gain", "5"], "--gain"),
        (["play", motif, *robot, "--seconds", "-1"], "--seconds"),
        (["play", motif, *robot, "--stats", "/dev/null/s.json"], "--stats"),
        (["play", motif, *robot, "--profile", "fast"], "profile"),
        (["play", tmp_path / "missing.yaml", *robot], "missing.yaml"),
        (["replay", rec, *robot, "--gain", "5"], "--gain"),
        (["teach", *robot, "--seconds", "1e6", "-o", tmp_path / "r.txt"], "--seconds"),
        (["teach", *robot, "--seconds", "1", "-o", "/dev/null/r.txt"], "/dev/null"),
        (["show", sheet, *robot, "--display", "99999"], "--display"),
        (["show", sheet, *robot, "--osc", "nohostport"], "--osc"),
        (["show", sheet, *robot, "--state", "/dev/null/s.json"], "--state"),
    ]
    with start_emulator(HOST) as emu:
        before = len(emu.events())   # the start-up probe's own connection
        for argv, fragment in refusals:
            assert_refused(run(argv, budget_s=20), fragment)
        events = emu.events()[before:]
        motion = [e for e in events if e.get("kind") == "command" and e.get("name") in MOTION]
        connections = [e for e in events if e.get("kind") in ("connection", "rtde", "script", "dashboard")]
        assert not motion, motion[:3]
        assert not connections, connections[:3]   # refused before connecting at all
        # the control: a valid play on the same emulator is logged as a servoJ stream
        ok = run(["play", motif, *robot, "--seconds", "0.5"], budget_s=60)
        assert ok.code == 0, ok.describe()
        assert len(emu.events(kind="command", name="servoJ")) > 100
