"""The kinds of run a sweep can repeat: ``cell``, ``network`` and ``walk``.

Each kind knows which fixed settings its ``[base]`` table takes, which swept
parameter names it accepts (checked before any run), which summary fields it
produces, and how to run once into a folder.  A run writes ``summary.json``
(the task's own summary) and its recording into that folder; the sweep driver
(:mod:`mlmp_brian.sweep`) adds the record of status, parameters and metrics.

``python -m mlmp_brian.tasks RUN.json`` runs one task in a fresh process (the
sweep's process isolation): the file holds ``task``, ``base``, ``params``,
``seed`` and ``run_dir``; the exit status is 0 on success and 1 with the reason
as the last line of stderr otherwise.
"""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

from mlmp_brian.errors import InputError, SimulationFailed


def _number(value, source, key, positive=True):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"expected a number, got {value!r}", source, key)
    if positive and value <= 0:
        raise InputError(f"expected a positive number, got {value!r}", source, key)
    return float(value)


def _unknown(table, allowed, source, where):
    bad = sorted(set(table) - set(allowed))
    if bad:
        raise InputError(f"unknown key {bad[0]!r}; expected one of {', '.join(sorted(allowed))}",
                         source, f"{where}{bad[0]}")


def _check_override(network, key, value, source):
    """``--set KEY=VALUE`` on ``network``; an error names the sweep file and ``vary.KEY``."""
    from mlmp_brian.network import load_network
    spec = load_network(network)   # a problem of the network file itself names that file
    keys = [key]
    try:   # the walk's --set also takes keys that name several joints at once
        from mlmp_brian.closed_loop import expand_key
        keys = expand_key(spec, key)
    except ImportError:
        pass
    except InputError as exc:
        raise InputError(exc.message, source, f"vary.{key}") from None
    try:
        load_network(network, overrides={k: value for k in keys})
    except InputError as exc:
        raise InputError(exc.message, source, f"vary.{key}") from None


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
    base_keys = {"model", "duration", "dt", "method", "pulses", "params"}
    isolation = "worker"

    def check_base(self, base, source):
        from mlmp_brian.models import load_model
        from mlmp_brian.single_cell import cell_parameters
        _unknown(base, self.base_keys, source, "base.")
        _number(base.get("duration", 30.0), source, "base.duration")
        _number(base.get("dt", 0.001), source, "base.dt")
        if base.get("method", "rk4") not in ("rk4", "euler", "rk2", "heun"):
            raise InputError("expected rk4, euler, rk2 or heun", source, "base.method")
        _pulses(base.get("pulses", ["1.0:1.08:1.0"]), source, "base.pulses")
        model = load_model(base.get("model", "rowat_selverston"))
        params = base.get("params", {})
        if not isinstance(params, dict):
            raise InputError("expected a table of model parameters", source, "base.params")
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

    def run(self, base, params, seed, run_dir):
        from brian2 import seed as brian_seed
        from mlmp_brian.single_cell import simulate_cell, summarize, write_trace
        brian_seed(seed)
        values = dict(base.get("params", {}), **params)
        trace = simulate_cell(values, float(base.get("duration", 30.0)),
                              _pulses(base.get("pulses", ["1.0:1.08:1.0"]), "base", "pulses"),
                              model=base.get("model", "rowat_selverston"),
                              dt=float(base.get("dt", 0.001)), method=base.get("method", "rk4"))
        write_trace(trace, Path(run_dir) / "trace.csv")
        return summarize(trace, trace["model"].output)


