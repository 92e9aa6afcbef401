"""Open-loop joint programs on the NAO body, without the CPG: what the body can do.

A *gait* is a parametrised kinematic walk: sinusoidal hip pitch, a half-wave
knee lift, hip and ankle roll swaying together, the ankle pitch keeping the
sole near the ground's angle.  A *step* is a reactive stepping motion, held
from ``delay_s`` after a push starts.  Both are plain functions of time
sending position targets to :class:`~mlmp_brian.body.NaoBody`: no neurons and
no feedback.  They answer "is this body able to walk at 0.1 m/s, or to catch
a 34 N push, at all?" apart from what a CPG makes of it.  A step may also take
over from a CPG walk (``walk``: the network drives the body up to the step), so
that "can any fixed step catch this push from this gait?" has an answer too.

The shipped programs (``robot/open_loop.json``) were found by CMA-ES in this
simulator; ``mlmp open-loop --help`` runs them.

Gait keys (angles in rad, phases relative to the left hip pitch)
-----------------------------------------------------------------
``period_s``
    Gait cycle (two steps).
``hip_amp``
    Hip pitch amplitude; left and right in antiphase.
``knee_amp``, ``knee_phase``
    Knee flexion ``knee_amp * max(0, sin(phase + knee_phase))`` (right: half a
    cycle later), added to the knee posture.
``roll_amp``, ``roll_phase``
    Lateral sway: both hip rolls ``roll_amp * sin(phase + roll_phase)``, both
    ankle rolls the opposite (the soles stay parallel to the ground).
``lean``
    Added to both hip pitches and taken from both ankle pitches.
``ankle_comp``
    The ankle pitch takes away this fraction of the hip and knee swing.
``knee_bend``
    Added to the knee posture and taken from the ankle pitch (a deeper crouch).
``ramp_s`` (optional, default 2)
    The amplitudes grow linearly from 0 over this time.

Step keys (left leg forward; ``mirror`` steps with the right leg)
-----------------------------------------------------------------
``delay_s``
    From the push's start to the reaction.
``hip_fwd``, ``hip_back``
    Hip pitch of the stepping leg forward (flexion), of the other leg backward.
``knee_lift``, ``lift_s``, ``knee_land``
    Knee flexion of the stepping leg for ``lift_s``, then ``knee_land``.
``knee_back``
    Knee flexion of the other leg.
``ankle_fwd``, ``ankle_back``
    Ankle pitch added on the stepping and the other leg.
``roll``
    Both hip rolls (ankle rolls the opposite).
``rate_hip_fwd``, ``rate_hip_back``, ``rate_knee``, ``rate_ankle`` (optional, default 0)
    Feedback from the torso's pitch rate ``w`` (the gyrometer, rad/s), read every
    tick: ``hip_fwd``, ``hip_back``, the stepping knee's flexion and both ankle
    pitches each gain ``rate_* * w`` (rad per rad/s).  With them a step is shaped by
    the state the push left, not only by time.
"""
import json
import math
import os
from types import SimpleNamespace

import numpy as np

from mlmp_brian.errors import InputError

#: the joints the programs drive, in the order of :func:`gait_targets`
JOINTS = ("LHipPitch", "RHipPitch", "LKneePitch", "RKneePitch", "LAnklePitch", "RAnklePitch",
          "LHipRoll", "RHipRoll", "LAnkleRoll", "RAnkleRoll")
GAIT_KEYS = ("period_s", "hip_amp", "knee_amp", "knee_phase", "roll_amp", "roll_phase", "lean",
             "ankle_comp", "knee_bend")
STEP_KEYS = ("delay_s", "hip_fwd", "hip_back", "knee_lift", "lift_s", "knee_land", "ankle_fwd",
             "ankle_back", "roll", "knee_back")
#: optional step keys: gains on the torso pitch rate
RATE_KEYS = ("rate_hip_fwd", "rate_hip_back", "rate_knee", "rate_ankle")
#: the posture the programs move around: the body's walking posture (hip, knee, ankle pitch)
HIP, KNEE, ANKLE = -0.4, 0.7, -0.35
POSTURE = (HIP, HIP, KNEE, KNEE, ANKLE, ANKLE, 0.0, 0.0, 0.0, 0.0)


def programs_path():
    from mlmp_brian.resources import robot_dir
    return robot_dir() / "open_loop.json"


def load_program(kind, name, path=None, overrides=None):
    """A gait (``kind = "gaits"``) or step (``"steps"``) by name from the JSON file.

    ``overrides`` (dict key -> float) replaces values.  Unknown names or keys,
    missing keys and non-finite numbers raise :class:`InputError` naming the
    file and the key."""
    path = programs_path() if path is None else path
    try:
        with open(path) as fh:
            data = json.load(fh)
    except OSError as exc:
        raise InputError(f"cannot read the open-loop programs ({exc.strerror})",
                         source=path) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc.msg}, line {exc.lineno})", source=path) from None
    table = data.get(kind, {})
    if name not in table:
        raise InputError(f"unknown {kind[:-1]} {name!r}; the file has: "
                         f"{', '.join(sorted(table)) or 'none'}", source=path, key=kind)
    keys = GAIT_KEYS if kind == "gaits" else STEP_KEYS
    optional = ("ramp_s",) if kind == "gaits" else RATE_KEYS
    values = dict(table[name])
    for key, value in (overrides or {}).items():
        if key not in keys + optional:
            raise InputError(f"unknown key {key!r}; expected one of {', '.join(keys + optional)}",
                             key="--set")
        values[key] = value
    where = f"{kind}.{name}"
    unknown = sorted(set(values) - set(keys) - set(optional))
    if unknown:
        raise InputError(f"unknown keys {unknown}; expected {', '.join(keys + optional)}",
                         source=path, key=where)
    missing = [k for k in keys if k not in values]
    if missing:
        raise InputError(f"missing keys {missing}", source=path, key=where)
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value):
            raise InputError(f"expected a finite number, got {value!r}", source=path,
                             key=f"{where}.{key}")
    if kind == "gaits" and values["period_s"] <= 0:
        raise InputError("expected a period > 0 s", source=path, key=f"{where}.period_s")
    return values


