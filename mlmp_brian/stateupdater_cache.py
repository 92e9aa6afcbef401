"""Brian2's state-updater derivation, kept on disk between processes.

Before a run Brian2 turns a group's differential equations into the update code
of its integration method (for the RG layer's Rowat-Selverston cell and RK4: a
symbolic derivation in SymPy of about 0.6 s).  Brian2 keeps compiled code on
disk but derives this text again in every process, so every walk of a sweep,
every ``mlmp walk`` and every benchmark paid it.  :class:`CachedMethod` wraps a
registered Brian2 method: the derived code is stored in a file named by a hash
of everything the derivation reads (the equations, the method and its options,
what Brian2 knows of each variable the equations name, and the Brian2 and SymPy
versions), and read back instead of derived again.  The text is the one Brian2
derives, so the generated code and every number are the same.

The files live in ``stateupdaters/`` under Brian2's Cython cache directory
(``MLMP_BRIAN_CACHE`` moves it; see :mod:`mlmp_brian.engine`).
"""
import hashlib
from pathlib import Path

from mlmp_brian.provenance import atomic_path


def cache_dir():
    """Where the derived code goes."""
    from mlmp_brian import engine
    return Path(engine.cache_dir()) / "stateupdaters"


def _variable_facts(eqs, variables):
    """What the derivation may read of each variable the equations name."""
    if not variables:
        return []
    names = set(eqs.names) | set(eqs.identifiers)
    facts = []
    for name in sorted(names & set(variables)):
        v = variables[name]
        facts.append((name, type(v).__name__, str(getattr(v, "dim", "")),
                      getattr(v, "scalar", None), getattr(v, "constant", None),
                      str(getattr(v, "dtype", "")), getattr(v, "expr", None)))
    return facts


def cache_key(method_name, eqs, variables, method_options):
    """The hash naming one derivation's file."""
    import brian2
    import sympy
    # the equations line by line in a fixed order (Brian2 orders them by a set's
    # iteration, which varies with the process's hash seed; the derived code does not)
    lines = sorted(str(eq) for eq in eqs.values())
    text = repr((method_name, lines, _variable_facts(eqs, variables),
                 sorted((method_options or {}).items()), brian2.__version__, sympy.__version__))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class CachedMethod:
    """A Brian2 state-updater method (``NeuronGroup(method=...)``) whose derived code
    is cached on disk; ``name`` is a registered method (``"rk4"``, ``"euler"``...)."""

    def __init__(self, name):
        from brian2.stateupdaters.base import StateUpdateMethod
        self.name = name
        self.method = StateUpdateMethod.stateupdaters[name]

    def __repr__(self):
        return self.name

    def __call__(self, eqs, variables=None, method_options=None):
        path = cache_dir() / f"{cache_key(self.name, eqs, variables, method_options)}.txt"
        try:
            return path.read_text(encoding="utf-8")
        except OSError:
            pass
        code = self.method(eqs, variables, method_options)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:     # a concurrent worker reads a whole file or none
                tmp.write_text(code, encoding="utf-8")
        except OSError:
            pass                               # a read-only cache: derive every time
        return code


def cached_method(name):
    """``name``'s :class:`CachedMethod`, or ``name`` itself if it is not a single
    registered method (Brian2 then chooses as usual)."""
    from brian2.stateupdaters.base import StateUpdateMethod
    if not isinstance(name, str) or name not in StateUpdateMethod.stateupdaters:
        return name
    return CachedMethod(name)
