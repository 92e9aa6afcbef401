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


def parameter_target(spec, groups, sensors, key):
    """(group variable array, indices or None for all) that a parameter key writes.

    Parameters
    ----------
    spec : NetworkSpec
    groups : dict
        Population name -> Brian2 group (``CPG.groups``).
    sensors : list of (int, SensorSpec)
        The SN neurons in order (``CPG.sensors``), for ``JOINT.SN.param``.
    key : str
        ``POP.param`` or ``JOINT.POP.param`` (no globs; see ``expand_key``).
    """
    parts = key.split(".")
    if len(parts) == 2:
        pop, name, idx = parts[0], parts[1], None
    elif len(parts) == 3:
        jname, pop, name = parts
        if jname not in spec.joint_names:
            raise InputError(f"unknown joint {jname!r}", "--at", key)
        k = spec.joint_names.index(jname)
        if pop in ("RG", "PF", "MN"):
            idx = np.array([2 * k, 2 * k + 1])
        elif pop == "JOINT":
            idx = np.array([k])
        else:
            idx = np.array([n for n, (jj, _) in enumerate(sensors) if jj == k])
    else:
        raise InputError("expected POP.param or JOINT.POP.param", "--at", key)
    if pop not in groups or name not in spec.models[pop].parameters:
        raise InputError(f"unknown parameter {name!r} of {pop!r}", "--at", key)
    from mlmp_brian.models import same_dimensions
    if not same_dimensions(spec.models[pop].parameters[name], 1.0):
        raise InputError(f"{key}: only dimensionless parameters can be scheduled", "--at", key)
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

    def set_parameter(self, key, value):
        """Set a descending control (or any dimensionless parameter) now.

        During the start-up ramp a PF ``alpha_MLR`` set here is where the ramp aims
        (the ramp would otherwise overwrite it on the next tick)."""
        for k in expand_key(self.spec, key, "--at"):
            arr, idx = parameter_target(self.spec, self.groups, self.sensors, k)
            sel = slice(None) if idx is None else idx
            arr[sel] = value
            if k.split(".")[-2:] == ["PF", "alpha_MLR"]:
                self.ramp.aim(sel, value)

    def step(self, t):
        """Apply every entry due by time ``t`` (s); returns how many were applied."""
        n = 0
        while self._pos < len(self.entries) and self.entries[self._pos].time <= t + 1e-9:
            e = self.entries[self._pos]
            self.set_parameter(e.key, e.value)
            self._pos += 1
            n += 1
        return n
