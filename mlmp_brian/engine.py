"""Brian2 code-generation settings, chosen in one place.

The default target is Cython (compiled once, then cached): for the small
per-joint groups of the closed loop and for single cells it is several times
faster than the NumPy target.  ``MLMP_BRIAN_TARGET=numpy`` selects the NumPy
target (no compiler needed); ``MLMP_BRIAN_CACHE`` moves the compiled-code cache
(batch workers each get their own).

The default compiler flags are portable (:data:`PORTABLE_FLAGS`): the
platform's baseline instruction set (``-march=x86-64`` on x86-64) with IEEE
arithmetic (no fast-math, no fused multiply-add contraction), so a closed-loop
walk computes the same bits on every CPU.  ``MLMP_BRIAN_FLAGS=native`` selects
Brian2's own ``-march=native -ffast-math`` instead.  The portable code lives in a
cache of its own (``DIR-portable``; Brian2's cache key does not include the
flags).  ``benchmarks/bench_compiler_flags.py`` measures the cost and checks that
a walk's summary does not change with the CPU features in use.
"""
import logging
import os
import platform

_configured = None
_native_flags = None      # Brian2's own flags, kept to switch back from portable

#: the instruction set of the portable flags: x86-64's baseline; elsewhere the
#: compiler's default target (its baseline for the platform)
#: whether this machine is x86-64 (the portable flags' target; cpu_pin pins there)
X86_64 = platform.machine().lower() in ("x86_64", "amd64")
_BASELINE = ["-march=x86-64", "-mtune=generic"] if X86_64 else []
#: the default compiler flags (``MLMP_BRIAN_FLAGS=portable``): the baseline instruction
#: set, IEEE arithmetic (no fast-math, no fused multiply-add contraction)
PORTABLE_FLAGS = ["-w", "-O3", *_BASELINE, "-fno-fast-math", "-ffp-contract=off",
                  "-std=c++11"]
#: the flag sets ``MLMP_BRIAN_FLAGS`` accepts; the first is the default
FLAG_SETS = ("portable", "native")


def cache_dir():
    """The Brian2 cache directory this process uses: the one :func:`configure` set, else
    the one it would set (from ``MLMP_BRIAN_CACHE`` and ``MLMP_BRIAN_FLAGS``).  The
    caches of :mod:`mlmp_brian.fastmap_cache` and :mod:`mlmp_brian.stateupdater_cache`
    live in it, also in a process that built a network without calling
    :func:`configure`, so that a parent and its subprocesses share them."""
    from brian2 import prefs
    chosen = prefs.codegen.runtime.cython.cache_dir
    if not chosen:
        chosen = _cache_for(os.environ.get("MLMP_BRIAN_CACHE"),
                            os.environ.get("MLMP_BRIAN_FLAGS", FLAG_SETS[0]))
    return os.path.expanduser(chosen)


def _cache_for(cache_dir, flags):
    """The cache directory of ``cache_dir`` (None: Brian2's default) for a flag set:
    the portable code in ``DIR-portable`` (Brian2's cache key ignores the flags)."""
    if not cache_dir:
        from brian2.codegen.runtime.cython_rt.extension_manager import get_cython_cache_dir
        cache_dir = get_cython_cache_dir()
    cache_dir = os.path.expanduser(cache_dir)
    return cache_dir + "-portable" if flags == "portable" else cache_dir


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
    flags : {'portable', 'native'}, optional
        Compiler flags (default from ``MLMP_BRIAN_FLAGS``, else portable).
    """
    global _configured, _native_flags
    from brian2 import prefs
    target = target or os.environ.get("MLMP_BRIAN_TARGET", "cython")
    if target not in ("cython", "numpy"):
        from mlmp_brian.errors import InputError
        raise InputError(f"unknown code-generation target {target!r}; expected cython or numpy",
                         "MLMP_BRIAN_TARGET")
    cache_dir = cache_dir or os.environ.get("MLMP_BRIAN_CACHE")
    flags = flags or os.environ.get("MLMP_BRIAN_FLAGS", FLAG_SETS[0])
    if flags not in FLAG_SETS:
        from mlmp_brian.errors import InputError
        raise InputError(f"unknown compiler flags {flags!r}; expected portable or native",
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
        cache_dir = _cache_for(cache_dir, flags)
    if cache_dir:
        os.makedirs(cache_dir, exist_ok=True)
        prefs.codegen.runtime.cython.cache_dir = cache_dir
    if quiet:
        from brian2 import BrianLogger
        BrianLogger.log_level_warn()
        logging.getLogger("brian2").setLevel(logging.WARNING)
    _configured = key
