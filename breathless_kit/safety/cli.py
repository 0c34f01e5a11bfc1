"""``breathless lint PATH... [--profile stage|ur5e] [--json]`` and ``breathless clean RECORDING -o OUT.csv``.

Exit status: 0 clean, 1 findings, 2 unusable input (one line naming the file and the fix).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import UserError

MOTIF_SUFFIXES = (".yaml", ".yml")
TRAJECTORY_SUFFIXES = (".csv", ".txt", ".npy")


def register(sub):
    p = sub.add_parser("lint", help="check motifs, trajectories, recordings or a cue sheet against a safety profile")
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="a motif file, a folder of motifs, a trajectory (.csv/.txt/.npy) or a cue sheet")
    p.add_argument("--profile", default="stage", help="stage (default: next to a person) or ur5e (the hardware)")
    p.add_argument("--json", action="store_true", help="print the findings as JSON")
    p.set_defaults(func=_cmd_lint)

    p = sub.add_parser("clean", help="make a teach recording replayable: drop stale repeats, smooth, ramp the ends")
    p.add_argument("recording", metavar="RECORDING", help="a recording (.txt as recorded, .csv or .npy)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv", help="the cleaned trajectory (.csv/.txt/.npy)")
    p.add_argument("--max-deviation", type=float, default=0.02,
                   help="largest distance from the recorded path, rad (default and maximum 0.02)")
    p.add_argument("--rate", type=float, default=500.0, help="output rate, Hz (default 500)")
    p.add_argument("--profile", default="stage", help="profile for the ramps and the final lint (default stage)")
    p.set_defaults(func=_cmd_clean)


def _is_sheet(path: Path) -> bool:
    if path.suffix.lower() == ".xlsx":
        return True
    if path.is_dir():
        names = [f.name for f in path.glob("*.csv")]
        return any(n.endswith("Material.csv") for n in names) and any(n.endswith("Sequence.csv") for n in names)
    return False


def lint_path(path, profile="stage") -> list:
    """Lint one PATH; returns a list of ``(name, report, lines)``: one per file linted.

    ``report`` has ``ok`` and ``to_dict()``; ``lines`` are the readable lines to print.
    """
    from ..motif import load_motif, motif_files
    from ..trajectory import load_trajectory
    from .lint import lint, lint_motif

    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such file or folder; give a motif, a folder of motifs, a trajectory "
                        "(.csv, .txt, .npy) or a cue sheet")
    if _is_sheet(path):
        from ..show.compile import lint_sheet
        from ..show.sync import song_lines

        rep = lint_sheet(path, profile=profile)
        entry = {"path": str(path), "ok": rep.ok,
                 "violations": [f.to_dict() for f in getattr(rep.safety, "findings", [])]}
        s = rep.summary
        head = f"{path}: {s.get('cues', '?')} cues, {s.get('total', '')}"
        lines = [head] + song_lines(s) + rep.lines() + ([f"{path}: clean"] if rep.ok else [])
        return [(str(path), _Entry(entry), lines)]
    if path.is_dir():
        files = motif_files(path)
        if not files:
            raise UserError(f"{path}: no motif files (*.yaml) in this folder")
        return [x for f in files for x in lint_path(f, profile)]
    suffix = path.suffix.lower()
    if suffix in MOTIF_SUFFIXES:
        report = lint_motif(load_motif(path), profile, source=str(path))
    elif suffix in TRAJECTORY_SUFFIXES:
        recording = suffix == ".txt"
        t, q = load_trajectory(path, allow_repeated_times=recording)
        report = lint(t, q, profile, recording=recording, source=str(path))
    else:
        raise UserError(f"{path}: cannot lint a {suffix or 'file without ending'}; give a motif (.yaml), "
                        "a trajectory (.csv, .txt, .npy) or a cue sheet (.xlsx or a folder of CSVs)")
    return [(str(path), report, report.summary().splitlines())]


class _Entry:
    def __init__(self, d):
        self.d, self.ok = d, d["ok"]

    def to_dict(self):
        return self.d


def _cmd_lint(args) -> int:
    from .profiles import get_profile

    get_profile(args.profile)  # a wrong name is a usage error (exit 2) before any work
    results = [r for p in args.paths for r in lint_path(p, args.profile)]
    if args.json:
        print(json.dumps({"files": [rep.to_dict() for _, rep, _ in results]}, indent=1))
    else:
        for _, _, lines in results:
            print("\n".join(lines))
        bad = sum(not rep.ok for _, rep, _ in results)
        if len(results) > 1:
            print(f"{len(results)} file(s), {bad} with findings (profile {args.profile})", file=sys.stderr)
    return 0 if all(rep.ok for _, rep, _ in results) else 1


def _cmd_clean(args) -> int:
    from ..trajectory import load_trajectory, save_trajectory
    from .clean import clean
    from .lint import lint
    from .profiles import get_profile

    get_profile(args.profile)
    if not 0 < args.max_deviation <= 0.02:
        raise UserError(f"--max-deviation {args.max_deviation:g}: give a value above 0 and at most 0.02 rad")
    if not (0 < args.rate < float("inf")):
        raise UserError(f"--rate {args.rate:g}: give a positive rate in Hz")
    out = Path(args.output)
    if out.suffix.lower() not in TRAJECTORY_SUFFIXES:
        raise UserError(f"-o {out}: give a .csv, .txt or .npy file")
    t, q = load_trajectory(args.recording, allow_repeated_times=True)
    (tc, qc), info = clean(t, q, args.max_deviation, args.rate, args.profile)
    save_trajectory(out, tc, qc)
    report = lint(tc, qc, args.profile, source=str(out))
    print(f"{args.recording}: {info.samples_in} samples, {info.readings} distinct readings; smoothed "
          f"(σ {info.sigma * 1000:.0f} ms, within {info.deviation:.4f} rad of the recording), ramps "
          f"{info.ramp_in:.2f} s in / {info.ramp_out:.2f} s out")
    print(report.summary())
    return 0 if report.ok else 1
