"""Brian2 code-generation settings, chosen in one place.

The default target is Cython (compiled once, then cached): for the small
per-joint groups of the closed loop and for single cells it is several times
faster than the NumPy target.  ``MLMP_BRIAN_TARGET=numpy`` selects the NumPy
target (no compiler needed); ``MLMP_BRIAN_CACHE`` moves the compiled-code cache
(batch workers each get their own).

``MLMP_BRIAN_FLAGS=portable`` compiles for baseline x86-64 without fast-math
(:data:`PORTABLE_FLAGS`) instead of Brian2's default ``-march=native -ffast-math``,
into a cache of its own (Brian2's cache key does not include the flags).  The
default stays native: the rates of record were measured with it
(``benchmarks/bench_compiler_flags.py`` measures the cost and whether a walk's
summary changes).
"""
import logging
import os

_configured = None
_native_flags = None      # Brian2's own flags, kept to switch back from portable

#: the compiler flags of ``MLMP_BRIAN_FLAGS=portable``: baseline x86-64, IEEE arithmetic
#: (no fast-math, no fused multiply-add contraction)
PORTABLE_FLAGS = ["-w", "-O3", "-march=x86-64", "-mtune=generic", "-fno-fast-math",
                  "-ffp-contract=off", "-std=c++11"]
FLAG_SETS = ("native", "portable")


def cache_dir():
    """The Brian2 cache directory this process uses: the one :func:`configure` set, else
    the one it would set from ``MLMP_BRIAN_CACHE``, else Brian2's default (the caches
    of :mod:`mlmp_brian.fastmap_cache` and :mod:`mlmp_brian.stateupdater_cache` live
    in it, also in a process that built a network without calling :func:`configure`)."""
    from brian2 import prefs
    chosen = prefs.codegen.runtime.cython.cache_dir or os.environ.get("MLMP_BRIAN_CACHE")
    if not chosen:
        from brian2.codegen.runtime.cython_rt.extension_manager import get_cython_cache_dir
        chosen = get_cython_cache_dir()
    return os.path.expanduser(chosen)


def check_environment():
    """InputError if ``MLMP_BRIAN_TARGET`` or ``MLMP_BRIAN_FLAGS`` has an unknown value
    (checked by the ``mlmp`` command before anything is imported or run)."""
    from mlmp_brian.errors import InputError
    for name, allowed in (("MLMP_BRIAN_TARGET", ("cython", "numpy")),
                          ("MLMP_BRIAN_FLAGS", FLAG_SETS)):
        value = os.environ.get(name)
        if value is not None and value not in allowed:
            raise InputError(f"unknown value {value!r}; expected {' or '.join(allowed)}", name)


def configure(target=None, cache_dir=None, quiet=True, flags=None):
    """Set Brian2's code-generation target and cache; idempotent.

    Parameters
    ----------
    target : {'cython', 'numpy'}, optional
        Runtime code-generation target; default from ``MLMP_BRIAN_TARGET`` or Cython.
    cache_dir : str, optional
        Directory of compiled Cython code (default Brian2's, or ``MLMP_BRIAN_CACHE``).
    quiet : bool
        Silence Brian2's informational log messages.
    flags : {'native', 'portable'}, optional
        Compiler flags (default from ``MLMP_BRIAN_FLAGS`` or native).
    """
    global _configured, _native_flags
    from brian2 import prefs
    target = target or os.environ.get("MLMP_BRIAN_TARGET", "cython")
    if target not in ("cython", "numpy"):
        from mlmp_brian.errors import InputError
        raise InputError(f"unknown code-generation target {target!r}; expected cython or numpy",
                         "MLMP_BRIAN_TARGET")
    cache_dir = cache_dir or os.environ.get("MLMP_BRIAN_CACHE")
    flags = flags or os.environ.get("MLMP_BRIAN_FLAGS", "native")
    if flags not in FLAG_SETS:
        from mlmp_brian.errors import InputError
        raise InputError(f"unknown compiler flags {flags!r}; expected native or portable",
                         "MLMP_BRIAN_FLAGS")
    key = (target, cache_dir, flags)
    if _configured == key:
        return
    if target == "cython":
        try:
            import Cython  # noqa: F401
        except ImportError:
            target = "numpy"
    prefs.codegen.target = target
    if _native_flags is None:
        _native_flags = list(prefs.codegen.cpp.extra_compile_args_gcc)
    prefs.codegen.cpp.extra_compile_args_gcc = list(_native_flags)
    if flags == "portable":
        prefs.codegen.cpp.extra_compile_args_gcc = list(PORTABLE_FLAGS)
        if not cache_dir:
            from brian2.codegen.runtime.cython_rt.extension_manager import get_cython_cache_dir
            cache_dir = get_cython_cache_dir()
        cache_dir = os.path.expanduser(cache_dir) + "-portable"
    if cache_dir:
        os.makedirs(cache_dir, exist_ok=True)
        prefs.codegen.runtime.cython.cache_dir = cache_dir
    if quiet:
        from brian2 import BrianLogger
        BrianLogger.log_level_warn()
        logging.getLogger("brian2").setLevel(logging.WARNING)
    _configured = key
