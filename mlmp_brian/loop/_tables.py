"""PRIVATE, TEMPORARY copy of the network-file tables the loop reads ([reset],
[startup], [body], [programs]) until mlmp_brian.network_file parses them
(spec.reset, spec.startup, spec.body, spec.programs); then this file goes."""
import fnmatch
import math

import numpy as np

from mlmp_brian.errors import InputError


def expand_key(spec, key, source="--set"):
    """Expand a key whose joint part is a glob into one key per matching joint."""
    parts = key.split(".")
    if len(parts) == 3 or (len(parts) == 2 and parts[1] in ("M", "posture")):
        if any(ch in parts[0] for ch in "*?["):
            names = fnmatch.filter(spec.joint_names, parts[0])
            if not names:
                raise InputError(f"no joint matches {parts[0]!r}; joints: "
                                 f"{', '.join(spec.joint_names)}", source, key)
            return [".".join([n] + parts[1:]) for n in names]
    return [key]


def _check_keys(table, allowed, where, src):
    bad = sorted(set(table) - set(allowed))
    if bad:
        raise InputError(f"unknown key {bad[0]!r}; expected one of {', '.join(sorted(allowed))}",
                         src, f"{where}.{bad[0]}")


def _number(table, key, where, src, default=None):
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"expected a number, got {value!r}", src, f"{where}.{key}")
    return float(value)


def _flag(table, key, where, src, default):
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise InputError(f"expected true or false, got {value!r}", src, f"{where}.{key}")
    return value


def read_reset(spec):
    """The ``[reset]`` table of a network file: pulse amplitude, duration, polarities."""
    raw = spec.raw.get("reset", {})
    src = spec.path
    if not isinstance(raw, dict):
        raise InputError("expected a table", src, "reset")
    _check_keys(raw, {"amplitude", "duration", "start", "min_interval", "landing_left",
                      "start_delay", "at_landing"}, "reset", src)
    pol = raw.get("landing_left", {})
    if not isinstance(pol, dict):
        raise InputError("expected a table JOINT = +1|-1", src, "reset.landing_left")
    polarity = np.zeros(len(spec.joints))
    for name, v in pol.items():
        if name not in spec.joint_names:
            raise InputError(f"unknown joint {name!r}", src, f"reset.landing_left.{name}")
        if v not in (-1, 0, 1):
            raise InputError("expected -1, 0 or +1", src, f"reset.landing_left.{name}")
        polarity[spec.joint_names.index(name)] = v
    # start_delay: JOINT = seconds after `start` of that joint's initial pulse (groups of
    # joints phased by pulses at different times, e.g. the lateral sway a quarter cycle
    # after the sagittal joints); at_landing: the joints a landing resets (default: every
    # joint with a polarity)
    delays = raw.get("start_delay", {})
    if not isinstance(delays, dict):
        raise InputError("expected a table JOINT = seconds", src, "reset.start_delay")
    delay = np.zeros(len(spec.joints))
    for name in delays:
        if name not in spec.joint_names:
            raise InputError(f"unknown joint {name!r}", src, f"reset.start_delay.{name}")
        d = _number(delays, name, "reset.start_delay", src)
        if d < 0:
            raise InputError(f"expected a delay >= 0 s, got {d}", src, f"reset.start_delay.{name}")
        delay[spec.joint_names.index(name)] = d
    landing = (polarity != 0).astype(float)
    at_landing = raw.get("at_landing")
    if at_landing is not None:
        if not isinstance(at_landing, list) or not all(isinstance(n, str) for n in at_landing):
            raise InputError("expected a list of joint names", src, "reset.at_landing")
        landing[:] = 0.0
        for name in at_landing:
            if name not in spec.joint_names:
                raise InputError(f"unknown joint {name!r}", src, "reset.at_landing")
            landing[spec.joint_names.index(name)] = 1.0
    return {"amplitude": _number(raw, "amplitude", "reset", src, 2.0),
            "start_delay": delay, "landing_mask": landing,
            "duration": _number(raw, "duration", "reset", src, 0.03),
            "start": _number(raw, "start", "reset", src, 0.1),
            "min_interval": _number(raw, "min_interval", "reset", src, 0.25),
            "polarity": polarity}


