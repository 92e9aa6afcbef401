"""The sweep's ``walk`` task: a closed-loop walk of NAO per run (:mod:`mlmp_brian.tasks`).

:class:`WalkTask` checks a walk sweep's ``[base]`` and swept values with the
validators of :mod:`mlmp_brian.validate` before any run, and runs one walk into a
folder with :func:`mlmp_brian.experiments.walk.run_walk`, in this process.
"""
import time
from pathlib import Path

from mlmp_brian.errors import InputError, SimulationFailed
from mlmp_brian.imperfections import DEFAULTS as IMPERFECTIONS, check_imperfection
from mlmp_brian.task_checks import check_not_controlled_key
from mlmp_brian.task_checks import check_override as _check_override
from mlmp_brian.validate import check_keys, flag, number, table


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
    ``push.direction`` (deg, 0 from behind), and one thrown ball as ``ball.mass`` (kg),
    ``ball.speed`` (m/s), ``ball.time`` (s) and ``ball.direction`` (deg), the soles'
    torsional friction ``sole_spin`` (m), the physics
    ``solver_iterations`` (an integer >= 1, default 50), and an imperfect body:
    ``friction``, ``mass_scale`` (%), ``sensor_noise`` (times nominal), ``latency``
    (control ticks; :mod:`mlmp_brian.imperfections`).  The walk runs in the process that
    calls :meth:`run` (the Dask worker, or with ``isolation = "process"`` a child
    of its own); ``timeout_s`` stops it between control ticks.
    """

    name = "walk"
    base_keys = {"scenario", "network", "duration", "set", "push", "ball", "slope", "reflex",
                 "phase_resetting", "descending", "speed", "sole_spin", "at", "terrain",
                 "posture_jitter", "solver_iterations"} | set(IMPERFECTIONS)
    #: the loop's switches (the WalkOptions fields of the same names)
    switches = ("reflex", "phase_resetting", "descending")
    option_keys = {"scenario", "slope", "speed", "duration", "push.force", "push.duration",
                   "push.time", "push.direction", "ball.mass", "ball.speed", "ball.time",
                   "ball.direction", "terrain", "posture_jitter", "sole_spin",
                   "solver_iterations"} | set(switches) | set(IMPERFECTIONS)
    isolation = "worker"
    #: walk options that are one number: their checks, the same in [base] and in vary
    numbers = {"posture_jitter": {"minimum": 0, "unit": "rad"},
               "sole_spin": {"minimum": 0, "unit": "m"},
               "solver_iterations": {"integer": True, "minimum": 1}}

    def check_base(self, base, source):
        from mlmp_brian.perturbations import parse_ball, parse_push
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
        for key, checks in self.numbers.items():
            if key in base:
                number(base[key], source, f"base.{key}", **checks)
        for key in self.switches:
            if key in base:
                flag(base[key], source, f"base.{key}")
        table(base.get("set", {}), source, "base.set", "{ 'RG.sigma_s' = 4.6 }")
        for key in IMPERFECTIONS:
            if key in base:
                check_imperfection(key, base[key], source, f"base.{key}")
        self._check_schedule(base.get("at", []), source)
        for name, parse, form in (("push", parse_push, "N:DURATION:TIME[:DIR]"),
                                  ("ball", parse_ball, "MASS:SPEED:TIME[:DIR]")):
            items = base.get(name, [])
            if not isinstance(items, list):
                raise InputError(f"expected a list of '{form}' strings", source, f"base.{name}")
            for n, p in enumerate(items):
                try:
                    parse(str(p))
                except InputError as exc:
                    raise InputError(exc.message, source, f"base.{name}[{n}]") from None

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

    @staticmethod
    def _descending_on(base, values):
        """Whether any run of the sweep walks with the descending controller on."""
        from mlmp_brian.scenarios import get_scenario
        scenarios = [base["scenario"]] + [str(v) for v in values.get("scenario", [])]
        default = any(get_scenario(name).descending for name in scenarios)
        flags = values.get("descending", [base.get("descending", default)])
        return any(bool(f) for f in flags)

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
            elif key in self.numbers:
                number(v, source, f"vary.{key}", **self.numbers[key])
            elif key in IMPERFECTIONS:
                check_imperfection(key, v, source, f"vary.{key}")
            elif key != "scenario":   # scenarios are checked with their networks
                number(v, source, f"vary.{key}",
                       positive=key in ("duration", "push.duration", "speed", "ball.mass",
                                        "ball.speed"))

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
                                 "(POP.param, JOINT.POP.param, JOINT.M, "
                                 "JOINT.SN.ROLE.alpha, ...) or one of "
                                 f"{', '.join(sorted(self.option_keys))}", source, key)
            for net in networks:
                for v in vals:
                    _check_override(net, key, v, source)
        if self._descending_on(base, values):
            from mlmp_brian.network import load_network
            keys = [(k, f"base.set.{k}") for k in base.get("set", {})]
            keys += [(k, f"vary.{k}") for k in values if k not in self.option_keys]
            for net in networks:
                spec = load_network(net)
                for key, where in keys:
                    check_not_controlled_key(spec, key, source, where)
        for what, needs in (("push.", "push.force"), ("ball.", "ball.mass")):
            swept = [k for k in values if k.startswith(what)]
            if swept and needs not in values:
                raise InputError(f"a swept {what[:-1]} needs {needs}", source, swept[0])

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
        balls = [str(b) for b in base.get("ball", [])]
        if "ball.mass" in params:
            ball = [params["ball.mass"], params.get("ball.speed", 6.8),
                    params.get("ball.time", 3.0), params.get("ball.direction", 0.0)]
            balls.append(":".join(str(float(x)) for x in ball))
        def value(key, cast=float):
            """The run's value of a walk option (swept, else [base]'s), or None."""
            v = params.get(key, base.get(key))
            return None if v is None else cast(v)

        return WalkOptions(
            scenario=str(params.get("scenario", base["scenario"])), network=base.get("network"),
            duration=value("duration"), slope=value("slope"),
            terrain=params.get("terrain", base.get("terrain")),
            posture_jitter=value("posture_jitter"), speed=value("speed"),
            pushes=pushes or None, balls=balls or None, seed=int(seed),
            settings=list(sets.items()), sole_spin=value("sole_spin"),
            schedule=[str(x) for x in base.get("at", [])],
            solver_iterations=value("solver_iterations", int),
            **{k: params.get(k, base.get(k)) for k in IMPERFECTIONS},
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
