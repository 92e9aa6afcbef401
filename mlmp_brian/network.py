"""The Brian2 builder: a validated network file turned into NeuronGroups and Synapses.

:func:`build` turns a :class:`~mlmp_brian.network_file.NetworkSpec` (read and
checked by :func:`~mlmp_brian.network_file.load_network`) into one Brian2
``NeuronGroup`` per population type, with all joints as indices, and one
``Synapses`` object per pair of populations.

Neuron indices: joint ``k`` of replica ``r`` is ``j = r * n_joints + k``; its
extensor cell in RG, PF and MN is ``2 j`` and its flexor cell ``2 j + 1``.
"""
import numpy as np

from mlmp_brian.errors import InputError
# the file side lives in network_file; these names stay importable from here
from mlmp_brian.network_file import (LAYER_ROLES, POPULATIONS, SLOPE_90,  # noqa: F401
                                     JointSpec, NetworkSpec, SensorSpec, apply_overrides,
                                     load_network, load_table, parse_number)


def _role_pop(role):
    return role.split("-")[0]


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
    rg_clock, static_clock : brian2.Clock
        The RG layer's clock and the static layers' (the same clock when both have
        one dt).  Every object of the network runs on one of the two: Brian2's
        scheduler compares every clock at every step, so one clock per object
        would cost it ~10 us a step (15 clocks) for the same schedule.
    """

    def __init__(self, spec, replicas, groups, synapses, sensors, objects, clocks):
        self.spec = spec
        self.replicas = replicas
        self.groups = groups
        self.synapses = synapses
        self.sensors = sensors
        self.objects = objects
        self.rg_clock, self.static_clock = clocks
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


def build(spec, replicas=1, open_loop=True, static_dt=None, name="cpg", samples=()):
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
    name : str
        Prefix of the Brian2 object names.
    samples : sequence of (population, variable)
        Values to keep at every step of the static clock (typically subexpressions,
        e.g. ``("PF", "PF")``): each gets a state variable ``<variable>_sample`` in
        its group, set at the start of the step after the network operations
        (``when="start", order=1``) and before the layers update.  A recording
        reads that array in the next step; one small code object per group costs
        less per step than a ``StateMonitor``, whose dynamic arrays grow through
        Python at every sample.

    Returns
    -------
    CPG
    """
    from brian2 import Clock
    J = len(spec.joints)
    static_dt = spec.dt if static_dt is None else static_dt
    rg_clock = Clock(spec.dt, name=f"{name}_rg_clock")
    clocks = (rg_clock, rg_clock if static_dt == spec.dt
              else Clock(static_dt, name=f"{name}_static_clock"))
    # one SN neuron per (joint, sensor), replicated
    sensors = [(r * J + k, s) for r in range(replicas) for k, j in enumerate(spec.joints)
               for s in j.sensors.values()]
    groups = _groups(spec, replicas, sensors, clocks, name, samples)
    conns = _connections(spec, replicas, sensors, open_loop)
    synapses, counts = _synapses(spec, groups, conns, clocks, name)
    for pop in ("PF", "MN"):
        if "n_in" in spec.models[pop].parameters:
            groups[pop].n_in = np.maximum(counts[pop], 1)
    objects = list(groups.values()) + list(synapses.values())
    return CPG(spec, replicas, groups, synapses, sensors, objects, clocks)


