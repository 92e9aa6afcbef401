"""The ``[descending]`` table of a network file: the supraspinal level's settings.

The descending controller (:mod:`mlmp_brian.loop.descending`) sets some of the
paper's descending controls (PF ``alpha_MLR``/``theta_MLR`` per joint, RG
``sigma_s``/``sigma_f``, a tonic current) at every control tick, each from
piecewise-linear maps of what the robot senses (the estimated ground slope,
deg) and of what it is asked (the target speed, m/s)::

    [descending]
    speed = 0.08                          # m/s, the default target (mlmp walk --speed)
    start_speed = 0.06                    # m/s, the gait starts at this speed: held through
    speed_rise = 3.0                      # the start-up ramp, then to the target over 3 s
    [descending.slope_estimate]
    time_constant = 0.3                   # s, low-pass filter of the estimate
    min_load = 20.0                       # N on the soles' force sensors to read a slope
    limit = 20.0                          # deg, the estimate is clipped to +-limit
    [descending.controls.ankle_theta]
    key = "*AnklePitch.PF.theta_MLR"      # what it sets: a schedule key (JOINT may be a
                                          # glob) or a list of them
    slope = { at = [-8.0, 0.0, 11.0], value = [0.15, 0.0, -0.3] }   # by the slope (deg)
    [descending.controls.hip_swing]
    key = "*HipPitch.PF.alpha_MLR"
    slope = { at = [0.0, 11.0], value = [1.0, 0.6] }
    speed = { at = [0.05, 0.08, 0.11], factor = [0.7, 1.0, 1.2] }  # times this, by the speed

A control has a ``slope`` map, a ``speed`` map or both.  ``slope.value`` (or
``speed.value`` for a control without a slope map) is the control's value;
with both, ``speed.factor`` multiplies the slope map's value.  Between points
the maps are linear (:func:`numpy.interp`), beyond the ends they hold.

Every number is a ``--set`` key too: ``descending.speed``,
``descending.slope_estimate.time_constant`` (and the other two),
``descending.controls.NAME.slope.value.I`` (point ``I`` of a map, from 0),
``...slope.at.I``, ``...speed.factor.I``, ``...speed.value.I``, ``...speed.at.I``;
this is how ``mlmp tune`` searches the controller's gains.
"""
import fnmatch

import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.validate import (check_keys, get_flag, get_number, number, parse_number,
                                 require, table)

_KEYS = {"enabled", "speed", "start_speed", "speed_rise", "slope_estimate", "controls"}
_ESTIMATE = {"time_constant": 0.3, "min_load": 20.0, "limit": 20.0}
_CONTROL_KEYS = {"key", "slope", "speed"}
#: what a control's map reads: its unit
BY = {"slope": "deg", "speed": "m/s"}
_MAP_KEYS = ("at", "value", "factor")
#: populations whose dimensionless parameters a descending control may set
_POPS = ("RG", "PF", "MN")


def read_descending(raw, spec, src):
    """Parse ``[descending]`` against a loaded spec (its joints and models).

    Returns
    -------
    dict or None
        None without the table; else ``enabled`` (bool), ``speed`` (m/s or None),
        ``start_speed`` (m/s or None: the target from the start), ``speed_rise`` (s),
        ``estimate`` (``time_constant`` s, ``min_load`` N, ``limit`` deg) and
        ``controls`` (name -> ``{"keys", "slope", "speed"}``: the keys it sets, and
        each map None or
        ``{"at", "value"}`` / ``{"at", "factor"}``, the points as float arrays).
    """
    if raw is None:
        return None
    check_keys(table(raw, src, "descending"), _KEYS, src, "descending")
    enabled = get_flag(raw, "enabled", src, "descending", default=True)
    speed = raw.get("speed")
    if speed is not None:
        speed = get_number(raw, "speed", src, "descending", positive=True, unit="m/s")
    start = raw.get("start_speed")
    if start is not None:
        start = get_number(raw, "start_speed", src, "descending", positive=True, unit="m/s")
    rise = get_number(raw, "speed_rise", src, "descending", default=0.0, minimum=0, unit="s")
    est = check_keys(table(raw.get("slope_estimate", {}), src, "descending.slope_estimate"),
                     set(_ESTIMATE), src, "descending.slope_estimate")
    estimate = {k: get_number(est, k, src, "descending.slope_estimate", default=d, minimum=0)
                for k, d in _ESTIMATE.items()}
    if estimate["time_constant"] <= 0:
        raise InputError("expected a time constant > 0 s", src,
                         "descending.slope_estimate.time_constant")
    controls = {}
    for name, c in table(raw.get("controls", {}), src, "descending.controls").items():
        controls[name] = _control(c, spec, src, f"descending.controls.{name}")
    _check_overlap(controls, spec, src)
    if speed is None and any(c["speed"] for c in controls.values()):
        raise InputError("a control maps the speed, so a default speed (m/s) is needed",
                         src, "descending.speed")
    return {"enabled": enabled, "speed": speed, "start_speed": start, "speed_rise": rise,
            "estimate": estimate, "controls": controls}


