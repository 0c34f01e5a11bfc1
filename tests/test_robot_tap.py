"""The tap detector: a loop re-implementation, closed-form crossings, bumps vs pushes."""
import json
import math

import numpy as np
import pytest

from breathless_kit.cli import main
from breathless_kit.robot.tap import TapDetector, bump_profile, detect_tap, push_profile, tap_signal

RATE = 500.0


def naive_average(f, window):
    base = f[:window].mean(axis=0)
    out = []
    for i in range(len(f)):
        if i < window - 1:
            out.append(math.nan)
            continue
        mags = [math.sqrt(sum((f[k][j] - base[j]) ** 2 for j in range(3))) for k in range(i - window + 1, i + 1)]
        out.append(sum(mags) / window)
    return np.array(out)


def scene(seconds=4.0, seed=1, pushes=(), bumps=(), noise=0.8):
    rng = np.random.default_rng(seed)
    t = np.arange(0, seconds, 1 / RATE)
    f = rng.normal(0, noise, (t.size, 3)) + np.array([1.5, -2.0, 4.0])
    for at in pushes:
        f[:, 0] += push_profile(t, at)
    for at, peak in bumps:
        f[:, 1] += bump_profile(t, at, peak=peak)
    return t, f


def test_moving_average_matches_a_plain_loop():
    _, f = scene(1.0, pushes=[0.5], bumps=[(0.2, 70.0)])
    np.testing.assert_allclose(tap_signal(f, 10), naive_average(f, 10), equal_nan=True, atol=1e-9)
    np.testing.assert_allclose(tap_signal(f, 4), naive_average(f, 4), equal_nan=True, atol=1e-9)


def test_step_force_fires_where_the_average_first_exceeds_the_threshold():
    # no noise: magnitudes are 0 before sample k and F after, so the average at i >= k is
    # (i − k + 1)·F / window; it first exceeds T at i = k + floor(T·window / F)
    for force, window, threshold in [(50.0, 10, 20.0), (25.0, 10, 20.0), (30.0, 5, 12.0)]:
        f = np.zeros((400, 3))
        k = 200
        f[k:, 2] = force
        expected = k + math.floor(threshold * window / force)
        assert detect_tap(f, window, threshold) == expected
    f = np.zeros((400, 3))
    f[200:, 2] = 19.9
    assert detect_tap(f) is None


def test_bumps_are_ignored_and_the_push_is_found_within_25_ms():
    bumps = [(0.7, 60.0), (1.3, 80.0), (2.1, 60.0)]
    t, f = scene(4.0, bumps=bumps)
    assert detect_tap(f) is None
    onset = 2.8
    t, f = scene(4.0, bumps=bumps, pushes=[onset])
    i = detect_tap(f)
    assert i is not None
    latency = t[i] - onset
    assert 0 <= latency <= 0.025


def test_online_detector_agrees_with_the_array_version():
    t, f = scene(3.0, seed=4, bumps=[(0.9, 70.0)], pushes=[2.2])
    det = TapDetector(10, 20.0)
    fired = next(i for i, fk in enumerate(f) if det.update(fk))
    assert fired == detect_tap(f)
    assert det.average == pytest.approx(tap_signal(f)[fired])


def test_cli_detect_tap(tmp_path, capsys):
    t, f = scene(3.0, bumps=[(0.5, 60.0)], pushes=[2.0])
    path = tmp_path / "forces.csv"
    np.savetxt(path, np.column_stack([t, f]), delimiter=",", header="t,fx,fy,fz", comments="")
    assert main(["detect-tap", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["index"] == detect_tap(f)
    assert out["t"] == pytest.approx(t[out["index"]])
    assert main(["detect-tap", str(path), "--json", "--threshold", "1000"]) == 0
    assert json.loads(capsys.readouterr().out) == {"index": None, "t": None}


def test_cli_detect_tap_bad_file(tmp_path, capsys):
    path = tmp_path / "forces.csv"
    path.write_text("t,fx,fy,fz\n0,1,2,3\n0.002,1,x,3\n")
    assert main(["detect-tap", str(path)]) == 2
    err = capsys.readouterr().err
    assert "row 3" in err and "forces.csv" in err
    path.write_text("time,a,b\n0,1,2\n")
    assert main(["detect-tap", str(path)]) == 2
    assert "t,fx,fy,fz" in capsys.readouterr().err
