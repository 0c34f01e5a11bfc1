"""The watchdog on a busy laptop: a busy process on every core (tests/cpu_hogs.py) beside a stream.

- feed gap: the longest silence between two input updates of the control interface (servoJ,
  any command, the feeder's kicks) that the controller emulator saw from the arming of the
  watchdog through a 20 s stream of ``motifs/stirring.yaml`` by the driver process (goal
  ≤ 20 ms; the watchdog stops the program at 100 ms), as a fraction of the watchdog period;
- stream periods: the driver's servoJ stream against a bare ``initPeriod``/``waitPeriod`` loop
  measured in the same run, under the same load and at the same scheduling as the driver (a
  process of its own raised like it — the process at ``DRIVER_PRIORITY``, ur_rtde's threads at
  ``RECEIVE_PRIORITY``, the loop at ``STREAM_PRIORITY``: :mod:`breathless_kit.robot.realtime`),
  both stamped with ``perf_counter`` right after ``initPeriod``; goal p99 ≤ 1.05 × bare. Printed
  with it: where the stream's periods went (:func:`breathless_kit.robot.ur.period_profile`: the
  servoJ call, the driver's sample hook, the wait for the parent's next block, the governor's and the state check's periods, and the
  wake-up after the deadline — the only part a bare loop has).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from breathless_kit.core.ci import shorten

HOST = "127.0.0.74"

_BARE = """
import json, sys, time
import numpy as np
import rtde_control
from breathless_kit.robot.base import period_stats
from breathless_kit.robot.realtime import DRIVER_PRIORITY, RECEIVE_PRIORITY, make_realtime, raise_native_threads, streaming
how = make_realtime(DRIVER_PRIORITY)
c = rtde_control.RTDEControlInterface(sys.argv[1], 500.0)
raise_native_threads(RECEIVE_PRIORITY)
n = int(float(sys.argv[2]) * 500)
stamps = np.empty(n)
with streaming():
    for k in range(n):
        start = c.initPeriod()
        stamps[k] = time.perf_counter()
        c.waitPeriod(start)
c.stopScript()
c.disconnect()
figures, misses = period_stats(np.diff(stamps))
print(json.dumps({"period_ms": figures, "misses": misses, "scheduling": how}))
"""


def bare_loop(host: str, seconds: float) -> dict:
    """The baseline: a bare initPeriod/waitPeriod loop of the real client in a process of its own,
    scheduled as the driver is; ``{"period_ms": {...}, "misses": n, "scheduling": "..."}``."""
    out = subprocess.run([sys.executable, "-c", _BARE, host, str(seconds)], capture_output=True, text=True,
                         timeout=300)
    if out.returncode:
        raise RuntimeError(f"bare loop failed: {out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def run():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from cpu_hogs import cpu_hogs

    from breathless_kit.motion.motif import load_motif
    from breathless_kit.robot import connect
    from breathless_kit.arm.controller import WATCHDOG_HZ
    from breathless_kit.robot.emulator.process import start_emulator

    print(f"   load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    seconds = shorten(20.0, 4.0)
    t, q = load_motif("motifs/stirring.yaml").sample(500)
    keep = t <= seconds
    t, q = t[keep], q[keep]
    with start_emulator(host=HOST) as emu, cpu_hogs() as hogs:
        bare = bare_loop(HOST, seconds)
        robot = connect(f"ur:{HOST}")
        try:
            robot.move_to_start(t, q)
            stats = robot.play(t, q)
            status = emu.status()
            robot.stop()
        finally:
            robot.close()
        stops = emu.events("watchdog", "stop")
    gap = status["watchdog_gap_max_s"]
    period = 1.0 / WATCHDOG_HZ
    b, p = bare["period_ms"], stats.period_ms
    print(f"   load: {len(hogs)} busy processes (one per core); driver and bare loop at {bare['scheduling']}")
    print(f"   longest gap between watchdog feeds (arming → end of a {seconds:g} s stream): {gap * 1e3:.1f} ms "
          f"= {gap / period:.3f} × the {period * 1e3:.0f} ms period (goal ≤ 20 ms "
          f"{'ok' if gap <= 0.020 else 'MISSED'}); watchdog stops: {len(stops)}")
    print(f"   bare loop:   p50 {b['p50']:.3f} ms  p99 {b['p99']:.3f} ms  max {b['max']:.3f} ms  misses {bare['misses']}")
    print(f"   stream:      p50 {p['p50']:.3f} ms  p99 {p['p99']:.3f} ms  max {p['max']:.3f} ms  "
          f"misses {stats.deadline_misses}")
    ratio = p["p99"] / b["p99"]
    for name, f in (stats.profile_ms or {}).items():
        print(f"   stream {name:9s} p50 {f['p50']:.3f} ms  p99 {f['p99']:.3f} ms  max {f['max']:.3f} ms  "
              f"({f['n']} periods)")
    print(f"   ratio stream/bare: p99 {ratio:.3f} (goal ≤ 1.05 {'ok' if ratio <= 1.05 else 'MISSED'})  "
          f"max {p['max'] / b['max']:.3f}; samples {stats.samples_sent} of {t.size}")
    assert np.isfinite(ratio)


if __name__ == "__main__":
    run()
