"""Network files (TOML): reading, ``extends``, and the validation of every table.

A network file declares the populations (which equation file each uses),
network-wide parameter values with units, the joints (each with its synaptic
table, paper Tables 1–3, its sensory neurons and its eq. 15 mapping), the
inter-joint couplings of Fig. 7 and the closed loop's tables (``[reset]``,
``[startup]``, ``[body]``, ``[programs]``).  :func:`load_network` reads a file,
lays it over the file it ``extends``, expands its short forms (the mirror rule
and named couplings, :mod:`mlmp_brian.network_expand`) and checks every key:
unknown keys are errors naming the file and key.  The format is described in
``docs/network-file.md``; :mod:`mlmp_brian.network` builds the Brian2 objects.
"""
import copy
import fnmatch
import math
from dataclasses import dataclass, field
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.models import check_value, load_model
from mlmp_brian.network_expand import (COUPLING_KEYS, JOINT_KEYS, derived_range,
                                       expand_couplings, expand_joints, read_network,
                                       without_removed)
from mlmp_brian.network_tables import (program_override, read_body, read_programs,
                                       read_reset, read_startup)
from mlmp_brian.network_descending import descending_override, read_descending
from mlmp_brian.resources import find_network, networks_dir
from mlmp_brian.signals import parse_signal
from mlmp_brian.validate import (check_keys, choice, get_number, number, parse_number,
                                 read_toml, require, table, text)

#: populations of the MLMP-CPG and whether they come in E/F pairs per joint
POPULATIONS = {"RG": True, "PF": True, "MN": True, "SN": False, "JOINT": False}
LAYER_ROLES = ("RG-E", "RG-F", "PF-E", "PF-F", "MN-E", "MN-F")
_TOP_KEYS = {"network", "populations", "parameters", "joints", "coupling", "reset",
             "programs", "startup", "body", "descending"}   # the last five: closed loop
_NETWORK_KEYS = {"name", "description", "dt", "method", "extends"}
_SENSOR_KEYS = {"signal", "kind", "alpha", "theta", "value"}
_METHODS = ("rk4", "euler", "rk2", "heun", "exact", "exponential_euler")
#: sigmoid slope so that the output changes by at least 90 % over the range (Sect. 2.5)
SLOPE_90 = 2.0 * math.log(19.0)

__all__ = ["load_network", "NetworkSpec", "JointSpec", "SensorSpec", "apply_overrides",
           "expand_key", "parse_number", "load_table", "POPULATIONS", "LAYER_ROLES",
           "SLOPE_90"]


@dataclass
class SensorSpec:
    """One sensory neuron: its role (``ES``), ``signal`` text, slope ``alpha`` (per
    unit of the signal), threshold ``theta`` (signal units) and initial input."""

    name: str
    signal: str
    alpha: float
    theta: float
    value: float = 0.0


@dataclass
class JointSpec:
    """One CPG joint: its synaptic table and eq. 15 mapping (angles in rad)."""

    name: str
    table: str
    weights: dict            # source role -> {target role: weight}
    M: float
    sign: float
    range: tuple             # (min, max) rad
    posture: float           # rad
    sensors: dict            # role -> SensorSpec
    parameters: dict         # population -> {param: value}
    nao: list = None         # the NAO joints it drives (default: its own name)
    side: str = None         # "left", "right" or None
    label: str = None        # short name for diagrams (default: its name)

    def __post_init__(self):
        self.nao = [self.name] if self.nao is None else list(self.nao)
        self.label = self.name if self.label is None else self.label

    @property
    def extra(self):
        """``nao``, ``side`` and ``label`` as one dict (the form older code reads)."""
        return {"nao": self.nao, "side": self.side, "label": self.label}


@dataclass
class NetworkSpec:
    """A validated network file (``raw``: its tables merged and expanded)."""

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
    reset: dict = None       # network_tables.read_reset
    startup: dict = None     # network_tables.read_startup (None: no ramp)
    body: dict = field(default_factory=dict)       # network_tables.read_body
    programs: dict = field(default_factory=dict)   # name -> network_tables.read_program
    descending: dict = None  # network_descending.read_descending (None: no controller)

    @property
    def joint_names(self):
        return [j.name for j in self.joints]

    def joint(self, name, source=None, key=None):
        """The joint ``name``; unknown, an InputError naming ``source`` (default the
        network file) and ``key``."""
        for j in self.joints:
            if j.name == name:
                return j
        raise InputError(f"unknown joint {name!r}; the network has "
                         f"{', '.join(self.joint_names)}", source or self.path, key)


