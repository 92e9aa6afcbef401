"""The closed-loop walk of the simulated NAO as a library call (paper Sect. 4-5).

:func:`run_walk` is what ``mlmp walk``, the sweep's ``walk`` task and the tests
call: a :class:`WalkOptions` and an output folder in, the ``summary.json`` fields
out.  The folder receives ``summary.json``, ``recording.npz`` (every joint,
population, contact and torso signal per control tick), PNG plots (the Poincaré
figures for ``long``, Fig. 12 after a push, Fig. 8 for ``phase-reset``) and with
``video`` an MP4.  A run whose state becomes invalid (NaN, explosion) ends with
``status: failed`` and a reason, and keeps its recording.

Example::

    from mlmp_brian.experiments.walk import WalkOptions, run_walk
    summary = run_walk(WalkOptions(scenario="push", duration=10.0, seed=0), "runs/push")
    print(summary["fell"], summary["distance_m"])
"""
import math
import time
from dataclasses import dataclass, field
from itertools import zip_longest
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.experiments.walk_metrics import (  # noqa: F401 (reached_end_at: API)
    disturbances, poincare_summary, push_outcome, reached_end_at)

#: the fields ``mlmp walk`` prints as its one-line summary
PRINTED = ("scenario", "status", "simulated_s", "fell", "fall_time_s", "distance_m",
           "mean_speed_mps", "steps", "step_length_m", "lateral_drift_m", "real_time_factor")
#: the per-run fields of the Fig. 8 comparison
COMPARED = ("fell", "fall_time_s", "distance_m", "mean_speed_mps", "steps", "phase_resets",
            "status")


@dataclass
class WalkOptions:
    """One walk: a scenario and what replaces its defaults (None keeps the scenario's).

    Attributes
    ----------
    scenario : str
        A name of :data:`mlmp_brian.scenarios.SCENARIOS` (or an alias).
    duration : float, optional
        Simulated time (s).
    slope : float, optional
        Ground slope (deg, positive uphill): the infinite plane.
    terrain : str or list of (float, float), optional
        Ground of segments instead of the plane: ``"LENGTH:SLOPE,..."`` or
        ``[(length m, slope deg), ...]`` (:mod:`mlmp_brian.terrain`); not with ``slope``.
    pushes : list, optional
        Pushes replacing the scenario's: ``"N:DURATION:TIME[:DIR]"`` strings (N, s, s,
        deg of the heading, 0 from behind) or ``(force N, duration s, start s, dir deg)``.
    balls : list, optional
        Balls thrown at the torso: ``"MASS:SPEED:TIME[:DIR]"`` strings (kg, m/s, s, deg;
        :func:`mlmp_brian.perturbations.parse_ball`) or such tuples.
    phase_resetting, reflex, descending : bool, optional
        Phase resetting at foot landing (Sect. 4.3), the recovery motor program
        (Sect. 5.3), the network's descending controller (slope and speed).
    speed : float, optional
        Target speed (m/s) of the descending controller; None: the network's.
    sole_spin : float, optional
        Torsional friction of the sole contacts (m); None: the network's [body] value.
    solver_iterations : int, optional
        Physics solver iterations per 1 ms step (an integer >= 1); None: 50
        (:data:`mlmp_brian.world.SOLVER_ITERATIONS`).
    friction, mass_scale, sensor_noise, latency : optional
        An imperfect body (:mod:`mlmp_brian.imperfections`): the ground's friction
        coefficient (1), each link's mass within ±``mass_scale`` % (0), times the
        nominal sensor noise (0), the actuation delay in control ticks (0).
    seed : int
        Seed of the initial membrane potentials, of the posture jitter and of the
        imperfections (masses, noise, bumps).
    posture_jitter : float, optional
        Each leg joint's initial angle + uniform(-j, j) (rad) from the seed; None:
        :class:`~mlmp_brian.closed_loop.LoopConfig`'s default, 0 turns it off.
    video : bool
        Also write an MP4 video and a snapshot.
    network : str, optional
        Network file or shipped name replacing the scenario's.
    settings : list of (str, object)
        ``--set`` overrides in order (a later one wins; a joint may be a glob).
    schedule : list of str
        ``"TIME:KEY=VALUE"`` descending-control changes during the run (``--at``).
    """

    scenario: str = "flat"
    duration: float = None
    slope: float = None
    terrain: object = None
    pushes: list = None
    balls: list = None
    phase_resetting: bool = None
    reflex: bool = None
    descending: bool = None
    speed: float = None
    sole_spin: float = None
    solver_iterations: int = None
    friction: float = None
    mass_scale: float = None
    sensor_noise: float = None
    latency: int = None
    seed: int = 0
    posture_jitter: float = None
    video: bool = False
    network: str = None
    settings: list = field(default_factory=list)
    schedule: list = field(default_factory=list)


