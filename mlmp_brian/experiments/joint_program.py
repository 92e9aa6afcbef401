"""The joint-program experiment: the NAO body driven by a kinematic program, no CPG.

What it is for: the body's own limits, apart from the CPG.  A gait of
``robot/joint_programs.json`` drives the body from t = 0, and/or a reactive
step takes over after the first push, optionally from the state a CPG walk
left (``from_walk``); the programs themselves are :mod:`mlmp_brian.joint_programs`.
:func:`simulate` runs it, :func:`plot` draws it, :func:`run` does both and
writes the folder ``mlmp joint-program`` writes: ``summary.json`` (the gait
measures of ``mlmp walk``, the program's values, provenance), ``series.npz``
(time, CoM, torso angles, contacts, joint targets) and ``joint_program.png``.
"""
import math
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.joint_programs import (JOINTS, POSTURE, gait_targets, load_program,
                                       programs_path, step_targets)

#: the series :func:`simulate` returns, and the shape of one row of each
_SHAPES = {"t": (), "com": (3,), "torso_rpy": (3,), "contact": (2,), "target": (len(JOINTS),)}


def _check(duration, gait, step, pushes, walk):
    """The first push's start (s, None without pushes); InputError on a bad combination."""
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 s, got {duration}", key="--duration")
    if step is not None and not pushes:
        raise InputError("a step reacts to a push: give --push", key="--step")
    if walk is not None and (step is None or gait is not None):
        raise InputError("a walk by the CPG hands over to a step: give --step and no --gait",
                         key="--from-walk")
    t_push = min(p[2] for p in pushes) if pushes else None
    if walk is not None and t_push + step["delay_s"] >= duration:
        raise InputError(f"the step starts at {t_push + step['delay_s']:.3f} s, after the "
                         f"run's {duration} s", key="--duration")
    return t_push


def _walk_until(network, until, pushes, seed, slope_deg, progress=None):
    """The CPG circuit ``network`` walking the body, reflex off, up to ``until`` s."""
    from mlmp_brian.closed_loop import ClosedLoop, LoopConfig
    from mlmp_brian.network import load_network

    spec = load_network(network) if isinstance(network, (str, os.PathLike)) else network
    loop = ClosedLoop(spec, LoopConfig(
        duration=until, seed=seed, pushes=list(pushes), reflex=False, slope_deg=slope_deg,
        stop_after_fall=0.0))
    try:
        # ClosedLoop.run reports progress to an object's update(n)
        failure = loop.run(None if progress is None else SimpleNamespace(update=progress))
    except BaseException:
        loop.close()
        raise
    if failure is not None:
        loop.close()
        raise failure
    return loop, loop.body


def _start(walk, step, t_push, pushes, setting, progress):
    """The body to drive, standing or where the CPG walk left it.

    Returns (owner to close, body, fall time of the walk or None, summary extras)."""
    from mlmp_brian.body import NaoBody

    seed, slope_deg, sole_spin = setting
    if walk is None:
        body = NaoBody(slope_deg=slope_deg, sole_spin=sole_spin)
        for push in pushes:
            body.add_push(*push)
        return body, body, None, {}
    # the circuit's last tick is the one before the step's first
    from mlmp_brian.closed_loop import LoopConfig
    dt = LoopConfig().control_dt
    until = math.ceil((t_push + step["delay_s"]) / dt - 1e-6) * dt
    owner, body = _walk_until(walk, until, pushes, seed, slope_deg, progress)
    fell = owner.fell_at          # the walk fell before the step: no handover
    return owner, body, fell, {"handover_s": body.time if fell is None else None}


