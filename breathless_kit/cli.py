"""The ``breathless`` command. Each area of the kit registers its own subcommands.

Exit status: 0 done / clean, 1 findings (lint), 2 unusable input (a one-line
message naming the file, the field and the fix; never a traceback), 130 stopped by
Ctrl-C. When the reader of the output goes away (``breathless lint … | head``) the
command ends quietly with the status it would have had (141 if it was still writing
its report, as a shell reports a command ended by SIGPIPE). Input beyond the kit's
budgets (:mod:`breathless_kit.core.limits`) is unusable input.
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from pathlib import Path

from .arm.controller import RATE
from .core.command import run
from .core.errors import UserError
from .motion.trajectory import MOTIF_SUFFIXES, TRAJECTORY_SUFFIXES

MAX_SAMPLES = 5e7
"""Most samples ``breathless sample`` writes (streamed chunk by chunk; 2.8 GB as an N×7 .npy)."""

# Modules that add subcommands: each has ``register(subparsers)``; a subcommand's
# handler takes the parsed arguments and returns the exit status.
COMMAND_MODULES = (
    "breathless_kit.cli",
    "breathless_kit.preview.cli",
    "breathless_kit.safety.cli",
    "breathless_kit.pose.cli",
    "breathless_kit.robot.cli",
    "breathless_kit.robot.emulator.cli",
    "breathless_kit.show.cli",
    "breathless_kit.show.effort_cli",
    "breathless_kit.music.cli",
)


def register(sub):
    p = sub.add_parser("lint", help="check motifs, trajectories, recordings or a cue sheet against a safety profile")
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="a motif file, a folder of motifs, a trajectory (.csv/.txt/.npy) or a cue sheet")
    p.add_argument("--profile", default="stage", help="stage (default: next to a person) or ur5e (the hardware)")
    p.add_argument("--safety", default="stage", metavar="CONFIG",
                   help="the controller's safety configuration to stay inside, less its tolerances: a shipped "
                        "name (default stage) or a YAML file with a safety: block")
    p.add_argument("--limit-set", default="normal", choices=("normal", "reduced"),
                   help="which of its limit sets applies (default normal)")
    p.add_argument("--json", action="store_true", help="print the findings as JSON (every span of every finding)")
    p.add_argument("--all", action="store_true", dest="all_spans",
                   help="list every span of every finding (and the findings that follow from a geometric one)")
    p.add_argument("--fix", action="store_true",
                   help="write the smallest change that passes (a motif: a uniform time stretch) to -o")
    p.add_argument("-o", "--output", metavar="FIXED.yaml", help="where --fix writes the fixed motif")
    p.set_defaults(func=_cmd_lint)

    p = sub.add_parser("sample", help="sample a motif to a trajectory file (.csv or .npy)")
    p.add_argument("motif", help="a motif file (YAML)")
    p.add_argument("--rate", type=float, default=RATE, help=f"samples per second (default {RATE:g})")
    p.add_argument("-o", "--output", help="OUT.csv or OUT.npy (default: CSV on standard output)")
    p.set_defaults(func=_cmd_sample)

    p = sub.add_parser("demo", help="the headless demo: a gallery of every motif in out/demo/")
    p.add_argument("--motifs", default=None,
                   help="motif folder (default: motifs/ here, else the kit's sample library)")
    p.add_argument("-o", "--output", default="out/demo", help="output folder (default out/demo)")
    p.set_defaults(func=_cmd_demo)


def _cmd_sample(args) -> int:
    from .motion.motif import load_motif
    from .motion.trajectory import CSV_HEADER, save_trajectory_chunks

    from .core.files import check_output

    if not math.isfinite(args.rate) or args.rate <= 0:
        raise UserError(f"--rate must be a positive number of samples per second, got {args.rate:g}")
    check_output(args.output, "-o", (".csv", ".npy"))
    motif = load_motif(args.motif)
    n = motif.duration * args.rate
    if n > MAX_SAMPLES:
        raise UserError(f"{args.motif}: {motif.duration:g} s at {args.rate:g} Hz is {n:.3g} samples, more than "
                        f"{MAX_SAMPLES:.0e} fit in memory; lower --rate or the motif's duration")
    import numpy as np

    chunks = motif.sample_chunks(args.rate)   # written chunk by chunk: bounded memory for any duration
    if args.output:
        total = int(np.floor(motif.duration * args.rate + 1e-9)) + 1
        total += motif._times(args.rate, total - 1, None).size - 1   # the end sample when off the grid
        save_trajectory_chunks(args.output, chunks, total)
        print(f"{args.output}: {total} samples, {motif.duration:g} s at {args.rate:g} Hz")
    else:
        sys.stdout.write(CSV_HEADER + "\n")
        for t, q in chunks:
            np.savetxt(sys.stdout, np.column_stack([t, q]), delimiter=",", fmt="%.9g")
    return 0


def _cmd_demo(args) -> int:
    from .demo import build_demo, demo_motifs

    folder, whose = demo_motifs(args.motifs)
    print(whose, flush=True)
    index, failures = build_demo(folder, args.output)
    if failures:   # each already named on standard error; the gallery's first line says so too
        print(f"demo written: {index} — FAILED: {', '.join(spec for spec, _ in failures)}", file=sys.stderr)
        return 1
    print(f"demo written: {index} (everything passed)")
    return 0


def _is_sheet(path: Path) -> bool:
    """An .xlsx, a tab's CSV export, or a folder holding one (a missing twin tab is the sheet's error to name)."""
    if path.suffix.lower() == ".xlsx":
        return True
    tab = ("Material.csv", "Sequence.csv")
    if path.is_dir():
        return any(f.name.endswith(tab) for f in path.glob("*.csv"))
    return path.suffix.lower() == ".csv" and path.name.endswith(tab)


def lint_path(path, profile="stage", all_spans: bool = False, safety="stage", limit_set="normal") -> list:
    """Lint one PATH; returns a list of ``(name, report, lines)``: one per file linted.

    ``report`` has ``ok`` and ``to_dict()``; ``lines`` are the readable lines to print (with
    ``all_spans``, every span of every finding). ``safety``/``limit_set``: the controller's
    configuration and limit set the lint keeps inside (:mod:`breathless_kit.safety.controller_limits`).
    """
    sk = {"safety": safety, "limit_set": limit_set}
    from .motion.motif import load_motif, motif_files
    from .motion.trajectory import load_trajectory, trajectory_chunks
    from .safety.lint import lint_chunks, lint_motif
    from .safety.takes import try_tool

    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such file or folder; give a motif, a folder of motifs, a trajectory "
                        "(.csv, .txt, .npy) or a cue sheet")
    if _is_sheet(path):
        from .show.compile import lint_sheet
        from .show.sync import song_lines

        rep = lint_sheet(path, profile=profile, **sk)
        entry = {"path": str(path), "ok": rep.ok, "violations": [f.to_dict() for f in rep.safety.findings]}
        s = rep.overview
        head = f"{path}: {s.get('cues', '?')} cues, {s.get('total', '')}"
        if s.get("reduced"):   # the cues the controller plays in reduced mode (show/reduced.py)
            head += f"; reduced mode ({s['safety']} reduced set) in cue(s) {', '.join(map(str, s['reduced']))}"
        lines = [head] + song_lines(s) + [f"{path}: music outside the sheet's folder: {m}" for m in s.get("music_outside", [])]
        lines += rep.lines(all_spans) + ([f"{path}: clean"] if rep.ok else [])
        return [(str(path), _Entry(entry), lines)]
    if path.is_dir():   # every file its verdict: a malformed one is reported and the rest still linted
        files = motif_files(path)
        if not files:
            raise UserError(f"{path}: no motif files (*.yaml) in this folder")
        out = []
        for f in files:
            try:
                out += lint_path(f, profile, all_spans, **sk)
            except UserError as e:
                out.append((str(f), Unusable(str(f), str(e)), []))
        return out
    suffix = path.suffix.lower()
    if suffix in MOTIF_SUFFIXES:
        report = lint_motif(load_motif(path), profile, source=str(path), **sk)
    elif suffix in TRAJECTORY_SUFFIXES:
        recording = suffix == ".txt"
        report = lint_chunks(trajectory_chunks(path, allow_repeated_times=recording), profile,
                             recording=recording, source=str(path),   # in chunks: any length, bounded memory
                             trajectory=lambda: load_trajectory(path, allow_repeated_times=recording),
                             tools=try_tool, **sk)   # the fix's clean / play --fit run on the take to check it
    else:
        raise UserError(f"{path}: cannot lint a {suffix or 'file without ending'}; give a motif (.yaml), "
                        "a trajectory (.csv, .txt, .npy) or a cue sheet (.xlsx or a folder of CSVs)")
    return [(str(path), report, report.summary(all_spans).splitlines())]


class Unusable:
    """A file that could not be linted (malformed, unreadable): its message instead of a verdict."""

    ok = False
    unusable = True

    def __init__(self, path: str, message: str):
        self.path, self.message = path, message

    def to_dict(self):
        return {"path": self.path, "ok": False, "error": self.message}


class _Entry:
    def __init__(self, d):
        self.d, self.ok = d, d["ok"]

    def to_dict(self):
        return self.d


def _cmd_lint(args) -> int:
    from .arm.profiles import get_profile

    get_profile(args.profile)  # a wrong name is a usage error (exit 2) before any work
    from .safety.controller_limits import get_safety

    args.safety = get_safety(args.safety)   # a missing or malformed configuration: exit 2, before any work
    if getattr(args, "fix", False):
        from .safety.cli import cmd_fix

        return cmd_fix(args)
    results = []
    for p in args.paths:
        try:
            results += lint_path(p, args.profile, args.all_spans, args.safety, args.limit_set)
        except UserError as e:
            if len(args.paths) == 1:
                raise    # one path, unusable: its message and exit 2, as for any command
            results.append((str(p), Unusable(str(p), str(e)), []))
    unusable = [rep for _, rep, _ in results if getattr(rep, "unusable", False)]
    if args.json:
        print(json.dumps({"files": [rep.to_dict() for _, rep, _ in results]}, indent=1))
    else:
        for _, rep, lines in results:
            if getattr(rep, "unusable", False):
                print(f"breathless lint: error: {rep.message}", file=sys.stderr)
            else:
                print("\n".join(lines))
        bad = sum(not rep.ok for _, rep, _ in results) - len(unusable)
        if len(results) > 1:
            print(f"{len(results)} file(s), {bad} with findings, {len(unusable)} unusable (profile {args.profile})",
                  file=sys.stderr)
    if unusable:
        return 2
    return 0 if all(rep.ok for _, rep, _ in results) else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="breathless", description="breathless-kit: choreography for a UR5e")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        module = sys.modules[__name__] if name == __name__ else importlib.import_module(name)
        module.register(sub)
    return parser


def main(argv=None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