def _expand_settings(pairs, spec):
    """``[(KEY, VALUE)]`` -> ``{key: value text}`` with glob joints expanded, in order."""
    from mlmp_brian.network_file import expand_key
    out = {}
    for key, value in pairs:
        for k in expand_key(spec, str(key).strip()):
            out[k] = str(value).strip()
    return out


def _override_scenario(sc, options):
    """Apply the options that replace a scenario's defaults (checked: InputError)."""
    from mlmp_brian.perturbations import parse_ball, parse_push
    if options.duration is not None:
        if not (math.isfinite(options.duration) and options.duration > 0):
            raise InputError(f"duration must be > 0 s, got {options.duration}", key="--duration")
        sc.duration = options.duration
    if options.slope is not None and options.terrain is not None:
        raise InputError("give --slope (one infinite plane) or --terrain (segments), not both",
                         key="--terrain")
    if options.slope is not None:
        if not math.isfinite(options.slope):
            raise InputError("slope must be finite", key="--slope")
        sc.slope_deg = options.slope
        sc.terrain = None
    if options.terrain is not None:
        sc.terrain = options.terrain
    if sc.terrain is not None:   # the robot starts on the first segment
        from mlmp_brian.terrain import as_terrain
        from mlmp_brian.closed_loop import LoopConfig
        from mlmp_brian.world import check_terrain
        sc.terrain = as_terrain(sc.terrain)
        check_terrain(sc.terrain, LoopConfig.friction if options.friction is None
                      else options.friction, False, "--terrain")
        sc.slope_deg = sc.terrain.segments[0][1]
    jitter = options.posture_jitter
    if jitter is not None and not (math.isfinite(jitter) and jitter >= 0):
        raise InputError(f"expected a jitter >= 0 rad, got {jitter}", key="--posture-jitter")
    spin = options.sole_spin
    if spin is not None and not (math.isfinite(spin) and spin >= 0):
        raise InputError(f"expected a torsional friction >= 0 m, got {spin}", key="--sole-spin")
    from mlmp_brian.world import check_solver_iterations
    check_solver_iterations(options.solver_iterations, "--solver-iterations")
    if options.pushes is not None:
        sc.pushes = [parse_push(p) if isinstance(p, str) else tuple(p) for p in options.pushes]
    sc.balls = [parse_ball(b if isinstance(b, str) else ":".join(str(x) for x in b))
                for b in options.balls or ()]
    if options.speed is not None and not (math.isfinite(options.speed) and options.speed > 0):
        raise InputError(f"expected a target speed > 0 m/s, got {options.speed}", key="--speed")
    for name in ("phase_resetting", "reflex", "descending"):
        if getattr(options, name) is not None:
            setattr(sc, name, getattr(options, name))
    if options.network is not None:
        sc.network = options.network
    return sc


