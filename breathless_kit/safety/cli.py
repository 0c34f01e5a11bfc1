"""The safety room's commands: ``breathless clean RECORDING -o OUT.csv`` and the ``--fix`` of
``breathless lint MOTIF --fix -o FIXED.yaml`` (:func:`cmd_fix`). The ``lint`` command itself reads
motifs, trajectories and cue sheets alike, so it lives with the ``breathless`` command
(:mod:`breathless_kit.cli`).

Exit status: 0 clean, 1 findings, 2 unusable input (one line naming the file and the fix).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..arm.controller import RATE
from ..core.errors import UserError
from ..core.files import check_output
from ..motion.trajectory import MOTIF_SUFFIXES, TRAJECTORY_SUFFIXES


def register(sub):
    p = sub.add_parser("clean", help="make a teach recording replayable: drop stale repeats, smooth, ramp the ends")
    p.add_argument("recording", metavar="RECORDING", help="a recording (.txt as recorded, .csv or .npy)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv", help="the cleaned trajectory (.csv/.txt/.npy)")
    p.add_argument("--max-deviation", type=float, default=0.02,
                   help="largest distance from the recorded path, rad (default and maximum 0.02)")
    p.add_argument("--rate", type=float, default=RATE, help=f"output rate, Hz (default {RATE:g})")
    p.add_argument("--profile", default="stage", help="profile for the ramps and the final lint (default stage)")
    p.add_argument("--safety", default="stage", metavar="CONFIG",
                   help="the controller's safety configuration the recording is slowed for and checked against "
                        "(a YAML file, or stage: the kit's own, the default)")
    p.set_defaults(func=_cmd_clean)


def cmd_fix(args) -> int:
    """``breathless lint MOTIF --fix -o FIXED.yaml``: see :func:`breathless_kit.safety.fix.fix_motif`."""
    from ..motion.motif import load_motif
    from .fix import fix_motif, write_fixed
    from .retime import RetimeRefused

    if len(args.paths) != 1 or Path(args.paths[0]).suffix.lower() not in MOTIF_SUFFIXES:
        raise UserError("--fix takes one motif file (.yaml); trajectories: `breathless play … --fit`, "
                        "recordings: `breathless clean`")
    if not args.output or Path(args.output).suffix.lower() not in MOTIF_SUFFIXES:
        raise UserError("--fix needs -o FIXED.yaml (a .yaml file to write the fixed motif to)")
    path = Path(args.paths[0])
    if not path.exists():
        raise UserError(f"{path}: no such file")
    out = check_output(args.output, "-o", MOTIF_SUFFIXES)
    try:
        sk = {"safety": getattr(args, "safety", "stage"), "limit_set": getattr(args, "limit_set", "normal")}
        result = fix_motif(load_motif(path), args.profile, **sk)
    except RetimeRefused as e:
        if args.json:
            print(json.dumps({**e.report.to_dict(), "output": None, "stretch": None, "change": None}))
        else:
            print(e.report.summary())
            print(f"{path}: neither slowing down nor a smaller gesture fixes this; nothing written")
        return 1
    why = None
    if not result.report.ok:
        report, why = result.report, f"{result.change}; nothing written"
    else:
        report = write_fixed(result, out, args.profile, **sk)   # the verdict of the file as written
        if not report.ok:
            why = (f"{result.change}, but {out} as written (its numbers rounded) still has the findings "
                   "above; nothing written")
    if why is not None:
        if args.json:
            print(json.dumps({**report.to_dict(), "path": str(path), "output": None, "stretch": None,
                              "change": None, "why": why}))
        else:
            print(report.summary())
            print(f"{path}: {why}")
        return 1
    if args.json:
        print(json.dumps({**report.to_dict(), "path": str(path), "output": str(out),
                          "stretch": result.stretch, "change": result.change, "why": list(result.reasons)}))
    else:   # "clean" is the lint of the file just written, read back
        from .controller_limits import get_safety

        cfg = get_safety(sk["safety"])
        under = f", controller {cfg.name} ({sk['limit_set']})" if cfg is not None else ""
        print(f"{path}: {result.change}; wrote {out} (read back: clean, profile {args.profile}{under})")
        if result.reasons:
            print(f"{path}: slowed because of {result.why}")
    return 0


def _cmd_clean(args) -> int:
    from ..motion.trajectory import load_trajectory
    from .clean import clean
    from ..arm.profiles import get_profile
    from .retime import RetimeRefused

    get_profile(args.profile)
    from .controller_limits import get_safety

    safety = get_safety(args.safety)          # a bad file: its problem named, exit 2, before any work
    if not 0 < args.max_deviation <= 0.02:
        raise UserError(f"--max-deviation {args.max_deviation:g}: give a value above 0 and at most 0.02 rad")
    from ..core.options import check_rate, check_take

    check_rate("--rate", args.rate)
    out = check_output(args.output, "-o", TRAJECTORY_SUFFIXES)
    t, q = load_trajectory(args.recording, allow_repeated_times=True)
    check_take(args.recording, t)
    try:
        (tc, qc), info = clean(t, q, args.max_deviation, args.rate, args.profile, source=args.recording,
                               safety=safety)
    except RetimeRefused as e:
        print(e.report.summary())
        print(f"{args.recording}: slowing down cannot fix this; nothing written to {out}")
        return 1
    print(f"{args.recording}: " + "\n".join(info.lines()))
    report = write_checked(out, tc, qc, args.profile, safety=safety)
    print(report.summary())
    if not report.ok:
        print(f"{out}: not written (the cleaned recording does not pass the lint)", file=sys.stderr)
    return 0 if report.ok else 1


def write_checked(out, t, q, profile="stage", stage=None, safety="stage"):
    """Write ``(t, q)`` to ``out`` only if the file, read back, passes the lint (under the controller's
    configuration ``safety``); returns that lint.

    The verdict is the file's, after its number formatting: it is written beside ``out``,
    read back and linted, and moved into place only when clean (otherwise removed).
    """
    from ..core.files import write_verified
    from ..motion.trajectory import load_trajectory, save_trajectory
    from .lint import lint

    return write_verified(out, lambda tmp: save_trajectory(tmp, t, q),
                          lambda tmp: lint(*load_trajectory(tmp), profile, stage=stage, source=str(out),
                                           safety=safety))