def _control(c, spec, src, where):
    check_keys(table(c, src, where), _CONTROL_KEYS, src, where)
    keys = [c["key"]] if isinstance(c.get("key"), str) else c.get("key")
    if not (isinstance(keys, list) and keys and all(isinstance(k, str) for k in keys)):
        raise InputError("expected a key such as '*AnklePitch.PF.theta_MLR', or a list of keys",
                         src, f"{where}.key")
    for k in keys:
        control_cells(spec, k, src, f"{where}.key")
    if "slope" not in c and "speed" not in c:
        raise InputError("expected a slope map, a speed map or both", src, where)
    slope = _map(c["slope"], ("value",), src, f"{where}.slope") if "slope" in c else None
    speed = None
    if "speed" in c:
        speed = _map(c["speed"], ("factor",) if slope else ("value",), src, f"{where}.speed")
    return {"keys": keys, "slope": slope, "speed": speed}


def _map(m, values, src, where):
    """``{at, value}`` or ``{at, factor}``: a piecewise-linear map's points."""
    check_keys(table(m, src, where), {"at", *values}, src, where)
    require(m, ("at", *values), src, where)
    out = {k: _points(m[k], src, f"{where}.{k}") for k in ("at", *values)}
    if len(out["at"]) != len(out[values[0]]):
        raise InputError(f"{len(out['at'])} points in 'at' but {len(out[values[0]])} in "
                         f"{values[0]!r}", src, f"{where}.{values[0]}")
    if np.any(np.diff(out["at"]) <= 0):
        raise InputError("expected increasing points", src, f"{where}.at")
    return out


def _points(v, src, where):
    if not isinstance(v, list) or not v:
        raise InputError("expected a non-empty list of numbers", src, where)
    return np.array([number(x, src, where) for x in v], dtype=float)


def control_cells(spec, key, src, where):
    """The cells a control key sets: ``[(population, joint index or None, param)]``.

    ``POP.param`` (every joint) or ``JOINT.POP.param`` (JOINT a name or a glob) of a
    dimensionless parameter of RG, PF or MN; anything else is an InputError."""
    from mlmp_brian.models import same_dimensions
    parts = key.split(".")
    if len(parts) == 2:
        pop, name, joints = parts[0], parts[1], [None]
    elif len(parts) == 3:
        pop, name = parts[1], parts[2]
        joints = [spec.joint_names.index(n) for n in fnmatch.filter(spec.joint_names, parts[0])]
        if not joints:
            raise InputError(f"no joint matches {parts[0]!r}; joints: "
                             f"{', '.join(spec.joint_names)}", src, where)
    else:
        raise InputError("expected POP.param or JOINT.POP.param", src, where)
    if pop not in _POPS or name not in spec.models[pop].parameters:
        raise InputError(f"expected a parameter of {', '.join(_POPS)}, got {pop}.{name}",
                         src, where)
    if not same_dimensions(spec.models[pop].parameters[name], 1.0):
        raise InputError(f"{pop}.{name} has units; a descending control is dimensionless",
                         src, where)
    return [(pop, j, name) for j in joints]


def cells_of(spec, control, src, where):
    """Every cell a parsed control sets (:func:`control_cells` of each of its keys)."""
    return [cell for k in control["keys"] for cell in control_cells(spec, k, src, where)]


def _check_overlap(controls, spec, src):
    """Two controls may not set the same cell (which would win is not obvious)."""
    owner = {}
    for cname, c in controls.items():
        for pop, j, name in cells_of(spec, c, src, f"descending.controls.{cname}"):
            idx = range(len(spec.joints)) if j is None else [j]
            for k in idx:
                if (pop, k, name) in owner:
                    raise InputError(f"{', '.join(c['keys'])} sets "
                                     f"{spec.joint_names[k]}.{pop}.{name}, "
                                     f"which control {owner[(pop, k, name)]!r} sets too", src,
                                     f"descending.controls.{cname}.key")
                owner[(pop, k, name)] = cname


