"""Circuits as data: network files (TOML) and the Brian2 builder.

A network file declares the populations (which equation file each uses),
network-wide parameter values with units, the joints (each with its synaptic
table, paper Tables 1–3, its sensory neurons and its eq. 15 mapping) and the
inter-joint couplings of Fig. 7.  :func:`load_network` reads and validates it
(unknown keys are errors); :func:`build` turns it into one Brian2
``NeuronGroup`` per population type, with all joints as indices, and one
``Synapses`` object per pair of populations.

Neuron indices: joint ``k`` of replica ``r`` is ``j = r * n_joints + k``; its
extensor cell in RG, PF and MN is ``2 j`` and its flexor cell ``2 j + 1``.
"""
import copy
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.models import check_value, load_model
from mlmp_brian.resources import find_network, networks_dir

#: populations of the MLMP-CPG and whether they come in E/F pairs per joint
POPULATIONS = {"RG": True, "PF": True, "MN": True, "SN": False, "JOINT": False}
LAYER_ROLES = ("RG-E", "RG-F", "PF-E", "PF-F", "MN-E", "MN-F")
_TOP_KEYS = {"network", "populations", "parameters", "joints", "coupling", "reset",
             "programs", "startup", "body"}   # reset, programs, startup, body: closed loop
_NETWORK_KEYS = {"name", "description", "dt", "method", "extends"}
_JOINT_KEYS = {"table", "M", "sign", "range", "posture", "sensors", "parameters", "nao",
               "side", "label"}
_SENSOR_KEYS = {"signal", "kind", "alpha", "theta", "value"}
_COUPLING_KEYS = {"source", "target", "weight", "via"}
_SIGNAL = re.compile(r"^(angle(:[A-Za-z0-9_]+)?|[a-z_]+(:[A-Za-z0-9_]+)?)$")
#: sigmoid slope so that the output changes by at least 90 % over the range (Sect. 2.5)
SLOPE_90 = 2.0 * math.log(19.0)


def _role_pop(role):
    return role.split("-")[0]


@dataclass
class SensorSpec:
    name: str
    signal: str
    alpha: float
    theta: float
    value: float = 0.0


@dataclass
class JointSpec:
    name: str
    table: str
    weights: dict            # source role -> {target role: weight}
    M: float
    sign: float
    range: tuple
    posture: float
    sensors: dict            # role -> SensorSpec
    parameters: dict         # population -> {param: value}
    extra: dict = field(default_factory=dict)   # nao, side, label


@dataclass
class NetworkSpec:
    """A validated network file."""

    path: Path
    name: str
    description: str
    dt: object
    method: str
    models: dict             # population -> NeuronModel
    parameters: dict         # population -> {param: value}
    joints: list             # of JointSpec, file order
    couplings: list          # (source joint, source role, target joint, target role, weight,
                             #  via: "fast" reads the coupling port, "slow" the slow_coupling)
    raw: dict

    @property
    def joint_names(self):
        return [j.name for j in self.joints]

    def joint(self, name):
        for j in self.joints:
            if j.name == name:
                return j
        raise InputError(f"unknown joint {name!r}; the network has "
                         f"{', '.join(self.joint_names)}", self.path)


def _expect_table(value, src, key):
    if not isinstance(value, dict):
        raise InputError(f"expected a table, got {type(value).__name__}", src, key)
    return value


def _unknown(keys, allowed, src, where):
    bad = sorted(set(keys) - set(allowed))
    if bad:
        raise InputError(f"unknown key {bad[0]!r}; expected one of "
                         f"{', '.join(sorted(allowed))}", src, f"{where}{bad[0]}")