def load_table(name, src, key):
    """Read a synaptic table (paper Tables 1–3) from ``networks/tables/NAME.toml``."""
    p = Path(text(name, src, key, "a table name or path"))
    if not p.suffix:
        cand = [Path(src).parent / "tables" / f"{name}.toml",
                networks_dir() / "tables" / f"{name}.toml"]
    else:
        cand = [Path(src).parent / p, p]
    path = next((c for c in cand if c.is_file()), None)
    if path is None:
        raise InputError(f"synaptic table {name!r} not found (looked in "
                         f"{', '.join(str(c) for c in cand)})", src, key)
    data = check_keys(read_toml(path, "synaptic table"), {"table", "weights"}, path)
    weights = table(data.get("weights", {}), path, "weights")
    if not weights:
        raise InputError("the table declares no synapses: expected a [weights] table with "
                         "SOURCE = { TARGET = weight, ... } rows", path, "weights")
    out = {}
    for source, targets in weights.items():
        table(targets, path, f"weights.{source}")
        if "-" in source and source not in LAYER_ROLES:
            raise InputError(f"unknown source neuron {source!r}", path, f"weights.{source}")
        out[source] = {}
        for target, w in targets.items():
            if target not in LAYER_ROLES:
                raise InputError(f"unknown target neuron {target!r}; expected one of "
                                 f"{', '.join(LAYER_ROLES)}", path, f"weights.{source}.{target}")
            out[source][target] = number(w, path, f"weights.{source}.{target}")
    return out


def _params(pop, values, model, src, where):
    out = {}
    for name, value in table(values, src, where).items():
        if name not in model.parameters:
            raise InputError(f"unknown parameter {name!r} of population {pop} (model "
                             f"{model.name}: {', '.join(model.parameters)})", src,
                             f"{where}.{name}")
        out[name] = check_value(name, value, model.parameters[name], src, f"{where}.{name}")
    return out


def _pop_params(raw, models, src, where):
    """``{POP: {param: value}}`` of a ``parameters`` table, checked against the models."""
    check_keys(table(raw, src, where), POPULATIONS, src, where)
    return {pop: _params(pop, vals, models[pop], src, f"{where}.{pop}")
            for pop, vals in raw.items()}


def load_network(name_or_path, overrides=None):
    """Read and validate a network file.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped network (``one_joint``) or a file path.
    overrides : dict, optional
        ``{"POP.param": value}`` or ``{"joint.POP.param": value}`` values that
        replace the file's (as ``--set`` gives them), validated the same way.

    Returns
    -------
    NetworkSpec
        With every table parsed: ``joints``, ``couplings``, ``reset``,
        ``startup``, ``body`` and ``programs``.

    Raises
    ------
    InputError
        For anything malformed, naming the file and key.
    """
    path = find_network(name_or_path)
    data = copy.deepcopy(read_network(path))
    check_keys(data, _TOP_KEYS, path)
    net = check_keys(table(data.get("network", {}), path, "network"), _NETWORK_KEYS, path,
                     "network")
    dt = check_value("dt", net.get("dt", "1 ms"), _second(), path, "network.dt")
    method = net.get("method", "rk4")
    if method not in _METHODS:
        raise InputError(f"unknown integration method {method!r}", path, "network.method")
    models = _models(data, path)
    parameters = _pop_params(data.get("parameters", {}), models, path, "parameters")
    data["joints"] = expand_joints(data.get("joints", {}), path)
    if not data["joints"]:
        raise InputError("no joints declared ([joints.NAME] tables)", path, "joints")
    joints = _joints(data["joints"], models, path)
    entries = expand_couplings(data.get("coupling", []), path)
    data["coupling"] = [c for _, c in entries]
    couplings = [_coupling(c, joints, models, path, where) for where, c in entries]
    names = [j.name for j in joints]
    data["programs"] = without_removed(data.get("programs", {}), path, "programs",
                                       "[programs.recovery]")
    spec = NetworkSpec(path, net.get("name", path.stem), net.get("description", ""), dt,
                       method, models, parameters, joints, couplings, data,
                       reset=read_reset(data.get("reset", {}), names, path),
                       startup=read_startup(data.get("startup"), names, path),
                       body=read_body(data.get("body", {}), path),
                       programs=read_programs(data.get("programs", {}), joints, models, path))
    spec.descending = read_descending(data.get("descending"), spec, path)
    if overrides:
        apply_overrides(spec, overrides)
    return spec


