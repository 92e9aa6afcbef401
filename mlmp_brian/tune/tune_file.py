"""Tune files: read and validate a search (nothing runs here).

A tune file (TOML, format in ``docs/tuning.md``) names the base circuit, the
``--set`` keys to search with their bounds, a battery of walks and how their
``summary.json`` scores.  :func:`load_tune` checks its structure with the
validators of :mod:`mlmp_brian.validate`; :func:`check_tune` checks it against
the circuits (every key the base network takes, every metric a walk writes).
Both raise one :class:`~mlmp_brian.errors.InputError` naming the file and key.
"""
from dataclasses import dataclass, field
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.sweep_file import NAME_OK
from mlmp_brian.walk_task import WalkTask
from mlmp_brian.validate import (check_keys, choice, flag, head_table, number, read_toml,
                                 require, table)

_TOP_KEYS = {"tune", "parameters", "walks", "score"}
_TUNE_KEYS = {"name", "description", "network", "sampler", "trials", "population", "seed",
              "timeout_s", "isolation"}
_BOUND_KEYS = {"low", "high", "log", "init"}
#: the keys of one [[walks]] entry: the sweep walk task's (``mlmp walk``'s options, the
#: imperfect body's among them), its seeds and a folder name
WALK_KEYS = {"name", "seeds"} | WalkTask.base_keys
_SCORE_KEYS = {"direction", "weights", "fall_penalty", "constraints", "objectives"}
_CONSTRAINT_KEYS = {"metric", "min", "max"}
_OBJECTIVE_KEYS = {"name", "weights", "direction"}
SAMPLERS = ("cmaes", "nsga2", "tpe", "random")
DIRECTIONS = ("maximize", "minimize")


@dataclass
class Parameter:
    """One dimension of the search: a ``--set`` key, its bounds and starting point."""

    key: str
    low: float
    high: float
    log: bool = False
    init: float = None


@dataclass
class Walk:
    """One entry of the battery: the sweep ``walk`` task's settings and its seeds."""

    name: str
    base: dict            # scenario, network, duration, ... as tasks.WalkTask takes them
    seeds: list
    duration: float       # s, the walk's own or its scenario's (the fall penalty's scale)

    def run_name(self, seed):
        """The walk's folder name inside a trial's folder."""
        return f"{self.name}-seed={seed}"


@dataclass
class Objective:
    """A weighted sum of summary fields and its direction."""

    name: str
    weights: dict
    direction: str = "maximize"


@dataclass
class Score:
    """How a walk's summary scores (one objective, or several for NSGA-II)."""

    objectives: list
    fall_penalty: float = 0.0
    constraints: list = field(default_factory=list)   # [(metric, min or None, max or None)]
    multi: bool = False

    @property
    def directions(self):
        return [o.direction for o in self.objectives]

    def metrics(self):
        """Every summary field the score reads, in order."""
        names = [m for o in self.objectives for m in o.weights] + [c[0] for c in self.constraints]
        return list(dict.fromkeys(names))


@dataclass
class Tune:
    """A structurally valid tune file (:func:`check_tune` checks it against the circuits)."""

    path: Path
    name: str
    description: str
    network: str          # the base as written
    base: str             # the base resolved: an absolute path or a shipped name
    sampler: str
    trials: int
    population: int
    seed: int
    timeout_s: float
    isolation: str
    parameters: list
    walks: list
    score: Score
    text: str = ""

    @property
    def keys(self):
        return [p.key for p in self.parameters]


def resolve_network(name, tune_path):
    """A network named in a tune file: a path relative to the file, else a shipped name,
    else ``NAME.toml`` in the tune file's parent folder (the ``networks/tunes/`` layout
    copied elsewhere, as the retired circuits' records are)."""
    from mlmp_brian.resources import find_network, networks_dir
    near = Path(tune_path).parent / name
    if near.is_file():
        return str(near.resolve())
    found = find_network(name)
    if found.is_file():
        return name if found.resolve().parent == networks_dir().resolve() \
            else str(found.resolve())
    beside = Path(tune_path).parent.parent / f"{name}.toml"
    return str(beside.resolve()) if beside.is_file() else None


