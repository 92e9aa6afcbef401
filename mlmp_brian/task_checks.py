"""Checks a sweep's task makes of its swept values before any run."""
from mlmp_brian.errors import InputError


def check_override(network, key, value, source):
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


def check_not_controlled_key(spec, key, source, where):
    """A swept or set ``key`` the descending controller of ``spec`` sets at every tick
    would change nothing: an InputError naming the sweep file and ``where``."""
    from mlmp_brian.network_descending import check_not_controlled
    from mlmp_brian.network_file import expand_key
    try:
        keys = expand_key(spec, key)
    except InputError as exc:
        raise InputError(exc.message, source, where) from None
    check_not_controlled(spec, keys, source, "the sweep", "set descending = false", where)
