"""A searched ``--set`` key on a circuit: which keys it sets, and the circuit's value.

A key is what ``mlmp walk --set`` takes (``POP.param``, ``JOINT.POP.param``,
``JOINT.M``, ``JOINT.posture``, ``JOINT.SN.ROLE.alpha`` / ``.theta``; JOINT may be
a glob, expanded by :func:`mlmp_brian.network_file.expand_key`), plus the base
name of a mirrored pair: ``[joints.HipPitch] mirror = true`` declares
``LHipPitch`` and ``RHipPitch`` (docs/network-file.md, the mirror rule), so
``HipPitch.PF.alpha`` sets both, one dimension of the search.
"""
import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.network_expand import other_side
from mlmp_brian.network_file import POPULATIONS, expand_key


def pair_sides(spec, name):
    """``[LNAME, RNAME]`` if ``name`` is the base name of a mirrored pair of ``spec``."""
    left = "L" + name            # the mirror rule: the side letter before the pair's name
    right = other_side(left)
    by_name = {j.name: j for j in spec.joints}
    if (name not in by_name and left in by_name and right in by_name
            and by_name[left].side == "left" and by_name[right].side == "right"):
        return [left, right]
    return None


def set_keys(spec, key, source="--set"):
    """The ``--set`` keys one searched key stands for (a glob or a pair: several)."""
    head, _, rest = key.partition(".")
    if rest and head not in POPULATIONS:
        sides = pair_sides(spec, head)
        if sides:
            return [f"{s}.{rest}" for s in sides]
    return expand_key(spec, key, source)


def check_key(network, key, value, source, where):
    """``key = value`` on ``network`` (a path or shipped name): the expanded keys, or an
    InputError naming ``source`` and ``where``."""
    from mlmp_brian.network import load_network
    spec = load_network(network)    # a problem of the network file itself names that file
    try:
        keys = set_keys(spec, key)
        load_network(network, overrides={k: value for k in keys})
    except InputError as exc:
        raise InputError(exc.message, source, where) from None
    return keys


def _si(q):
    return float(np.asarray(q))


def base_value(spec, key):
    """The circuit's value (SI float) of one expanded ``--set`` key, or None."""
    parts = key.split(".")
    if parts[0] == "descending":
        from mlmp_brian.network_descending import descending_value
        return descending_value(spec, key)
    if parts[0] == "programs" and parts[2] == "resume":       # programs.NAME.resume.KEY
        from mlmp_brian.network_tables import resume_value
        return resume_value(spec, parts[1], parts[3])
    if parts[0] == "programs":       # programs.NAME.joints.JOINT.PF.p / ...SN.ROLE.p
        _pattern, _direction, shape, gains = spec.programs[parts[1]]["joints"][parts[3]]
        own = shape if parts[4] == "PF" else gains.get(parts[5], {})
        return own.get(parts[-1])
    if len(parts) == 2 and parts[0] in POPULATIONS:
        pop, name = parts
        value = spec.parameters.get(pop, {}).get(name, spec.models[pop].parameters.get(name))
        return None if value is None else _si(value)
    if len(parts) == 2:
        return float(getattr(spec.joint(parts[0]), parts[1]))
    if len(parts) == 4:              # JOINT.SN.ROLE.alpha / .theta
        return float(getattr(spec.joint(parts[0]).sensors[parts[2]], parts[3]))
    jname, pop, name = parts
    own = spec.joint(jname).parameters.get(pop, {})
    if name in own:
        return _si(own[name])
    value = spec.parameters.get(pop, {}).get(name, spec.models[pop].parameters.get(name))
    return None if value is None else _si(value)
