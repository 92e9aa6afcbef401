"""``mlmp walk``: the MLMP-CPG walks the simulated NAO (paper Sect. 4-5).

Writes into ``--out`` (default ``runs/walk-SCENARIO``): ``summary.json``, the
recording ``recording.npz`` (every joint, neuron population, contact and torso
signal per control tick, compressed), PNG plots (joint angles, neurons, torso,
gait; the Poincaré figures for ``long``, Fig. 12 for ``push``, Fig. 8 for
``phase-reset``) and with ``--video`` an MP4.  A run whose network or body
becomes invalid (NaN, explosion) stops with ``status: failed`` and a reason,
keeps its recording and exits with status 1.  The walk itself is the library
call :func:`mlmp_brian.experiments.walk.run_walk`; this module turns the options
into a :class:`~mlmp_brian.experiments.walk.WalkOptions`.
"""
from mlmp_brian.errors import InputError
from mlmp_brian.scenarios import SCENARIOS

SCENARIO_NAMES = tuple(SCENARIOS)


def _ground_and_disturbances(parser):
    """--slope, --terrain, --push, --ball."""
    parser.add_argument("--slope", type=float, default=None, metavar="DEG",
                        help="ground slope (deg, positive uphill, negative downhill): one "
                             "infinite plane")
    parser.add_argument("--terrain", default=None, metavar="LENGTH:SLOPE,...",
                        help="ground of straight segments, m along the ground and deg, from "
                             "x = 0 where the robot starts, e.g. 1.5:0,1.5:11,1:0 (not with "
                             "--slope; the course scenario's: 1.5:0,1.5:11,1:0,1.5:-8,2:0)")
    parser.add_argument("--push", action="append", default=None, metavar="N:DURATION:TIME[:DIR]",
                        help="a push of N newtons for DURATION s at TIME s; DIR deg of the "
                             "heading (0 from behind, 180 from the front, 90 towards the left); "
                             "repeatable; replaces the scenario's pushes")
    parser.add_argument("--ball", action="append", default=None,
                        metavar="MASS:SPEED:TIME[:DIR]",
                        help="a ball of MASS kg thrown at SPEED m/s at the torso, released at "
                             "TIME s 0.4 m away; DIR deg of the heading (0 from behind, the "
                             "default); summary.json's impulse_ns is what it passed on "
                             "(0.5:7.2:9 passes about 3.4 N s, as 34 N x 0.1 s); repeatable")


def _physics(parser):
    """--solver-iterations."""
    parser.add_argument("--solver-iterations", dest="solver_iterations", default=None,
                        metavar="N", help="physics solver iterations per 1 ms step (default "
                        "50; fewer are faster and change the walks: docs/performance.md)")


def _imperfect_body(parser):
    """--friction, --mass-scale, --sensor-noise, --latency (mlmp_brian.imperfections)."""
    parser.add_argument("--friction", type=float, default=None, metavar="MU",
                        help="the ground's friction coefficient (default 1)")
    parser.add_argument("--mass-scale", dest="mass_scale", type=float, default=None,
                        metavar="PCT", help="each link's mass and inertia times a factor "
                        "uniform within +-PCT %% from the seed (default 0)")
    parser.add_argument("--sensor-noise", dest="sensor_noise", type=float, default=None,
                        metavar="SCALE", help="noise on the joint encoders, gyrometer, "
                        "accelerometer and foot force sensors, SCALE times the nominal levels "
                        "of NAO's sensors (docs/disturbances.md; default 0)")
    parser.add_argument("--latency", type=int, default=None, metavar="TICKS",
                        help="the joint targets reach the servos TICKS control ticks (10 ms "
                        "each) late (default 0)")


def _switches(parser):
    """Phase resetting, the recovery program, the descending controller: on or off."""
    parser.add_argument("--no-phase-resetting", dest="phase_resetting", action="store_false",
                        default=None, help="no phase resetting at foot landing (Sect. 4.3)")
    parser.add_argument("--phase-resetting", dest="phase_resetting", action="store_true",
                        help="phase resetting on (the default)")
    parser.add_argument("--no-reflex", dest="reflex", action="store_false", default=None,
                        help="no accelerometer-triggered recovery motor program (Sect. 5.3)")
    parser.add_argument("--reflex", dest="reflex", action="store_true",
                        help="recovery motor program on (the default)")
    parser.add_argument("--no-descending", dest="descending", action="store_false",
                        default=None, help="switch the network's descending controller off: "
                        "the descending controls stay the file's (and --at's)")
    parser.add_argument("--descending", dest="descending", action="store_true",
                        help="descending controller on (the default)")


