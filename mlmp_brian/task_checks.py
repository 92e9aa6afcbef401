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
