"""A tune file against the circuits: every ``--set`` key, walk option and metric.

Runs before any walk (``mlmp tune --check`` and every run): a key the base
network rejects, a walk option ``mlmp walk`` rejects or a metric that no walk
writes is one :class:`~mlmp_brian.errors.InputError` naming the tune file and key.
"""
from mlmp_brian.errors import InputError
from mlmp_brian.tune.keys import base_value, check_key
from mlmp_brian.tune.objective import PUSH_METRICS, WALK_METRICS


def _walk_options(tune, n, walk):
    """The walk task's own checks, with its keys named as in the tune file."""
    from mlmp_brian.tasks import get_task
    task = get_task("walk")
    try:
        task.check_base(walk.base, str(tune.path))
        task._networks(walk.base, {}, str(tune.path))
    except InputError as exc:
        key = exc.key or ""
        key = f"walks[{n}]" + (key[len("base"):] if key.startswith("base") else f".{key}")
        raise InputError(exc.message, exc.source, key) from None
    settings = walk.base.get("set", {})
    owned = _controlled_spec(walk) if settings else None
    for key, value in settings.items():
        keys = check_key(walk.base["network"], key, value, str(tune.path),
                         f"walks[{n}].set.{key}")
        if owned is not None:
            _not_controlled(tune, owned, keys, f"walks[{n}].set.{key}", "the walk")


def _controlled_spec(walk):
    """The walk's network spec if its descending controller runs, else None."""
    from mlmp_brian.network import load_network
    from mlmp_brian.scenarios import get_scenario
    if not walk.base.get("descending", get_scenario(walk.base["scenario"]).descending):
        return None
    return load_network(walk.base["network"])


def _not_controlled(tune, spec, keys, where, what):
    """InputError naming ``where`` if the descending controller of ``spec`` sets one of
    ``keys`` at every tick."""
    from mlmp_brian.network_descending import check_not_controlled
    check_not_controlled(spec, keys, str(tune.path), what, "set the walks' descending = false",
                         where)


def _pushed(walk):
    from mlmp_brian.scenarios import get_scenario
    return bool(walk.base.get("push") or get_scenario(walk.base["scenario"]).pushes)


def _metrics(tune):
    known = set(WALK_METRICS)
    if all(_pushed(w) for w in tune.walks):
        known |= set(PUSH_METRICS)
    where = {}
    for n, o in enumerate(tune.score.objectives):
        prefix = f"score.objectives[{n}].weights" if tune.score.multi else "score.weights"
        for m in o.weights:
            where.setdefault(m, f"{prefix}.{m}")
    for n, (m, _, _) in enumerate(tune.score.constraints):
        where.setdefault(m, f"score.constraints[{n}].metric")
    for m, key in where.items():
        if m not in known:
            raise InputError(f"no walk of this battery writes {m!r} (walk metrics: "
                             f"{', '.join(sorted(known))})", tune.path, key)


def check_tune(tune):
    """Check ``tune`` against its circuits; returns ``{key: {network: [set keys]}}``."""
    for n, walk in enumerate(tune.walks):
        _walk_options(tune, n, walk)
    expanded = {}
    for p in tune.parameters:
        value = p.init if p.init is not None else 0.5 * (p.low + p.high)
        for walk in tune.walks:
            net = walk.base["network"]
            if net not in expanded.setdefault(p.key, {}):
                expanded[p.key][net] = check_key(net, p.key, value, str(tune.path),
                                                 f"parameters.{p.key}")
    _controlled(tune, expanded)
    _metrics(tune)
    return expanded


def _controlled(tune, expanded):
    """A searched key the descending controller of a walk sets at every tick would
    change nothing: one InputError naming the parameter."""
    for walk in tune.walks:
        spec = _controlled_spec(walk)
        if spec is not None:
            for p in tune.parameters:
                _not_controlled(tune, spec, expanded[p.key][walk.base["network"]],
                                f"parameters.{p.key}", "the search")


def initial_point(tune):
    """The search's start (CMA-ES ``x0``): each key's ``init``, else the base circuit's
    value if it lies inside the bounds, else the middle.  Returns ``(x0, where)`` with
    ``where[key]`` one of ``"init"``, ``"base"``, ``"middle"``."""
    from mlmp_brian.network import load_network
    from mlmp_brian.tune.keys import set_keys
    spec = load_network(tune.base)
    x0, where = {}, {}
    for p in tune.parameters:
        if p.init is not None:
            x0[p.key], where[p.key] = p.init, "init"
            continue
        v = base_value(spec, set_keys(spec, p.key)[0])
        if v is not None and p.low <= v <= p.high:
            x0[p.key], where[p.key] = v, "base"
        else:
            x0[p.key], where[p.key] = 0.5 * (p.low + p.high), "middle"
    return x0, where