class NetworkTask:
    """An open-loop network run (``mlmp network``); swept names are ``--set`` keys."""

    name = "network"
    base_keys = {"network", "duration", "pulses", "antiphase", "set", "record_dt"}
    isolation = "worker"

    def check_base(self, base, source):
        from mlmp_brian.network import load_network
        _unknown(base, self.base_keys, source, "base.")
        _number(base.get("duration", 20.0), source, "base.duration")
        _number(base.get("record_dt", 0.01), source, "base.record_dt")
        if "pulses" in base:
            _pulses(base["pulses"], source, "base.pulses")
        else:
            _number(base.get("antiphase", 1.0), source, "base.antiphase", positive=False)
        fixed = base.get("set", {})
        if not isinstance(fixed, dict):
            raise InputError("expected a table of --set KEY = VALUE", source, "base.set")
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

    def run(self, base, params, seed, run_dir):
        import numpy as np
        from brian2 import seed as brian_seed
        from mlmp_brian.network import build, load_network
        from mlmp_brian.simulate import antiphase_pulses, run_network
        from mlmp_brian.single_cell import period_and_amplitude
        brian_seed(seed)
        spec = load_network(base.get("network", "one_joint"),
                            overrides=dict(base.get("set", {}), **params))
        if "pulses" in base:
            pulses = _pulses(base["pulses"], "base", "pulses")
        else:
            pulses = antiphase_pulses(amplitude=float(base.get("antiphase", 1.0)))
        duration = float(base.get("duration", 20.0))
        out = run_network(build(spec), duration, pulses, record=[("JOINT", "angle")],
                          record_dt=float(base.get("record_dt", 0.01)))
        t, angles = out["t"], out["JOINT.angle"]
        summary = {"network": spec.name, "duration_s": duration,
                   "energy": {}, "period_s": {}, "amplitude": {}}
        for k, j in enumerate(spec.joint_names):
            period, amp = period_and_amplitude(t, angles[:, k])
            summary["energy"][j] = float(out["energy"][k])
            summary["period_s"][j] = None if math.isnan(period) else period
            summary["amplitude"][j] = amp
        np.savetxt(Path(run_dir) / "angles.csv", np.column_stack([t, angles]), delimiter=",",
                   header=",".join(["t"] + spec.joint_names), comments="", fmt="%.9g")
        return summary


