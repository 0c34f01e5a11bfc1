"""Robot layer: streaming periods against the emulator, tap latency, sim throughput.

- streaming: ``initPeriod``/``waitPeriod`` periods of a bare loop (the baseline) and of
  the driver streaming servoJ through the governor, against the controller emulator in
  another process; samples lost = sent − decoded by the emulator. Goals: p99 ≤ 2.5 ms,
  max ≤ 5 ms, none lost.
- tap latency: from the onset of a scripted 40 N push to the detector firing on the
  simulated robot, over several seeds (goal ≤ 25 ms), beside the detector's window.
- sim throughput: samples per second in fast mode, as a multiple of real time, and the
  time 8 hours of 500 Hz would take.
"""
from __future__ import annotations

import time

import numpy as np

from breathless_kit.ci import shorten

HOST = "127.0.0.70"


def bench_stream(seconds: float):
    import rtde_control

    from breathless_kit.robot import connect
    from breathless_kit.robot.base import period_stats
    from breathless_kit.robot.emulator.process import start_emulator
    from breathless_kit.motif import load_motif

    with start_emulator(host=HOST) as emu:
        c = rtde_control.RTDEControlInterface(HOST, 500.0)
        n = int(seconds * 500)
        stamps = np.empty(n)
        for k in range(n):
            start = c.initPeriod()
            stamps[k] = time.perf_counter()
            c.waitPeriod(start)
        c.disconnect()
        bare, bare_miss = period_stats(np.diff(stamps))
        robot = connect(f"ur:{HOST}")
        motif = load_motif("motifs/stirring.yaml")
        t, q = motif.sample(500)
        keep = t <= seconds
        t, q = t[keep], q[keep]
        robot.move_to_start(t, q)
        before = emu.status()["received"].get("servoJ", 0)
        stats = robot.play(t, q)
        time.sleep(0.2)
        decoded = emu.status()["received"].get("servoJ", 0) - before
        robot.stop()
        robot.close()
    lost = stats.samples_sent - decoded
    print(f"   bare initPeriod/waitPeriod loop: p50 {bare['p50']:.3f} ms  p99 {bare['p99']:.3f} ms  "
          f"max {bare['max']:.3f} ms  misses {bare_miss}")
    p = stats.period_ms
    print(f"   servoJ stream via driver:        p50 {p['p50']:.3f} ms  p99 {p['p99']:.3f} ms  "
          f"max {p['max']:.3f} ms  misses {stats.deadline_misses}")
    print(f"   ratio driver/bare: p99 {p['p99'] / bare['p99']:.3f}  max {p['max'] / bare['max']:.3f}")
    print(f"   samples sent {stats.samples_sent}, decoded by the emulator {decoded}, lost {lost}  "
          f"(goals: p99 ≤ 2.5 ms {'ok' if p['p99'] <= 2.5 else 'MISSED'}, "
          f"max ≤ 5 ms {'ok' if p['max'] <= 5 else 'MISSED'}, none lost {'ok' if lost == 0 else 'MISSED'})")


def bench_tap(trials: int):
    from breathless_kit.robot import connect

    lat = []
    for seed in range(trials):
        robot = connect("sim", seed=seed)
        now = robot.state().timestamp
        robot.bump(now + 0.2)
        onset = now + 0.5 + 0.0013 * seed
        robot.push(onset, peak=40.0)
        event = robot.wait_for_tap(timeout=2.0)
        lat.append(np.nan if event is None else (event.t - onset) * 1e3)
    lat = np.array(lat)
    print(f"   tap latency from push onset over {trials} seeds: median {np.nanmedian(lat):.1f} ms, "
          f"max {np.nanmax(lat):.1f} ms, missed {int(np.isnan(lat).sum())}; "
          f"ratio to the 20 ms window {np.nanmax(lat) / 20:.2f} (goal ≤ 25 ms "
          f"{'ok' if np.nanmax(lat) <= 25 else 'MISSED'})")


def bench_sim(minutes: float):
    from breathless_kit.motif import load_motif
    from breathless_kit.robot import connect

    motif = load_motif("motifs/stirring.yaml").variant(duration=minutes * 60)
    t0 = time.perf_counter()
    t, q = motif.sample(500)
    sample_s = time.perf_counter() - t0
    robot = connect("sim")
    robot.move_to_start(t, q)
    t0 = time.perf_counter()
    stats = robot.play(t, q)
    wall = time.perf_counter() - t0
    rate = stats.samples_sent / wall
    print(f"   sim fast mode: {stats.samples_sent} samples ({minutes:g} min) in {wall:.2f} s = {rate / 1e3:.0f} k "
          f"samples/s, {rate / 500:.0f}× real time (sampling the motif alone took {sample_s:.2f} s, "
          f"ratio play/sample {wall / max(sample_s, 1e-9):.1f}); 8 h would take {14.4e6 / rate:.0f} s")


def run():
    bench_sim(shorten(30.0, 2.0))
    bench_tap(shorten(20, 5))
    bench_stream(shorten(10.0, 3.0))
