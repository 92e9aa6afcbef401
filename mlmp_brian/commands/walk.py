"""``mlmp walk``: the MLMP-CPG walks the simulated NAO (paper Sect. 4-5).

Writes into ``--out`` (default ``runs/walk-SCENARIO``): ``summary.json``, the
recording ``recording.npz`` (every joint, neuron population, contact and torso
signal per control tick, compressed), PNG plots (joint angles, neurons, torso,
gait; the Poincaré figures for ``long``, Fig. 12 for ``push``, Fig. 8 for
``phase-reset``) and with ``--video`` an MP4.  A run whose network or body
becomes invalid (NaN, explosion) stops with ``status: failed`` and a reason,
keeps its recording and exits with status 1.
"""
import math
import os
import sys

from mlmp_brian.errors import InputError

SCENARIO_NAMES = ("flat", "uphill", "long", "push", "phase-reset")


def register(subparsers):
    parser = subparsers.add_parser(
        "walk", help="walk the NAO with the MLMP-CPG in PyBullet (flat, uphill, long, push, "
                     "phase-reset)",
        description="Closed-loop walk of the simulated NAO driven by the MLMP-CPG. Without "
                    "options: 20 s on flat ground.")
    parser.add_argument("--scenario", default="flat", metavar="NAME",
                        help=f"one of {', '.join(SCENARIO_NAMES)} (default flat)")
    parser.add_argument("--duration", type=float, default=None, help="simulated time (s)")
    parser.add_argument("--slope", type=float, default=None, metavar="DEG",
                        help="ground slope (deg, positive uphill, negative downhill)")
    parser.add_argument("--push", action="append", default=None, metavar="N:DURATION:TIME[:DIR]",
                        help="a push of N newtons for DURATION s at TIME s; DIR deg of the "
                             "heading (0 from behind, 180 from the front, 90 towards the left); "
                             "repeatable; replaces the scenario's pushes")
    parser.add_argument("--no-phase-resetting", dest="phase_resetting", action="store_false",
                        default=None, help="no phase resetting at foot landing (Sect. 4.3)")
    parser.add_argument("--phase-resetting", dest="phase_resetting", action="store_true",
                        help="phase resetting on (the default)")
    parser.add_argument("--no-reflex", dest="reflex", action="store_false", default=None,
                        help="no accelerometer-triggered recovery motor program (Sect. 5.3)")
    parser.add_argument("--reflex", dest="reflex", action="store_true",
                        help="recovery motor program on (the default)")
    parser.add_argument("--slope-modulation", dest="slope_modulation", action="store_true",
                        default=None, help="ankle descending control for the slope (paper "
                                           "alpha_MLR = -0.2, theta_MLR = 0.15 at 11 deg)")
    parser.add_argument("--no-slope-modulation", dest="slope_modulation", action="store_false",
                        help="no slope modulation (uphill's default is on)")
    parser.add_argument("--sole-spin", dest="sole_spin", type=float, default=None, metavar="M",
                        help="torsional friction of the sole contacts (m; default the "
                             "network's [body] sole_spin, else 0)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the initial membrane potentials (default 0)")
    parser.add_argument("--video", action="store_true", help="also write an MP4 video")
    parser.add_argument("--network", default=None, metavar="FILE",
                        help="network file or shipped name (default the scenario's: "
                             "nao_walking_long_steps for flat, nao_walking_quarter for "
                             "phase-reset, nao_walking_uphill for uphill and long, "
                             "nao_walking_push for push)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a network value: POP.param, JOINT.POP.param, JOINT.M, "
                             "JOINT.posture (JOINT may be a glob: '*AnklePitch.PF.theta_MLR=0.1')")
    parser.add_argument("--at", action="append", default=[], metavar="TIME:KEY=VALUE",
                        help="change a descending control during the run, e.g. "
                             "'10:*AnklePitch.PF.theta_MLR=0.15'; repeatable")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output folder (default runs/walk-SCENARIO)")
    parser.set_defaults(func=run)


def _parse_set(items, spec):
    from mlmp_brian.closed_loop import expand_key
    out = {}
    for item in items:
        if "=" not in item:
            raise InputError(f"expected KEY=VALUE, got {item!r}", key="--set")
        key, value = item.split("=", 1)
        for k in expand_key(spec, key.strip()):
            out[k] = value.strip()
    return out


