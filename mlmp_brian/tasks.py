"""The kinds of run a sweep can repeat: ``cell``, ``network`` and ``walk``.

Each kind knows which fixed settings its ``[base]`` table takes, which swept
parameter names it accepts (checked before any run, with the validators of
:mod:`mlmp_brian.validate`), which summary fields it produces, and how to run
once into a folder, in this process (library calls, never our own command
line).  A run writes ``summary.json`` (the task's own summary) and its
recording into that folder; the sweep (:mod:`mlmp_brian.sweep_run`) adds the
record of status, parameters and metrics.

``python -m mlmp_brian.tasks RUN.json`` runs one task in a fresh process (the
sweep's process isolation): the file holds ``task``, ``base``, ``params``,
``seed`` and ``run_dir``; the exit status is 0 on success and 1 with the reason
as the last line of stderr otherwise.
"""
import json
import math
import os
import sys
from pathlib import Path

from mlmp_brian.errors import InputError, SimulationFailed
from mlmp_brian.task_checks import check_override as _check_override
from mlmp_brian.validate import check_keys, number, table
from mlmp_brian.walk_task import WalkTask


def _pulses(items, source, key):
    from mlmp_brian.simulate import parse_pulse
    if not isinstance(items, list):
        raise InputError("expected a list of 'START:END:AMPLITUDE' strings", source, key)
    out = []
    for n, text in enumerate(items):
        try:
            out.append(parse_pulse(str(text)))
        except InputError as exc:
            raise InputError(exc.message, source, f"{key}[{n}]") from None
    return out


class CellTask:
    """One rhythm-generator cell (``mlmp cell``); swept names are model parameters."""

    name = "cell"
    base_keys = {"model", "duration", "dt", "method", "pulses", "params", "trace_dt"}
    isolation = "worker"

    def check_base(self, base, source):
        from mlmp_brian.models import load_model
        from mlmp_brian.single_cell import cell_parameters
        check_keys(base, self.base_keys, source, "base")
        number(base.get("duration", 30.0), source, "base.duration", positive=True)
        number(base.get("dt", 0.001), source, "base.dt", positive=True)
        self.trace_every(base, source)
        if base.get("method", "rk4") not in ("rk4", "euler", "rk2", "heun"):
            raise InputError("expected rk4, euler, rk2 or heun", source, "base.method")
        _pulses(base.get("pulses", ["1.0:1.08:1.0"]), source, "base.pulses")
        model = load_model(base.get("model", "rowat_selverston"))
        params = table(base.get("params", {}), source, "base.params", "{ tau_m = 0.1 }")
        cell_parameters(model, params, source=source)
        return model

    def check_params(self, base, values, source):
        """``values``: swept name -> list of the values it takes."""
        from mlmp_brian.single_cell import cell_parameters
        model = self.check_base(base, source)
        for key, vals in values.items():
            for v in vals:
                cell_parameters(model, {key: v}, source=source)

    def metric_names(self, base):
        from mlmp_brian.models import load_model
        model = load_model(base.get("model", "rowat_selverston"))
        state = list(model.state) or [model.output]
        return {"period_s", "amplitude", "duration_s"} | {f"final_{v}" for v in state}

    def settings(self, base):
        """The keyword arguments of :func:`~mlmp_brian.single_cell.simulate_cell` that
        ``[base]`` gives (all but the parameters)."""
        return {"duration": float(base.get("duration", 30.0)),
                "pulses": _pulses(base.get("pulses", ["1.0:1.08:1.0"]), "base", "pulses"),
                "model": base.get("model", "rowat_selverston"),
                "dt": float(base.get("dt", 0.001)), "method": base.get("method", "rk4")}

    @staticmethod
    def trace_every(base, source="base"):
        """Every how many integration steps ``trace.csv`` takes a row: ``[base]
        trace_dt`` (s, a whole multiple of ``dt``; default ``dt``, every step).  The
        summary is computed from every step either way."""
        dt = float(base.get("dt", 0.001))
        trace_dt = number(base.get("trace_dt", dt), source, "base.trace_dt", positive=True)
        every = round(trace_dt / dt)
        if every < 1 or abs(every * dt - trace_dt) > 1e-9 * max(trace_dt, 1.0):
            raise InputError(f"expected a whole multiple of base.dt ({dt:g} s), got "
                             f"{trace_dt!r}", source, "base.trace_dt")
        return every

    def run(self, base, params, seed, run_dir, timeout_s=None):
        """One cell run into ``run_dir`` (``timeout_s``: only a child process can be
        stopped, see the sweep's ``isolation``)."""
        from brian2 import seed as brian_seed
        from mlmp_brian.single_cell import simulate_cell
        brian_seed(seed)
        trace = simulate_cell(dict(base.get("params", {}), **params), **self.settings(base))
        return cell_outputs(trace, 0, run_dir, every=self.trace_every(base))

    def batchable(self, base, keys):
        """Whether runs sweeping ``keys`` can share one group of cells (see
        :mod:`mlmp_brian.task_batch`)."""
        from mlmp_brian.task_batch import cell_batchable
        return cell_batchable(base, keys)

    def run_batch(self, base, params_list, seed):
        """Simulate one cell per run in one group; returns ``write(k, run_dir) ->
        summary`` for run ``k``."""
        from mlmp_brian.task_batch import cell_batch
        return cell_batch(self.settings(base), base.get("params", {}), params_list, seed,
                          every=self.trace_every(base))