def register(subparsers):
    parser = subparsers.add_parser(
        "walk", help=f"walk the NAO with the MLMP-CPG in PyBullet ({', '.join(SCENARIO_NAMES)})",
        description="Closed-loop walk of the simulated NAO driven by the MLMP-CPG. Without "
                    "options: 20 s on flat ground.")
    parser.add_argument("--scenario", default="flat", metavar="NAME",
                        help=f"one of {', '.join(SCENARIO_NAMES)} (default flat)")
    parser.add_argument("--duration", type=float, default=None, help="simulated time (s)")
    _ground_and_disturbances(parser.add_argument_group("ground and disturbances"))
    _switches(parser.add_argument_group("the loop's parts (each on by default)"))
    _imperfect_body(parser.add_argument_group("an imperfect body (a perfect one by default)"))
    _physics(parser.add_argument_group("physics"))
    parser.add_argument("--speed", type=float, default=None, metavar="V",
                        help="target speed (m/s) the descending controller turns into "
                             "descending controls (default the network's [descending] speed)")
    parser.add_argument("--sole-spin", dest="sole_spin", type=float, default=None, metavar="M",
                        help="torsional friction of the sole contacts (m; default the "
                             "network's [body] sole_spin, else 0)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the initial membrane potentials and of the posture "
                             "jitter (default 0)")
    parser.add_argument("--posture-jitter", dest="posture_jitter", type=float, default=None,
                        metavar="RAD", help="each leg joint's initial angle + uniform(-RAD, "
                        "RAD) from the seed (default 0.005; 0 turns it off)")
    parser.add_argument("--video", action="store_true", help="also write an MP4 video")
    parser.add_argument("--network", default=None, metavar="FILE",
                        help="network file or shipped name (default nao_walking, the one "
                             "walking circuit of every scenario)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a network value: POP.param, JOINT.POP.param, JOINT.M, "
                             "JOINT.posture, JOINT.SN.ROLE.alpha|theta, "
                             "programs.NAME.joints.JOINT.PF.param, "
                             "programs.NAME.resume.KEY, descending.KEY "
                             "(JOINT may be a glob: '*AnklePitch.posture=-0.4'; a control the "
                             "descending controller sets needs --no-descending)")
    parser.add_argument("--at", action="append", default=[], metavar="TIME:KEY=VALUE",
                        help="change a descending control during the run, e.g. "
                             "'10:*AnklePitch.PF.theta_MLR=0.15'; repeatable")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output folder (default runs/walk-SCENARIO)")
    parser.set_defaults(func=run)


def _integer(text, option):
    """An integer option's text as int (None stays None); InputError, one line, if not."""
    if text is None:
        return None
    try:
        return int(text)
    except ValueError:
        raise InputError(f"expected an integer >= 1, got {text!r}", key=option) from None


def options_from(args):
    """The :class:`~mlmp_brian.experiments.walk.WalkOptions` of the parsed options."""
    from mlmp_brian.experiments.walk import WalkOptions
    settings = []
    for item in args.set:
        if "=" not in item:
            raise InputError(f"expected KEY=VALUE, got {item!r}", key="--set")
        settings.append(tuple(item.split("=", 1)))
    return WalkOptions(scenario=args.scenario, duration=args.duration, slope=args.slope,
                       terrain=args.terrain, posture_jitter=args.posture_jitter,
                       pushes=args.push, balls=args.ball, phase_resetting=args.phase_resetting,
                       reflex=args.reflex, descending=args.descending, speed=args.speed,
                       sole_spin=args.sole_spin,
                       solver_iterations=_integer(args.solver_iterations, "--solver-iterations"),
                       friction=args.friction, mass_scale=args.mass_scale,
                       sensor_noise=args.sensor_noise, latency=args.latency,
                       seed=args.seed, video=args.video,
                       network=args.network, settings=settings, schedule=list(args.at))


def run(args):
    from mlmp_brian.experiments.walk import failed, report_lines, run_walk
    summary = run_walk(options_from(args), args.out)
    print("\n".join(report_lines(summary)))
    return 1 if failed(summary) else 0