def _drive(body, ticks, program, progress):
    """Play ``program`` for ``ticks`` control ticks; return the rows, the fall time
    (s, None if standing) and the leg that took the step (None if not chosen by load)."""
    gait, step, t_push, leg_right, by_load = program
    rows = {k: [] for k in _SHAPES}
    leg = None
    s = body.sensors()
    for _ in range(ticks):
        t = body.time
        if step is not None and t >= t_push + step["delay_s"] - 1e-9:
            if by_load and leg is None:
                leg_right = bool(s.fsr[1].sum() < s.fsr[0].sum())
                leg = "right" if leg_right else "left"
            q = step_targets(step, t - t_push, leg_right, s.gyro[1])
        elif gait is not None:
            q = gait_targets(gait, t)
        else:
            q = POSTURE
        body.set_targets((JOINTS, q))
        body.step()
        s = body.sensors()
        for key, value in (("t", s.time), ("com", s.com), ("torso_rpy", s.torso_rpy),
                           ("contact", s.contact), ("target", q)):
            rows[key].append(value)
        if progress is not None:
            progress(1)
        if body.fell():
            return rows, s.time, leg
    return rows, None, leg


def simulate(duration, gait=None, step=None, pushes=(), mirror=False, sole_spin=0.02,
             slope_deg=0.0, progress=None, walk=None, seed=0, by_load=False):
    """Drive the body with joint programs; return the gait summary and a time series.

    Parameters
    ----------
    duration : float
        Simulated time (s).
    gait, step : dict, optional
        A gait (from the start) and/or a step (from the first push's start +
        its delay, replacing the gait), from :func:`~mlmp_brian.joint_programs.load_program`.
        Neither: the robot holds the posture.
    pushes : sequence of (force N, duration s, start s, direction deg)
    mirror : bool
        The step is taken with the right leg.
    sole_spin : float
        Torsional friction of the sole contacts (m), without ``walk``.
    slope_deg : float
        Ground slope (deg).
    progress : callable, optional
        Called with the number of control ticks done.
    walk : str, path or NetworkSpec, optional
        A network (name, file or loaded spec): the CPG walks the body (closed
        loop, no reflex, the network's sole friction; ``seed``) until the step
        starts, and the step takes over from the state the circuit left.  Joints
        the step does not drive keep the circuit's last targets.  Needs ``step``
        and no ``gait``.
    seed : int
        Seed of the ``walk`` circuit.
    by_load : bool
        The leg whose sole carries less load when the step starts takes the step
        (``mirror`` is ignored).

    Returns
    -------
    summary : dict
        :func:`analysis.gait.gait_summary` measures plus ``fell``, ``fall_time_s``
        (and with ``by_load``, ``step_leg``; with ``walk``, ``handover_s``).
        With ``walk`` the measures cover the time from the handover.
    series : dict of ndarray
        ``t``, ``com`` (n, 3), ``torso_rpy`` (n, 3), ``contact`` (n, 2), ``target`` (n, 10).
    """
    from mlmp_brian.analysis.gait import gait_summary

    t_push = _check(duration, gait, step, pushes, walk)
    owner, body, fell, extra = _start(walk, step, t_push, pushes, (seed, slope_deg, sole_spin),
                                      progress)
    try:
        n = int(round((duration - body.time) / body.control_dt))
        rows, fell_now, leg = _drive(body, n if fell is None else 0,
                                     (gait, step, t_push, mirror, by_load), progress)
    finally:
        owner.close()
    fell = fell if fell_now is None else fell_now
    if leg is not None:
        extra["step_leg"] = leg
    series = {k: np.asarray(v).reshape((-1,) + _SHAPES[k]) for k, v in rows.items()}
    summary = gait_summary(series["t"], series["com"], series["torso_rpy"], series["contact"],
                           slope_deg, fell)
    summary.update({"fell": fell is not None, "fall_time_s": fell,
                    "simulated_s": float(series["t"][-1]) if len(series["t"]) else body.time},
                   **extra)
    return summary, series


def plot(series, path, title):
    """Draw the CoM displacement, the pitch targets and the torso angles with contacts.

    Parameters
    ----------
    series : dict of ndarray
        As :func:`simulate` returns it (not empty).
    path : Path
        The PNG file to write (atomically).
    title : str
    """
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


