"""The lint under the controller's safety configuration: the fast path against the exact one,
chunking, the findings' words, the CLI's --safety, planes and the tool cone refused, what
gravity alone asks refused, and the retime / --fix slowing for the controller's limits."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from breathless_kit.arm.safety_config import TOLERANCE, parse_safety_config
from breathless_kit.safety import lint
from breathless_kit.safety.controller_limits import (
    ControllerCheck, check_controller_limits, controller_quantities, get_safety)
from breathless_kit.safety.findings import SafetyError
from breathless_kit.safety.lint import lint_chunks, lint_motif
from breathless_kit.safety.retime import RetimeRefused, retime

LIMITS = dict(power=40, momentum=5.5, stopping_time=300, stopping_distance=300, tool_speed=700, tool_force=150,
              elbow_speed=700, elbow_force=150)
REDUCED = dict(power=30, momentum=4.5, stopping_time=200, stopping_distance=200, tool_speed=500, tool_force=120,
               elbow_speed=500, elbow_force=120)


def tight(**extra):
    """A configuration tight enough that ordinary motion meets it (limits in the pendant's units)."""
    return parse_safety_config({"safety": {"name": "tight", "source": "test", "normal": LIMITS,
                                           "reduced": REDUCED, **extra}}, "tight.yaml")


def swing(amp=0.9, freq=0.2, seconds=6.0, dt=0.002):
    t = np.arange(0.0, seconds, dt)
    q = np.zeros((t.size, 6))
    q[:, 0] = amp * np.sin(2 * np.pi * freq * t)
    q[:, 1], q[:, 2], q[:, 3], q[:, 4] = -1.2, 0.3, -1.5, 1.57
    return t, q


def random_motion(rng, n=3000, dt=0.002, scale=1.0):
    """A smooth random motion of every joint: a few sinusoids each."""
    t = np.arange(n) * dt
    q = np.zeros((n, 6))
    for j in range(6):
        for _ in range(3):
            f = rng.uniform(0.05, 0.8)
            q[:, j] += scale * rng.uniform(0.05, 0.5) / (1 + f) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3))
        q[:, j] += rng.uniform(-1.5, 1.5)
    return t, q


