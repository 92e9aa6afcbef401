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
import time
from pathlib import Path

from mlmp_brian.errors import InputError, SimulationFailed
from mlmp_brian.validate import check_keys, flag, number, table


def _check_override(network, key, value, source):
    """``--set KEY=VALUE`` on ``network``; an error names the sweep file and ``vary.KEY``."""
    from mlmp_brian.network_file import expand_key
    from mlmp_brian.network import load_network
    spec = load_network(network)   # a problem of the network file itself names that file
    try:   # the walk's --set also takes keys that name several joints at once
        keys = expand_key(spec, key)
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
        check_keys(base, self.base_keys, source, "base")
        number(base.get("duration", 30.0), source, "base.duration", positive=True)
        number(base.get("dt", 0.001), source, "base.dt", positive=True)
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

    def run(self, base, params, seed, run_dir, timeout_s=None):
        """One cell run into ``run_dir`` (``timeout_s``: only a child process can be
        stopped, see the sweep's ``isolation``)."""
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

    def run(self, base, params, seed, run_dir, timeout_s=None):
        """One open-loop network run into ``run_dir`` (``timeout_s`` as for the cell)."""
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


class _Deadline:
    """A progress object that stops a walk after ``timeout_s`` of wall time.

    The loop calls ``update`` every few ticks; raising there ends the run the same
    way an invalid state does (recorded as failed, recording kept).
    """

    def __init__(self, timeout_s):
        self.timeout_s = timeout_s
        self.end = time.monotonic() + timeout_s if timeout_s else None

    def __call__(self, total, label):
        return self

    def update(self, n=1):
        if self.end is not None and time.monotonic() > self.end:
            raise TimeoutError(f"timeout after {self.timeout_s} s")

    def close(self):
        pass


