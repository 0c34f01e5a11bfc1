"""``breathless play | detect-tap | teach | replay``: the robot layer's subcommands.

``play``, ``replay`` and ``teach`` outlive their driver (:mod:`.outlive`): a driver that dies,
a program the controller stopped, a protective stop or a dropped link is recovered and the
command finishes, saying what happened (exit 0); what cannot be recovered ends it with exit 2
and a message without Python in it.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..arm.controller import RATE
from ..core.errors import UserError


def register(sub):
    p = sub.add_parser("play", help="lint, move to the start safely, stream to the robot, stop safely")
    p.add_argument("source", metavar="MOTIF_OR_TRAJECTORY", help="a motif (.yaml) or a trajectory (.csv/.txt/.npy)")
    _robot_args(p)
    p.add_argument("--seconds", type=float, help="play only the first S seconds")
    p.add_argument("--stats", help="write streaming figures to STATS.json")
    p.add_argument("--lookahead", type=float, default=0.2, help="servoJ lookahead, s (0.03–0.2; default 0.2)")
    p.add_argument("--gain", type=float, default=None, help="servoJ gain (100–2000; default 1000, 400 for recordings)")
    p.add_argument("--fit", action="store_true",
                   help="retime a too-fast trajectory: slow it down only where a speed limit fails")
    p.add_argument("--safety", default="stage", metavar="CONFIG",
                   help="the controller's safety configuration the lint (and --fit) keeps inside "
                        "(a YAML file, or stage: the kit's own, the default)")
    p.set_defaults(func=_cmd_play)

    p = sub.add_parser("detect-tap", help="find the first tap in a force log (CSV t,fx,fy,fz in N)")
    p.add_argument("forces", metavar="FORCES.csv")
    p.add_argument("--window", type=int, default=10, help="samples averaged (default 10)")
    p.add_argument("--threshold", type=float, default=20.0, help="N above the baseline (default 20)")
    p.add_argument("--json", action="store_true", help='print {"index": i, "t": s} (null when none)')
    p.set_defaults(func=_cmd_detect_tap)

    p = sub.add_parser("teach", help="teach mode: record what the dancer shows the arm")
    _robot_args(p)
    p.add_argument("--seconds", type=float, help="how long to record (not with --keyframes)")
    p.add_argument("-o", "--output", required=True, metavar="REC.txt|MOTIF.yaml",
                   help="the recording (.txt), or with --keyframes the keyframe motif (.yaml)")
    p.add_argument("--keyframes", action="store_true",
                   help="teach by posing: pose the arm, tap it at each pose; writes a keyframe motif")
    p.add_argument("--keys", type=int, help="with --keyframes: stop after this many taps (default: until no tap)")
    p.add_argument("--pose-seconds", type=float, default=6.0, help="with --keyframes: teach time per pose (6 s)")
    p.add_argument("--tap-timeout", type=float, default=10.0,
                   help="with --keyframes: wait this long for a tap; none ends the session (10 s)")
    p.set_defaults(func=_cmd_teach)

    p = sub.add_parser("replay", help="clean and lint a recording, then play it on the robot")
    p.add_argument("recording", metavar="REC.txt")
    _robot_args(p)
    p.add_argument("--gain", type=float, default=400, help="servoJ gain (default 400)")
    p.set_defaults(func=_cmd_replay)


def _on_robot(body):
    """Run ``body()``; a robot fault that reaches here (connecting, or past the recoveries) is exit 2
    with the command-line wording (no Python method to call)."""
    from .base import RobotFault
    from .outlive import cli_words

    try:
        return body()
    except RobotFault as e:
        raise UserError(cli_words(str(e))) from None


def _say(line: str):
    import sys

    print(line, file=sys.stderr, flush=True)


def _positive(flag: str, value: float, unit: str = "s"):
    """A flag's number must be finite and above zero (NaN and inf would run nothing or forever)."""
    import math

    if not (math.isfinite(value) and value > 0):
        raise UserError(f"{flag} must be a positive number of {unit}, got {value:g}")


def _robot_args(p):
    p.add_argument("--robot", default="sim", help="sim (default) or ur:HOST")
    p.add_argument("--profile", default="stage", help="safety profile: stage (default) or ur5e")


def _check_options(args, lookahead=None, gain=None):
    """Every option, before anything loads, connects or moves (exit 2 on a bad one)."""
    from ..core.files import check_output
    from ..arm.controller import check_servo
    from ..core.options import check_robot
    from ..arm.profiles import get_profile

    check_robot("--robot", args.robot)
    get_profile(args.profile)
    check_servo(lookahead, gain)
    check_output(getattr(args, "stats", None), "--stats", (".json",))


def _load(source: str, seconds: float | None = None):
    from ..core.limits import MAX_TAKE_SECONDS
    from ..motion.motif import load_motif
    from ..core.options import check_take
    from ..motion.trajectory import MOTIF_SUFFIXES, TRAJECTORY_SUFFIXES, load_trajectory

    path = Path(source)
    suffix = path.suffix.lower()
    if suffix in MOTIF_SUFFIXES:
        motif = load_motif(path)
        length = min(motif.duration, seconds if seconds is not None else math.inf)
        if length > MAX_TAKE_SECONDS:
            raise UserError(f"{source}: {motif.duration:g} s is longer than the {MAX_TAKE_SECONDS:g} s one play "
                            "streams; give --seconds, or put it in a cue sheet (breathless show)")
        import dataclasses

        motif_cut = dataclasses.replace(motif, duration=length)   # sample only what plays
        t, q = motif_cut.sample(RATE)
        return t, q, motif, False
    if suffix in TRAJECTORY_SUFFIXES:
        t, q = load_trajectory(path, allow_repeated_times=(suffix == ".txt"))
        check_take(source, t)
        return t, q, None, suffix == ".txt"
    raise UserError(f"{source}: give a motif (.yaml) or a trajectory (.csv, .txt, .npy)")