def _tty_progress(total, desc):
    from tqdm import tqdm
    quiet = (not sys.stderr.isatty()) or os.environ.get("CI", "").lower() in ("1", "true")
    return tqdm(total=total, desc=desc, unit="tick", disable=quiet, leave=False)


def prepare(args):
    """Scenario, network spec and loop configuration from the parsed options."""
    from mlmp_brian import scenarios
    from mlmp_brian.closed_loop import LoopConfig, parse_schedule
    from mlmp_brian.commands.stand import parse_push
    from mlmp_brian.network import load_network

    sc = scenarios.get_scenario(args.scenario)
    if args.duration is not None:
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise InputError(f"duration must be > 0 s, got {args.duration}", key="--duration")
        sc.duration = args.duration
    if args.slope is not None:
        if not math.isfinite(args.slope):
            raise InputError("slope must be finite", key="--slope")
        sc.slope_deg = args.slope
    if args.sole_spin is not None and not (math.isfinite(args.sole_spin) and args.sole_spin >= 0):
        raise InputError(f"expected a torsional friction >= 0 m, got {args.sole_spin}",
                         key="--sole-spin")
    if args.push is not None:
        sc.pushes = [parse_push(x) for x in args.push]
    for name in ("phase_resetting", "reflex", "slope_modulation"):
        if getattr(args, name) is not None:
            setattr(sc, name, getattr(args, name))
    if args.network is not None:
        sc.network = args.network
    base = load_network(sc.network)
    settings = {}
    if sc.slope_modulation:
        settings.update(_parse_set([f"{k}={v}" for k, v in
                                    scenarios.slope_modulation(sc.slope_deg).items()], base))
    settings.update(_parse_set(args.set, base))
    spec = load_network(sc.network, overrides=settings)
    schedule = [parse_schedule(x) for x in args.at]
    config = LoopConfig(duration=sc.duration, slope_deg=sc.slope_deg, pushes=list(sc.pushes),
                        phase_resetting=sc.phase_resetting, reflex=sc.reflex,
                        schedule=schedule, seed=args.seed, sole_spin=args.sole_spin,
                        video_every=4 if args.video else 0)
    return sc, spec, config, settings


def simulate(spec, config, out_dir=None, video=False, label="walk", record_name="recording.npz"):
    """Run one closed loop; return (summary fields, recording arrays, loop facts).

    The recording is written to ``out_dir / record_name`` also when the run fails.
    """
    import time

    from mlmp_brian.analysis.gait import gait_summary, landings
    from mlmp_brian.closed_loop import ClosedLoop

    loop = ClosedLoop(spec, config)
    camera = None
    try:
        if video:
            from mlmp_brian.camera import FollowCamera
            camera = FollowCamera(loop.body)
            loop.camera = camera
        progress = _tty_progress(int(round(config.duration / config.control_dt)), label)
        t0 = time.perf_counter()
        try:
            failure = loop.run(progress)
        finally:
            progress.close()
        wall = time.perf_counter() - t0
        rec = loop.recorder.arrays()
        if out_dir is not None:
            loop.recorder.save(out_dir / record_name)
        simulated = float(loop.body.time)
        fell = loop.fell_at is not None
        g = gait_summary(rec["t"], rec["com"], rec["torso_rpy"], rec["contact"],
                         config.slope_deg, loop.fell_at)
        facts = {
            "failure": failure, "simulated_s": simulated, "wall_s": wall, "fell": fell,
            "fall_time_s": loop.fell_at, "gait": g,
            "landings": landings(rec["t"], rec["contact"]),
            "phase_resets": list(loop.reset_times),
            "program_switched_at_s": loop.program_switched_at,
            "program_mirrored": loop.program_mirrored,
            "total_mass_kg": loop.body.total_mass(),
            "sole_spin_m": loop.body.sole_spin,
            "standing_at_end": not loop.body.fell(),
        }
        if camera is not None and out_dir is not None and camera.frames:
            camera.write_video(out_dir / f"{label}.mp4", fps=1.0 / (4 * config.control_dt))
            camera.snapshot(out_dir / f"{label}_snapshot.png")
        return facts, rec
    finally:
        loop.close()