def load_table(name, src, key):
    """Read a synaptic table (paper Tables 1–3) from ``networks/tables/NAME.toml``."""
    p = Path(name)
    if not p.suffix:
        cand = [Path(src).parent / "tables" / f"{name}.toml",
                networks_dir() / "tables" / f"{name}.toml"]
    else:
        cand = [Path(src).parent / p, p]
    path = next((c for c in cand if c.is_file()), None)
    if path is None:
        raise InputError(f"synaptic table {name!r} not found (looked in "
                         f"{', '.join(str(c) for c in cand)})", src, key)
    data = _read_toml(path)
    _unknown(data, {"table", "weights"}, path, "")
    weights = _expect_table(data.get("weights", {}), path, "weights")
    if not weights:
        raise InputError("the table declares no synapses: expected a [weights] table with "
                         "SOURCE = { TARGET = weight, ... } rows", path, "weights")
    out = {}
    for source, targets in weights.items():
        _expect_table(targets, path, f"weights.{source}")
        if "-" in source and source not in LAYER_ROLES:
            raise InputError(f"unknown source neuron {source!r}", path, f"weights.{source}")
        out[source] = {}
        for target, w in targets.items():
            if target not in LAYER_ROLES:
                raise InputError(f"unknown target neuron {target!r}; expected one of "
                                 f"{', '.join(LAYER_ROLES)}", path, f"weights.{source}.{target}")
            if not isinstance(w, (int, float)) or isinstance(w, bool):
                raise InputError(f"expected a number, got {w!r}", path,
                                 f"weights.{source}.{target}")
            out[source][target] = float(w)
    return out


def _read_toml(path):
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", path) from None


