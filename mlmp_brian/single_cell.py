"""One rhythm-generator cell on its own: quick looks and checks.

The cell is built from the same equation file as the RG layer of a network
(``rowat_selverston.eqs`` by default), so a check of the cell is a check of the
network's RG equations.
"""
import numpy as np

from mlmp_brian.errors import InputError, SimulationFailed
from mlmp_brian.models import check_value, load_model


def cell_parameters(model, overrides, source="--param"):
    """Validate ``{name: value}`` against the model's parameters (unknown names are errors)."""
    out = {}
    for name, value in overrides.items():
        if name not in model.parameters:
            raise InputError(f"unknown parameter {name!r} of model {model.name} (known: "
                             f"{', '.join(model.parameters)})", source, name)
        out[name] = check_value(name, value, model.parameters[name], source, name,
                                bare_is_si=True)
    return out


def simulate_cell(params=None, duration=30.0, pulses=(), model="rowat_selverston",
                  dt=0.001, method="rk4", record_dt=None, n=1):
    """Simulate ``n`` uncoupled cells with the same pulses.

    Parameters
    ----------
    params : dict
        Parameter values (numbers in SI units, Brian2 quantities, or strings such as
        ``"100 ms"``); a value may be an array of length ``n`` to give each cell its own.
    duration : float
        Model time in seconds.
    pulses : sequence of mlmp_brian.simulate.Pulse
        Current pulses (channel 0 drives every cell).
    model : str or Path
        Built-in model name or equation file.
    dt, record_dt : float
        Integration and sampling steps in seconds.

    Returns
    -------
    dict
        ``t`` (s), and for each state variable of the model an array (samples, n).
    """
    from brian2 import NeuronGroup, StateMonitor, second

    from mlmp_brian.periodic_network import PeriodicNetwork
    from mlmp_brian import engine
    from mlmp_brian.simulate import attach_stimulus, on_clock
    from mlmp_brian.stateupdater_cache import cached_method
    engine.configure()
    m = load_model(model)
    params = params or {}
    arrays = {k: v for k, v in params.items() if np.ndim(v) > 0}
    scalars = cell_parameters(m, {k: v for k, v in params.items() if k not in arrays})
    try:
        g = NeuronGroup(n, m.full_equations("stim_channel : integer (constant)"),
                        method=cached_method(method), dt=dt * second, namespace={}, name="cell")
    except Exception as exc:
        raise InputError(f"cannot build the cell: {str(exc).strip().splitlines()[0]}",
                         m.path, "[equations]") from None
    for name, default in m.parameters.items():
        setattr(g, name, default)
    for name, value in scalars.items():
        setattr(g, name, value)
    for name, value in arrays.items():
        if name not in m.parameters:
            raise InputError(f"unknown parameter {name!r}", "--param", name)
        # a Quantity keeps its unit (one value per cell of a batched sweep's chunk)
        setattr(g, name, value if hasattr(value, "dim") else np.asarray(value))
    drive = attach_stimulus(g, list(pulses), duration, dt, channels=np.zeros(n, dtype=int))
    state = list(m.state) or [m.output]
    mon = StateMonitor(g, state, record=True, **on_clock(g, record_dt or dt), name="cell_mon")
    net = PeriodicNetwork(g, drive, mon)
    net.run(duration * second, namespace={})
    out = {"t": np.asarray(mon.t / second)}
    for v in state:
        out[v] = np.asarray(getattr(mon, v)).T
        if not np.all(np.isfinite(out[v])):
            bad = int(np.argmax(~np.all(np.isfinite(out[v]), axis=1)))
            raise SimulationFailed(f"non-finite {v} in the cell", time_s=float(out["t"][bad]))
    out["model"] = m
    return out


def period_and_amplitude(t, v, t_min=None):
    """Period (s) from upward mean crossings, and peak-to-peak amplitude, of a trace.

    Only samples after ``t_min`` (default: the second half of the run) are used.
    The period is the mean interval between linearly interpolated upward crossings
    of the trace's mean; ``nan`` when fewer than three crossings (no oscillation).
    """
    t = np.asarray(t)
    v = np.asarray(v)
    if t_min is None:
        t_min = t[0] + 0.5 * (t[-1] - t[0])
    sel = t >= t_min
    t, v = t[sel], v[sel]
    amplitude = float(v.max() - v.min()) if v.size else float("nan")
    if v.size < 3 or amplitude < 1e-6:
        return float("nan"), amplitude
    c = v - 0.5 * (v.max() + v.min())
    up = np.nonzero((c[:-1] < 0) & (c[1:] >= 0))[0]
    if up.size < 3:
        return float("nan"), amplitude
    tc = t[up] - c[up] * (t[up + 1] - t[up]) / (c[up + 1] - c[up])
    return float(np.mean(np.diff(tc))), amplitude


def summarize(trace, output="V"):
    """The one-line summary of a cell run."""
    t = trace["t"]
    m = trace["model"]
    v = trace[output][:, 0] if trace[output].ndim == 2 else trace[output]
    period, amp = period_and_amplitude(t, v)
    s = {"model": m.name, "duration_s": round(float(t[-1] + (t[1] - t[0]) if t.size > 1 else 0.0), 6),
         "period_s": None if np.isnan(period) else round(period, 6),
         "amplitude": round(amp, 6)}
    for var in (list(m.state) or [output]):
        s[f"final_{var}"] = round(float(trace[var][-1, 0]), 6)
    return s


def trace_times(t):
    """The time column of a trace file as text, one string per sample (the cells of a
    batched sweep's chunk share it)."""
    return ["%.9g" % v for v in np.asarray(t).tolist()]


def write_trace(trace, path, times=None):
    """Write a cell trace as CSV: ``t`` (s) and the model's state variables, atomically.

    ``times``: :func:`trace_times` of ``trace["t"]``, if already made.  The bytes are
    those of ``np.savetxt(fmt="%.9g", delimiter=",")``, formatted in one operation
    (2-3x faster: a batched sweep writes a thousand of these).
    """
    from mlmp_brian.provenance import atomic_path
    m = trace["model"]
    cols = ["t"] + (list(m.state) or [m.output])
    args = [None] * (len(trace["t"]) * len(cols))
    args[0::len(cols)] = trace_times(trace["t"]) if times is None else times
    for n, v in enumerate(cols[1:], 1):
        args[n::len(cols)] = trace[v][:, 0].tolist()
    row = "%s" + ",%.9g" * (len(cols) - 1) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(",".join(cols) + "\n" + (row * len(trace["t"])) % tuple(args),
                       encoding="utf-8")
    return path