def summary_of(sc, config, facts, seed, settings):
    """The summary.json fields of the issue, from one run's facts."""
    from mlmp_brian.provenance import versions
    g = facts["gait"]
    failure = facts["failure"]
    out = {
        "scenario": sc.name,
        "status": "failed" if failure is not None else "ok",
        "simulated_s": facts["simulated_s"],
        "fell": facts["fell"],
        "fall_time_s": facts["fall_time_s"],
        "distance_m": g["distance_m"],
        "mean_speed_mps": g["mean_speed_mps"],
        "lateral_drift_m": g["lateral_drift_m"],
        "heading_change_deg": g["heading_change_deg"],
        "steps": g["steps"],
        "step_length_m": g["step_length_m"],
        "cadence_steps_per_s": g["cadence_steps_per_s"],
        "slope_deg": config.slope_deg,
        "sole_spin_m": facts["sole_spin_m"],
        "push": [{"force_n": f, "duration_s": d, "start_s": s, "direction_deg": a}
                 for f, d, s, a in config.pushes] or None,
        "phase_resetting": config.phase_resetting,
        "reflex": config.reflex,
        "seed": seed,
        "wall_s": facts["wall_s"],
        "real_time_factor": facts["simulated_s"] / facts["wall_s"] if facts["wall_s"] else None,
        "versions": versions(),
    }
    if failure is not None:
        out["reason"] = failure.reason
        out["failed_at_s"] = failure.time_s
    out["phase_resets"] = len(facts["phase_resets"])
    out["program_switched_at_s"] = facts["program_switched_at_s"]
    out["program_mirrored"] = facts["program_mirrored"]
    out["walking_time_s"] = g["walking_time_s"]
    out["total_mass_kg"] = facts["total_mass_kg"]
    out["settings"] = {k: str(v) for k, v in settings.items()}
    return out


def _plots(rec, facts, out, title):
    from mlmp_brian import walk_plots
    walk_plots.joint_angles(rec, out / "joints.png", f"{title}: joint angles")
    walk_plots.neurons(rec, out / "neurons.png", f"{title}: RG, PF, MN (left side)")
    walk_plots.torso(rec, out / "torso.png", f"{title}: torso")
    walk_plots.gait(rec, out / "gait.png", facts["landings"], facts["phase_resets"],
                    f"{title}: gait")


def run(args):
    from mlmp_brian import walk_plots
    from mlmp_brian.provenance import output_folder, write_json

    sc, spec, config, settings = prepare(args)
    out = output_folder(args.out or f"runs/walk-{sc.name}")

    if sc.compare_phase_resetting:
        return _run_phase_reset(sc, spec, config, settings, args, out)

    facts, rec = simulate(spec, config, out, video=args.video, label=f"walk-{sc.name}")
    summary = summary_of(sc, config, facts, args.seed, settings)
    if sc.poincare:
        summary["poincare"] = _poincare(rec, facts, out)
    if config.pushes:
        end = max(s + d for _, d, s, _ in config.pushes)
        summary["standing_5s_after_push"] = _standing_after(facts, end + 5.0)
        if facts["program_switched_at_s"] is not None or config.reflex:
            walk_plots.pattern_switch(rec, facts["program_switched_at_s"], out / "fig12.png",
                                      f"{sc.name}: motor program switch")
    write_json(out / "summary.json", summary)
    _plots(rec, facts, out, f"{sc.name}")
    _print(summary)
    return 1 if summary["status"] == "failed" else 0


def _standing_after(facts, t):
    """Whether the robot had not fallen by time ``t`` (and the run reached it)."""
    if facts["fall_time_s"] is not None:
        return facts["fall_time_s"] > t
    return facts["simulated_s"] >= t - 1e-9