def read_body(spec):
    """The ``[body]`` table: contact settings of the body a network was tuned with.

    ``sole_spin`` (m, default 0): torsional (spinning) friction of each sole
    contact point, see :class:`mlmp_brian.body.NaoBody`.  ``start`` (default
    ``"default"``): the robot starts in the body's walking posture
    (:data:`mlmp_brian.body.WALKING_POSTURE`); ``"network"`` starts it in the
    network's joint postures instead (the other NAO joints keep the walking
    posture's), so that a circuit with another posture does not jump at t = 0."""
    raw = spec.raw.get("body", {})
    src = spec.path
    if not isinstance(raw, dict):
        raise InputError("expected a table", src, "body")
    _check_keys(raw, {"sole_spin", "start"}, "body", src)
    spin = _number(raw, "sole_spin", "body", src, 0.0)
    if spin < 0:
        raise InputError(f"expected a torsional friction >= 0 m, got {spin}", src,
                         "body.sole_spin")
    start = raw.get("start", "default")
    if start not in ("default", "network"):
        raise InputError(f"expected \"default\" or \"network\", got {start!r}", src,
                         "body.start")
    return {"sole_spin": spin, "start": start}


def read_startup(spec):
    """The ``[startup]`` table: gait initiation by a rising descending drive.

    ``ramp`` (s): the PF slope control alpha_MLR of the joints matching ``joints``
    (globs, default every joint) rises linearly from 0 to its value over the first
    ``ramp`` seconds, so the rhythm's amplitude grows from the posture instead of
    starting at full swing.  Returns ``None`` without the table or with ramp 0."""
    raw = spec.raw.get("startup")
    if raw is None:
        return None
    src = spec.path
    if not isinstance(raw, dict):
        raise InputError("expected a table", src, "startup")
    _check_keys(raw, {"ramp", "joints"}, "startup", src)
    ramp = _number(raw, "ramp", "startup", src, 0.0)
    if ramp < 0:
        raise InputError(f"expected a ramp >= 0 s, got {ramp}", src, "startup.ramp")
    pats = raw.get("joints", ["*"])
    if not isinstance(pats, list) or not all(isinstance(x, str) for x in pats):
        raise InputError("expected a list of joint names or globs", src, "startup.joints")
    mask = np.zeros(len(spec.joints), dtype=bool)
    for pat in pats:
        hit = fnmatch.filter(spec.joint_names, pat)
        if not hit:
            raise InputError(f"no joint matches {pat!r}; joints: {', '.join(spec.joint_names)}",
                             src, "startup.joints")
        for name in hit:
            mask[spec.joint_names.index(name)] = True
    if ramp == 0:
        return None
    return {"ramp": ramp, "cells": np.repeat(mask, 2)}


