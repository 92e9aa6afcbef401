"""The closed-loop tables of a network file: ``[reset]``, ``[startup]``, ``[body]``,
``[programs]``.

Each reader takes the raw (merged, mirror-expanded) table, the joints it may
name and the file it came from, checks every key with :mod:`mlmp_brian.validate`
and returns plain values (seconds, model units, numpy masks over the joints in
file order).  :func:`mlmp_brian.network_file.load_network` calls them at load
time and stores the results as ``spec.reset``, ``spec.startup``, ``spec.body``
and ``spec.programs``, so a bad key is an error before anything is built.
"""
import fnmatch

import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.signals import TRIGGER_SIGNALS
from mlmp_brian.validate import (check_keys, choice, flag, get_flag, get_number, key_in,
                                 parse_number, require, strings, table)

_RESET_KEYS = {"amplitude", "duration", "start", "min_interval", "landing_left",
               "start_delay", "at_landing"}
_PROGRAM_KEYS = {"enabled", "trigger", "threshold", "window", "rise", "rise_max_slope",
                 "rise_min_vertical", "rise_min_level", "sustained", "mirror_by_load", "pulse",
                 "pulse_duration", "patterns", "joints", "resume"}
#: ``resume``'s keys and defaults (s, deg, deg/s, share of the load, s, s; ramp None: the
#: ``[startup]`` ramp's)
_RESUME = {"after": 1.0, "tilt": 8.0, "rate": 90.0, "load": 0.2, "hold": 1.0, "blend": 2.0,
           "ramp": None}


def _joint_index(names, name, src, key):
    if name not in names:
        raise InputError(f"unknown joint {name!r}; joints: {', '.join(names)}", src, key)
    return names.index(name)


def read_reset(raw, names, src):
    """``[reset]``: phase-resetting and initial pulses (paper Sect. 4.3).

    Returns ``amplitude`` (pulse current, model units), ``duration``, ``start``
    and ``min_interval`` (s), and per joint ``polarity`` (-1, 0, +1 at a left
    landing), ``start_delay`` (s after ``start`` of its initial pulse) and
    ``landing_mask`` (1 where a landing resets the joint; default every joint
    with a polarity).
    """
    check_keys(table(raw, src, "reset"), _RESET_KEYS, src, "reset")
    pol = table(raw.get("landing_left", {}), src, "reset.landing_left", "{ JOINT = +1|-1 }")
    polarity = np.zeros(len(names))
    for name, v in pol.items():
        k = _joint_index(names, name, src, f"reset.landing_left.{name}")
        polarity[k] = choice(v, (-1, 0, 1), src, f"reset.landing_left.{name}")
    # start_delay: groups of joints phased by pulses at different times (e.g. the lateral
    # sway a quarter cycle after the sagittal joints)
    delays = table(raw.get("start_delay", {}), src, "reset.start_delay", "{ JOINT = seconds }")
    delay = np.zeros(len(names))
    for name in delays:
        k = _joint_index(names, name, src, f"reset.start_delay.{name}")
        delay[k] = get_number(delays, name, src, "reset.start_delay", minimum=0, unit="s")
    landing = (polarity != 0).astype(float)
    if "at_landing" in raw:
        landing[:] = 0.0
        for name in strings(raw["at_landing"], src, "reset.at_landing", "joint names"):
            landing[_joint_index(names, name, src, "reset.at_landing")] = 1.0
    num = {k: get_number(raw, k, src, "reset", default=d) for k, d in
           (("amplitude", 2.0), ("duration", 0.03), ("start", 0.1), ("min_interval", 0.25))}
    return {"amplitude": num["amplitude"], "start_delay": delay, "landing_mask": landing,
            "duration": num["duration"], "start": num["start"],
            "min_interval": num["min_interval"], "polarity": polarity}


def read_body(raw, src):
    """``[body]``: contact settings of the body a network was tuned with.

    ``sole_spin`` (m, default 0): torsional friction of each sole contact point.
    ``start`` (default ``"default"``): the robot starts in the body's walking
    posture; ``"network"`` starts it in the network's joint postures.
    """
    check_keys(table(raw, src, "body"), {"sole_spin", "start"}, src, "body")
    spin = get_number(raw, "sole_spin", src, "body", default=0.0, minimum=0, unit="m")
    start = choice(raw.get("start", "default"), ("default", "network"), src, "body.start")
    return {"sole_spin": spin, "start": start}