class WalkTask:
    """A closed-loop walk of NAO (``mlmp walk``), always in its own process.

    Swept names are ``--set`` keys of the scenario's network (or of the base's
    ``network``, a file or shipped name that replaces the scenario's), the walk options
    ``scenario`` and ``slope`` (degrees), and one push given as ``push.force``
    (N), ``push.duration`` (s), ``push.time`` (s) and ``push.direction`` (deg,
    0 from behind).  The walk runs through the ``mlmp walk`` command in a
    subprocess so that a PyBullet crash costs one run, never the worker.
    """

    name = "walk"
    base_keys = {"scenario", "network", "duration", "set", "push", "slope", "reflex",
                 "phase_resetting", "slope_modulation"}
    #: switches of the loop: name -> (flag when true, flag when false) of ``mlmp walk``
    switches = {"reflex": ("--reflex", "--no-reflex"),
                "phase_resetting": ("--phase-resetting", "--no-phase-resetting"),
                "slope_modulation": ("--slope-modulation", "--no-slope-modulation")}
    option_keys = {"scenario", "slope", "duration", "push.force", "push.duration",
                   "push.time", "push.direction"} | set(switches)
    isolation = "process"
    #: the task starts its own child process: a sweep need not wrap it in another one
    own_process = True

    def _network_for(self, scenario):
        """The network file a scenario runs, when the scenario module says so."""
        try:
            from mlmp_brian import scenarios
        except ImportError:
            return None
        for attr in ("load_scenario", "get_scenario", "scenario"):
            fn = getattr(scenarios, attr, None)
            if callable(fn):
                try:
                    sc = fn(scenario)
                except InputError:
                    raise
                except Exception:
                    return None
                net = getattr(sc, "network", None)
                if net is None and isinstance(sc, dict):
                    net = sc.get("network")
                return getattr(net, "path", net)
        return None

    def check_base(self, base, source):
        _unknown(base, self.base_keys, source, "base.")
        if not isinstance(base.get("scenario"), str):
            raise InputError("a walk sweep names its scenario: scenario = 'NAME'", source,
                             "base.scenario")
        if "network" in base and not isinstance(base["network"], str):
            raise InputError("expected a network file or shipped name", source, "base.network")
        if "duration" in base:
            _number(base["duration"], source, "base.duration")
        _number(base.get("slope", 0.0), source, "base.slope", positive=False)
        for key in self.switches:
            if key in base and not isinstance(base[key], bool):
                raise InputError("expected true or false", source, f"base.{key}")
        fixed = base.get("set", {})
        if not isinstance(fixed, dict):
            raise InputError("expected a table of --set KEY = VALUE", source, "base.set")
        push = base.get("push", [])
        if not isinstance(push, list):
            raise InputError("expected a list of 'N:DURATION:TIME[:DIR]' strings", source,
                             "base.push")
        from mlmp_brian.commands.stand import parse_push
        for n, p in enumerate(push):
            try:
                parse_push(str(p))
            except InputError as exc:
                raise InputError(exc.message, source, f"base.push[{n}]") from None

    def check_params(self, base, values, source):
        self.check_base(base, source)
        scenarios = [base["scenario"]] + [str(v) for v in values.get("scenario", [])]
        if "network" in base:
            from mlmp_brian.resources import find_network
            net = find_network(base["network"])
            if not net.is_file():
                raise InputError(f"no network file {base['network']!r} (expected a file or "
                                 "the name of a shipped network)", source, "base.network")
            from mlmp_brian.network import load_network
            load_network(net)       # a malformed file fails here, naming that file
            networks = {str(net)}
        else:
            networks = {self._network_for(s) for s in scenarios}
        pushed = [k for k in values if k.startswith("push.")]
        for key, vals in values.items():
            if key in self.option_keys:
                if key in self.switches:
                    for v in vals:
                        if not isinstance(v, bool):
                            raise InputError(f"expected true or false, got {v!r}", source,
                                             f"vary.{key}")
                elif key != "scenario":
                    for v in vals:
                        _number(v, source, f"vary.{key}", positive=key in ("duration",
                                                                            "push.duration"))
                continue
            if "." not in key:
                raise InputError(f"unknown walk parameter {key!r}; expected a --set key "
                                 "(POP.param, JOINT.POP.param, JOINT.M) or one of "
                                 f"{', '.join(sorted(self.option_keys))}", source, key)
            for net in networks:
                if net is None:
                    continue
                for v in vals:
                    _check_override(net, key, v, source)
        if pushed and "push.force" not in values:
            raise InputError("a swept push needs push.force", source, pushed[0])

    def metric_names(self, base):
        return None  # the walk summary's fields are checked when the runs come back

    def command(self, base, params, seed, run_dir):
        """The ``mlmp walk`` command line of one run."""
        cmd = [sys.executable, "-m", "mlmp_brian", "walk",
               "--scenario", str(params.get("scenario", base["scenario"])),
               "--seed", str(int(seed)), "--out", str(run_dir)]
        if "network" in base:
            cmd += ["--network", str(base["network"])]
        if "duration" in params or "duration" in base:
            cmd += ["--duration", str(params.get("duration", base.get("duration")))]
        slope = params.get("slope", base.get("slope"))
        if slope is not None:
            cmd += ["--slope", str(slope)]
        for key, value in dict(base.get("set", {}), **{k: v for k, v in params.items()
                                                         if k not in self.option_keys}).items():
            cmd += ["--set", f"{key}={value}"]
        for key, (on, off) in self.switches.items():
            value = params.get(key, base.get(key))
            if value is not None:
                cmd.append(on if value else off)
        for p in base.get("push", []):
            cmd += ["--push", str(p)]
        if "push.force" in params:
            push = [params["push.force"], params.get("push.duration", 0.1),
                    params.get("push.time", 3.0), params.get("push.direction", 0.0)]
            cmd += ["--push", ":".join(str(float(x)) for x in push)]
        return cmd

    def run(self, base, params, seed, run_dir, env=None, timeout=None, preexec_fn=None):
        """Run ``mlmp walk`` in a child process; ``env``, ``timeout`` (s) and
        ``preexec_fn`` are passed to :func:`subprocess.run`."""
        cmd = self.command(base, params, seed, run_dir)
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env, timeout=timeout, preexec_fn=preexec_fn)
        (Path(run_dir) / "walk.log").write_text(proc.stdout + proc.stderr, encoding="utf-8")
        if proc.returncode != 0:
            raise SimulationFailed(_reason(proc.returncode, proc.stderr))
        path = Path(run_dir) / "summary.json"
        if not path.is_file():
            raise SimulationFailed("mlmp walk wrote no summary.json")
        return json.loads(path.read_text(encoding="utf-8"))


TASKS = {t.name: t for t in (CellTask(), NetworkTask(), WalkTask())}


def get_task(name, source=None, key="sweep.task"):
    if name not in TASKS:
        raise InputError(f"unknown task {name!r}; expected one of {', '.join(TASKS)}", source,
                         key)
    return TASKS[name]


def _reason(returncode, stderr):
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


def run_task(task, base, params, seed, run_dir):
    """Run one task into ``run_dir``; writes and returns its summary."""
    from mlmp_brian.provenance import write_json
    summary = get_task(task).run(base, params, seed, run_dir)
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
