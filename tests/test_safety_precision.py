"""Verdicts that hold for the file as written: derivatives within the file's own precision.

A trajectory written with 6 decimals carries rounding of ±0.5e-6 rad; its sample-to-sample
third difference over 2 ms is then up to 4e-6 / (2 ms)³ = 500 rad/s³ of pure noise. The lint
(and retime, so `play --fit`) must judge the motion, not the rounding: the same verdict, the
same findings and the same factors (±2 %) as the full-precision twin — checked here against the
closed form of a sinusoid's jerk, A·(2πf)³, and through the command line on the files themselves.
"""
import json
import re

import numpy as np
import pytest

from breathless_kit.cli import main
from breathless_kit.safety.lint import file_precision, lint, stencils
from breathless_kit.safety.retime import retime
from breathless_kit.motion.trajectory import CSV_HEADER, save_trajectory

POSE = np.array([np.pi, -1.7, 1.5, -1.5, -np.pi / 2, 0.0])


def sines(ratio, rate=500.0, seconds=4.0):
    """Elbow at 2 Hz and wrist_1 at 2.5 Hz, each with peak jerk ``ratio`` × its stage limit
    (40 and 80 rad/s³): A = ratio · limit / (2πf)³."""
    t = np.arange(int(seconds * rate) + 1) / rate
    q = np.tile(POSE, (t.size, 1))
    for j, f, lim in ((2, 2.0, 40.0), (3, 2.5, 80.0)):
        q[:, j] += ratio * lim / (2 * np.pi * f) ** 3 * np.sin(2 * np.pi * f * t)
    return t, q


def write_decimals(path, t, q, decimals=6):
    """The file a spreadsheet or a script writes: every number with ``decimals`` decimals."""
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", fmt=f"%.{decimals}f", header=CSV_HEADER,
               comments="")
    return path


def cli_lint(path, capsys):
    code = main(["lint", str(path), "--json"])
    return code, json.loads(capsys.readouterr().out)["files"][0]


def test_the_precision_is_read_from_the_numbers():
    t, q = sines(1.0)
    assert file_precision(np.round(q, 6)) == 1e-6
    assert file_precision(np.round(q, 5)) == 1e-5
    assert file_precision(np.round(q, 3)) == 0.0        # coarser than rounding allowed for
    assert file_precision(q) == 0.0                      # full precision
    assert file_precision(np.zeros((100, 6))) == 0.0     # a still pose at whole numbers tells nothing
    q32 = q.astype(np.float32).astype(float)
    assert 0 < file_precision(q32) <= float(np.spacing(np.float32(np.pi)))
    # 6 decimals at 500 Hz: velocity sample to sample, acceleration over 4 steps, jerk over 11
    assert [m for m, _ in stencils(1e-6, 0.002, "stage")] == [1, 4, 11]
    assert stencils(0.0, 0.002, "stage") == [(1, 0.0)] * 3


def test_a_6_decimal_file_of_a_passing_motion_passes(tmp_path, capsys):
    t, q = sines(0.97)
    full = save_trajectory(tmp_path / "full.csv", t, q)
    six = write_decimals(tmp_path / "six.csv", t, q)
    assert cli_lint(full, capsys)[0] == 0
    code, entry = cli_lint(six, capsys)
    assert code == 0, entry
    # the rounding is really there: judged sample to sample, the same numbers fail on jerk
    raw = lint(t, np.round(q, 6), precision=0)
    assert "jerk" in raw.kinds() and max(f.value for f in raw.findings if f.kind == "jerk") > 100