def prepare(options):
    """Scenario, network spec, loop configuration and expanded ``--set`` settings.

    Everything is checked here, before any simulation: bad input raises
    :class:`~mlmp_brian.errors.InputError`.
    """
    from mlmp_brian import scenarios
    from mlmp_brian.closed_loop import LoopConfig, parse_schedule
    from mlmp_brian.network import load_network

    from mlmp_brian.imperfections import DEFAULTS, check_imperfection
    sc = _override_scenario(scenarios.get_scenario(options.scenario), options)
    imperfect = {k: check_imperfection(k, getattr(options, k)) for k in DEFAULTS}
    base = load_network(sc.network)
    settings = {}
    pairs = options.settings.items() if isinstance(options.settings, dict) else options.settings
    settings.update(_expand_settings(pairs, base))
    spec = load_network(sc.network, overrides=settings)
    if sc.descending:
        from mlmp_brian.network_descending import check_not_controlled
        check_not_controlled(spec, settings, "--set", "--set")
    schedule = [parse_schedule(x) for x in options.schedule]
    if options.speed is not None and not (sc.descending and spec.descending):
        raise InputError(f"network {spec.name} has no descending controller to set the speed"
                         if not spec.descending else "--speed needs the descending controller "
                         "(drop --no-descending)", key="--speed")
    config = LoopConfig(duration=sc.duration, slope_deg=sc.slope_deg, pushes=list(sc.pushes),
                        balls=list(sc.balls),
                        phase_resetting=sc.phase_resetting, reflex=sc.reflex,
                        descending=sc.descending, speed=options.speed,
                        schedule=schedule, seed=options.seed, sole_spin=options.sole_spin,
                        solver_iterations=options.solver_iterations, **imperfect,
                        video_every=4 if options.video else 0,
                        terrain=None if sc.terrain is None else list(sc.terrain.segments),
                        rough=0.0 if sc.terrain is None else sc.terrain.rough)
    if options.posture_jitter is not None:
        config.posture_jitter = float(options.posture_jitter)
    return sc, spec, config, settings


def _loop_facts(loop, rec, failure, wall, config):
    """What a finished loop tells the summary: fall, gait, resets, program switch, mass."""
    from mlmp_brian.analysis.gait import gait_summary, landings
    from mlmp_brian.loop.descending import descending_summary
    from mlmp_brian.provenance import network_identity
    g = gait_summary(rec["t"], rec["com"], rec["torso_rpy"], rec["contact"],
                     config.slope_deg, loop.fell_at)
    return {
        "failure": failure, "simulated_s": float(loop.body.time), "wall_s": wall,
        "fell": loop.fell_at is not None, "fall_time_s": loop.fell_at, "gait": g,
        "landings": landings(rec["t"], rec["contact"]),
        "phase_resets": list(loop.reset_times),
        "program_switched_at_s": loop.program_switched_at,
        "program_resumed_at_s": loop.program_resumed_at,
        "program_switches": loop.program_switches,
        "program": loop.program_name,
        "program_mirrored": loop.program_mirrored,
        "total_mass_kg": loop.body.total_mass(),
        "ball_impulses_ns": loop.body.ball_impulses(),
        "sole_spin_m": loop.body.sole_spin,
        "solver_iterations": loop.body.solver_iterations,
        "slope_deg": config.slope_deg,
        "standing_at_end": not loop.body.fell(),
        "network": network_identity(loop.spec),
        "descending": descending_summary(loop, rec),
        "reached_end_at_s": reached_end_at(rec, loop.body.terrain, loop.fell_at),
    }


