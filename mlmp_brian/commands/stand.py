"""``mlmp stand``: hold the walking posture and check that the body stands.

The experiment is :func:`mlmp_brian.experiments.stand.run`; it writes
``DIR/summary.json``, ``DIR/stand.png`` and, with ``--video``, ``DIR/stand.mp4``
and ``DIR/stand_snapshot.png``.
"""


def register(subparsers):
    parser = subparsers.add_parser(
        "stand", help="hold NAO's walking posture in PyBullet and report how it stands",
        description="Hold the walking posture (hip pitch -0.4, knee 0.7, ankle pitch -0.35 rad) "
                    "and write DIR/summary.json and a plot.")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--slope", type=float, default=0.0,
                        help="ground slope (deg, positive uphill along the heading)")
    parser.add_argument("--friction", type=float, default=1.0, help="sole-ground friction")
    parser.add_argument("--push", action="append", default=[], metavar="N:DURATION:TIME[:DIR]",
                        help="a push of N newtons for DURATION s starting at TIME s, from "
                             "direction DIR deg (0 from behind, 180 from the front, 90 towards "
                             "the left); may be repeated")
    parser.add_argument("--video", action="store_true", help="also write an MP4 and a snapshot")
    parser.set_defaults(func=run)


def run(args):
    from mlmp_brian.experiments import stand
    from mlmp_brian.perturbations import parse_push
    from mlmp_brian.provenance import dumps_line

    pushes = [parse_push(x) for x in args.push]
    summary = stand.run(args.out, args.duration, args.slope, args.friction, pushes, args.video)
    print(dumps_line({k: summary[k] for k in ("total_mass_kg", "fell", "com_drift_m",
                                              "mean_vertical_foot_force_n", "weight_n")}))
    return 0