def read_startup(raw, names, src):
    """``[startup]``: gait initiation by a rising descending drive.

    ``ramp`` (s): the PF slope control alpha_MLR of the joints matching ``joints``
    (globs, default every joint) rises linearly from 0 over the first ``ramp``
    seconds.  Returns ``None`` without the table or with ramp 0, else ``ramp``
    and ``cells`` (a mask over the PF cells, E and F of each joint).
    """
    if raw is None:
        return None
    check_keys(table(raw, src, "startup"), {"ramp", "joints"}, src, "startup")
    ramp = get_number(raw, "ramp", src, "startup", default=0.0, minimum=0, unit="s")
    mask = np.zeros(len(names), dtype=bool)
    pats = strings(raw.get("joints", ["*"]), src, "startup.joints", "joint names or globs")
    for pat in pats:
        hit = fnmatch.filter(names, pat)
        if not hit:
            raise InputError(f"no joint matches {pat!r}; joints: {', '.join(names)}",
                             src, "startup.joints")
        for name in hit:
            mask[names.index(name)] = True
    if ramp == 0:
        return None
    return {"ramp": ramp, "cells": np.repeat(mask, 2)}


def read_programs(raw, joints, models, src):
    """``[programs]``: every motor program of the file (Sect. 5.3), by name."""
    table(raw, src, "programs", "[programs.recovery]")
    return {name: read_program(prog, name, joints, models, src) for name, prog in raw.items()}


def read_program(raw, name, joints, models, src):
    """One motor program ``[programs.NAME]``: trigger, RG patterns and per-joint settings.

    Returns ``enabled``, ``trigger`` (a signal of :data:`~mlmp_brian.signals.TRIGGER_SIGNALS`),
    ``threshold`` (m/s^2 on the mean over ``window`` s), ``rise`` (m/s^2 within a tick, or
    None), ``rise_max_slope`` (deg: the rise receptor is off while the descending
    controller's slope estimate is steeper, or None), ``rise_min_vertical`` (m/s^2:
    the rise receptor is off while the accelerometer's upward reading is lower, or
    None), ``rise_min_level`` (m/s^2: a rise counts only if the trigger's reading
    reaches this level, or None), ``sustained`` (``{level, duration}`` or None),
    ``pulse`` and ``pulse_duration`` (model units, s), ``patterns`` and ``joints``
    (name -> (pattern, direction, PF parameters, SN parameters by role));
    ``mirrored_joints`` is ``joints`` with left and right swapped when
    ``mirror_by_load`` (else None).
    """
    where = f"programs.{name}"
    check_keys(table(raw, src, where), _PROGRAM_KEYS, src, where)
    enabled = get_flag(raw, "enabled", src, where, True)
    trigger = choice(raw.get("trigger", "accel_x"), TRIGGER_SIGNALS, src, f"{where}.trigger")
    patterns = {}
    for pname, pd in table(raw.get("patterns", {}), src, f"{where}.patterns").items():
        w = f"{where}.patterns.{pname}"
        check_keys(table(pd, src, w), {"sigma_f", "sigma_s", "factor"}, src, w)
        patterns[pname] = {k: get_number(pd, k, src, w, default=1.0)
                           for k in ("sigma_f", "sigma_s", "factor")}
    names = [j.name for j in joints]
    settings = {}
    for jname, jd in table(raw.get("joints", {}), src, f"{where}.joints").items():
        w = f"{where}.joints.{jname}"
        joint = joints[_joint_index(names, jname, src, w)]
        settings[jname] = _program_joint(jd, joint, patterns, models, src, w)
    rise = None
    if "rise" in raw:
        rise = get_number(raw, "rise", src, where, positive=True, unit="m/s^2")
    rise_max_slope = _rise_gate(raw, "rise_max_slope", "deg", rise, src, where)
    rise_min_vertical = _rise_gate(raw, "rise_min_vertical", "m/s^2", rise, src, where)
    rise_min_level = _rise_gate(raw, "rise_min_level", "m/s^2", rise, src, where)
    sustained = None
    if "sustained" in raw:     # the reading above `level` on every tick for `duration` s
        w = f"{where}.sustained"
        sd = table(raw["sustained"], src, w, "{ level = m/s^2, duration = s }")
        check_keys(sd, {"level", "duration"}, src, w)
        require(sd, ("level", "duration"), src, w, "{ level = m/s^2, duration = s }")
        sustained = {"level": get_number(sd, "level", src, w),
                     "duration": get_number(sd, "duration", src, w, positive=True, unit="s")}
    resume = None
    if "resume" in raw:
        resume = _program_resume(raw["resume"], src, f"{where}.resume")
    mirrored = None
    if flag(raw.get("mirror_by_load", False), src, f"{where}.mirror_by_load"):
        # each entry on the other side's joint (LHipPitch <-> RHipPitch)
        swap = {"L": "R", "R": "L"}
        other = {n: swap[n[0]] + n[1:] for n in names
                 if n[:1] in swap and swap[n[0]] + n[1:] in names}
        mirrored = {other.get(n, n): v for n, v in settings.items()}
    num = {k: get_number(raw, k, src, where, default=d) for k, d in
           (("threshold", 4.0), ("window", 0.1), ("pulse", 2.0), ("pulse_duration", 0.05))}
    return {"name": name, "enabled": enabled, "trigger": trigger,
            "threshold": num["threshold"], "rise": rise, "rise_max_slope": rise_max_slope,
            "rise_min_vertical": rise_min_vertical, "rise_min_level": rise_min_level,
            "sustained": sustained, "resume": resume,
            "mirrored_joints": mirrored, "window": num["window"], "pulse": num["pulse"],
            "pulse_duration": num["pulse_duration"], "patterns": patterns, "joints": settings}