def _cmd_play(args) -> int:
    import numpy as np

    from ..safety import clean_recording, enforce, lint
    from .connect import connect

    _check_options(args, args.lookahead, args.gain)
    if args.seconds is not None:
        _positive("--seconds", args.seconds)
    t, q, motif, recording = _load(args.source, args.seconds)
    if args.seconds is not None:
        keep = t <= t[0] + args.seconds + 1e-9
        t, q = t[keep], q[keep]
    if recording or (t.size > 1 and np.ptp(np.diff(t)) > 1e-6):
        t, q = clean_recording(t, q)
    t = t - t[0]
    from ..safety.controller_limits import get_safety

    safety = get_safety(getattr(args, "safety", "stage"))
    report = lint(t, q, args.profile, recording=recording, motif=motif, source=args.source, safety=safety)
    if not report.ok and getattr(args, "fit", False) and motif is None:
        from ..safety.retime import retime

        t, q, info = retime(t, q, args.profile, source=args.source, safety=safety)  # refuses what slowing cannot fix
        print(f"{args.source}: " + "\n".join(info.lines()))
        report = info.report
    elif not report.ok and motif is None and report.kinds() <= {"velocity", "acceleration", "jerk", "tcp_speed"}:
        from ..safety import SafetyError

        raise _with_fit_hint(SafetyError(report))
    enforce(report, "strict")
    gain = args.gain if args.gain is not None else (400 if recording else 1000)
    from .outlive import play_through

    def body():
        with connect(args.robot, profile=args.profile) as robot:
            return play_through(robot, t, q, say=_say, lookahead=args.lookahead, gain=gain)

    stats, recovered = _on_robot(body)
    figures = stats.to_dict()
    if args.stats:
        from ..core.files import atomic_write_text

        atomic_write_text(args.stats, json.dumps(figures, indent=2) + "\n")
    print(f"played {figures['samples_sent']} samples ({figures['duration_s']:.2f} s) on {args.robot}: "
          f"period p99 {figures['period_ms']['p99']:.3f} ms, {figures['deadline_misses']} deadline misses, "
          f"max tracking error {figures['max_tracking_error_rad']:.4f} rad"
          + (f" ({recovered} fault{'s' if recovered > 1 else ''} recovered on the way)" if recovered else ""))
    return 0


def _with_fit_hint(err):
    """The strict lint's error, naming ``--fit`` (only speed limits failed: slowing down fixes it)."""
    err.message += "\n  only speed limits fail: `breathless play … --fit` retimes it (slower only where needed)"
    err.args = (err.message,)
    return err


def _cmd_detect_tap(args) -> int:
    from .tap import detect_tap, load_forces

    if not 1 <= args.window <= 10000:
        raise UserError(f"--window must be 1 to 10000 samples, got {args.window}")
    _positive("--threshold", args.threshold, "N")
    t, f = load_forces(args.forces)
    i = detect_tap(f, args.window, args.threshold)
    result = {"index": i, "t": None if i is None else float(t[i])}
    if args.json:
        print(json.dumps(result))
    elif i is None:
        print(f"{args.forces}: no tap (threshold {args.threshold:g} N over {args.window} samples)")
    else:
        print(f"{args.forces}: tap at sample {i}, t = {t[i]:.4f} s")
    return 0


def _cmd_teach(args) -> int:
    from ..core.files import check_output
    from ..core.options import check_seconds
    from .connect import connect
    from .sim import ScriptedDancer
    from .teach import save_recording_safely

    if args.keyframes:
        from .posing import teach_keys_cli

        return teach_keys_cli(args)
    if args.seconds is None:
        raise UserError("teach: give --seconds (how long to record), or --keyframes to teach by posing")
    check_output(args.output, "-o", (".txt",))
    _check_options(args)
    check_seconds("--seconds", args.seconds)
    from .outlive import teach_through

    def body():
        # the simulated robot's dancer guides it along a scripted gesture; on the arm, she is there
        with connect(args.robot, profile=args.profile, dancer=ScriptedDancer()) as robot:
            return teach_through(robot, args.seconds, say=_say)

    t, q, recovered = _on_robot(body)
    if not t.size:
        raise UserError(f"teach: nothing was recorded on {args.robot}")
    saved = save_recording_safely(args.output, t, q)
    print(f"{saved}: {t.size} samples, {t[-1]:.2f} s recorded on {args.robot}"
          + (f" ({recovered} fault{'s' if recovered > 1 else ''} recovered on the way)" if recovered else ""))
    return 0


def _cmd_replay(args) -> int:
    from ..core.options import check_take
    from .connect import connect
    from .teach import load_recording, prepare_replay

    _check_options(args, None, args.gain)
    t, q = load_recording(args.recording)
    check_take(args.recording, t)
    tc, qc, _, info = prepare_replay(t, q, args.profile, source=args.recording, with_info=True)
    print(f"{args.recording}: " + "\n".join(info.retime.lines()))
    from .outlive import play_through

    def body():
        with connect(args.robot, profile=args.profile) as robot:
            return play_through(robot, tc, qc, say=_say, what="replay", gain=args.gain)

    stats, recovered = _on_robot(body)
    print(f"replayed {args.recording}: {stats.samples_sent} samples on {args.robot}, "
          f"max tracking error {stats.max_tracking_error_rad:.4f} rad"
          + (f" ({recovered} fault{'s' if recovered > 1 else ''} recovered on the way)" if recovered else ""))
    return 0
