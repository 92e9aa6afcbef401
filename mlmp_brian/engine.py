"""Brian2 code-generation settings, chosen in one place.

The default target is Cython (compiled once, then cached): for the small
per-joint groups of the closed loop and for single cells it is several times
faster than the NumPy target.  ``MLMP_BRIAN_TARGET=numpy`` selects the NumPy
target (no compiler needed); ``MLMP_BRIAN_CACHE`` moves the compiled-code cache
(batch workers each get their own).
"""
import logging
import os

_configured = None


def configure(target=None, cache_dir=None, quiet=True):
    """Set Brian2's code-generation target and cache; idempotent.

    Parameters
    ----------
    target : {'cython', 'numpy'}, optional
        Runtime code-generation target; default from ``MLMP_BRIAN_TARGET`` or Cython.
    cache_dir : str, optional
        Directory of compiled Cython code (default Brian2's, or ``MLMP_BRIAN_CACHE``).
    quiet : bool
        Silence Brian2's informational log messages.
    """
    global _configured
    from brian2 import prefs
    target = target or os.environ.get("MLMP_BRIAN_TARGET", "cython")
    if target not in ("cython", "numpy"):
        from mlmp_brian.errors import InputError
        raise InputError(f"unknown code-generation target {target!r}; expected cython or numpy",
                         "MLMP_BRIAN_TARGET")
    cache_dir = cache_dir or os.environ.get("MLMP_BRIAN_CACHE")
    key = (target, cache_dir)
    if _configured == key:
        return
    if target == "cython":
        try:
            import Cython  # noqa: F401
        except ImportError:
            target = "numpy"
    prefs.codegen.target = target
    if cache_dir:
        os.makedirs(cache_dir, exist_ok=True)
        prefs.codegen.runtime.cython.cache_dir = cache_dir
    if quiet:
        from brian2 import BrianLogger
        BrianLogger.log_level_warn()
        logging.getLogger("brian2").setLevel(logging.WARNING)
    _configured = key
