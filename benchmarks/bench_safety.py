"""Safety lint throughput: an hour of show at 500 Hz with every check, against python-fcl.

Figures: samples/s of the full lint (goal ≥ 1 M/s), the 8-hour show's time
(extrapolated from the hour; ``BENCH_FULL=1`` runs all 14.4 M samples), peak memory
of the chunked lint, and the speed-up over a per-sample python-fcl check of the same
capsule pairs measured in the same run (goal ≥ 30×).
"""
from __future__ import annotations

import os
import time
import tracemalloc

import numpy as np

RATE = 500.0


def show_cycle(motif_dir="motifs"):
    """Every library motif in turn with the transitions between them, as one (t, q) cycle
    whose end runs smoothly into its start (so it can repeat for hours)."""
    from breathless_kit.motif import load_motifs
    from breathless_kit.safety import between_motifs

    motifs = list(load_motifs(motif_dir).values())
    qs = []
    for i, m in enumerate(motifs):
        _, q = m.sample(RATE)
        qs.append(q[:-1])
        _, tq = between_motifs(m, motifs[(i + 1) % len(motifs)])
        qs.append(tq[:-1])
    return np.concatenate(qs)


def chunks(cycle, seconds, chunk=65536):
    """``(t, q)`` chunks of the repeated cycle for ``seconds`` (views: no big copies)."""
    n = int(seconds * RATE)
    m = cycle.shape[0]
    i = 0
    while i < n:
        k = i % m
        size = min(chunk, n - i, m - k)
        yield (i + np.arange(size)) / RATE, cycle[k:k + size]
        i += size


def run():
    from breathless_kit.safety import lint_chunks
    from breathless_kit.safety.collision import self_distances
    from breathless_kit.safety.fcl_check import FclChecker

    cycle = show_cycle()
    seconds = 3600.0
    n = int(seconds * RATE)
    lint_chunks(chunks(cycle, 60), "stage")  # warm up (imports, caches)
    hour = float("inf")
    for _ in range(2):  # best of two: the machine is shared
        t0 = time.perf_counter()
        report = lint_chunks(chunks(cycle, seconds), "stage")
        hour = min(hour, time.perf_counter() - t0)
    rate = n / hour
    print(f"   lint 1 h at 500 Hz ({n:,} samples, all checks, best of 2): {hour:.2f} s = {rate / 1e6:.2f} M samples/s "
          f"(goal ≥ 1 M/s); findings: {len(report.findings)}")
    if os.environ.get("BENCH_FULL"):
        t0 = time.perf_counter()
        r8 = lint_chunks(chunks(cycle, 8 * 3600.0), "stage")
        eight = time.perf_counter() - t0
        print(f"   8-hour show (14.4 M samples), run: {eight:.1f} s (goal < 15 s); findings: {len(r8.findings)}")
    else:
        print(f"   8-hour show (14.4 M samples), extrapolated: {8 * hour:.1f} s (goal < 15 s; BENCH_FULL=1 runs it)")
    tracemalloc.start()
    lint_chunks(chunks(cycle, 600.0), "stage")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"   peak memory of the chunked lint (10 min run, traced): {peak / 2**20:.1f} MB "
          f"(the same for any length: one 65 536-sample chunk at a time)")
    # the per-sample python-fcl baseline on a subset, and the vectorised capsule distances alone
    sub = cycle[:: max(1, cycle.shape[0] // 400)][:400]
    checker = FclChecker()
    t0 = time.perf_counter()
    for q in sub:
        checker.distances(q)
    fcl_per = (time.perf_counter() - t0) / len(sub)
    big = cycle[:65536]
    t0 = time.perf_counter()
    self_distances(big)
    exact_per = (time.perf_counter() - t0) / len(big)
    print(f"   python-fcl, pose by pose ({len(col_pairs())} pairs): {fcl_per * 1e6:.0f} µs/sample")
    print(f"   vectorised exact capsule distances, every pair, every sample: {exact_per * 1e6:.2f} µs/sample "
          f"= {fcl_per / exact_per:.0f}× python-fcl")
    print(f"   full lint (all checks): {1e6 / rate:.2f} µs/sample = {fcl_per * rate:.0f}× python-fcl "
          f"(goal ≥ 30×)")


def col_pairs():
    from breathless_kit.safety.collision import PAIRS

    return PAIRS


if __name__ == "__main__":
    run()
