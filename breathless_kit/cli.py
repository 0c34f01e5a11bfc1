"""The ``breathless`` command. Each area of the kit registers its own subcommands.

Exit status: 0 done / clean, 1 findings (lint), 2 unusable input (a one-line
message naming the file, the field and the fix; never a traceback).
"""
from __future__ import annotations

import argparse
import importlib
import math
import sys

from .errors import UserError

MAX_SAMPLES = 5e7
"""Most samples ``breathless sample`` writes in one go (about 2.8 GB as N×7 floats)."""

# Modules that add subcommands: each has ``register(subparsers)``; a subcommand's
# handler takes the parsed arguments and returns the exit status.
COMMAND_MODULES = (
    "breathless_kit.cli",
    "breathless_kit.safety.cli",
    "breathless_kit.pose.cli",
    "breathless_kit.robot.cli",
    "breathless_kit.robot.emulator.cli",
    "breathless_kit.show.cli",
    "breathless_kit.music_cli",
)


def register(sub):
    p = sub.add_parser("sample", help="sample a motif to a trajectory file (.csv or .npy)")
    p.add_argument("motif", help="a motif file (YAML)")
    p.add_argument("--rate", type=float, default=500.0, help="samples per second (default 500)")
    p.add_argument("-o", "--output", help="OUT.csv or OUT.npy (default: CSV on standard output)")
    p.set_defaults(func=_cmd_sample)

    p = sub.add_parser("demo", help="the headless demo: a gallery of every motif in out/demo/")
    p.add_argument("--motifs", default="motifs", help="motif folder (default motifs/)")
    p.add_argument("-o", "--output", default="out/demo", help="output folder (default out/demo)")
    p.set_defaults(func=_cmd_demo)


def _cmd_sample(args) -> int:
    from .motif import load_motif
    from .trajectory import CSV_HEADER, save_trajectory

    if not math.isfinite(args.rate) or args.rate <= 0:
        raise UserError(f"--rate must be a positive number of samples per second, got {args.rate:g}")
    motif = load_motif(args.motif)
    n = motif.duration * args.rate
    if n > MAX_SAMPLES:
        raise UserError(f"{args.motif}: {motif.duration:g} s at {args.rate:g} Hz is {n:.3g} samples, more than "
                        f"{MAX_SAMPLES:.0e} fit in memory; lower --rate or the motif's duration")
    t, q = motif.sample(args.rate)
    if args.output:
        if not args.output.lower().endswith((".csv", ".npy")):
            raise UserError(f"-o {args.output}: give a .csv or .npy file")
        save_trajectory(args.output, t, q)
        print(f"{args.output}: {t.size} samples, {motif.duration:g} s at {args.rate:g} Hz")
    else:
        import numpy as np

        np.savetxt(sys.stdout, np.column_stack([t, q]), delimiter=",", header=CSV_HEADER,
                   comments="", fmt="%.9g")
    return 0


def _cmd_demo(args) -> int:
    from .demo import run_demo

    index = run_demo(args.motifs, args.output)
    print(f"demo written: {index}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="breathless", description="breathless-kit: choreography for a UR5e")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        module = sys.modules[__name__] if name == __name__ else importlib.import_module(name)
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UserError as e:
        print(f"breathless {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"breathless {args.command}: stopped", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