def controlled_keys(spec):
    """``{(JOINT, POP, param): control name}`` of every cell an enabled controller sets
    (empty without one)."""
    d = spec.descending
    if not d or not d["enabled"]:
        return {}
    out = {}
    for cname, c in d["controls"].items():
        for pop, j, name in cells_of(spec, c, spec.path, "descending"):
            idx = range(len(spec.joints)) if j is None else [j]
            out.update(((spec.joint_names[k], pop, name), cname) for k in idx)
    return out


def check_not_controlled(spec, keys, source, what, off="pass --no-descending", where=None):
    """InputError if one of ``keys`` (expanded ``POP.param`` / ``JOINT.POP.param``) sets
    a cell the descending controller sets at every tick: the value would be
    overwritten one tick later.  ``what`` gave the value (``--set``, the schedule, the
    search); ``off``: how to walk without the controller there; ``where``: the key the
    error names (default the expanded key)."""
    owned = controlled_keys(spec)
    for key in keys:
        parts = key.split(".")
        if len(parts) == 2 and parts[0] in _POPS:
            cells = [(j, *parts) for j in spec.joint_names]
        elif len(parts) == 3:
            cells = [tuple(parts)]
        else:
            continue
        names = sorted({owned[c] for c in cells if c in owned})
        if names:
            raise InputError(f"the descending controller sets {key} at every tick (control "
                             f"{', '.join(names)}), so {what}'s value would be overwritten; set "
                             f"its map (descending.controls.{names[0]}.slope.value.I) or "
                             f"{off}", source, where or key)


def descending_override(spec, key, value, source="--set"):
    """Set one value of ``[descending]`` as ``--set`` gives it (see the module doc)."""
    d = spec.descending
    if d is None:
        raise InputError("the network has no [descending] table", source, key)
    parts = key.split(".")
    v = parse_number(value, source, key)
    if len(parts) == 2 and parts[1] in ("speed", "start_speed", "speed_rise"):
        if v < 0 or (v == 0 and parts[1] != "speed_rise"):
            raise InputError(f"expected a value > 0, got {v}", source, key)
        d[parts[1]] = v
    elif len(parts) == 3 and parts[1] == "slope_estimate" and parts[2] in _ESTIMATE:
        if v < 0 or (parts[2] == "time_constant" and v == 0):
            raise InputError(f"expected a value > 0, got {v}", source, key)
        d["estimate"][parts[2]] = v
    elif len(parts) == 6 and parts[1] == "controls" and parts[4] in _MAP_KEYS:
        _set_point(d, parts, v, source, key)
    else:
        raise InputError("expected descending.speed (start_speed, speed_rise), "
                         "descending.slope_estimate.KEY or "
                         "descending.controls.NAME.slope|speed.at|value|factor.I", source, key)


def _set_point(d, parts, v, source, key):
    """``descending.controls.NAME.MAP.FIELD.I = v``."""
    _, _, name, which, field, index = parts
    control = d["controls"].get(name)
    if control is None:
        raise InputError(f"no descending control {name!r}; the network has "
                         f"{', '.join(d['controls']) or 'none'}", source, key)
    m = control.get(which)
    if m is None or field not in m:
        have = [f"{w}.{f}" for w in ("slope", "speed") if control.get(w) for f in control[w]]
        raise InputError(f"control {name!r} has no {which}.{field}; it has {', '.join(have)}",
                         source, key)
    if not index.isdigit() or int(index) >= len(m[field]):
        raise InputError(f"expected a point index 0-{len(m[field]) - 1}", source, key)
    m[field][int(index)] = v
    if np.any(np.diff(m["at"]) <= 0):
        raise InputError("the map's points must stay increasing", source, key)


def descending_value(spec, key):
    """The value (float) of one ``descending.`` key, as :func:`descending_override` sets it."""
    parts, d = key.split("."), spec.descending
    if parts[1] in ("speed", "start_speed", "speed_rise"):
        return d[parts[1]]
    if parts[1] == "slope_estimate":
        return d["estimate"][parts[2]]
    return float(d["controls"][parts[2]][parts[3]][parts[4]][int(parts[5])])