def _second():
    from brian2 import second
    return 1.0 * second


def _models(data, path):
    pops = check_keys(table(data.get("populations", {}), path, "populations"), POPULATIONS,
                      path, "populations")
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
    return models


def _joints(raw, models, path):
    """One JointSpec per expanded joint table; sensors second (they may read another
    joint's range)."""
    joints = []
    for jname, jd in raw.items():
        where = f"joints.{jname}"
        check_keys(table(jd, path, where), JOINT_KEYS, path, where)
        require(jd, ("table",), path, where, "the joint's synaptic table")
        weights = load_table(jd["table"], path, f"{where}.table")
        posture = get_number(jd, "posture", path, where, default=0.0, unit="rad")
        rng = jd.get("range", derived_range(posture))
        if (not isinstance(rng, list) or len(rng) != 2 or
                not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng)
                or rng[1] <= rng[0]):
            raise InputError("expected [min, max] in rad with min < max", path, f"{where}.range")
        sign = choice(get_number(jd, "sign", path, where, default=1), (1.0, -1.0), path,
                      f"{where}.sign")
        nao = jd.get("nao")
        if nao is not None:
            nao = [nao] if isinstance(nao, str) else nao
            strings_ok = isinstance(nao, list) and all(isinstance(n, str) for n in nao)
            if not strings_ok:
                raise InputError("expected a NAO joint name or a list of them", path,
                                 f"{where}.nao")
        joints.append(JointSpec(
            jname, jd["table"], weights, get_number(jd, "M", path, where, default=5.0),
            sign, (float(rng[0]), float(rng[1])), posture, {},
            _pop_params(jd.get("parameters", {}), models, path, f"{where}.parameters"),
            nao=nao, side=jd.get("side"), label=jd.get("label")))
    names = [j.name for j in joints]
    for j in joints:
        where = f"joints.{j.name}.sensors"
        for role, sd in table(raw[j.name].get("sensors", {}), path, where).items():
            j.sensors[role] = _sensor(role, sd, j, joints, names, path, f"{where}.{role}")
        for s in (s for s in j.weights if "-" not in s):
            if s not in j.sensors:
                raise InputError(f"table {j.table!r} uses sensory neuron {s!r}, which the "
                                 "joint does not declare", path, where)
    return joints


def _sensor(role, sd, joint, joints, names, src, where):
    """A sensory neuron; ``kind`` derives slope and threshold from a joint's range."""
    check_keys(table(sd, src, where), _SENSOR_KEYS, src, where)
    require(sd, ("signal",), src, where, "'angle', 'angle:JOINT' or a body signal")
    sig, arg = parse_signal(sd["signal"], names, src, f"{where}.signal")
    kind = sd.get("kind")
    if kind is not None:
        choice(kind, ("extension", "flexion"), src, f"{where}.kind")
        if sig.name != "angle":
            raise InputError("'kind' derives slope and threshold from a joint range: only "
                             "for angle signals", src, f"{where}.kind")
        ref = joint if arg is None else joints[names.index(arg)]
        lo, hi = ref.range
        alpha = SLOPE_90 / (hi - lo) * ref.sign * (1 if kind == "extension" else -1)
        theta = 0.5 * (lo + hi)
    else:
        require(sd, ("alpha", "theta"), src, where,
                "either kind = 'extension'|'flexion' or both alpha and theta")
        alpha = theta = None
    return SensorSpec(role, sd["signal"],
                      get_number(sd, "alpha", src, where, default=alpha),
                      get_number(sd, "theta", src, where, default=theta),
                      get_number(sd, "value", src, where, default=0.0))