def simulate(spec, config, out_dir=None, video=False, label="walk", record_name="recording.npz",
             progress=None):
    """Run one closed loop; return (loop facts, recording arrays).

    The recording is written to ``out_dir / record_name`` also when the run fails.
    ``progress(total_ticks, label)`` makes the progress bar (default
    :func:`mlmp_brian.progress.bar`, quiet in batches).
    """
    from mlmp_brian.closed_loop import ClosedLoop
    from mlmp_brian.progress import bar

    loop = ClosedLoop(spec, config)
    camera = None
    try:
        if video:
            from mlmp_brian.camera import FollowCamera
            camera = FollowCamera(loop.body)
            loop.camera = camera
        ticks = int(round(config.duration / config.control_dt))
        shown = progress(ticks, label) if progress is not None else bar(ticks, label)
        t0 = time.perf_counter()
        try:
            failure = loop.run(shown)
        finally:
            shown.close()
        wall = time.perf_counter() - t0
        rec = loop.recorder.arrays()
        if out_dir is not None:
            loop.recorder.save(Path(out_dir) / record_name)
        facts = _loop_facts(loop, rec, failure, wall, config)
        if camera is not None and out_dir is not None and camera.frames:
            camera.write_video(Path(out_dir) / f"{label}.mp4", fps=1.0 / (4 * config.control_dt))
            camera.snapshot(Path(out_dir) / f"{label}_snapshot.png")
        return facts, rec
    finally:
        loop.close()


def summary_of(sc, config, facts, seed, settings):
    """The ``summary.json`` fields of one run, from its facts."""
    from mlmp_brian.imperfections import summary_fields
    from mlmp_brian.perturbations import ball_arrival_s
    from mlmp_brian.provenance import compiler, versions
    g = facts["gait"]
    failure = facts["failure"]
    out = {
        "scenario": sc.name,
        "status": "failed" if failure is not None else "ok",
        "simulated_s": facts["simulated_s"],
        "fell": facts["fell"],
        "fall_time_s": facts["fall_time_s"],
        **{k: g[k] for k in ("distance_m", "mean_speed_mps", "lateral_drift_m",
                             "heading_change_deg", "steps", "step_length_m",
                             "cadence_steps_per_s")},
        "network": facts["network"],
        "descending": facts["descending"],
        "slope_deg": config.slope_deg,
        "posture_jitter_rad": config.posture_jitter,
        "sole_spin_m": facts["sole_spin_m"],
        "solver_iterations": facts["solver_iterations"],
        **summary_fields(config.friction, config.mass_scale, config.sensor_noise,
                         config.latency, config.control_dt),
        "push": [{"force_n": f, "duration_s": d, "start_s": s, "direction_deg": a}
                 for f, d, s, a in config.pushes] or None,
        "ball": [{"mass_kg": m, "speed_mps": v, "released_s": t, "direction_deg": a,
                  "momentum_ns": m * v, "arrives_s": ball_arrival_s((m, v, t, a)),
                  "impulse_ns": impulse}
                 # a ball the run ended before releasing has passed nothing on: None
                 for (m, v, t, a), impulse in zip_longest(config.balls,
                                                          facts["ball_impulses_ns"])] or None,
        "phase_resetting": config.phase_resetting,
        "reflex": config.reflex,
        "seed": seed,
        "wall_s": facts["wall_s"],
        "real_time_factor": facts["simulated_s"] / facts["wall_s"] if facts["wall_s"] else None,
        "versions": versions(),
        "compiler": compiler(),
    }
    if failure is not None:
        out["reason"] = failure.reason
        out["failed_at_s"] = failure.time_s
    out["phase_resets"] = len(facts["phase_resets"])
    out["program_switched_at_s"] = facts["program_switched_at_s"]
    out["program_resumed_at_s"] = facts["program_resumed_at_s"]
    out["program_switches"] = facts["program_switches"]
    out["program"] = facts["program"]
    out["program_mirrored"] = facts["program_mirrored"]
    out["walking_time_s"] = g["walking_time_s"]
    out["total_mass_kg"] = facts["total_mass_kg"]
    if config.terrain is not None:
        out["terrain"] = [list(s) for s in config.terrain]
        out["rough_m"] = config.rough
        out["reached_end"] = facts["reached_end_at_s"] is not None
        out["reached_end_at"] = facts["reached_end_at_s"]
    out["settings"] = {k: str(v) for k, v in settings.items()}
    return out