def _rise_gate(raw, key, unit, rise, src, where):
    """A gate of the rise receptor (``rise_max_slope``, ``rise_min_vertical``,
    ``rise_min_level``): a positive number in ``unit``, or None when absent; it
    needs ``rise``."""
    if key not in raw:
        return None
    if rise is None:
        raise InputError(f"{key} gates the rise receptor: it needs rise", src, f"{where}.{key}")
    return get_number(raw, key, src, where, positive=True, unit=unit)


def _program_resume(raw, src, where):
    """A program's ``resume``: when the body stands again and walks (all keys optional)."""
    example = ("{ after = 1.0, tilt = 8.0, rate = 90.0, load = 0.2, hold = 1.0, blend = 2.0, "
               "ramp = 5.0 }")
    check_keys(table(raw, src, where, example), set(_RESUME), src, where)
    out = {"after": get_number(raw, "after", src, where, default=_RESUME["after"], minimum=0,
                               unit="s"),
           "tilt": get_number(raw, "tilt", src, where, default=_RESUME["tilt"], positive=True,
                              unit="deg"),
           "rate": get_number(raw, "rate", src, where, default=_RESUME["rate"], positive=True,
                              unit="deg/s"),
           "load": get_number(raw, "load", src, where, default=_RESUME["load"], minimum=0,
                              unit="(share of the FSR total)"),
           "hold": get_number(raw, "hold", src, where, default=_RESUME["hold"], positive=True,
                              unit="s"),
           "blend": get_number(raw, "blend", src, where, default=_RESUME["blend"], minimum=0,
                               unit="s"),
           "ramp": None}
    if "ramp" in raw:
        out["ramp"] = get_number(raw, "ramp", src, where, positive=True, unit="s")
    if out["load"] > 0.5:
        raise InputError(f"expected a share <= 0.5 (each sole at least this share of the "
                         f"load), got {out['load']!r}", src, key_in(where, "load"))
    return out


def resume_value(spec, pname, name):
    """A program's ``resume`` value (its default where the program has none), or None."""
    return (spec.programs[pname]["resume"] or _RESUME)[name]


def _resume_override(spec, pname, name, value, source, key):
    """``--set programs.NAME.resume.KEY=V``: the program's resume with one key set."""
    if pname not in spec.programs:
        raise InputError(f"the network has no motor program {pname!r}; it has "
                         f"{', '.join(spec.programs) or 'none'}", source, key)
    if name not in _RESUME:
        raise InputError(f"unknown resume key {name!r}; expected one of "
                         f"{', '.join(_RESUME)}", source, key)
    current = spec.programs[pname]["resume"] or {}
    raw = {k: v for k, v in current.items() if v is not None}
    raw[name] = parse_number(value, source, key)
    spec.programs[pname]["resume"] = _program_resume(raw, source, f"programs.{pname}.resume")