def _poincare(rec, facts, out):
    import numpy as np

    from mlmp_brian import walk_plots
    from mlmp_brian.analysis.poincare import poincare
    t = rec["t"]
    end = len(t)
    if facts["fall_time_s"] is not None:
        end = int(np.searchsorted(t, facts["fall_time_s"]))
    fp = poincare(t[:end], rec["torso_rpy"][:end, 1])
    walk_plots.poincare({k: v[:end] if getattr(v, "ndim", 0) and len(v) == len(t) else v
                         for k, v in rec.items()}, fp, out / "poincare.png",
                        "torso inclination (pitch): phase diagram, return map, cobweb")
    return {"r_star": fp["r_star"], "map_slope": fp["map_slope"], "returns": fp["returns"],
            "fitted": fp["fitted"], "residual_sd": fp["residual_sd"],
            "section": "torso pitch maxima (inclination velocity + to -)"}


def _run_phase_reset(sc, spec, config, settings, args, out):
    """Fig. 8: the same push held for a step, with and without phase resetting."""
    import copy

    from mlmp_brian import scenarios, walk_plots
    from mlmp_brian.body import NaoBody
    from mlmp_brian.provenance import write_json

    if not config.pushes:
        with NaoBody() as body:
            mass = body.total_mass()
        force = scenarios.phase_reset_force(mass)
        step_s = 0.5 * _gait_period(spec)
        config.pushes = [(force, step_s, 6.0, 0.0)]
    runs, recs = {}, {}
    for on in (True, False):
        cfg = copy.deepcopy(config)
        cfg.phase_resetting = on
        label = "with_resetting" if on else "without_resetting"
        facts, rec = simulate(spec, cfg, out, video=args.video and on, label=f"walk-{label}",
                              record_name=f"recording_{label}.npz")
        runs[label] = summary_of(sc, cfg, facts, args.seed, settings)
        recs[label] = rec
        _plots(rec, facts, out / label, f"{sc.name} {label.replace('_', ' ')}")
    summary = dict(runs["with_resetting"])
    summary["comparison"] = {k: {f: v[f] for f in ("fell", "fall_time_s", "distance_m",
                                                  "mean_speed_mps", "steps", "phase_resets",
                                                  "status")}
                             for k, v in runs.items()}
    f, d, s, a = config.pushes[0]
    summary["push_scaling"] = ("Fig. 8 used 10 N on a 22 kg biped held for a whole step; the "
                               f"same force per kg on this {runs['with_resetting']['total_mass_kg']:.2f}"
                               f" kg robot is {f:.2f} N, held {d:.3f} s (one step)")
    walk_plots.phase_reset_comparison(recs, out / "fig8.png", config.pushes)
    write_json(out / "summary.json", summary)
    _print(summary)
    for k, v in summary["comparison"].items():
        print(f"  {k}: fell={v['fell']} distance={v['distance_m']:.3f} m "
              f"resets={v['phase_resets']}")
    return 1 if any(v["status"] == "failed" for v in runs.values()) else 0


def _gait_period(spec):
    """Period (s) of the hip pitch rhythm of a network, from an open-loop run of its RG."""
    from brian2 import second

    import numpy as np

    from mlmp_brian import engine
    from mlmp_brian.network import build
    from mlmp_brian.simulate import run_network
    engine.configure()
    cpg = build(spec, open_loop=True, name="period")
    k = cpg.rg_index(spec.joint_names[0], "E")
    for name in spec.joint_names:
        if name.endswith("HipPitch"):
            k = cpg.rg_index(name, "E")
            break
    from mlmp_brian.simulate import antiphase_pulses
    res = run_network(cpg, 4.0, antiphase_pulses(0.0, 0.05, 2.0), record=[("RG", "V")],
                      record_dt=float(spec.dt / second))
    v = res["RG.V"][:, k]
    t = res["t"]
    up = t[np.flatnonzero((v[1:] > 0) & (v[:-1] <= 0))]
    up = up[up > 1.0]
    return float(np.median(np.diff(up))) if len(up) > 2 else 0.75


def _print(summary):
    from mlmp_brian.provenance import dumps_line
    keys = ("scenario", "status", "simulated_s", "fell", "fall_time_s", "distance_m",
            "mean_speed_mps", "steps", "step_length_m", "lateral_drift_m", "real_time_factor")
    line = {k: summary.get(k) for k in keys}
    if "poincare" in summary:
        line["poincare"] = {k: summary["poincare"][k] for k in ("r_star", "map_slope")}
    if "reason" in summary:
        line["reason"] = summary["reason"]
    print(dumps_line(line))
