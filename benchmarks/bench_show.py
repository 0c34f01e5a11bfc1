"""The 8-hour dress rehearsal: wall time and peak memory, with 13 faults (3 runner crashes, 2 driver
crashes: the simulated robot runs in its own driver process, as the arm does on stage).

Figures: wall time against the 10-minute goal and against real time (8 h), and against a
baseline measured in the same run — sampling the whole compiled timeline once (what
any rehearsal must at least compute). Peak memory is the largest runner process's RSS.
"""
import resource
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHEET = ROOT / "media" / "show" / "workday"
FAULTS = "protective_stop:3,disconnect:3,crash:3,timeout:2,driver_crash:2"
GOAL_S = 600.0


def run():
    from breathless_kit.show.compile import compile_show
    from breathless_kit.show.rehearse import rehearse

    show = compile_show(SHEET)
    t0 = time.perf_counter()
    samples = sum(t.size for t, _ in show.chunks(20.0))
    baseline = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        rep = rehearse(SHEET, fast=True, faults=FAULTS, seed=1, workdir=d)
        wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    full_mb = samples * 6 * 8 / 2**20
    print(f"   show {rep['show_duration_s'] / 3600:.2f} h, {rep['cues_completed']}/{rep['cues_total']} cues, "
          f"faults {rep['faults_recovered']}/{rep['faults_injected']} recovered, "
          f"max resume jump {rep['max_resume_jump_rad']:.2g} rad, runner runs {rep['runner_runs']}")
    print(f"   wall {wall:.1f} s = {wall / GOAL_S:.2f} × the 10-minute goal, "
          f"{rep['show_duration_s'] / wall:.0f} × real time")
    print(f"   baseline (sample the {samples / 1e6:.1f} M-sample timeline once) {baseline:.1f} s; "
          f"rehearsal = {wall / baseline:.1f} × baseline")
    print(f"   peak memory of a runner process {peak_mb:.0f} MB "
          f"({peak_mb / full_mb:.2f} × the {full_mb:.0f} MB the whole timeline would take)")


if __name__ == "__main__":
    run()