def _programs(gait, step, programs, overrides, from_walk, seed, sole_spin):
    """Check the options and read the programs before anything runs (InputError)."""
    if from_walk is not None and sole_spin is not None:
        raise InputError("the walking network sets the sole friction ([body] sole_spin); "
                         "--sole-spin is for programs from standing", key="--sole-spin")
    if from_walk is None and seed is not None:
        raise InputError("only the --from-walk circuit has a seed; the joint programs "
                         "are deterministic", key="--seed")
    sole_spin = 0.02 if sole_spin is None else sole_spin
    if not (math.isfinite(sole_spin) and sole_spin >= 0):
        raise InputError(f"expected a torsional friction >= 0 m, got {sole_spin}",
                         key="--sole-spin")
    if overrides and gait is None and step is None:
        raise InputError("--set needs --gait or --step", key="--set")
    path = Path(programs) if programs else None
    gait_values = step_values = None
    if gait is not None:
        gait_values = load_program("gaits", gait, path, overrides)
    if step is not None:
        step_values = load_program("steps", step, path, overrides if gait is None else None)
    return gait_values, step_values, sole_spin, path


def _write_series(out, series, title):
    """``series.npz`` and, unless the series is empty, ``joint_program.png`` in ``out``."""
    from mlmp_brian.provenance import atomic_path

    with atomic_path(out / "series.npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, joint_names=np.array(JOINTS), **series)
    if len(series["t"]):        # empty when the walk fell before the step
        plot(series, out / "joint_program.png", title)


def run(out, gait=None, step=None, pushes=(), mirror=False, by_load=False, from_walk=None,
        seed=None, overrides=None, programs=None, duration=20.0, sole_spin=None):
    """Run the joint-program experiment and write its folder (``mlmp joint-program``).

    Parameters
    ----------
    out : str or Path
        Output folder (made if missing, after every option was checked).
    gait, step : str, optional
        Names of a gait and a step of the programs file.
    pushes : sequence of (force N, duration s, start s, direction deg)
    mirror, by_load : bool
        Step with the right leg; step with the less loaded leg.
    from_walk : str, optional
        A network (name or file) that walks the body until the step starts.
    seed : int, optional
        Seed of the ``from_walk`` circuit (default 0; only with ``from_walk``).
    overrides : dict, optional
        Values replacing the gait's (or, with a step and no gait, the step's).
    programs : str or Path, optional
        A JSON programs file; default :func:`~mlmp_brian.joint_programs.programs_path`.
    duration : float
        Simulated time (s).
    sole_spin : float, optional
        Torsional friction of the soles (m), default 0.02; not with ``from_walk``.

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    SimulationFailed
        If the ``from_walk`` circuit's simulation fails before the step.
    """
    from mlmp_brian.progress import bar
    from mlmp_brian.provenance import output_folder, provenance, write_json

    pushes = [tuple(push) for push in pushes]
    gait_values, step_values, spin, path = _programs(gait, step, programs, overrides or {},
                                                     from_walk, seed, sole_spin)
    walk = None
    if from_walk is not None:      # read (and checked) before anything runs
        from mlmp_brian.network import load_network
        walk = load_network(from_walk)
    out = output_folder(out)
    with bar(int(round(duration / 0.01))) as progress:
        summary, series = simulate(duration, gait_values, step_values, pushes, mirror, spin,
                                   progress=progress.update, walk=walk,
                                   seed=0 if seed is None else seed, by_load=by_load)
    _write_series(out, series, f"joint program: gait {gait or '-'}, step {step or '-'}"
                  + (f", push {pushes[0][0]:g} N" if pushes else "")
                  + (f", from the walk of {from_walk}" if from_walk else ""))
    parameters = {"gait": gait, "gait_values": gait_values, "step": step,
                  "step_values": step_values, "mirror": bool(mirror), "by_load": bool(by_load),
                  "from_walk": from_walk, "pushes": pushes, "duration_s": duration,
                  "sole_spin_m": None if from_walk else spin,
                  "programs": str(path or programs_path())}
    summary.update(provenance(seed=(0 if seed is None else seed) if from_walk else None,
                              parameters=parameters))
    write_json(out / "summary.json", summary)
    return summary
