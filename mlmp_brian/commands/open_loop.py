"""``mlmp open-loop``: drive the NAO body with a kinematic joint program, no CPG.

Writes ``DIR/summary.json`` (the gait measures of ``mlmp walk``, the program's
values, provenance), ``DIR/series.npz`` (time, CoM, torso angles, contacts,
joint targets) and ``DIR/open_loop.png``.  What it is for: the body's own
limits, apart from the CPG (see :mod:`mlmp_brian.open_loop`).
"""
import math
import os
import sys

from mlmp_brian.errors import InputError, SimulationFailed


def register(subparsers):
    parser = subparsers.add_parser(
        "open-loop", help="drive the body with a kinematic gait or reactive step (no CPG): "
                          "what the body can do by itself",
        description="Drive the simulated NAO with an open-loop joint program from "
                    "robot/open_loop.json (or --programs FILE): a gait from t = 0, and/or a "
                    "reactive step after a push. Without --gait the robot holds the walking "
                    "posture. Writes DIR/summary.json, DIR/series.npz and DIR/open_loop.png.")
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
                        help="a JSON file of programs (default the shipped robot/open_loop.json)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time (s)")
    parser.add_argument("--sole-spin", dest="sole_spin", type=float, default=None, metavar="M",
                        help="torsional friction of the sole contacts (m, default 0.02 as the "
                             "walking networks; with --from-walk the network's own)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.set_defaults(func=run)


def _overrides(items):
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"expected KEY=VALUE, got {item!r}", key="--set")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise InputError(f"expected a number for {key.strip()}, got {value!r}",
                             key="--set") from None
    return out


def plot(series, path, title):
    from mlmp_brian.open_loop import JOINTS
    from mlmp_brian.walk_plots import _plt, _save

    plt = _plt()
    t = series["t"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    com = series["com"] - series["com"][0]
    axes[0].plot(t, com[:, 0], label="CoM x (forward)")
    axes[0].plot(t, com[:, 1], label="CoM y (left)")
    axes[0].set_ylabel("displacement (m)")
    axes[0].legend(loc="best", fontsize=8)
    for k in (0, 2, 4, 6):
        axes[1].plot(t, series["target"][:, k], label=JOINTS[k])
    axes[1].set_ylabel("target (rad)")
    axes[1].legend(loc="best", fontsize=7, ncol=2)
    axes[2].plot(t, series["torso_rpy"][:, 0], label="torso roll")
    axes[2].plot(t, series["torso_rpy"][:, 1], label="torso pitch")
    axes[2].fill_between(t, -0.3, -0.3 + 0.1 * series["contact"][:, 0], step="post",
                         alpha=0.5, label="left contact")
    axes[2].fill_between(t, -0.45, -0.45 + 0.1 * series["contact"][:, 1], step="post",
                         alpha=0.5, label="right contact")
    axes[2].set_ylabel("rad")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(loc="best", fontsize=7, ncol=2)
    fig.suptitle(title)
    _save(fig, path)


def run(args):
    from pathlib import Path

    import numpy as np
    from tqdm import tqdm

    from mlmp_brian import open_loop
    from mlmp_brian.commands.stand import parse_push
    from mlmp_brian.provenance import atomic_path, dumps_line, output_folder, provenance, \
        write_json

    pushes = [parse_push(x) for x in args.push]
    if args.from_walk is not None and args.sole_spin is not None:
        raise InputError("the walking network sets the sole friction ([body] sole_spin); "
                         "--sole-spin is for programs from standing", key="--sole-spin")
    if args.from_walk is None and args.seed is not None:
        raise InputError("only the --from-walk circuit has a seed; the open-loop programs "
                         "are deterministic", key="--seed")
    seed = 0 if args.seed is None else args.seed
    sole_spin = 0.02 if args.sole_spin is None else args.sole_spin
    if not (math.isfinite(sole_spin) and sole_spin >= 0):
        raise InputError(f"expected a torsional friction >= 0 m, got {sole_spin}",
                         key="--sole-spin")
    over = _overrides(args.set)
    if over and args.gait is None and args.step is None:
        raise InputError("--set needs --gait or --step", key="--set")
    path = Path(args.programs) if args.programs else None
    gait = step = None
    if args.gait is not None:
        gait = open_loop.load_program("gaits", args.gait, path, over)
    if args.step is not None:
        step = open_loop.load_program("steps", args.step, path, over if gait is None else None)
    walk = None
    if args.from_walk is not None:      # read (and checked) before anything runs
        from mlmp_brian.network import load_network
        walk = load_network(args.from_walk)
    out = output_folder(args.out)
    quiet = (not sys.stderr.isatty()) or os.environ.get("CI", "").lower() in ("1", "true")
    with tqdm(total=int(round(args.duration / 0.01)), unit="tick", disable=quiet,
              leave=False) as bar:
        try:
            summary, series = open_loop.run(args.duration, gait, step, pushes, args.mirror,
                                            sole_spin, progress=bar.update,
                                            walk=walk, seed=seed,
                                            by_load=args.by_load)
        except SimulationFailed as exc:
            print(f"error: the walk of {args.from_walk} before the step failed: {exc}",
                  file=sys.stderr)
            return 1
    with atomic_path(out / "series.npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, joint_names=np.array(open_loop.JOINTS), **series)
    if len(series["t"]):        # empty when the walk fell before the step
        plot(series, out / "open_loop.png",
             f"open loop: gait {args.gait or '-'}, step {args.step or '-'}"
             + (f", push {pushes[0][0]:g} N" if pushes else "")
             + (f", from the walk of {args.from_walk}" if args.from_walk else ""))
    parameters = {"gait": args.gait, "gait_values": gait, "step": args.step,
                  "step_values": step, "mirror": bool(args.mirror),
                  "by_load": bool(args.by_load), "from_walk": args.from_walk, "pushes": pushes,
                  "duration_s": args.duration,
                  "sole_spin_m": None if args.from_walk else sole_spin,
                  "programs": str(path or open_loop.programs_path())}
    summary.update(provenance(seed=seed if args.from_walk else None,
                              parameters=parameters))
    write_json(out / "summary.json", summary)
    keys = ("fell", "fall_time_s", "distance_m", "mean_speed_mps", "steps", "step_length_m",
            "step_leg", "handover_s")
    print(dumps_line({k: summary[k] for k in keys if k in summary}))
    return 0
