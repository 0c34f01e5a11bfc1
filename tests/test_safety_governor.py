"""The governor's promise, property-tested: no emitted sample breaks the profile, ever."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from breathless_kit.arm import ur5e
from breathless_kit.motion.motif import load_motif
from breathless_kit.safety import Governor, GovernorFault, get_profile, motif_state
from breathless_kit.safety.controller_limits import QUANTITIES

DT = 0.002
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def run(gov, stream, chunk=None):
    """Feed a stream; returns (emitted commands incl. the ramp, fault or None)."""
    sent = []
    try:
        if chunk is None:
            for q in stream:
                sent.append(gov.step(q))
        else:
            for i in range(0, len(stream), chunk):
                sent.extend(gov.check_chunk(stream[i:i + chunk]))
    except GovernorFault as e:
        if chunk is not None:
            sent.extend(stream[i:i + e.accepted])
        sent.extend(e.ramp)
        return np.array(sent).reshape(-1, 6), e
    return np.array(sent).reshape(-1, 6), None


def assert_within(history, emitted, profile):
    """Position, velocity and acceleration of every emitted sample, by the same differences
    the governor promises (from the samples sent before it)."""
    q = np.vstack([history, emitted])
    v = np.diff(q, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    tol = 1e-6
    assert np.all(np.abs(q) <= profile.position + tol)
    assert np.all(np.abs(v[1:]) <= profile.velocity + tol), np.abs(v[1:]).max(0) / profile.velocity
    assert np.all(np.abs(a) <= profile.acceleration + tol), np.abs(a).max(0) / profile.acceleration


def start_history(q0):
    return np.tile(q0, (3, 1))


def stream_from_jerk(q0, jerk):
    """Integrate a jerk sequence (n, 6) from rest at q0."""
    a = np.cumsum(jerk * DT, axis=0)
    v = np.cumsum(a * DT, axis=0)
    return q0 + np.cumsum(v * DT, axis=0)


@SETTINGS
@given(seed=st.integers(0, 2**31), kind=st.sampled_from(["sine", "jumps", "limit", "bang", "noise"]),
       profile=st.sampled_from(["stage", "ur5e"]), chunked=st.booleans())
def test_no_emitted_sample_violates(seed, kind, profile, chunked):
    rng = np.random.default_rng(seed)
    p = get_profile(profile)
    n = 600
    q0 = ur5e.HOME + rng.uniform(-0.5, 0.5, 6)
    t = np.arange(1, n + 1) * DT
    if kind == "sine":  # amplitudes and frequencies around and beyond the limits
        amp = rng.uniform(0, 0.6, 6)
        freq = rng.uniform(0.1, 3.0, 6)
        s = q0 + amp * (1 - np.cos(2 * np.pi * np.outer(t, freq)))
    elif kind == "jumps":  # a smooth path with a sudden step somewhere
        s = q0 + np.outer(t, rng.uniform(-0.5, 0.5, 6))
        k = rng.integers(1, n)
        s[k:] += rng.normal(0, 0.05, 6)
    elif kind == "limit":  # run at top speed towards a position limit, close to it
        j = rng.integers(6)
        q0[j] = p.position[j] - rng.uniform(0.05, 1.0)
        v = rng.uniform(0.5, 1.0) * p.velocity[j]
        s = np.tile(q0, (n, 1))
        ramp = np.minimum(t / 0.5, 1.0)  # speed up over half a second
        s[:, j] = q0[j] + np.cumsum(ramp * v * DT)
    elif kind == "bang":  # full acceleration, then full reverse
        jerk = np.zeros((n, 6))
        jerk[: n // 4] = rng.choice([-1, 1], 6) * p.jerk
        jerk[n // 4: n // 2] = -jerk[: n // 4]
        jerk[n // 2: 3 * n // 4] = -jerk[: n // 4]
        s = stream_from_jerk(q0, jerk * rng.uniform(0.5, 1.5))
    else:  # measurement-like noise on a hold
        s = q0 + rng.normal(0, rng.choice([1e-6, 1e-5, 1e-4]), (n, 6))
    gov = Governor(p, q0=q0, dt=DT)
    emitted, fault = run(gov, s, chunk=int(rng.integers(1, 200)) if chunked else None)
    assert_within(start_history(q0), emitted, p)
    if fault is not None:
        # the ramp ends at rest (its last steps fade as jerk·t²)
        tail = np.vstack([start_history(q0), emitted])[-3:]
        assert np.all(np.abs(np.diff(tail, axis=0)) / DT <= 2 * p.jerk * DT**2)
        # the profile's limits, or the controller's (the default `stage` configuration's tool speed:
        # a 3 Hz sine of 0.6 rad under the `ur5e` profile outruns it, seed 225955)
        assert fault.finding.kind in ("position", "velocity", "acceleration", *QUANTITIES)


@settings(max_examples=25, deadline=None)
@given(jerk=arrays(float, (300, 6), elements=st.floats(-1.0, 1.0)), scale=st.floats(10.0, 3000.0))
def test_random_jerk_streams(jerk, scale):
    p = get_profile("stage")
    q0 = ur5e.HOME.copy()
    s = stream_from_jerk(q0, jerk * scale)
    emitted, _ = run(Governor(p, q0=q0, dt=DT), s)
    assert_within(start_history(q0), emitted, p)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_step_and_chunk_agree(seed):
    rng = np.random.default_rng(seed)
    q0 = ur5e.HOME.copy()
    t = np.arange(1, 401) * DT
    s = q0 + rng.uniform(0, 0.4, 6) * (1 - np.cos(2 * np.pi * np.outer(t, rng.uniform(0.2, 2.5, 6))))
    a, fa = run(Governor("stage", q0=q0), s)
    b, fb = run(Governor("stage", q0=q0), s, chunk=int(rng.integers(1, 150)))
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert (fa is None) == (fb is None)
    if fa is not None:
        assert fa.index == fb.index


def test_a_library_motif_passes_untouched():
    m = load_motif("motifs/hammering.yaml")
    t, q = m.sample()
    q0, v0, a0 = motif_state(m)
    gov = Governor("stage", q0=q[0], qd0=v0, qdd0=a0)
    np.testing.assert_array_equal(gov.check_chunk(q[1:]), q[1:])


def test_fault_is_clear_and_accepted_prefix_reported():
    m = load_motif("motifs/hammering.yaml").variant(speed=3)
    t, q = m.sample()
    q0, v0, a0 = motif_state(m)
    gov = Governor("stage", q0=q[0], qd0=v0, qdd0=a0)
    with pytest.raises(GovernorFault) as e:
        gov.check_chunk(q[1:])
    f = e.value
    assert f.accepted == f.index > 0
    assert f.finding.value > f.finding.limit
    assert "limit" in str(f) and "ramp" in str(f)
    assert f.ramp.shape[1] == 6 and len(f.ramp) > 10
    with pytest.raises(RuntimeError):
        gov.step(q[1])  # stays stopped until reset
    gov.reset(f.ramp[-1])
    gov.step(f.ramp[-1])