def test_a_6_decimal_file_truly_over_fails_by_the_same_factor(tmp_path, capsys):
    t, q = sines(1.5)
    code_full, full = cli_lint(save_trajectory(tmp_path / "full.csv", t, q), capsys)
    code_six, six = cli_lint(write_decimals(tmp_path / "six.csv", t, q), capsys)
    assert code_full == code_six == 1

    def worst(entry):
        out = {}
        for f in entry["violations"]:
            key = (f["kind"], f["joint"])
            out[key] = max(out.get(key, 0.0), f["value"] / f["limit"])
        return out

    wf, ws = worst(full), worst(six)
    assert set(wf) == set(ws) and ("jerk", "elbow") in ws and ("jerk", "wrist_1") in ws
    for key in wf:
        assert ws[key] == pytest.approx(wf[key], rel=0.02), key
    # and the jerk is the closed form's: A·(2πf)³ = 1.5 × the limit
    assert ws[("jerk", "elbow")] == pytest.approx(1.5, rel=0.02)
    assert ws[("jerk", "wrist_1")] == pytest.approx(1.5, rel=0.02)
    assert len(six["violations"]) == len(full["violations"])


def test_chunks_and_uneven_rates_do_not_change_the_verdict():
    t, q = sines(1.5, seconds=3.0)
    q6 = np.round(q, 6)
    whole = lint(t, q6)
    for chunk in (50, 257, 1000):
        part = lint(t, q6, chunk=chunk)
        assert [(f.kind, f.joint) for f in part.findings] == [(f.kind, f.joint) for f in whole.findings]
        assert max(f.value for f in part.findings) == pytest.approx(max(f.value for f in whole.findings))
    # 300 Hz written at 6 decimals: the times' own rounding makes the steps differ by 1e-6 s
    t3, q3 = sines(0.97, rate=300.0)
    assert np.ptp(np.diff(np.round(t3, 6))) > 0
    assert lint(np.round(t3, 6), np.round(q3, 6)).ok
    assert not lint(np.round(t3, 6), np.round(sines(1.5, rate=300.0)[1], 6)).ok


def test_retime_stretches_the_motion_not_the_rounding():
    t, q = sines(1.5)
    _, _, full = retime(t, q)
    _, _, six = retime(t, np.round(q, 6))
    _, _, raw = retime(t, np.round(q, 6), precision=0)
    assert full.report.ok and six.report.ok
    assert six.stretch == pytest.approx(full.stretch, rel=0.02)
    assert raw.stretch > 1.2 * full.stretch            # what it did before: the noise retimed as jerk


def test_play_fit_of_a_6_decimal_file_slows_it_as_its_twin(tmp_path, capsys):
    t, q = sines(1.5, seconds=2.0)
    six = write_decimals(tmp_path / "six.csv", t, q)
    assert main(["play", str(six), "--robot", "sim", "--fit"]) == 0
    printed = capsys.readouterr().out
    _, _, full = retime(t, q)
    said = float(re.search(r"stretch ×([0-9.]+)", printed).group(1))
    assert said == pytest.approx(full.stretch, rel=0.02), printed


def test_only_rounding_is_allowed_for_not_coarse_steps_or_still_poses():
    t, q = sines(1.5)
    # a still pose written with one decimal followed by motion: the motion is judged exactly
    still = np.tile(np.round(POSE, 1), (2000, 1))
    tt = np.arange(2000 + t.size) / 500.0
    qq = np.vstack([still, q - q[0] + still[-1]])
    assert file_precision(still) == 0.0
    exact = lint(tt, qq, precision=0)
    assert [(f.kind, f.joint) for f in lint(tt, qq).findings] == [(f.kind, f.joint) for f in exact.findings]
    # 3 decimals is coarser than any rounding allowed for: judged sample to sample, as it would be sent
    q3 = np.round(q, 3)
    assert file_precision(q3) == 0.0
    assert len(lint(t, q3).findings) == len(lint(t, q3, precision=0).findings)
    # jittered stamps are not taken for rounded ones: the poses of a uniform clock stamped with
    # ±30 µs of jitter are an uneven motion as written (taken as uniform they would pass)
    qj = np.round(sines(0.97)[1], 6)
    assert lint(np.round(t, 6), qj).ok
    tj = np.round(t + np.random.default_rng(1).uniform(-3e-5, 3e-5, t.size), 6)
    assert not lint(tj, qj).ok


