"""Batched runs of the ``cell`` and ``network`` tasks: one Brian2 network, one replica per run.

A chunk of a sweep's runs that differ only in per-neuron parameters is simulated
as one network (``N`` uncoupled cells for ``cell``, ``build(spec, replicas=N)``
for ``network``) with one parameter value per cell or replica, then split into
each run's outputs (``trace.csv`` or ``angles.csv``, and its summary), written by
the same functions as a single run's.  Build, code generation and start-up are
paid once per chunk instead of once per run.

The runs keep their numbers: Brian2's runtime (Cython) code computes every
neuron with the same per-element arithmetic whatever the size of its group, and
the summed synaptic inputs of a replica add up in the order of a single build,
so each run's outputs are those of a single run (``tests/test_sweep_batch.py``
checks them to 1e-9; measured equal to the last bit).  The standalone build of
:mod:`mlmp_brian.fastmap` is not used: its ``-ffast-math`` code differs from the
single runs in the last digits.

What can share a network: swept names that are per-neuron parameters.  For
``cell`` every swept name is a model parameter, so every run of a deterministic
model can (a model that draws random numbers, ``xi`` or ``rand()``, would draw
them differently for N cells: its runs stay single).  For ``network``:
``POP.param`` and ``JOINT.POP.param`` of the RG, PF and MN layers; keys that
change the circuit's structure or its synapses (``JOINT.M``, ``JOINT.posture``,
programs, globs, sensors) and keys also fixed in ``[base].set`` stay single runs.
"""
import re

import numpy as np

from mlmp_brian.models import check_value, load_model

#: populations whose parameters a replica may take from its run (one value per cell)
REPLICA_POPS = ("RG", "PF", "MN")
#: parameters build() sets itself after the file's values (so a replica cannot take them)
_BUILT = {"n_in"}
#: a noise term or a random draw in Brian2 equations
_RANDOM = re.compile(r"\bxi\w*\b|\brandn?\s*\(")


def cell_batchable(base, keys):
    """Whether cell runs sweeping ``keys`` can be cells of one group: the model is
    deterministic (every swept name of the cell task is a model parameter)."""
    model = load_model(base.get("model", "rowat_selverston"))
    return not _RANDOM.search(model.equations)


def _column(model, key, values):
    """The checked values of one parameter, one per cell (a Quantity if it has a unit)."""
    from brian2.units.fundamentalunits import Quantity, get_dimensions
    from mlmp_brian.single_cell import cell_parameters
    checked = [cell_parameters(model, {key: v}, source="vary")[key] for v in values]
    column = np.array([np.asarray(v, dtype=float) for v in checked])
    dim = get_dimensions(checked[0])
    return Quantity(column, dim=dim) if not dim.is_dimensionless else column


def cell_batch(settings, fixed, params_list, seed, every=1):
    """One cell per run in one group.

    Parameters
    ----------
    settings : dict
        :func:`~mlmp_brian.single_cell.simulate_cell` keywords (duration in s, pulses,
        model, dt in s, method), as :meth:`mlmp_brian.tasks.CellTask.settings` gives.
    fixed : dict
        ``[base].params``: values every cell takes.
    params_list : list of dict
        Each run's swept values (the same names in every run).
    seed : int
    every : int
        ``trace.csv`` takes every ``every``-th sample (``[base] trace_dt``).

    Returns
    -------
    callable
        ``write(k, run_dir)``: writes run ``k``'s ``trace.csv``, returns its summary.
    """
    from brian2 import seed as brian_seed
    from mlmp_brian.single_cell import simulate_cell, trace_times
    from mlmp_brian.tasks import cell_outputs
    brian_seed(seed)
    model = load_model(settings["model"])
    columns = {key: _column(model, key, [p[key] for p in params_list])
               for key in params_list[0]}
    trace = simulate_cell(dict(fixed, **columns), n=len(params_list), **settings)
    times = trace_times(trace["t"][::every])
    return lambda k, run_dir: cell_outputs(trace, k, run_dir, times, every)


def _replica_key(spec, key):
    """``(pop, name, joint index or None)`` of a swept key that sets one per-neuron
    parameter of the RG, PF or MN layer (network-wide or of one joint), else None."""
    parts = key.split(".")
    if len(parts) == 2:
        joint, (pop, name) = None, parts
    elif len(parts) == 3 and parts[0] in spec.joint_names:
        joint, pop, name = spec.joint_names.index(parts[0]), parts[1], parts[2]
    else:
        return None
    if pop not in REPLICA_POPS or name not in spec.models[pop].parameters or name in _BUILT:
        return None
    return pop, name, joint


def _base_spec(base):
    from mlmp_brian.network import load_network
    return load_network(base.get("network", "one_joint"),
                        overrides=dict(base.get("set", {})) or None)


def network_batchable(base, keys):
    """Whether network runs sweeping ``keys`` can be replicas of one build: the models
    are deterministic and every key sets a per-neuron parameter (see
    :func:`_replica_key`) that ``[base].set`` does not also set (a single run applies
    the two in the file's order)."""
    spec = _base_spec(base)
    if any(_RANDOM.search(m.equations) for m in spec.models.values()):
        return False        # N replicas would draw other random numbers than one
    fixed = set(base.get("set", {}))
    return all(key not in fixed and _replica_key(spec, key) is not None for key in keys)


def _set_replicas(cpg, spec, params_list):
    """Give replica ``r`` the swept values of run ``r``, key after key in the run's order
    (a network-wide value covers the replica's joints, as the single run's override
    replaces per-joint values)."""
    J = cpg.n_joints
    arrays = {}
    for r, params in enumerate(params_list):
        for key, value in params.items():
            pop, name, joint = _replica_key(spec, key)
            model = spec.models[pop]
            v = check_value(name, value, model.parameters[name], "vary", key, bare_is_si=True)
            cells = (slice(2 * r * J, 2 * (r + 1) * J) if joint is None
                     else slice(2 * (r * J + joint), 2 * (r * J + joint) + 2))
            if (pop, name) not in arrays:
                arrays[pop, name] = np.array(getattr(cpg.groups[pop], name + "_")[:])
            arrays[pop, name][cells] = float(np.asarray(v))
    for (pop, name), values in arrays.items():
        setattr(cpg.groups[pop], name + "_", values)   # SI values, as check_value gives


def network_batch(base, settings, params_list, seed):
    """One replica of ``[base]``'s circuit per run in one build.

    Parameters
    ----------
    base : dict
        The sweep's ``[base]`` (``network``, ``set``).
    settings : tuple
        (duration in s, pulses, record_dt in s), as
        :meth:`mlmp_brian.tasks.NetworkTask.settings` gives.
    params_list : list of dict
        Each run's swept values (keys that :func:`network_batchable` accepts).
    seed : int

    Returns
    -------
    callable
        ``write(k, run_dir)``: writes run ``k``'s ``angles.csv``, returns its summary.
    """
    from brian2 import seed as brian_seed
    from mlmp_brian.network import build
    from mlmp_brian.simulate import run_network
    from mlmp_brian.tasks import network_outputs
    brian_seed(seed)
    spec = _base_spec(base)
    cpg = build(spec, replicas=len(params_list))
    _set_replicas(cpg, spec, params_list)
    duration, pulses, record_dt = settings
    out = run_network(cpg, duration, pulses, record=[("JOINT", "angle")], record_dt=record_dt)
    J = cpg.n_joints

    def write(k, run_dir):
        joints = slice(k * J, (k + 1) * J)
        return network_outputs(spec, duration, out["t"], out["JOINT.angle"][:, joints],
                               out["energy"][joints], run_dir)
    return write