def read_program(spec, name):
    """A motor program of the ``[programs]`` table (Sect. 5.3)."""
    src = spec.path
    programs = spec.raw.get("programs", {})
    if name not in programs:
        raise InputError(f"the network has no motor program {name!r} ([programs.{name}])", src,
                         "programs")
    raw = programs[name]
    where = f"programs.{name}"
    _check_keys(raw, {"enabled", "trigger", "threshold", "window", "rise", "sustained",
                      "mirror_by_load", "pulse", "pulse_duration", "patterns", "joints"},
                where, src)
    enabled = _flag(raw, "enabled", where, src, True)
    mirror = _flag(raw, "mirror_by_load", where, src, False)
    trigger = raw.get("trigger", "accel_x")
    if trigger not in ("accel_x", "accel_y"):
        raise InputError("expected 'accel_x' or 'accel_y'", src, f"{where}.trigger")
    patterns = {}
    for pname, pd in raw.get("patterns", {}).items():
        _check_keys(pd, {"sigma_f", "sigma_s", "factor"}, f"{where}.patterns.{pname}", src)
        patterns[pname] = {k: _number(pd, k, f"{where}.patterns.{pname}", src, 1.0)
                           for k in ("sigma_f", "sigma_s", "factor")}
    joints = {}
    for jname, jd in raw.get("joints", {}).items():
        w = f"{where}.joints.{jname}"
        if jname not in spec.joint_names:
            raise InputError(f"unknown joint {jname!r}", src, w)
        _check_keys(jd, {"pattern", "direction", "PF", "SN"}, w, src)
        if jd.get("pattern") not in patterns:
            raise InputError(f"unknown pattern {jd.get('pattern')!r}; declared: "
                             f"{', '.join(patterns)}", src, f"{w}.pattern")
        if jd.get("direction") not in (-1, 1):
            raise InputError("expected -1 or +1", src, f"{w}.direction")
        pf = jd.get("PF", {})
        if not isinstance(pf, dict):
            raise InputError("expected a table of PF parameters, e.g. { alpha_MLR = 4 }", src,
                             f"{w}.PF")
        known = set(spec.models["PF"].parameters) - {"n_in"}    # n_in is set by the builder
        _check_keys(pf, known, f"{w}.PF", src)
        shape = {k: _number(pf, k, f"{w}.PF", src) for k in pf}
        # the program's gating of this joint's reflexes: sensory-neuron parameters by role
        sn = jd.get("SN", {})
        if not isinstance(sn, dict):
            raise InputError("expected a table of sensory neurons by role, e.g. "
                             "{ AS = { theta = 2.0 } }", src, f"{w}.SN")
        roles = spec.joints[spec.joint_names.index(jname)].sensors
        sn_known = set(spec.models["SN"].parameters)
        gains = {}
        for role, params in sn.items():
            if role not in roles:
                raise InputError(f"joint {jname} has no sensory neuron {role!r}; it has "
                                 f"{', '.join(roles) or 'none'}", src, f"{w}.SN.{role}")
            if not isinstance(params, dict):
                raise InputError(f"expected a table of SN parameters, e.g. "
                                 f"{{ {', '.join(f'{k} = 1.0' for k in sorted(sn_known))} }}",
                                 src, f"{w}.SN.{role}")
            _check_keys(params, sn_known, f"{w}.SN.{role}", src)
            gains[role] = {k: _number(params, k, f"{w}.SN.{role}", src) for k in params}
        joints[jname] = (jd["pattern"], int(jd["direction"]), shape, gains)
    rise = None
    if "rise" in raw:
        rise = _number(raw, "rise", where, src)
        if not rise > 0:
            raise InputError(f"expected a rise > 0 m/s^2, got {rise}", src, f"{where}.rise")
    sustained = None
    if "sustained" in raw:     # the reading above `level` on every tick for `duration` s
        sd = raw["sustained"]
        if not isinstance(sd, dict):
            raise InputError("expected { level = m/s^2, duration = s }", src,
                             f"{where}.sustained")
        _check_keys(sd, {"level", "duration"}, f"{where}.sustained", src)
        for k in ("level", "duration"):
            if k not in sd:
                raise InputError(f"missing {k!r}: expected {{ level = m/s^2, duration = s }}",
                                 src, f"{where}.sustained.{k}")
        sustained = {k: _number(sd, k, f"{where}.sustained", src) for k in ("level", "duration")}
        if not sustained["duration"] > 0:
            raise InputError(f"expected a duration > 0 s, got {sustained['duration']}", src,
                             f"{where}.sustained.duration")
    mirrored = None
    if mirror:      # each entry on the other side's joint (LHipPitch <-> RHipPitch)
        swap = {"L": "R", "R": "L"}
        other = {n: swap[n[0]] + n[1:] for n in spec.joint_names
                 if n[:1] in swap and swap[n[0]] + n[1:] in spec.joint_names}
        mirrored = {other.get(n, n): v for n, v in joints.items()}
    return {"name": name, "enabled": enabled, "trigger": trigger,
            "threshold": _number(raw, "threshold", where, src, 4.0),
            "rise": rise, "sustained": sustained, "mirrored_joints": mirrored,
            "window": _number(raw, "window", where, src, 0.1),
            "pulse": _number(raw, "pulse", where, src, 2.0),
            "pulse_duration": _number(raw, "pulse_duration", where, src, 0.05),
            "patterns": patterns, "joints": joints}