def _govern(q, dt=0.002, block=10):
    """Stream ``q`` through a fresh governor in blocks as the real-time loops do; the refused command or None."""
    from breathless_kit.safety import Governor, GovernorFault

    qd0 = (q[1] - q[0]) / dt
    gov = Governor("stage", q0=q[0], dt=dt, qd0=qd0, qdd0=np.zeros(6))
    try:
        for i in range(1, q.shape[0], block):
            gov.check_chunk(q[i:i + block])
    except GovernorFault as e:
        return e
    return None


def test_the_governor_sees_the_motion_of_a_rounded_stream_not_its_rounding(monkeypatch):
    from breathless_kit.safety import governor

    t = np.arange(0, 4.0, 0.002)
    q = np.tile(POSE, (t.size, 1))
    ratio = 0.97          # the elbow's acceleration peaks at 0.97 of its 4 rad/s²: A·(2πf)² at 1.5 Hz
    q[:, 2] += ratio * 4.0 / (2 * np.pi * 1.5) ** 2 * np.cos(2 * np.pi * 1.5 * t)
    q[:, 2] -= q[0, 2] - POSE[2]
    assert _govern(q) is None                       # full precision: passes
    assert _govern(np.round(q, 6)) is None          # 6 decimals: passes too
    monkeypatch.setattr(governor, "MAX_PRECISION", 0.0)   # judged sample to sample, as before
    refused = _govern(np.round(q, 6))
    assert refused is not None and refused.finding.kind == "acceleration"
    monkeypatch.undo()
    over = np.tile(POSE, (t.size, 1))
    over[:, 2] += 1.1 * 4.0 / (2 * np.pi * 1.5) ** 2 * np.cos(2 * np.pi * 1.5 * t)
    over[:, 2] -= over[0, 2] - POSE[2]
    fault = _govern(np.round(over, 6))             # truly over: still refused, on its acceleration
    assert fault is not None and fault.finding.kind == "acceleration"
    assert 4.0 < fault.finding.value < 4.0 * 1.05   # refused as it crosses the limit (±a step, ±rounding)


def test_clean_of_a_6_decimal_recording_is_clean_of_its_twin(tmp_path, capsys):
    t, q = sines(1.5, seconds=3.0)
    full = save_trajectory(tmp_path / "full.csv", t, q)
    six = write_decimals(tmp_path / "six.csv", t, q)
    said = []
    for src in (full, six):
        assert main(["clean", str(src), "-o", str(tmp_path / f"clean_{src.stem}.csv")]) == 0
        said.append(re.search(r"stretch ×([0-9.]+)", capsys.readouterr().out))
    if said[0] is None:
        assert said[1] is None          # neither needed slowing after smoothing
    else:
        assert float(said[1].group(1)) == pytest.approx(float(said[0].group(1)), rel=0.02)


def test_late_in_a_long_show_the_verdict_is_the_one_at_its_start():
    """Hour 8 of a show: times computed as start + i/500 carry float rounding of a few ulps
    (3.6e-12 s at 28 800 s, 2e-9 of a step), more than equal steps allow; they still come from a
    uniform clock, judged so (faster), with the findings and values of the same motion at t = 0."""
    from breathless_kit.safety.lint import _uniform_step

    t, q = sines(1.5)
    late = 28_800.0 + np.arange(t.size) / 500.0
    steps = np.diff(late)
    assert np.ptp(steps) > 1e-9 * 0.002                     # unequal steps, by rounding alone
    assert _uniform_step(late) == pytest.approx(0.002, rel=1e-9)
    early, later = lint(t, q), lint(late, q)
    assert not early.ok and [(f.kind, f.joint) for f in later.findings] == [(f.kind, f.joint) for f in early.findings]
    for a, b in zip(early.findings, later.findings):
        assert b.value == pytest.approx(a.value, rel=1e-6)
    # stamps jittered by 1 µs are not a uniform clock: judged step by step, as before
    jitter = late + np.random.default_rng(0).uniform(-1e-6, 1e-6, late.size)
    assert _uniform_step(jitter) is None