def cell_outputs(trace, k, run_dir, times=None, every=1):
    """Write cell ``k`` of a trace as ``run_dir/trace.csv``, every ``every``-th sample
    (``times``: the written time column's text,
    :func:`~mlmp_brian.single_cell.trace_times`); return its summary (from every
    sample)."""
    from mlmp_brian.single_cell import summarize, write_trace
    m = trace["model"]
    one = {"t": trace["t"], "model": m}
    for v in list(m.state) or [m.output]:
        one[v] = trace[v][:, k:k + 1]
    write_trace({key: a[::every] if key != "model" else a for key, a in one.items()},
                Path(run_dir) / "trace.csv", times)
    return summarize(one, m.output)


class NetworkTask:
    """An open-loop network run (``mlmp network``); swept names are ``--set`` keys."""

    name = "network"
    base_keys = {"network", "duration", "pulses", "antiphase", "set", "record_dt"}
    isolation = "worker"

    def check_base(self, base, source):
        from mlmp_brian.network import load_network
        check_keys(base, self.base_keys, source, "base")
        number(base.get("duration", 20.0), source, "base.duration", positive=True)
        number(base.get("record_dt", 0.01), source, "base.record_dt", positive=True)
        if "pulses" in base:
            _pulses(base["pulses"], source, "base.pulses")
        else:
            number(base.get("antiphase", 1.0), source, "base.antiphase")
        fixed = table(base.get("set", {}), source, "base.set", "{ 'RG.sigma_s' = 4.6 }")
        return load_network(base.get("network", "one_joint"), overrides=fixed or None)

    def check_params(self, base, values, source):
        self.check_base(base, source)
        name = base.get("network", "one_joint")
        for key, vals in values.items():
            for v in vals:
                _check_override(name, key, v, source)

    def metric_names(self, base):
        spec = self.check_base(base, "base")
        out = set()
        for j in spec.joint_names:
            out |= {f"energy.{j}", f"period_s.{j}", f"amplitude.{j}"}
        return out

    def settings(self, base):
        """(duration in s, pulses, record_dt in s) of ``[base]``."""
        from mlmp_brian.simulate import antiphase_pulses
        if "pulses" in base:
            pulses = _pulses(base["pulses"], "base", "pulses")
        else:
            pulses = antiphase_pulses(amplitude=float(base.get("antiphase", 1.0)))
        return float(base.get("duration", 20.0)), pulses, float(base.get("record_dt", 0.01))

    def run(self, base, params, seed, run_dir, timeout_s=None):
        """One open-loop network run into ``run_dir`` (``timeout_s`` as for the cell)."""
        from brian2 import seed as brian_seed
        from mlmp_brian.network import build, load_network
        from mlmp_brian.simulate import run_network
        brian_seed(seed)
        spec = load_network(base.get("network", "one_joint"),
                            overrides=dict(base.get("set", {}), **params))
        duration, pulses, record_dt = self.settings(base)
        out = run_network(build(spec), duration, pulses, record=[("JOINT", "angle")],
                          record_dt=record_dt)
        return network_outputs(spec, duration, out["t"], out["JOINT.angle"], out["energy"],
                               run_dir)

    def batchable(self, base, keys):
        """Whether runs sweeping ``keys`` can be replicas of one circuit (see
        :mod:`mlmp_brian.task_batch`)."""
        from mlmp_brian.task_batch import network_batchable
        return network_batchable(base, keys)

    def run_batch(self, base, params_list, seed):
        """Simulate one replica of the circuit per run in one build; returns
        ``write(k, run_dir) -> summary`` for run ``k``."""
        from mlmp_brian.task_batch import network_batch
        return network_batch(base, self.settings(base), params_list, seed)


def network_outputs(spec, duration, t, angles, energy, run_dir):
    """Write one circuit's joint angles (samples, joints) as ``run_dir/angles.csv``;
    return its summary (``energy``: eq. 14 per joint)."""
    import numpy as np
    from mlmp_brian.single_cell import period_and_amplitude
    summary = {"network": spec.name, "duration_s": duration,
               "energy": {}, "period_s": {}, "amplitude": {}}
    for k, j in enumerate(spec.joint_names):
        period, amp = period_and_amplitude(t, angles[:, k])
        summary["energy"][j] = float(energy[k])
        summary["period_s"][j] = None if math.isnan(period) else period
        summary["amplitude"][j] = amp
    np.savetxt(Path(run_dir) / "angles.csv", np.column_stack([t, angles]), delimiter=",",
               header=",".join(["t"] + spec.joint_names), comments="", fmt="%.9g")
    return summary


TASKS = {t.name: t for t in (CellTask(), NetworkTask(), WalkTask())}


def get_task(name, source=None, key="sweep.task"):
    if not isinstance(name, str) or name not in TASKS:
        raise InputError(f"unknown task {name!r}; expected one of {', '.join(TASKS)}", source,
                         key)
    return TASKS[name]


def child_failure(returncode, stderr):
    """Why a child process failed: its signal, or the last line it printed."""
    import signal
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"process killed by {name}"
    lines = [ln for ln in (stderr or "").strip().splitlines() if ln.strip()]
    return lines[-1].strip() if lines else f"process exited with status {returncode}"


def run_task(task, base, params, seed, run_dir, timeout_s=None):
    """Run one task into ``run_dir`` in this process; writes and returns its summary."""
    from mlmp_brian.provenance import write_json
    summary = get_task(task).run(base, params, seed, run_dir, timeout_s=timeout_s)
    write_json(Path(run_dir) / "summary.json", summary)
    return summary


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m mlmp_brian.tasks RUN.json", file=sys.stderr)
        return 2
    spec = json.loads(Path(argv[0]).read_text(encoding="utf-8"))
    from mlmp_brian import engine
    engine.configure(cache_dir=os.environ.get("MLMP_BRIAN_CACHE"))
    try:
        run_task(spec["task"], spec["base"], spec["params"], spec["seed"], spec["run_dir"])
    except (InputError, SimulationFailed) as exc:
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
