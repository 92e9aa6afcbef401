"""The descending-control schedule: parameters set at given times of a run.

A schedule entry ``TIME:KEY=VALUE`` (``--at``) sets a dimensionless parameter
of the network at ``TIME`` s: ``POP.param`` for every cell of a population,
``JOINT.POP.param`` for one joint's cells (JOINT may be a glob such as
``*AnklePitch``).  This is how the brain's descending controls (alpha_MLR,
theta_MLR of the PF layer, paper Sect. 3) change during a walk.
"""
import math
from dataclasses import dataclass

import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.network_file import expand_key


@dataclass
class ScheduleEntry:
    """At ``time`` (s), set ``key`` (``POP.param`` or ``JOINT.POP.param``, JOINT may
    be a glob such as ``*AnklePitch``) to ``value`` (dimensionless)."""

    time: float
    key: str
    value: float


def parse_schedule(text):
    """``TIME:KEY=VALUE`` -> :class:`ScheduleEntry`."""
    try:
        t, rest = text.split(":", 1)
        key, value = rest.split("=", 1)
        entry = ScheduleEntry(float(t), key.strip(), float(value))
    except ValueError:
        raise InputError(f"expected TIME:KEY=VALUE (e.g. 10:*AnklePitch.PF.theta_MLR=0.15), "
                         f"got {text!r}", key="--at") from None
    if not (math.isfinite(entry.time) and entry.time >= 0 and math.isfinite(entry.value)):
        raise InputError(f"schedule time must be >= 0 and values finite, got {text!r}",
                         key="--at")
    return entry


def parameter_cells(spec, key, source="--at"):
    """Check a parameter key; returns (population, parameter, joint index or None).

    ``key`` is ``POP.param`` (every cell) or ``JOINT.POP.param`` (no globs; see
    ``expand_key``) of a dimensionless parameter; otherwise InputError naming
    ``source`` (the option or file) and the key."""
    parts = key.split(".")
    if len(parts) == 2:
        pop, name, k = parts[0], parts[1], None
    elif len(parts) == 3:
        jname, pop, name = parts
        if jname not in spec.joint_names:
            raise InputError(f"unknown joint {jname!r}", source, key)
        k = spec.joint_names.index(jname)
    else:
        raise InputError("expected POP.param or JOINT.POP.param", source, key)
    if pop not in spec.models or name not in spec.models[pop].parameters:
        raise InputError(f"unknown parameter {name!r} of {pop!r}", source, key)
    from mlmp_brian.models import same_dimensions
    if not same_dimensions(spec.models[pop].parameters[name], 1.0):
        raise InputError(f"{key}: only dimensionless parameters can be set", source, key)
    return pop, name, k


def parameter_target(spec, groups, sensors, key, source="--at"):
    """(group variable array, indices or None for all) that a parameter key writes.

    Parameters
    ----------
    spec : NetworkSpec
    groups : dict
        Population name -> Brian2 group (``CPG.groups``).
    sensors : list of (int, SensorSpec)
        The SN neurons in order (``CPG.sensors``), for ``JOINT.SN.param``.
    key : str
        As for :func:`parameter_cells` (checked there).
    source : str
        The option or file an error names.
    """
    pop, name, k = parameter_cells(spec, key, source)
    if k is None:
        idx = None
    elif pop in ("RG", "PF", "MN"):
        idx = np.array([2 * k, 2 * k + 1])
    elif pop == "JOINT":
        idx = np.array([k])
    else:
        idx = np.array([n for n, (jj, _) in enumerate(sensors) if jj == k])
    return groups[pop].variables[name].get_value(), idx


class Schedule:
    """Apply :class:`ScheduleEntry` items when their time comes.

    Parameters
    ----------
    spec : NetworkSpec
    groups, sensors
        As for :func:`parameter_target`.
    entries : list of ScheduleEntry
        Checked now (a bad key is an error before the run starts).
    ramp : StartupRamp
        Told of every PF ``alpha_MLR`` set, so that during the ramp the value set
        is where the ramp aims.
    """

    def __init__(self, spec, groups, sensors, entries, ramp):
        self.spec, self.groups, self.sensors, self.ramp = spec, groups, sensors, ramp
        self.entries = sorted(entries, key=lambda e: e.time)
        for e in self.entries:
            for k in expand_key(spec, e.key, "--at"):
                parameter_target(spec, groups, sensors, k)
        self._pos = 0

    def writes(self, key, source="--at"):
        """[(array, selection, is PF alpha_MLR)] that setting ``key`` writes (checked:
        InputError naming ``source``); resolve once, then :meth:`write` at every tick."""
        out = []
        for k in expand_key(self.spec, key, source):
            arr, idx = parameter_target(self.spec, self.groups, self.sensors, k, source)
            out.append((arr, slice(None) if idx is None else idx,
                        k.split(".")[-2:] == ["PF", "alpha_MLR"]))
        return out

    def write(self, writes, value):
        """Write ``value`` through :meth:`writes`' targets.  During the start-up ramp
        a PF ``alpha_MLR`` written is where the ramp aims (the ramp would otherwise
        overwrite it on the next tick)."""
        for arr, sel, is_alpha in writes:
            arr[sel] = value
            if is_alpha:
                self.ramp.aim(sel, value)

    def set_parameter(self, key, value):
        """Set a descending control (or any dimensionless parameter) now (see :meth:`write`)."""
        self.write(self.writes(key), value)

    def step(self, t):
        """Apply every entry due by time ``t`` (s); returns how many were applied."""
        n = 0
        while self._pos < len(self.entries) and self.entries[self._pos].time <= t + 1e-9:
            e = self.entries[self._pos]
            self.set_parameter(e.key, e.value)
            self._pos += 1
            n += 1
        return n
