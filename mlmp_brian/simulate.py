"""Open-loop simulation of a network or of one cell.

Pulses of injected current (one :class:`~mlmp_brian.loop.pulses.Pulses`
schedule, the closed loop's mechanism too, rendered on the integration grid)
drive the RG neurons through a ``TimedArray`` (``i_drive = stimulus(t,
stim_channel)``); the joint energy of eq. 14 is accumulated on line in the
JOINT layer so that large parameter maps need not record every trace.
"""
import math
from dataclasses import dataclass

import numpy as np

from mlmp_brian.errors import InputError, SimulationFailed


@dataclass
class Pulse:
    """A rectangular current pulse into the RG cells of one stimulus channel.

    Parameters
    ----------
    start, end : float
        Times in seconds.
    amplitude : float
        Current in model units (added to ``i_inj``).
    channel : int
        Stimulus channel; by default RG-E cells are channel 0 and RG-F cells 1.
    """

    start: float
    end: float
    amplitude: float
    channel: int = 0


def parse_pulse(text, channel=0):
    """``START:END:AMPLITUDE`` (seconds, seconds, model units) -> :class:`Pulse`."""
    try:
        a, b, c = (float(x) for x in text.split(":"))
    except ValueError:
        raise InputError(f"expected START:END:AMPLITUDE (s:s:model units), got {text!r}",
                         "--pulse") from None
    if b <= a:
        raise InputError(f"pulse end {b} must be after its start {a}", "--pulse", text)
    return Pulse(a, b, c, channel)


def stimulus_array(pulses, duration, dt, n_channels=2):
    """Values of the stimulus ``TimedArray``: shape (steps, channels).

    The array ends one step after the last pulse (a ``TimedArray`` keeps its last
    value, zero, beyond its end), so its size, which Brian2 compiles into the code,
    depends on the pulses and not on the run's duration: runs of any length share
    one compiled code object.
    """
    from mlmp_brian.loop.pulses import Pulses
    horizon = max((p.end for p in pulses), default=0.0)
    steps = int(math.ceil(horizon / dt)) + 2
    schedule = Pulses(n_channels)
    for p in pulses:
        if p.channel >= n_channels:
            raise InputError(f"pulse channel {p.channel} but only {n_channels} channels")
        values = np.zeros(n_channels)
        values[p.channel] = p.amplitude
        schedule.add(p.start, p.end, values)
    return schedule.render(np.arange(steps) * dt)


def antiphase_pulses(start=0.1, end=0.2, amplitude=1.0):
    """The authors' phase set-up: simultaneous pulses of opposite sign into E and F."""
    return [Pulse(start, end, amplitude, 0), Pulse(start, end, -amplitude, 1)]


def on_clock(group, dt):
    """Keywords that put a new Brian2 object on ``group``'s clock if it runs at
    ``dt`` (s), else on a clock of its own: Brian2's scheduler compares every
    clock of a network at every step, so sharing one costs nothing."""
    from brian2 import second
    if group.clock.dt == dt * second:
        return {"clock": group.clock}
    return {"dt": dt * second}


def attach_stimulus(group, pulses, duration, dt, channels=None, name="stimulus"):
    """Drive ``group.i_drive`` from pulses; returns the ``run_regularly`` object."""
    from brian2 import TimedArray, second
    n_channels = 2 if channels is None else int(np.max(channels)) + 1
    n_channels = max(n_channels, 1 + max((p.channel for p in pulses), default=0))
    values = stimulus_array(pulses, duration, dt, n_channels)
    stim = TimedArray(values, dt=dt * second, name=f"{group.name}_{name}")
    if channels is None:
        channels = np.arange(len(group)) % 2
    group.stim_channel = channels
    # the group was built with an explicit namespace; the driver adds its one name
    group.namespace["stimulus"] = stim
    return group.run_regularly("i_drive = stimulus(t, stim_channel)", clock=group.clock,
                               when="start", name=f"{group.name}_drive")


def run_network(cpg, duration, pulses=(), record=(), record_dt=None, report=None,
                channels=None):
    """Simulate a built CPG open-loop.

    Parameters
    ----------
    cpg : mlmp_brian.network.CPG
    duration : float
        Seconds of model time.
    pulses : sequence of Pulse
    record : sequence of (population, variable)
        Variables to record for every neuron (``("RG", "V")``, ``("JOINT", "angle")``).
    record_dt : float, optional
        Sampling step of the recordings in seconds (default: the RG step).
    channels : array of int, optional
        Stimulus channel of every RG neuron (default: E cells 0, F cells 1).

    Returns
    -------
    dict
        ``t`` (s) and one array (samples, neurons) per ``"POP.var"``; plus
        ``energy`` (per joint, eq. 14) and ``final`` (state at the end).
    """
    from brian2 import StateMonitor, second

    from mlmp_brian.periodic_network import PeriodicNetwork
    dt = float(cpg.spec.dt / second)
    rg = cpg.groups["RG"]
    joint = cpg.groups["JOINT"]
    ops = [attach_stimulus(rg, list(pulses), duration, dt, channels=channels)]
    ops.append(joint.run_regularly(
        "energy += (angle - angle_prev)**2 / dt\nangle_prev = angle",
        clock=joint.clock, when="end", name=f"{joint.name}_energy"))
    monitors = {}
    for pop, var in record:
        g = cpg.groups.get(pop)
        if g is None:
            raise InputError(f"unknown population {pop!r}", "record")
        if var not in g.variables:
            raise InputError(f"population {pop} has no variable {var!r}", "record")
        monitors[f"{pop}.{var}"] = StateMonitor(
            g, var, record=True, **on_clock(g, record_dt or dt),
            name=f"mon_{pop.lower()}_{var}")
    net = PeriodicNetwork(*cpg.objects, *ops, *monitors.values())
    joint.angle_prev = joint.posture[:]
    net.run(duration * second, report=report, namespace={})
    out = {}
    t = None
    for key, mon in monitors.items():
        pop, var = key.split(".")
        values = np.asarray(getattr(mon, var)).T
        out[key] = values
        t = np.asarray(mon.t / second)
    out["t"] = t
    out["energy"] = np.asarray(joint.energy[:] * second)
    for key, values in out.items():
        if key != "t" and values is not None and not np.all(np.isfinite(values)):
            raise SimulationFailed(f"non-finite values in {key}")
    return out