def test_screen_never_clears_a_sample_the_exact_pass_flags():
    """The bounds are upper bounds: wherever the exact quantities pass a limit less its tolerance,
    the screen sent the sample to the exact pass (random motions, payloads, limit sets)."""
    rng = np.random.default_rng(7)
    flagged = 0
    cleared = 0
    for trial in range(8):
        cfg = tight(payload={"mass": float(rng.uniform(0, 5)), "cog": [0.0, 0.0, float(rng.uniform(0, 0.2))]})
        check = ControllerCheck(cfg, "reduced" if trial % 2 else "normal")
        t, q = random_motion(rng, scale=rng.uniform(0.5, 3.0))
        if trial >= 6:    # slow, with one fast burst: most blocks clear whole, a few go sample by sample
            _, slow = random_motion(rng, scale=0.05)
            bump = np.exp(-0.5 * ((t - t[t.size // 2]) / 0.15) ** 2)[:, None]
            q = slow + bump * (q - q[t.size // 2])
        qd = np.gradient(q, t, axis=0, edge_order=2)
        qdd = np.gradient(qd, t, axis=0, edge_order=2)
        got = controller_quantities(t, q, cfg)
        screened = check.screen(qd, qdd)
        over = np.zeros(t.size, dtype=bool)
        for kind, margin in check.margin.items():
            over |= got[kind] > margin
        over |= (np.abs(got["torque"]) > np.array([150, 150, 150, 28, 28, 28])).any(axis=1)
        assert not (over & ~screened).any(), f"trial {trial}: the screen cleared samples over a limit"
        flagged += int(over.sum())
        cleared += int(trial >= 6 and over.any() and (~screened).sum() > t.size // 2)
    assert flagged > 1000   # the motions did reach the limits: the check above had something to check
    assert cleared == 2     # and the bursts: the screen cleared most of their samples, flagged the burst


def test_lint_findings_are_the_exact_spans_in_any_chunking():
    """The lint's controller spans are those of check_controller_limits (all samples, exact), and
    do not depend on where the chunks are cut."""
    cfg = tight()
    t, q = swing()
    exact = check_controller_limits(t, q, cfg)
    assert {s.kind for s in exact} >= {"momentum"}
    for chunk in (t.size, 997, 64):
        rep = lint(t, q, "ur5e", safety=cfg, chunk=chunk, hints=False)
        got = {(f.kind, round(a, 6), round(b, 6)) for f in rep.findings if f.limit_set for a, b, _ in f.spans}
        want = {(s.kind, round(s.t_start, 6), round(s.t_end, 6)) for s in exact if s.kind != "torque"}
        assert got == want, chunk
        mom = next(f for f in rep.findings if f.kind == "momentum")
        assert mom.value == pytest.approx(max(s.value for s in exact if s.kind == "momentum"), rel=1e-9)


def test_finding_names_the_limit_set_value_unit_span_and_fix():
    rep = lint(*swing(), "stage", safety=tight(), limit_set="reduced")
    f = next(f for f in rep.findings if f.kind == "momentum")
    assert f.limit_set == "reduced"
    assert f.limit == pytest.approx(4.5 - TOLERANCE["momentum"])
    line = f.line()
    assert "reduced limit 4.50 kg·m/s less its tolerance 3.00 kg·m/s: 1.50 kg·m/s" in line
    assert f"{f.value:.2f} kg·m/s" in line and " s" in line and "--fit" in line
    assert f.to_dict()["limit_set"] == "reduced" and f.to_dict()["unit"] == "kg·m/s"
    assert "controller" not in rep.summary().splitlines()[0]   # (the header names the profile; clean says both)
    clean = lint(*swing(amp=0.2), "stage", safety=tight())
    assert clean.ok and "controller tight normal" in clean.summary()


def test_the_default_configuration_is_the_kits_stage_file_and_none_turns_it_off():
    t, q = swing()
    assert lint(t, q, "stage").controller == "stage normal"
    assert lint(t, q, "stage", safety=None).controller is None
    assert get_safety("stage").name == "stage"


def test_planes_and_tool_cone_are_refused_not_retimed():
    t, q = swing(amp=0.4)
    # the flange stays below z = 0.5 m; a plane at 0.45 m with the restricted side up: the tool crosses it
    from breathless_kit.arm.ur5e import fk

    z = fk(q)[:, 2, 3]
    cfg = parse_safety_config({"safety": {"name": "tight", "normal": {**LIMITS, "momentum": 25, "power": 300},
                                          "reduced": {**REDUCED, "momentum": 20, "power": 200},
                                          "planes": [{"name": "ceiling", "point": [0, 0, float(z.min()) + 0.01],
                                                      "normal": [0, 0, 1], "restrict": "tool"}]}})
    rep = lint(t, q, "stage", safety=cfg)
    f = next(f for f in rep.findings if f.kind == "plane")
    assert f.links == ("ceiling", "tool") and f.rank == 1
    assert f.value == pytest.approx(float(z.max() - (z.min() + 0.01)), abs=1e-6)   # the worst: the highest point
    assert "slowing cannot fix it" in f.fix and "mm" in f.what
    with pytest.raises(RetimeRefused):
        retime(t, q, "stage", safety=cfg)
    axis_cfg = parse_safety_config({"safety": {"name": "cone", "normal": {**LIMITS, "momentum": 25, "power": 300},
                                               "reduced": {**REDUCED, "momentum": 20, "power": 200},
                                               "tool_orientation": {"axis": [0, 0, -1], "angle": 10}}})
    f = next(f for f in lint(t, q, "stage", safety=axis_cfg).findings if f.kind == "tool_orientation")
    zt = fk(q)[:, :3, 2]
    worst = np.arccos(np.clip(-zt[:, 2], -1, 1)).max()
    assert f.value == pytest.approx(worst, abs=1e-9) and f.limit == pytest.approx(math.radians(7))



def test_a_joint_range_is_refused_not_retimed_both_sides():
    """The configuration's joint position range (base within ±20°, here swung ±0.4 rad ≈ ±22.9°):
    the kit keeps 5° inside it, so the base's samples beyond ±15° are found on each side, the
    worst the swing's peak; a swing inside ±15° passes."""
    t, q = swing(amp=0.4)
    base = {"name": "ranges", "normal": {**LIMITS, "momentum": 25, "power": 300},
            "reduced": {**REDUCED, "momentum": 20, "power": 200}}
    cfg = parse_safety_config({"safety": {**base, "joint_position": [[-20, 20]] + [[-360, 360]] * 5}})
    found = {f.links: f for f in lint(t, q, "stage", safety=cfg).findings if f.kind == "joint_range"}
    assert set(found) == {("above",), ("below",)}
    above, below = found[("above",)], found[("below",)]
    assert above.joint == below.joint == "shoulder_pan"
    assert above.value == pytest.approx(q[:, 0].max()) and above.limit == pytest.approx(math.radians(15))
    assert below.value == pytest.approx(-q[:, 0].min()) and below.limit == pytest.approx(math.radians(15))
    beyond = np.flatnonzero(q[:, 0] > math.radians(15))          # the samples past +15°, counted by hand
    assert sum(int(round((e - s) / 0.002)) + 1 for s, e, _ in above.spans) == beyond.size
    assert "22.9°, above" in above.what and "15.0°" in above.what and "slowing cannot fix it" in above.fix
    assert "-22.9°, below" in below.what
    with pytest.raises(RetimeRefused):
        retime(t, q, "stage", safety=cfg)
    t2, q2 = swing(amp=math.radians(14))
    assert not [f for f in lint(t2, q2, "stage", safety=cfg).findings if f.kind == "joint_range"]

def test_gravity_alone_is_refused_and_names_the_payload():
    """5 kg held 0.6 m out from the flange: wrist_2 must hold more than its rated 28 N·m at rest,
    which no slowing changes (holding_torque, refused); a lighter payload only asks a speed."""
    t = np.arange(0, 2, 0.002)
    q = np.tile([0.0, -1.57, 0.0, 0.0, 0.0, 0.0], (t.size, 1))   # wrist_2 holds 5 kg·0.6 m level: 35 N·m
    q[:, 0] += 0.05 * np.sin(2 * np.pi * 0.5 * t)
    cfg = get_safety("stage").with_payload(5.0, (0.0, 0.0, 0.6))
    rep = lint(t, q, "stage", safety=cfg)
    held = [f for f in rep.findings if f.kind == "holding_torque"]
    assert held and "gravity" in held[0].fix and held[0].limit_set == "rated"
    with pytest.raises(RetimeRefused):
        retime(t, q, "stage", safety=cfg)


def test_retime_slows_what_the_controller_limits_and_says_so():
    cfg = tight()
    t, q = swing()
    t2, q2, info = retime(t, q, "stage", safety=cfg)
    assert info.report.ok
    assert not check_controller_limits(t2, q2, cfg)     # the independent check of the output
    assert any(s.limit.startswith("controller") for s in info.spans), [s.limit for s in info.spans]
    assert "controller momentum" in info.summary()
    assert np.allclose(q2[0], q[0]) and np.allclose(q2[-1], q[-1])   # the same path, later


def test_fix_motif_slows_for_the_controller_and_relints_the_file(tmp_path):
    cfg_file = tmp_path / "tight.yaml"
    cfg_file.write_text("safety:\n  name: tight\n  normal: " + json.dumps(LIMITS) + "\n  reduced: " + json.dumps(REDUCED) + "\n")
    motif = tmp_path / "swing.yaml"
    motif.write_text("name: swing\nduration: 10\njoints:\n  shoulder_pan: {terms: [{amp: 0.9, freq: 0.2}]}\n"
                     "  shoulder_lift: {offset: -1.2}\n  elbow: {offset: 0.3}\n")
    run = [sys.executable, "-m", "breathless_kit.cli", "lint", str(motif), "--safety", str(cfg_file)]
    before = subprocess.run(run, capture_output=True, text=True)
    assert before.returncode == 1 and "momentum" in before.stdout and "normal limit" in before.stdout
    out = tmp_path / "fixed.yaml"
    fixed = subprocess.run(run + ["--fix", "-o", str(out)], capture_output=True, text=True)
    assert fixed.returncode == 0, fixed.stdout + fixed.stderr
    assert "uniform time stretch" in fixed.stdout and "slowed because of momentum" in fixed.stdout
    assert "controller tight (normal)" in fixed.stdout
    from breathless_kit.motion.motif import load_motif

    back = lint_motif(load_motif(out), "stage", safety=str(cfg_file))
    assert back.ok                                   # the file as written passes under the configuration
    bad = subprocess.run(run[:-1] + [str(tmp_path / "none.yaml")], capture_output=True, text=True)
    assert bad.returncode == 2 and "none.yaml" in bad.stderr and "Traceback" not in bad.stderr


def test_stage_default_keeps_the_kit_motifs_clean():
    """The shipped motifs lint clean under the kit's own stage configuration (what `breathless lint` checks)."""
    from breathless_kit.motion.motif import load_motif

    rep = lint_motif(load_motif("motifs/hammering.yaml"), "stage")
    assert rep.ok and rep.controller == "stage normal"


def test_lint_chunks_final_samples_get_a_verdict():
    """The last two samples (whose central differences the next chunk would give) are judged at the end."""
    cfg = tight()
    t, q = swing(seconds=1.25)          # the fastest part at the very end? no: at t = 0 and 2.5 s; cut at its peak
    t = t[:626]
    q = q[:626]
    q = q[::-1].copy()                  # reversed: the peak speed is at the end
    rep = lint_chunks([(t[:300], q[:300]), (t[300:], q[300:])], "ur5e", safety=cfg, hints=False)
    exact = check_controller_limits(t, q, cfg)
    last = max(s.t_end for s in exact)
    assert last == pytest.approx(t[-1])
    assert max(b for f in rep.findings if f.limit_set for _, b, _ in f.spans) == pytest.approx(t[-1])


def test_transition_is_planned_slow_enough_for_the_controller():
    """A long base turn at the profile's pace breaks the tight configuration's momentum; the planner
    slows it until the lint (and the independent check) pass."""
    from breathless_kit.safety.transitions import plan_transition

    a = np.array([-1.5, -1.2, 0.3, -1.5, 1.57, 0.0])
    b = a.copy()
    b[0] = 1.5
    cfg = tight()
    t0, q0 = plan_transition(a, b, "stage", safety=None)
    assert check_controller_limits(t0, q0, cfg)          # the profile's pace alone is too fast for it
    t1, q1 = plan_transition(a, b, "stage", safety=cfg)
    assert not check_controller_limits(t1, q1, cfg)
    assert t1[-1] > t0[-1] and np.allclose(q1[-1], b)


def test_governor_refuses_a_stream_beyond_the_controller_and_passes_what_the_lint_passed():
    from breathless_kit.safety.governor import Governor, GovernorFault

    cfg = tight()
    t, q = swing(amp=1.2, freq=0.15)
    qd0 = np.zeros(6)
    qd0[0] = 1.2 * 2 * np.pi * 0.15
    g = Governor("stage", q0=q[0], qd0=qd0, safety=cfg, limit_set="reduced")
    with pytest.raises(GovernorFault) as e:
        for k in range(1, len(q)):
            g.step(q[k])
    assert e.value.finding.kind == "momentum" and "reduced limit less half its tolerance" in e.value.finding.what
    t2, q2, _ = retime(t, q, "stage", safety=cfg, limit_set="reduced")   # what the lint passes streams through
    g = Governor("stage", q0=q2[0], qd0=(q2[1] - q2[0]) / (t2[1] - t2[0]), safety=cfg, limit_set="reduced")
    for k in range(1, len(q2)):
        g.step(q2[k])
