"""`clean` on stair-stepped recordings that start and end mid-motion."""
import numpy as np
import pytest

from breathless_kit.cli import main
from breathless_kit.motif import load_motif
from breathless_kit.safety import clean, clean_recording, lint
from breathless_kit.safety.clean import distinct_readings
from breathless_kit.trajectory import load_trajectory, save_trajectory


def stair_recording(seed=3, seconds=10.0, motif="wall_painting", offset=7.3, noise=2e-5):
    """What a slow reader records: the controller's 500 Hz path (plus encoder noise),
    each reading repeated 3–4 samples, timestamps of the controller, mid-motion."""
    rng = np.random.default_rng(seed)
    m = load_motif(f"motifs/{motif}.yaml")
    tc = 3000.0 + np.arange(int(seconds * 500)) * 0.002
    truth = m.positions(tc - 3000.0 + offset)
    qc = truth + rng.normal(0, noise, truth.shape)
    idx, i = [], 0
    while len(idx) < tc.size:
        k = int(rng.integers(3, 5))
        idx += [i] * k
        i += k
    idx = np.minimum(np.array(idx[: tc.size]), tc.size - 1)
    return tc, qc[idx], truth


def test_raw_recording_fails_and_cleaned_passes():
    t, q, truth = stair_recording()
    raw = lint(t, q, recording=True)
    assert {"stale_samples", "jerk"} <= raw.kinds()
    assert "breathless clean" in next(f for f in raw.findings if f.kind == "stale_samples").hint
    (tc, qc), info = clean(t, q)
    r = lint(tc, qc)
    assert r.ok, r.summary()
    assert np.allclose(np.diff(tc), 0.002)
    assert info.readings < t.size / 3 + 1
    assert info.deviation <= 0.02


def test_within_the_stated_deviation_of_the_recorded_path():
    t, q, truth = stair_recording(seed=5, motif="stirring", offset=2.0)
    (tc, qc), info = clean(t, q, max_deviation=0.01)
    tk, qk = distinct_readings(t, q)
    # the cleaned path, aligned by the ramp-in, at the readings' times
    shift = info.ramp_in - (tk[0] - t[0])
    on = np.column_stack([np.interp(tk - t[0] + shift, tc, qc[:, j]) for j in range(6)])
    assert np.abs(on - qk).max() <= 0.01
    assert np.abs(on - qk).max() == pytest.approx(info.deviation, abs=1e-3)


def test_both_ends_at_rest():
    t, q, _ = stair_recording(seed=9, motif="hammering", offset=1.0)
    v_raw = (q[8] - q[0]) / (t[8] - t[0])
    assert np.abs(v_raw).max() > 0.1  # the recording starts moving
    tc, qc = clean_recording(t, q)
    v = np.diff(qc, axis=0) / 0.002
    assert np.abs(v[0]).max() < 1e-3 and np.abs(v[-1]).max() < 1e-3
    assert lint(tc, qc, start=qc[0]).ok  # startable from rest at its first pose


def test_distinct_readings_keeps_first_of_each_run():
    t = np.arange(8) * 0.002
    q = np.repeat(np.arange(2)[:, None], 4, axis=0) * np.ones((1, 6))
    tk, qk = distinct_readings(t, q)
    np.testing.assert_array_equal(tk, [0.0, 0.008])
    np.testing.assert_array_equal(qk[:, 0], [0, 1])


def test_cli_clean(tmp_path, capsys):
    t, q, _ = stair_recording(seconds=4.0)
    rec = tmp_path / "rec.txt"
    save_trajectory(rec, t, q)
    out = tmp_path / "clean.csv"
    assert main(["clean", str(rec), "-o", str(out)]) == 0
    assert "clean" in capsys.readouterr().out
    tc, qc = load_trajectory(out)
    assert lint(tc, qc).ok
    assert main(["lint", str(rec)]) == 1
    assert main(["clean", str(rec), "-o", str(tmp_path / "x.csv"), "--max-deviation", "0.5"]) == 2
    short = tmp_path / "short.txt"
    save_trajectory(short, t[:3], q[:3])
    assert main(["clean", str(short), "-o", str(out)]) == 2