def gait_targets(g, t):
    """Joint targets (rad, :data:`JOINTS` order) of gait ``g`` at time ``t`` (s)."""
    r = min(1.0, t / g.get("ramp_s", 2.0)) if g.get("ramp_s", 2.0) > 0 else 1.0
    ph = 2.0 * math.pi * t / g["period_s"]
    lean, bend = g["lean"], g["knee_bend"]
    hip = [HIP + lean + r * g["hip_amp"] * math.sin(ph), HIP + lean - r * g["hip_amp"] * math.sin(ph)]
    knee = [KNEE + bend + r * g["knee_amp"] * max(0.0, math.sin(ph + g["knee_phase"] + k * math.pi))
            for k in (0, 1)]
    ankle = [ANKLE - lean - bend - g["ankle_comp"] * ((hip[k] - HIP - lean) + (knee[k] - KNEE - bend))
             for k in (0, 1)]
    sway = r * g["roll_amp"] * math.sin(ph + g["roll_phase"])
    return hip + knee + ankle + [sway, sway, -sway, -sway]


def step_targets(s, since_push, mirror=False, pitch_rate=0.0):
    """Joint targets of step ``s`` at ``since_push`` s after the push started (the
    walking posture before ``delay_s``); ``pitch_rate`` (rad/s) feeds the step's
    optional ``rate_*`` gains."""
    if since_push < s["delay_s"] - 1e-9:      # (ticks are sums of floats)
        q = list(POSTURE)
    else:
        w = pitch_rate
        g = {k: s.get(k, 0.0) * w for k in RATE_KEYS}
        lift = s["knee_lift"] if since_push < s["delay_s"] + s["lift_s"] else s["knee_land"]
        q = [HIP - s["hip_fwd"] - g["rate_hip_fwd"], HIP + s["hip_back"] + g["rate_hip_back"],
             KNEE + lift + g["rate_knee"], KNEE + s["knee_back"],
             ANKLE + s["ankle_fwd"] + g["rate_ankle"], ANKLE + s["ankle_back"] + g["rate_ankle"],
             s["roll"], s["roll"], -s["roll"], -s["roll"]]
    if mirror:
        q = [q[1], q[0], q[3], q[2], q[5], q[4], -q[6], -q[7], -q[8], -q[9]]
    return q


def run(duration, gait=None, step=None, pushes=(), mirror=False, sole_spin=0.02,
        slope_deg=0.0, progress=None, walk=None, seed=0, by_load=False):
    """Drive the body open loop; return the gait summary and a time series.

    Parameters
    ----------
    duration : float
        Simulated time (s).
    gait, step : dict, optional
        A gait (from the start) and/or a step (from the first push's start +
        its delay, replacing the gait).  Neither: the robot holds the posture.
    pushes : sequence of (force N, duration s, start s, direction deg)
    mirror : bool
        The step is taken with the right leg.
    walk : str, path or NetworkSpec, optional
        A network (name, file or loaded spec): the CPG walks the body (closed
        loop, no reflex, the network's sole friction; ``seed``) until the step
        starts, and the step takes over from the state the circuit left.  Joints the step does not drive keep the
        circuit's last targets.  Needs ``step`` and no ``gait``.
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
    from mlmp_brian.body import NaoBody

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
    rows = {"t": [], "com": [], "torso_rpy": [], "contact": [], "target": []}
    fell = None
    extra = {}
    if walk is None:
        body = NaoBody(slope_deg=slope_deg, sole_spin=sole_spin)
        for push in pushes:
            body.add_push(*push)
        owner = body
    else:
        # the circuit's last tick is the one before the step's first
        from mlmp_brian.closed_loop import LoopConfig
        dt = LoopConfig().control_dt
        until = math.ceil((t_push + step["delay_s"]) / dt - 1e-6) * dt
        owner, body = _walk_until(walk, until, pushes, seed, slope_deg, progress)
        fell = owner.fell_at          # the walk fell before the step: no handover
        extra["handover_s"] = body.time if fell is None else None
    leg_right = mirror
    try:
        n = int(round((duration - body.time) / body.control_dt))
        s = body.sensors()
        for _ in range(n if fell is None else 0):
            t = body.time
            if step is not None and t >= t_push + step["delay_s"] - 1e-9:
                if by_load and "step_leg" not in extra:
                    leg_right = bool(s.fsr[1].sum() < s.fsr[0].sum())
                    extra["step_leg"] = "right" if leg_right else "left"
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
                fell = s.time
                break
    finally:
        owner.close()
    end = body.time
    shapes = {"t": (), "com": (3,), "torso_rpy": (3,), "contact": (2,),
              "target": (len(JOINTS),)}
    series = {k: np.asarray(v).reshape((-1,) + shapes[k]) for k, v in rows.items()}
    summary = gait_summary(series["t"], series["com"], series["torso_rpy"], series["contact"],
                           slope_deg, fell)
    summary.update({"fell": fell is not None, "fall_time_s": fell,
                    "simulated_s": float(series["t"][-1]) if len(series["t"]) else end},
                   **extra)
    return summary, series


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