def _merged(over, base):
    """``over`` laid over ``base``: tables merge key by key, anything else replaces."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(value, out[key])
        else:
            out[key] = value
    return out


def _read_network(path, seen=()):
    """A network file's tables, with ``[network] extends = "BASE"`` resolved.

    The file's tables are laid over BASE's (a shipped name, or a path relative to
    the file): ``[joints.X]`` or ``[joints.X.sensors]`` need state only what differs;
    a list such as ``[[coupling]]`` replaces BASE's whole list.  Tables, equations and
    relative paths are looked up next to the extending file.
    """
    data = _read_toml(path)
    net = _expect_table(data.get("network", {}), path, "network")
    base = net.get("extends")
    if base is None:
        return data
    if not isinstance(base, str):
        raise InputError("expected the name or path of a network file", path,
                         "network.extends")
    base_path = Path(path).parent / base
    if not base_path.suffix or not base_path.exists():
        base_path = find_network(base)
    if not base_path.exists():
        raise InputError(f"network {base!r} not found (looked next to the file and among "
                         "the shipped networks)", path, "network.extends")
    key = base_path.resolve()
    if key in seen or key == Path(path).resolve():
        raise InputError(f"network {base!r} extends itself (through {len(seen)} files)", path,
                         "network.extends")
    parent = _read_network(base_path, seen + (Path(path).resolve(),))
    parent.get("network", {}).pop("extends", None)
    data["network"] = {k: v for k, v in net.items() if k != "extends"}
    return _merged(data, parent)


def _params(pop, values, model, src, where):
    _expect_table(values, src, where)
    out = {}
    for name, value in values.items():
        if name not in model.parameters:
            raise InputError(f"unknown parameter {name!r} of population {pop} (model "
                             f"{model.name}: {', '.join(model.parameters)})", src,
                             f"{where}.{name}")
        out[name] = check_value(name, value, model.parameters[name], src, f"{where}.{name}")
    return out


def load_network(name_or_path, overrides=None):
    """Read and validate a network file.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped network (``one_joint``) or a file path.
    overrides : dict, optional
        ``{"POP.param": value}`` or ``{"joint.POP.param": value}`` values that
        replace the file's (as ``--set`` gives them), validated the same way.

    Raises
    ------
    InputError
        For anything malformed, naming the file and key.
    """
    path = find_network(name_or_path)
    data = copy.deepcopy(_read_network(path))
    _unknown(data, _TOP_KEYS, path, "")
    net = _expect_table(data.get("network", {}), path, "network")
    _unknown(net, _NETWORK_KEYS, path, "network.")
    dt = check_value("dt", net.get("dt", "1 ms"), _second(), path, "network.dt")
    method = net.get("method", "rk4")
    if method not in ("rk4", "euler", "rk2", "heun", "exact", "exponential_euler"):
        raise InputError(f"unknown integration method {method!r}", path, "network.method")

    pops = _expect_table(data.get("populations", {}), path, "populations")
    _unknown(pops, POPULATIONS, path, "populations.")
    missing = [p for p in POPULATIONS if p not in pops]
    if missing:
        raise InputError(f"missing population {missing[0]} (a network declares "
                         f"{', '.join(POPULATIONS)})", path, "populations")
    models = {}
    for pop, spec in pops.items():
        if not isinstance(spec, str):
            raise InputError("expected the name of a built-in model or an .eqs path", path,
                             f"populations.{pop}")
        models[pop] = load_model(spec, relative_to=path,
                                 referenced_from=(path, f"populations.{pop}"))

    top_params = _expect_table(data.get("parameters", {}), path, "parameters")
    _unknown(top_params, POPULATIONS, path, "parameters.")
    parameters = {pop: _params(pop, vals, models[pop], path, f"parameters.{pop}")
                  for pop, vals in top_params.items()}

    joints_raw = _expect_table(data.get("joints", {}), path, "joints")
    if not joints_raw:
        raise InputError("no joints declared ([joints.NAME] tables)", path, "joints")
    joints = []
    for jname, jd in joints_raw.items():
        where = f"joints.{jname}"
        _expect_table(jd, path, where)
        _unknown(jd, _JOINT_KEYS, path, where + ".")
        if "table" not in jd:
            raise InputError("missing 'table' (the joint's synaptic table)", path, where)
        weights = load_table(jd["table"], path, f"{where}.table")
        rng = jd.get("range", [-1.0, 1.0])
        if (not isinstance(rng, list) or len(rng) != 2 or
                not all(isinstance(v, (int, float)) for v in rng) or rng[1] <= rng[0]):
            raise InputError("expected [min, max] in rad with min < max", path, f"{where}.range")
        sign = float(jd.get("sign", 1))
        if sign not in (1.0, -1.0):
            raise InputError("expected +1 or -1", path, f"{where}.sign")
        M = jd.get("M", 5.0)
        if not isinstance(M, (int, float)):
            raise InputError("expected a number", path, f"{where}.M")
        jparams_raw = _expect_table(jd.get("parameters", {}), path, f"{where}.parameters")
        _unknown(jparams_raw, POPULATIONS, path, f"{where}.parameters.")
        jparams = {pop: _params(pop, vals, models[pop], path, f"{where}.parameters.{pop}")
                   for pop, vals in jparams_raw.items()}
        sensors = {}
        sens_raw = _expect_table(jd.get("sensors", {}), path, f"{where}.sensors")
        joints.append(JointSpec(jname, jd["table"], weights, float(M), sign, tuple(rng),
                                float(jd.get("posture", 0.0)), sensors, jparams,
                                {k: jd[k] for k in ("nao", "side", "label") if k in jd}))
        joints[-1]._sens_raw = sens_raw
    names = [j.name for j in joints]
    for j in joints:   # sensors second: AS-type sensors may read another joint's range
        where = f"joints.{j.name}.sensors"
        for role, sd in j._sens_raw.items():
            j.sensors[role] = _sensor(role, sd, j, joints, path, f"{where}.{role}")
        used = [s for s in j.weights if "-" not in s]
        for s in used:
            if s not in j.sensors:
                raise InputError(f"table {j.table!r} uses sensory neuron {s!r}, which the "
                                 "joint does not declare", path, where)
        del j._sens_raw

    couplings = []
    for n, c in enumerate(data.get("coupling", [])):
        where = f"coupling[{n}]"
        _expect_table(c, path, where)
        _unknown(c, _COUPLING_KEYS, path, where + ".")
        try:
            sj, sr = c["source"].split(":")
            tj, tr = c["target"].split(":")
            w = float(c["weight"])
        except (KeyError, ValueError, AttributeError):
            raise InputError("expected source = 'JOINT:RG-E', target = 'JOINT:RG-F', "
                             "weight = NUMBER", path, where) from None
        for jn, role, k in ((sj, sr, "source"), (tj, tr, "target")):
            if jn not in names:
                raise InputError(f"unknown joint {jn!r}; declared: {', '.join(names)}", path,
                                 f"{where}.{k}")
            if role not in ("RG-E", "RG-F"):
                raise InputError(f"coupling connects RG neurons: expected RG-E or RG-F, got "
                                 f"{role!r}", path, f"{where}.{k}")
        via = c.get("via", "fast")
        if via not in ("fast", "slow"):
            raise InputError(f"expected via = \"fast\" (the RG model's coupling port) or "
                             f"\"slow\" (its slow_coupling port), got {via!r}", path,
                             f"{where}.via")
        if via == "slow" and models["RG"].slow_coupling is None:
            raise InputError(f"via = \"slow\" needs an RG model with a 'slow_coupling' port; "
                             f"{models['RG'].path} declares none", path, f"{where}.via")
        couplings.append((sj, sr, tj, tr, w, via))

    spec = NetworkSpec(path, net.get("name", path.stem), net.get("description", ""), dt,
                       method, models, parameters, joints, couplings, data)
    if overrides:
        apply_overrides(spec, overrides)
    return spec


def _second():
    from brian2 import second
    return 1.0 * second


def _sensor(role, sd, joint, joints, src, where):
    _expect_table(sd, src, where)
    _unknown(sd, _SENSOR_KEYS, src, where + ".")
    signal = sd.get("signal")
    if not isinstance(signal, str) or not _SIGNAL.match(signal):
        raise InputError("expected signal = 'angle', 'angle:JOINT' or a body signal "
                         "name such as 'force_rear:left'", src, f"{where}.signal")
    kind = sd.get("kind")
    if kind is not None:
        if kind not in ("extension", "flexion"):
            raise InputError("expected 'extension' or 'flexion'", src, f"{where}.kind")
        if not signal.startswith("angle"):
            raise InputError("'kind' derives slope and threshold from a joint range: only "
                             "for angle signals", src, f"{where}.kind")
        ref = joint
        if ":" in signal:
            other = signal.split(":")[1]
            ref = next((j for j in joints if j.name == other), None)
            if ref is None:
                raise InputError(f"unknown joint {other!r}", src, f"{where}.signal")
        lo, hi = ref.range
        alpha = SLOPE_90 / (hi - lo) * ref.sign * (1 if kind == "extension" else -1)
        theta = 0.5 * (lo + hi)
    else:
        if "alpha" not in sd or "theta" not in sd:
            raise InputError("give either kind = 'extension'|'flexion' or both alpha and "
                             "theta", src, where)
        alpha, theta = sd["alpha"], sd["theta"]
    alpha = float(sd.get("alpha", alpha))
    theta = float(sd.get("theta", theta))
    return SensorSpec(role, signal, alpha, theta, float(sd.get("value", 0.0)))


def apply_overrides(spec, overrides, source="--set"):
    """Apply ``{"POP.param": v, "JOINT.POP.param": v, "JOINT.M": v}`` to a spec."""
    for key, value in overrides.items():
        parts = key.split(".")
        if len(parts) == 2 and parts[0] in POPULATIONS:
            pop, name = parts
            model = spec.models[pop]
            if name not in model.parameters:
                raise InputError(f"unknown parameter {name!r} of {pop} (known: "
                                 f"{', '.join(model.parameters)})", source, key)
            spec.parameters.setdefault(pop, {})[name] = check_value(
                name, value, model.parameters[name], source, key, bare_is_si=True)
            for j in spec.joints:   # a network-wide value replaces per-joint ones
                j.parameters.get(pop, {}).pop(name, None)
        elif len(parts) == 3 and parts[1] in POPULATIONS:
            jname, pop, name = parts
            j = spec.joint(jname)
            model = spec.models[pop]
            if name not in model.parameters:
                raise InputError(f"unknown parameter {name!r} of {pop}", source, key)
            j.parameters.setdefault(pop, {})[name] = check_value(
                name, value, model.parameters[name], source, key, bare_is_si=True)
        elif len(parts) == 2 and parts[1] in ("M", "posture"):
            j = spec.joint(parts[0])
            setattr(j, parts[1], float(parse_number(value, source, key)))
        else:
            raise InputError("expected POP.param, JOINT.POP.param or JOINT.M (POP one of "
                             f"{', '.join(POPULATIONS)})", source, key)


def parse_number(value, source, key):
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"expected a number, got {value!r}", source, key) from None


class CPG:
    """A built MLMP-CPG: Brian2 groups and synapses plus the index maps.

    Attributes
    ----------
    groups : dict
        Population name -> ``NeuronGroup``.
    synapses : dict
        ``(source, target)`` -> ``Synapses``.
    sensors : list of (joint index j, SensorSpec)
        One entry per SN neuron, in index order.
    """

    def __init__(self, spec, replicas, groups, synapses, sensors, objects):
        self.spec = spec
        self.replicas = replicas
        self.groups = groups
        self.synapses = synapses
        self.sensors = sensors
        self.objects = objects
        self.n_joints = len(spec.joints)

    def rg_index(self, joint, side, replica=0):
        """Index in RG/PF/MN of a joint's E (``side='E'``) or F cell."""
        k = self.spec.joint_names.index(joint)
        return 2 * (replica * self.n_joints + k) + (0 if side == "E" else 1)

    def set_parameter(self, pop, name, values):
        """Set a parameter of every neuron of a population (scalar or array)."""
        model = self.spec.models[pop]
        if name not in model.parameters:
            raise InputError(f"unknown parameter {name!r} of {pop} (known: "
                             f"{', '.join(model.parameters)})", "parameter", name)
        setattr(self.groups[pop], name, values)