def _program_joint(jd, joint, patterns, models, src, where):
    """One joint of a program: (pattern, direction, PF parameters, SN parameters by role)."""
    check_keys(table(jd, src, where), {"pattern", "direction", "PF", "SN"}, src, where)
    if jd.get("pattern") not in patterns:
        raise InputError(f"unknown pattern {jd.get('pattern')!r}; declared: "
                         f"{', '.join(patterns)}", src, f"{where}.pattern")
    direction = choice(jd.get("direction"), (-1, 1), src, f"{where}.direction")
    pf = table(jd.get("PF", {}), src, f"{where}.PF", "{ alpha_MLR = 4 }")
    known = set(models["PF"].parameters) - {"n_in"}      # n_in is set by the builder
    check_keys(pf, known, src, f"{where}.PF")
    shape = {k: get_number(pf, k, src, f"{where}.PF") for k in pf}
    # the program's gating of this joint's reflexes: sensory-neuron parameters by role
    sn = table(jd.get("SN", {}), src, f"{where}.SN", "{ AS = { theta = 2.0 } }")
    sn_known = set(models["SN"].parameters)
    gains = {}
    for role, params in sn.items():
        w = key_in(f"{where}.SN", role)
        if role not in joint.sensors:
            raise InputError(f"joint {joint.name} has no sensory neuron {role!r}; it has "
                             f"{', '.join(joint.sensors) or 'none'}", src, w)
        example = "{ " + ", ".join(f"{k} = 1.0" for k in sorted(sn_known)) + " }"
        check_keys(table(params, src, w, example), sn_known, src, w)
        gains[role] = {k: get_number(params, k, src, w) for k in params}
    return (jd["pattern"], int(direction), shape, gains)


def program_override(spec, key, value, source="--set"):
    """Set one value of a motor program, as ``--set`` gives it.

    ``programs.NAME.joints.JOINT.PF.param`` (a PF parameter the program gives the
    joint at the switch) or ``programs.NAME.joints.JOINT.SN.ROLE.param`` (the
    program's gating of one sensory neuron).  The joint must be one the program
    sets; the value is a number in the model's units.
    """
    parts = key.split(".")
    if len(parts) == 4 and parts[2] == "resume":
        return _resume_override(spec, parts[1], parts[3], value, source, key)
    shape_ok = len(parts) == 6 and parts[4] == "PF"
    gate_ok = len(parts) == 7 and parts[4] == "SN"
    if parts[2:3] != ["joints"] or not (shape_ok or gate_ok):
        raise InputError("expected programs.NAME.joints.JOINT.PF.param, "
                         "programs.NAME.joints.JOINT.SN.ROLE.param or "
                         "programs.NAME.resume.KEY", source, key)
    pname, jname = parts[1], parts[3]
    if pname not in spec.programs:
        raise InputError(f"the network has no motor program {pname!r}; it has "
                         f"{', '.join(spec.programs) or 'none'}", source, key)
    settings = spec.programs[pname]["joints"]
    if jname not in settings:
        raise InputError(f"program {pname!r} sets no joint {jname!r}; it sets "
                         f"{', '.join(settings)}", source, key)
    v = parse_number(value, source, key)
    _pattern, _direction, shape, gains = settings[jname]    # shared with mirrored_joints
    if shape_ok:
        known = set(spec.models["PF"].parameters) - {"n_in"}    # n_in is the builder's
        if parts[5] not in known:
            raise InputError(f"unknown PF parameter {parts[5]!r}; expected one of "
                             f"{', '.join(sorted(known))}", source, key)
        shape[parts[5]] = v
        return
    role, name = parts[5], parts[6]
    roles = spec.joint(jname).sensors
    if role not in roles:
        raise InputError(f"joint {jname} has no sensory neuron {role!r}; it has "
                         f"{', '.join(roles) or 'none'}", source, key)
    if name not in spec.models["SN"].parameters:
        raise InputError(f"unknown SN parameter {name!r}; expected one of "
                         f"{', '.join(sorted(spec.models['SN'].parameters))}", source, key)
    gains.setdefault(role, {})[name] = v