def _coupling(c, joints, models, path, where):
    """``(source joint, role, target joint, role, weight, via)`` of one coupling."""
    check_keys(table(c, path, where), COUPLING_KEYS, path, where)
    names = [j.name for j in joints]
    try:
        sj, sr = c["source"].split(":")
        tj, tr = c["target"].split(":")
    except (KeyError, ValueError, AttributeError):
        raise InputError("expected source = 'JOINT:RG-E', target = 'JOINT:RG-F', "
                         "weight = NUMBER", path, where) from None
    require(c, ("weight",), path, where, "a number")
    w = get_number(c, "weight", path, where)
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
    return (sj, sr, tj, tr, w, via)


def apply_overrides(spec, overrides, source="--set"):
    """Apply ``{"POP.param": v, "JOINT.POP.param": v, "JOINT.M": v}`` to a spec, a
    sensory neuron's slope or threshold ``JOINT.SN.ROLE.alpha`` / ``.theta``, and
    motor-program values ``programs.NAME.joints.JOINT.PF.param`` /
    ``...SN.ROLE.param`` (:func:`~mlmp_brian.network_tables.program_override`)."""
    for key, value in overrides.items():
        parts = key.split(".")
        if parts[0] == "programs":
            program_override(spec, key, value, source)
        elif parts[0] == "descending":
            descending_override(spec, key, value, source)
        elif len(parts) == 2 and parts[0] in POPULATIONS:
            pop, name = parts
            spec.parameters.setdefault(pop, {})[name] = _override(spec, pop, name, value,
                                                                  source, key)
            for j in spec.joints:   # a network-wide value replaces per-joint ones
                j.parameters.get(pop, {}).pop(name, None)
        elif len(parts) == 3 and parts[1] in POPULATIONS:
            jname, pop, name = parts
            j = spec.joint(jname, source, key)
            j.parameters.setdefault(pop, {})[name] = _override(spec, pop, name, value,
                                                               source, key)
        elif len(parts) == 2 and parts[1] in ("M", "posture"):
            j = spec.joint(parts[0], source, key)
            setattr(j, parts[1], float(parse_number(value, source, key)))
        elif len(parts) == 4 and parts[1] == "SN":
            _sensor_override(spec.joint(parts[0], source, key), parts[2], parts[3], value,
                             source, key)
        else:
            raise InputError("expected POP.param, JOINT.POP.param, JOINT.M, JOINT.posture, "
                             "JOINT.SN.ROLE.alpha, JOINT.SN.ROLE.theta, "
                             "programs.NAME.joints.JOINT.PF.param or descending.KEY (POP one of "
                             f"{', '.join(POPULATIONS)})", source, key)


def _sensor_override(joint, role, name, value, source, key):
    """``JOINT.SN.ROLE.alpha`` / ``.theta``: one sensory neuron's slope or threshold
    (eq. 13, in the signal's units)."""
    if role not in joint.sensors:
        raise InputError(f"joint {joint.name} has no sensory neuron {role!r}; it has "
                         f"{', '.join(joint.sensors) or 'none'}", source, key)
    if name not in ("alpha", "theta"):
        raise InputError(f"expected alpha or theta of sensory neuron {role}, not {name!r}",
                         source, key)
    setattr(joint.sensors[role], name, float(parse_number(value, source, key)))


def _override(spec, pop, name, value, source, key):
    model = spec.models[pop]
    if name not in model.parameters:
        raise InputError(f"unknown parameter {name!r} of {pop} (known: "
                         f"{', '.join(model.parameters)})", source, key)
    return check_value(name, value, model.parameters[name], source, key, bare_is_si=True)


def expand_key(spec, key, source="--set"):
    """Expand a key whose joint part is a glob into one key per matching joint."""
    parts = key.split(".")
    at = None
    if (len(parts) == 3 or (len(parts) == 2 and parts[1] in ("M", "posture"))
            or (len(parts) == 4 and parts[1] == "SN")):
        at = 0
    elif parts[0] == "programs" and len(parts) >= 6 and parts[2] == "joints":
        at = 3      # programs.NAME.joints.JOINT...: the joints the program sets
    if at is None or not any(ch in parts[at] for ch in "*?["):
        return [key]
    pool = spec.joint_names
    if at == 3 and parts[1] in spec.programs:
        pool = list(spec.programs[parts[1]]["joints"])
    names = fnmatch.filter(pool, parts[at])
    if not names:
        raise InputError(f"no joint matches {parts[at]!r}; joints: {', '.join(pool)}",
                         source, key)
    return [".".join(parts[:at] + [n] + parts[at + 1:]) for n in names]