def _parameter(key, spec, src):
    where = f"parameters.{key}"
    check_keys(table(spec, src, where, "{ low = 0.03, high = 0.08 }"), _BOUND_KEYS, src, where)
    require(spec, ("low", "high"), src, where, "{ low = NUMBER, high = NUMBER }")
    low = number(spec["low"], src, f"{where}.low")
    high = number(spec["high"], src, f"{where}.high")
    if not low < high:
        raise InputError(f"bounds reversed: expected low < high, got low = {low:g}, "
                         f"high = {high:g}", src, where)
    log = flag(spec.get("log", False), src, f"{where}.log")
    if log and low <= 0:
        raise InputError(f"a log scale needs low > 0, got low = {low:g}", src, f"{where}.low")
    init = None
    if "init" in spec:
        init = number(spec["init"], src, f"{where}.init")
        if not low <= init <= high:
            raise InputError(f"init {init:g} is outside [{low:g}, {high:g}]", src,
                             f"{where}.init")
    return Parameter(key, low, high, log, init)


def _walk(n, w, base, src):
    """One [[walks]] entry -> :class:`Walk` (its options checked by the walk task later)."""
    from mlmp_brian.scenarios import get_scenario
    where = f"walks[{n}]"
    check_keys(table(w, src, where), WALK_KEYS, src, where)
    if not isinstance(w.get("scenario", "flat"), str):
        raise InputError("expected a scenario name", src, f"{where}.scenario")
    try:
        scenario = get_scenario(w.get("scenario", "flat"))
    except InputError as exc:
        raise InputError(exc.message, src, f"{where}.scenario") from None
    seeds = w.get("seeds", [0])
    if (not isinstance(seeds, list) or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
            or len(set(seeds)) != len(seeds)):
        raise InputError("expected a list of distinct integers", src, f"{where}.seeds")
    duration = number(w.get("duration", scenario.duration), src, f"{where}.duration",
                      positive=True, unit="s")
    net = base
    if "network" in w:
        if not isinstance(w["network"], str):
            raise InputError("expected a network file or shipped name", src, f"{where}.network")
        net = resolve_network(w["network"], src)
        if net is None:
            raise InputError(f"no network file {w['network']!r} (looked next to the tune "
                             "file and among the shipped networks)", src, f"{where}.network")
    out = {k: v for k, v in w.items() if k not in ("name", "seeds", "network", "scenario")}
    out.update(scenario=scenario.name, network=net, duration=duration)
    name = w.get("name", scenario.name)
    if not isinstance(name, str) or not name or NAME_OK.search(name):
        raise InputError("expected a folder name (letters, digits, . _ = + -)", src,
                         f"{where}.name")
    return Walk(name, out, list(seeds), duration)


def _weights(w, src, where):
    table(w, src, where, "{ distance_m = 10.0 }")
    if not w:
        raise InputError("expected at least one metric = weight", src, where)
    return {m: number(v, src, f"{where}.{m}") for m, v in w.items()}


def _score(sc, sampler, src):
    check_keys(table(sc, src, "score"), _SCORE_KEYS, src, "score")
    direction = choice(sc.get("direction", "maximize"), DIRECTIONS, src, "score.direction")
    if ("weights" in sc) == ("objectives" in sc):
        raise InputError("give weights = { METRIC = W } (one objective) or [[score.objectives]]"
                         " (several), not both or neither", src, "score")
    if "objectives" in sc:
        items = sc["objectives"]
        if not isinstance(items, list) or not items:
            raise InputError("expected [[score.objectives]] tables", src, "score.objectives")
        objectives = []
        for n, o in enumerate(items):
            where = f"score.objectives[{n}]"
            check_keys(table(o, src, where), _OBJECTIVE_KEYS, src, where)
            require(o, ("name", "weights"), src, where)
            objectives.append(Objective(str(o["name"]), _weights(o["weights"], src,
                                                                f"{where}.weights"),
                                        choice(o.get("direction", "maximize"), DIRECTIONS,
                                               src, f"{where}.direction")))
        if sampler == "cmaes":
            raise InputError("CMA-ES has one objective; [[score.objectives]] needs sampler "
                             "'nsga2' (or 'tpe', 'random')", src, "tune.sampler")
    else:
        objectives = [Objective("score", _weights(sc["weights"], src, "score.weights"),
                                direction)]
        if sampler == "nsga2":
            raise InputError("NSGA-II is multi-objective: give [[score.objectives]] instead "
                             "of score.weights (or use sampler 'cmaes')", src, "tune.sampler")
    penalty = number(sc.get("fall_penalty", 0.0), src, "score.fall_penalty", minimum=0)
    constraints = []
    items = sc.get("constraints", [])
    if not isinstance(items, list):
        raise InputError("expected a list of { metric, min, max }", src, "score.constraints")
    for n, c in enumerate(items):
        where = f"score.constraints[{n}]"
        check_keys(table(c, src, where), _CONSTRAINT_KEYS, src, where)
        if not isinstance(c.get("metric"), str) or not ({"min", "max"} & set(c)):
            raise InputError("expected { metric = 'FIELD', min = X } and/or max = Y", src,
                             where)
        lo = number(c["min"], src, f"{where}.min") if "min" in c else None
        hi = number(c["max"], src, f"{where}.max") if "max" in c else None
        constraints.append((c["metric"], lo, hi))
    return Score(objectives, penalty, constraints, multi="objectives" in sc)