class WalkTask:
    """A closed-loop walk of NAO (:func:`mlmp_brian.experiments.walk.run_walk`).

    Swept names are ``--set`` keys of the scenario's network (or of the base's
    ``network``, a file or shipped name that replaces the scenario's), the walk options
    ``scenario``, ``slope`` (degrees), ``terrain`` (``"LENGTH:SLOPE,..."``, m and deg;
    not with ``slope``) and ``posture_jitter`` (rad), the switches ``reflex``,
    ``phase_resetting`` and ``descending``, the target ``speed`` (m/s) and one push given as
    ``push.force`` (N), ``push.duration`` (s), ``push.time`` (s) and
    ``push.direction`` (deg, 0 from behind).  The walk runs in the process that
    calls :meth:`run` (the Dask worker, or with ``isolation = "process"`` a child
    of its own); ``timeout_s`` stops it between control ticks.
    """

    name = "walk"
    base_keys = {"scenario", "network", "duration", "set", "push", "slope", "reflex",
                 "phase_resetting", "descending", "speed", "sole_spin", "at", "terrain",
                 "posture_jitter"}
    #: the loop's switches (the WalkOptions fields of the same names)
    switches = ("reflex", "phase_resetting", "descending")
    option_keys = {"scenario", "slope", "speed", "duration", "push.force", "push.duration",
                   "push.time", "push.direction", "terrain", "posture_jitter"} | set(switches)
    isolation = "worker"

    def check_base(self, base, source):
        from mlmp_brian.perturbations import parse_push
        check_keys(base, self.base_keys, source, "base")
        if not isinstance(base.get("scenario"), str):
            raise InputError("a walk sweep names its scenario: scenario = 'NAME'", source,
                             "base.scenario")
        if "network" in base and not isinstance(base["network"], str):
            raise InputError("expected a network file or shipped name", source, "base.network")
        if "duration" in base:
            number(base["duration"], source, "base.duration", positive=True)
        number(base.get("slope", 0.0), source, "base.slope")
        if "speed" in base:
            number(base["speed"], source, "base.speed", positive=True, unit="m/s")
        if "terrain" in base:
            self._check_terrain(base["terrain"], source, "base.terrain")
        self._one_ground(set(base), source, "base.terrain")
        if "posture_jitter" in base:
            number(base["posture_jitter"], source, "base.posture_jitter", minimum=0, unit="rad")
        for key in self.switches:
            if key in base:
                flag(base[key], source, f"base.{key}")
        table(base.get("set", {}), source, "base.set", "{ 'RG.sigma_s' = 4.6 }")
        if "sole_spin" in base:
            number(base["sole_spin"], source, "base.sole_spin", minimum=0, unit="m")
        self._check_schedule(base.get("at", []), source)
        push = base.get("push", [])
        if not isinstance(push, list):
            raise InputError("expected a list of 'N:DURATION:TIME[:DIR]' strings", source,
                             "base.push")
        for n, p in enumerate(push):
            try:
                parse_push(str(p))
            except InputError as exc:
                raise InputError(exc.message, source, f"base.push[{n}]") from None

    @staticmethod
    def _one_ground(names, source, key):
        """``slope`` and ``terrain`` are two grounds: at most one of them."""
        if {"slope", "terrain"} <= names:
            raise InputError("give slope (one infinite plane) or terrain (segments), not "
                             "both", source, key)

    @staticmethod
    def _check_terrain(text, source, key):
        """``terrain = "LENGTH:SLOPE,..."``: the ground's segments (``mlmp walk --terrain``)."""
        from mlmp_brian.closed_loop import LoopConfig
        from mlmp_brian.terrain import parse_terrain
        from mlmp_brian.world import check_terrain
        if not isinstance(text, str):
            raise InputError("expected a string 'LENGTH:SLOPE,...' (m, deg)", source, key)
        try:
            check_terrain(parse_terrain(text), LoopConfig.friction, False)
        except InputError as exc:
            raise InputError(exc.message, source, key) from None

    @staticmethod
    def _check_schedule(items, source):
        """``at = ["TIME:KEY=VALUE", ...]``: descending-control changes (``mlmp walk --at``)."""
        from mlmp_brian.loop.schedule import parse_schedule
        if not isinstance(items, list):
            raise InputError("expected a list of 'TIME:KEY=VALUE' strings", source, "base.at")
        for n, item in enumerate(items):
            try:
                parse_schedule(str(item))
            except InputError as exc:
                raise InputError(exc.message, source, f"base.at[{n}]") from None

    def _networks(self, base, values, source):
        """The network files the runs use: the base's, else each swept scenario's."""
        from mlmp_brian.network import load_network
        from mlmp_brian.resources import find_network
        from mlmp_brian.scenarios import get_scenario
        if "network" not in base:
            named = [("base.scenario", base["scenario"])] + [
                ("vary.scenario", str(v)) for v in values.get("scenario", [])]
            networks = set()
            for key, name in named:
                try:
                    networks.add(get_scenario(name).network)
                except InputError as exc:
                    raise InputError(exc.message, source, key) from None
            return networks
        net = find_network(base["network"])
        if not net.is_file():
            raise InputError(f"no network file {base['network']!r} (expected a file or "
                             "the name of a shipped network)", source, "base.network")
        load_network(net)       # a malformed file fails here, naming that file
        return {str(net)}

    def _check_option(self, key, vals, source):
        for v in vals:
            if key in self.switches:
                flag(v, source, f"vary.{key}")
            elif key == "terrain":
                self._check_terrain(v, source, "vary.terrain")
            elif key == "posture_jitter":
                number(v, source, "vary.posture_jitter", minimum=0, unit="rad")
            elif key != "scenario":   # scenarios are checked with their networks
                number(v, source, f"vary.{key}",
                       positive=key in ("duration", "push.duration", "speed"))

    def check_params(self, base, values, source):
        """Check the base and every swept value (``values``: name -> list of values)."""
        self.check_base(base, source)
        self._one_ground(set(base) | set(values), source,
                         "vary.terrain" if "terrain" in values else "vary.slope")
        networks = self._networks(base, values, source)
        for key, vals in values.items():
            if key in self.option_keys:
                self._check_option(key, vals, source)
                continue
            if "." not in key:
                raise InputError(f"unknown walk parameter {key!r}; expected a --set key "
                                 "(POP.param, JOINT.POP.param, JOINT.M) or one of "
                                 f"{', '.join(sorted(self.option_keys))}", source, key)
            for net in networks:
                for v in vals:
                    _check_override(net, key, v, source)
        pushed = [k for k in values if k.startswith("push.")]
        if pushed and "push.force" not in values:
            raise InputError("a swept push needs push.force", source, pushed[0])

    def metric_names(self, base):
        return None  # the walk summary's fields are checked when the runs come back

    def options(self, base, params, seed):
        """The :class:`~mlmp_brian.experiments.walk.WalkOptions` of one run."""
        from mlmp_brian.experiments.walk import WalkOptions
        sets = dict(base.get("set", {}), **{k: v for k, v in params.items()
                                            if k not in self.option_keys})
        pushes = [str(p) for p in base.get("push", [])]
        if "push.force" in params:
            push = [params["push.force"], params.get("push.duration", 0.1),
                    params.get("push.time", 3.0), params.get("push.direction", 0.0)]
            pushes.append(":".join(str(float(x)) for x in push))
        duration = params.get("duration", base.get("duration"))
        slope = params.get("slope", base.get("slope"))
        speed = params.get("speed", base.get("speed"))
        terrain = params.get("terrain", base.get("terrain"))
        jitter = params.get("posture_jitter", base.get("posture_jitter"))
        return WalkOptions(
            scenario=str(params.get("scenario", base["scenario"])), network=base.get("network"),
            duration=None if duration is None else float(duration),
            slope=None if slope is None else float(slope), terrain=terrain,
            posture_jitter=None if jitter is None else float(jitter),
            speed=None if speed is None else float(speed),
            pushes=pushes or None, seed=int(seed), settings=list(sets.items()),
            sole_spin=base.get("sole_spin"), schedule=[str(x) for x in base.get("at", [])],
            **{k: params.get(k, base.get(k)) for k in self.switches})

    def run(self, base, params, seed, run_dir, timeout_s=None):
        """Walk once into ``run_dir``; what ``mlmp walk`` would print goes to ``walk.log``.

        A walk that fails (invalid state, timeout, bad input) raises with the
        reason; its summary and recording, if it got that far, stay in ``run_dir``.
        """
        from mlmp_brian.experiments.walk import failed, report_lines, run_walk
        from mlmp_brian.provenance import atomic_path
        lines = []
        try:
            summary = run_walk(self.options(base, params, seed), run_dir,
                               progress=_Deadline(timeout_s))
            lines = report_lines(summary)
        except Exception as exc:
            lines = [f"{type(exc).__name__}: {exc}"]
            raise
        finally:
            with atomic_path(Path(run_dir) / "walk.log") as tmp:
                tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
        if failed(summary):
            raise SimulationFailed(summary.get("reason") or "a run of the comparison failed")
        return summary


TASKS = {t.name: t for t in (CellTask(), NetworkTask(), WalkTask())}


def get_task(name, source=None, key="sweep.task"):
    if name not in TASKS:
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
