"""Joint programs: the NAO body driven by functions of time, without the CPG.

A *gait* is a parametrised kinematic walk: sinusoidal hip pitch, a half-wave
knee lift, hip and ankle roll swaying together, the ankle pitch keeping the
sole near the ground's angle.  A *step* is a reactive stepping motion, held
from ``delay_s`` after a push starts.  Both are plain functions of time
sending position targets to :class:`~mlmp_brian.body.NaoBody`: no neurons and
no feedback.  They answer "is this body able to walk at 0.1 m/s, or to catch
a 34 N push, at all?" apart from what a CPG makes of it.  A step may also take
over from a CPG walk (``walk``: the network drives the body up to the step), so
that "can any fixed step catch this push from this gait?" has an answer too.

The shipped programs (``robot/joint_programs.json``) were found by CMA-ES in
this simulator; ``mlmp joint-program --help`` runs them
(:mod:`mlmp_brian.experiments.joint_program`).  Not to be confused with the
CPG "open loop" (``build(open_loop=True)``: the network without the body).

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

from mlmp_brian.errors import InputError
from mlmp_brian.validate import number
from mlmp_brian.world import WALKING_POSTURE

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
HIP, KNEE, ANKLE = (WALKING_POSTURE["L" + j] for j in ("HipPitch", "KneePitch", "AnklePitch"))
POSTURE = (HIP, HIP, KNEE, KNEE, ANKLE, ANKLE, 0.0, 0.0, 0.0, 0.0)


def programs_path():
    """The shipped programs file, ``robot/joint_programs.json``."""
    from mlmp_brian.resources import robot_dir
    return robot_dir() / "joint_programs.json"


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
        raise InputError(f"cannot read the joint programs ({exc.strerror})",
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
        number(value, path, f"{where}.{key}", positive=kind == "gaits" and key == "period_s",
               unit="s" if key.endswith("_s") else "")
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