def load_tune(path):
    """Read and structurally validate a tune file (or a shipped one by name).

    Raises
    ------
    InputError
        For anything malformed, naming the file and key.
    """
    path = find_tune(path)
    data = read_toml(path, "tune file")
    src = str(path)
    check_keys(data, _TOP_KEYS, src)
    head = head_table(data, "tune", _TUNE_KEYS, src, "network, sampler, trials, ...")
    require(head, ("network",), src, "tune", "the base circuit, a shipped name or a path")
    if not isinstance(head["network"], str):
        raise InputError("expected a network file or shipped name", src, "tune.network")
    base = resolve_network(head["network"], src)
    if base is None:
        raise InputError(f"no network file {head['network']!r} (looked beside the tune "
                         "file, among the shipped networks and in the tune file's parent "
                         "folder)", src, "tune.network")
    sampler = choice(head.get("sampler", "cmaes"), SAMPLERS, src, "tune.sampler")
    trials = number(head.get("trials", 24), src, "tune.trials", integer=True, minimum=1)
    population = number(head.get("population", 4), src, "tune.population", integer=True,
                        minimum=2 if sampler in ("cmaes", "nsga2") else 1)
    seed = number(head.get("seed", 0), src, "tune.seed", integer=True, minimum=0)
    timeout = number(head.get("timeout_s", 0), src, "tune.timeout_s", minimum=0,
                     unit="s (0: no limit)")
    isolation = choice(head.get("isolation", "worker"), ("worker", "process"), src,
                       "tune.isolation")
    params = table(data.get("parameters", {}), src, "parameters",
                   "{ 'HipPitch.PF.alpha' = { low = 0.03, high = 0.08 } }")
    if not params:
        raise InputError("no parameter to search ([parameters] KEY = { low, high })", src,
                         "parameters")
    walks = data.get("walks", [])
    if not isinstance(walks, list) or not walks:
        raise InputError("the battery is empty: expected [[walks]] tables (scenario, "
                         "duration, seeds)", src, "walks")
    walks = [_walk(n, w, base, src) for n, w in enumerate(walks)]
    names = [w.name for w in walks]
    for n, w in enumerate(walks):
        if names.count(w.name) > 1:
            raise InputError(f"two walks are named {w.name!r}: give each a name = '...'", src,
                             f"walks[{n}].name")
    if "score" not in data:
        raise InputError("missing the [score] table (weights, fall_penalty, ...)", src, "score")
    return Tune(path, str(head.get("name", path.stem)), str(head.get("description", "")),
                head["network"], base, sampler, trials, population, seed, float(timeout),
                isolation, [_parameter(k, v, src) for k, v in params.items()], walks,
                _score(data["score"], sampler, src), path.read_text(encoding="utf-8"))


def find_tune(name_or_path):
    """A path, or the name of a shipped tune file (``networks/tunes/NAME.toml``)."""
    from mlmp_brian.resources import find_shipped
    return find_shipped("tunes", name_or_path)


def shipped_tunes():
    """Paths of the tune files shipped with the package."""
    from mlmp_brian.resources import shipped
    return shipped("tunes")

