"""``mlmp joint-program``: drive the NAO body with a kinematic joint program, no CPG.

The experiment is :func:`mlmp_brian.experiments.joint_program.run`; it writes
``DIR/summary.json``, ``DIR/series.npz`` and ``DIR/joint_program.png``.  (Until
the redesign of issue 18 this was ``mlmp open-loop``; the CPG's own "open loop",
the network without the body, keeps that name.)
"""
import sys

from mlmp_brian.errors import SimulationFailed


def register(subparsers):
    parser = subparsers.add_parser(
        "joint-program", help="drive the body with a kinematic gait or reactive step (no CPG): "
                              "what the body can do by itself",
        description="Drive the simulated NAO with a joint program (no neurons) from "
                    "robot/joint_programs.json (or --programs FILE): a gait from t = 0, and/or "
                    "a reactive step after a push. Without --gait the robot holds the walking "
                    "posture. Writes DIR/summary.json, DIR/series.npz and "
                    "DIR/joint_program.png.")
    parser.add_argument("--gait", default=None, metavar="NAME",
                        help="a gait of the programs file (shipped: paper, fast)")
    parser.add_argument("--step", default=None, metavar="NAME",
                        help="a reactive step taken after the first push (shipped: push_34N from "
                             "standing; walk_34N, walk_34N_rate for --from-walk)")
    legs = parser.add_mutually_exclusive_group()
    legs.add_argument("--mirror", action="store_true", help="step with the right leg")
    legs.add_argument("--by-load", dest="by_load", action="store_true",
                      help="step with the leg whose sole carries less load when the step "
                           "starts (summary.json: step_leg)")
    parser.add_argument("--from-walk", dest="from_walk", default=None, metavar="NETWORK",
                        help="let this CPG network (name or file) walk the body, reflex off, "
                             "until the step starts; the step then takes over from the "
                             "circuit's state (needs --step, no --gait)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of the --from-walk circuit (default 0)")
    parser.add_argument("--push", action="append", default=[], metavar="N:DURATION:TIME[:DIR]",
                        help="a push of N newtons for DURATION s at TIME s, DIR deg of the "
                             "heading (0 from behind); repeatable")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a value of the gait (or, with --step and no --gait, of "
                             "the step), e.g. period_s=0.6")
    parser.add_argument("--programs", default=None, metavar="FILE",
                        help="a JSON file of programs (default the shipped "
                             "robot/joint_programs.json)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time (s)")
    parser.add_argument("--sole-spin", dest="sole_spin", type=float, default=None, metavar="M",
                        help="torsional friction of the sole contacts (m, default 0.02 as the "
                             "walking networks; with --from-walk the network's own)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.set_defaults(func=run)


def _overrides(items):
    """``KEY=VALUE`` options as a dict key -> float."""
    from mlmp_brian.errors import InputError
    from mlmp_brian.validate import parse_number

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"expected KEY=VALUE, got {item!r}", key="--set")
        out[key.strip()] = parse_number(value, None, "--set")
    return out


def run(args):
    from mlmp_brian.experiments import joint_program
    from mlmp_brian.perturbations import parse_push
    from mlmp_brian.provenance import dumps_line

    try:
        summary = joint_program.run(
            args.out, args.gait, args.step, [parse_push(x) for x in args.push], args.mirror,
            args.by_load, args.from_walk, args.seed, _overrides(args.set), args.programs,
            args.duration, args.sole_spin)
    except SimulationFailed as exc:
        print(f"error: the walk of {args.from_walk} before the step failed: {exc}",
              file=sys.stderr)
        return 1
    keys = ("fell", "fall_time_s", "distance_m", "mean_speed_mps", "steps", "step_length_m",
            "step_leg", "handover_s")
    print(dumps_line({k: summary[k] for k in keys if k in summary}))
    return 0