def plots(rec, facts, out, title):
    """The four plots of every walk: joint angles, neurons, torso, gait."""
    from mlmp_brian import walk_plots
    out = Path(out)
    walk_plots.joint_angles(rec, out / "joints.png", f"{title}: joint angles")
    walk_plots.neurons(rec, out / "neurons.png", f"{title}: RG, PF, MN (left side)")
    walk_plots.torso(rec, out / "torso.png", f"{title}: torso")
    walk_plots.gait(rec, out / "gait.png", facts["landings"], facts["phase_resets"],
                    f"{title}: gait")
    if "descending_slope_deg" in rec:
        walk_plots.descending(rec, out / "descending.png",
                              rec.get("true_slope_deg", facts["slope_deg"]),
                              f"{title}: descending controller")


def walk_run(sc, spec, config, settings, out=None, video=False, progress=None):
    """One walk of a scenario: (summary, recording arrays, loop facts).

    With an output folder ``out`` the summary, recording and plots are written
    there (what ``mlmp walk`` leaves); without, nothing is written (a notebook's
    walk, :func:`mlmp_brian.walk_result.walk`)."""
    from mlmp_brian import walk_plots
    from mlmp_brian.provenance import write_json
    facts, rec = simulate(spec, config, out, video=video, label=f"walk-{sc.name}",
                          progress=progress)
    summary = summary_of(sc, config, facts, config.seed, settings)
    if sc.poincare:
        summary["poincare"] = poincare_summary(rec, facts, out)
    if config.pushes or config.balls:
        summary.update(push_outcome(rec, facts, disturbances(config)))
        if out is not None and (facts["program_switched_at_s"] is not None or config.reflex):
            walk_plots.pattern_switch(rec, facts["program_switched_at_s"], out / "fig12.png",
                                      f"{sc.name}: motor program switch")
    if out is not None:
        write_json(out / "summary.json", summary)
        plots(rec, facts, out, f"{sc.name}")
    return summary, rec, facts


def walk_once(sc, spec, config, settings, out, video=False, progress=None):
    """One walk of a scenario into ``out``: summary (also written), plots; returns it."""
    return walk_run(sc, spec, config, settings, out, video, progress)[0]


def report_lines(summary):
    """What ``mlmp walk`` prints: the summary's main fields as one JSON line, then one
    line per run of a Fig. 8 comparison."""
    from mlmp_brian.provenance import dumps_line
    line = {k: summary.get(k) for k in PRINTED}
    if "poincare" in summary:
        line["poincare"] = {k: summary["poincare"][k] for k in ("r_star", "map_slope")}
    if "reason" in summary:
        line["reason"] = summary["reason"]
    return [dumps_line(line)] + [
        f"  {k}: fell={v['fell']} distance={v['distance_m']:.3f} m resets={v['phase_resets']}"
        for k, v in summary.get("comparison", {}).items()]


def failed(summary):
    """Whether a walk's summary (or one run of its Fig. 8 comparison) failed."""
    runs = [summary] + list(summary.get("comparison", {}).values())
    return any(r.get("status") == "failed" for r in runs)


def run_walk(options, out_dir=None, progress=None):
    """Run the walk of ``options`` into ``out_dir``; return the ``summary.json`` fields.

    Parameters
    ----------
    options : WalkOptions
        The scenario and what replaces its defaults.
    out_dir : str or Path, optional
        Output folder (created; default ``runs/walk-SCENARIO``).  It is checked
        before the simulation starts.
    progress : callable, optional
        ``progress(total_ticks, label)`` returns an object with ``update(n)`` and
        ``close()``; default a tqdm bar, quiet in batches and CI.

    Raises
    ------
    InputError
        Bad options or an output folder that cannot be written (before any simulation).
    """
    from mlmp_brian.provenance import output_folder
    sc, spec, config, settings = prepare(options)
    out = output_folder(out_dir or f"runs/walk-{sc.name}")
    if sc.compare_phase_resetting:
        from mlmp_brian.experiments.phase_reset import phase_reset_comparison
        return phase_reset_comparison(sc, spec, config, settings, out, options.video, progress)
    return walk_once(sc, spec, config, settings, out, options.video, progress)