def build(spec, replicas=1, open_loop=True, static_dt=None, name="cpg"):
    """Turn a network spec into Brian2 objects.

    Parameters
    ----------
    spec : NetworkSpec
    replicas : int
        Number of independent copies of the whole circuit (vectorised parameter maps).
    open_loop : bool
        If True, angle sensors read the simulated joint angle through synapses from
        the JOINT layer; if False, the body writes every sensor's ``phi``.
    static_dt : Quantity, optional
        Clock of the static layers (PF, MN, SN, JOINT and their synapses); by default
        the network's dt.  The closed loop uses the control tick.

    Returns
    -------
    CPG
    """
    from brian2 import NeuronGroup, Synapses

    J = len(spec.joints)
    N = J * replicas
    static_dt = spec.dt if static_dt is None else static_dt

    # one SN neuron per (joint, sensor), replicated
    sensors = []
    for r in range(replicas):
        for k, j in enumerate(spec.joints):
            for role, s in j.sensors.items():
                sensors.append((r * J + k, s))
    sizes = {"RG": 2 * N, "PF": 2 * N, "MN": 2 * N, "SN": max(len(sensors), 1), "JOINT": N}

    groups = {}
    for pop, model in spec.models.items():
        extra = []
        if POPULATIONS[pop]:
            extra.append("side : 1 (constant)  # +1 extensor cell, -1 flexor cell")
        if pop == "RG":
            extra.append("stim_channel : integer (constant)")
        extra = "\n".join(extra)
        dt = spec.dt if pop == "RG" else static_dt
        method = spec.method if pop == "RG" else "euler"
        try:
            g = NeuronGroup(sizes[pop], model.full_equations(extra), method=method, dt=dt,
                            namespace={}, name=f"{name}_{pop.lower()}")
        except Exception as exc:
            raise InputError(f"cannot build population {pop}: {_first_line(exc)}",
                             model.path, "[equations]") from None
        groups[pop] = g
        if POPULATIONS[pop]:
            g.side = np.tile([1.0, -1.0], N)
        # defaults of the model file, then network-wide, then per joint
        for pname, default in model.parameters.items():
            setattr(g, pname, default)
        for pname, value in spec.parameters.get(pop, {}).items():
            setattr(g, pname, value)
        for k, j in enumerate(spec.joints):
            for pname, value in j.parameters.get(pop, {}).items():
                idx = _pop_indices(pop, k, J, replicas, sensors)
                getattr(g, pname)[idx] = value

    # joint-level values
    joint_g = groups["JOINT"]
    joint_g.posture = np.tile([j.posture for j in spec.joints], replicas)
    joint_g.angle_prev = joint_g.posture[:] if hasattr(joint_g, "angle_prev") else 0
    sn = groups["SN"]
    if sensors:
        sn.alpha = [s.alpha for _, s in sensors]
        sn.theta = [s.theta for _, s in sensors]
        sn.phi = [s.value for _, s in sensors]

    # connections: (source pop, target pop) -> lists of (i, j, w)
    conns = {}

    def add(src_pop, i, tgt_pop, jj, w, slow=False):
        conns.setdefault((src_pop, tgt_pop), []).append((i, jj, w, slow))

    sensor_index = {}
    for n, (jj, s) in enumerate(sensors):
        sensor_index[(jj, s.name)] = n
    for r in range(replicas):
        for k, j in enumerate(spec.joints):
            jj = r * J + k
            for src, targets in j.weights.items():
                for tgt, w in targets.items():
                    ti = 2 * jj + (0 if tgt.endswith("E") else 1)
                    if "-" in src:
                        si = 2 * jj + (0 if src.endswith("E") else 1)
                        add(_role_pop(src), si, _role_pop(tgt), ti, w)
                    else:
                        add("SN", sensor_index[(jj, src)], _role_pop(tgt), ti, w)
            # eq. 15: angle = posture + sign M (MN_E - MN_F)
            add("MN", 2 * jj, "JOINT", jj, j.sign * j.M)
            add("MN", 2 * jj + 1, "JOINT", jj, -j.sign * j.M)
            if open_loop:
                for role, s in j.sensors.items():
                    if s.signal.startswith("angle"):
                        other = s.signal.split(":")[1] if ":" in s.signal else j.name
                        ok = r * J + spec.joint_names.index(other)
                        add("JOINT", ok, "SN", sensor_index[(jj, role)], 1.0)
        for sj, sr, tj, tr, w, via in spec.couplings:
            si = 2 * (r * J + spec.joint_names.index(sj)) + (0 if sr.endswith("E") else 1)
            ti = 2 * (r * J + spec.joint_names.index(tj)) + (0 if tr.endswith("E") else 1)
            add("RG", si, "RG", ti, w, slow=via == "slow")

    synapses = {}
    counts = {pop: np.zeros(len(g)) for pop, g in groups.items()}
    for (sp, tp), lst in conns.items():
        src_model, tgt_model = spec.models[sp], spec.models[tp]
        port = f"I_{sp.lower()}"
        if port not in tgt_model.variables():
            raise InputError(f"population {tp} (model {tgt_model.name}) has no input "
                             f"{port!r} for connections from {sp}; declare '{port} : 1'",
                             tgt_model.path, "[equations]")
        out_var = src_model.coupling if sp == tp else src_model.output
        ii = np.array([c[0] for c in lst], dtype=int)
        jj = np.array([c[1] for c in lst], dtype=int)
        ww = np.array([c[2] for c in lst], dtype=float)
        slow = np.array([c[3] for c in lst], dtype=bool)
        dt = spec.dt if tp == "RG" else static_dt
        model = f"w : 1 (constant)\n{port}_post = w * {out_var}_pre : 1 (summed)"
        if slow.any():
            # couplings declared via = "slow" read the model's slow_coupling port
            model = (f"w : 1 (constant)\nw_slow : 1 (constant)\n{port}_post = w * {out_var}_pre"
                     f" + w_slow * {src_model.slow_coupling}_pre : 1 (summed)")
        syn = Synapses(groups[sp], groups[tp], model=model,
                       dt=dt, namespace={}, name=f"{name}_{sp.lower()}_to_{tp.lower()}")
        syn.connect(i=ii, j=jj)
        syn.w = np.where(slow, 0.0, ww)
        if slow.any():
            syn.w_slow = np.where(slow, ww, 0.0)
        synapses[(sp, tp)] = syn
        if sp != "JOINT":
            np.add.at(counts[tp], jj, 1)
    for pop in ("PF", "MN"):
        if "n_in" in spec.models[pop].parameters:
            groups[pop].n_in = np.maximum(counts[pop], 1)
    objects = list(groups.values()) + list(synapses.values())
    return CPG(spec, replicas, groups, synapses, sensors, objects)


def _pop_indices(pop, k, J, replicas, sensors):
    if pop in ("RG", "PF", "MN"):
        return np.concatenate([[2 * (r * J + k), 2 * (r * J + k) + 1] for r in range(replicas)])
    if pop == "JOINT":
        return np.array([r * J + k for r in range(replicas)])
    return np.array([n for n, (jj, _) in enumerate(sensors) if jj % J == k])


def _first_line(exc):
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