def _groups(spec, replicas, sensors, clocks, name, samples=()):
    """One NeuronGroup per population, with the parameter values and postures set:
    the model file's defaults, then network-wide values, then per joint; and the
    ``samples`` (see :func:`build`)."""
    from brian2 import NeuronGroup
    from mlmp_brian.stateupdater_cache import cached_method

    J = len(spec.joints)
    N = J * replicas
    sizes = {"RG": 2 * N, "PF": 2 * N, "MN": 2 * N, "SN": max(len(sensors), 1), "JOINT": N}
    groups = {}
    for pop, model in spec.models.items():
        extra = []
        if POPULATIONS[pop]:
            extra.append("side : 1 (constant)  # +1 extensor cell, -1 flexor cell")
        if pop == "RG":
            extra.append("stim_channel : integer (constant)")
        sampled = [var for p, var in samples if p == pop]
        extra += [f"{var}_sample : 1  # {var} at the last static step" for var in sampled]
        clock = clocks[0] if pop == "RG" else clocks[1]
        method = cached_method(spec.method if pop == "RG" else "euler")
        try:
            g = NeuronGroup(sizes[pop], model.full_equations("\n".join(extra)), method=method,
                            clock=clock, namespace={}, name=f"{name}_{pop.lower()}")
        except Exception as exc:
            raise InputError(f"cannot build population {pop}: {_first_line(exc)}",
                             model.path, "[equations]") from None
        groups[pop] = g
        if sampled:
            g.run_regularly("\n".join(f"{var}_sample = {var}" for var in sampled),
                            clock=clocks[1], when="start", order=1,
                            name=f"{name}_{pop.lower()}_samples")
        if POPULATIONS[pop]:
            g.side = np.tile([1.0, -1.0], N)
        for pname, default in model.parameters.items():
            setattr(g, pname, default)
        for pname, value in spec.parameters.get(pop, {}).items():
            setattr(g, pname, value)
        for k, j in enumerate(spec.joints):
            for pname, value in j.parameters.get(pop, {}).items():
                getattr(g, pname)[_pop_indices(pop, k, J, replicas, sensors)] = value
    joint_g = groups["JOINT"]
    joint_g.posture = np.tile([j.posture for j in spec.joints], replicas)
    joint_g.angle_prev = joint_g.posture[:] if hasattr(joint_g, "angle_prev") else 0
    if sensors:
        groups["SN"].alpha = [s.alpha for _, s in sensors]
        groups["SN"].theta = [s.theta for _, s in sensors]
        groups["SN"].phi = [s.value for _, s in sensors]
    return groups


def _connections(spec, replicas, sensors, open_loop):
    """``{(source pop, target pop): [(i, j, w, slow)]}``: per replica, each joint's table
    (in its order), eq. 15's MN -> JOINT weights, the open-loop angle sensors, then the
    couplings in file order (the order the summed inputs add up in)."""
    J = len(spec.joints)
    conns = {}

    def add(src_pop, i, tgt_pop, jj, w, slow=False):
        conns.setdefault((src_pop, tgt_pop), []).append((i, jj, w, slow))

    sensor_index = {(jj, s.name): n for n, (jj, s) in enumerate(sensors)}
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
    return conns


def _synapses(spec, groups, conns, clocks, name):
    """One Synapses object per pair of populations; and per population the number of
    synapses onto each cell (eq. 12's n_in)."""
    from brian2 import Synapses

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
        ii, jj, ww, slow = (np.array(col, dtype=t) for col, t in
                            zip(zip(*lst), (int, int, float, bool)))
        model = f"w : 1 (constant)\n{port}_post = w * {out_var}_pre : 1 (summed)"
        if slow.any():
            # couplings declared via = "slow" read the model's slow_coupling port
            model = (f"w : 1 (constant)\nw_slow : 1 (constant)\n{port}_post = w * {out_var}_pre"
                     f" + w_slow * {src_model.slow_coupling}_pre : 1 (summed)")
        syn = Synapses(groups[sp], groups[tp], model=model,
                       clock=clocks[0] if tp == "RG" else clocks[1], namespace={},
                       name=f"{name}_{sp.lower()}_to_{tp.lower()}")
        syn.connect(i=ii, j=jj)
        syn.w = np.where(slow, 0.0, ww)
        if slow.any():
            syn.w_slow = np.where(slow, ww, 0.0)
        synapses[(sp, tp)] = syn
        if sp != "JOINT":
            np.add.at(counts[tp], jj, 1)
    return synapses, counts


def _pop_indices(pop, k, J, replicas, sensors):
    if pop in ("RG", "PF", "MN"):
        return np.concatenate([[2 * (r * J + k), 2 * (r * J + k) + 1] for r in range(replicas)])
    if pop == "JOINT":
        return np.array([r * J + k for r in range(replicas)])
    return np.array([n for n, (jj, _) in enumerate(sensors) if jj % J == k])


def _first_line(exc):
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
