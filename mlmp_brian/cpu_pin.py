"""The same arithmetic on every x86-64 CPU: the libraries' run-time CPU dispatch pinned.

The portable compiler flags (:mod:`mlmp_brian.engine`) fix the code Brian2 builds,
but two libraries pick code by the CPU while the program runs: glibc's libm (``exp``,
``log``, ``pow``, ``sin``, ... have FMA and AVX2 variants, chosen when the process
starts) and NumPy (SIMD loops per instruction-set extension, chosen at import).  The
variants round differently in the last bits, and a closed-loop walk is chaotic in the
last bits: measured with ``benchmarks/bench_compiler_flags.py`` (2026-12-17), a 20 s
walk told by glibc that the CPU has no AVX or FMA went 1.6230 m instead of 1.6006 m.

So with the portable flags (the default), the ``mlmp`` command on Linux x86-64 starts
itself once more with ``GLIBC_TUNABLES`` (:data:`GLIBC_MASK`: libm's baseline SSE2
code) and ``NPY_DISABLE_CPU_FEATURES`` (every extension NumPy dispatches to: its
baseline loops) in the environment, which sweep and tune workers inherit.  The same
command then computes the same bits on any x86-64 CPU, for the same versions of the
libraries.  ``MLMP_BRIAN_FLAGS=native`` (fastest, CPU-specific) does not pin; neither
does Python code that imports the package (set the two variables before Python
starts for that: :func:`pinned_environment` gives them).
"""
import os
import sys

#: set in the pinned process (the command does not start itself twice)
PIN_VAR = "MLMP_BRIAN_PINNED"
#: glibc's CPU features masked (the names since glibc 2.33, and the ``_Usable`` ones before;
#: glibc ignores names it does not know)
GLIBC_MASK = "glibc.cpu.hwcaps=" + ",".join(
    f"-{f}{suffix}" for suffix in ("", "_Usable")
    for f in ("AVX", "AVX2", "FMA", "FMA4", "AVX512F", "AVX512DQ", "AVX512VL", "AVX512BW",
              "AVX512CD", "AVX512ER", "AVX512PF"))


def applies(environ=None):
    """Whether the command pins here: Linux x86-64, portable flags (the default)."""
    environ = os.environ if environ is None else environ
    from mlmp_brian.engine import FLAG_SETS, X86_64
    return (sys.platform.startswith("linux") and X86_64
            and environ.get("MLMP_BRIAN_FLAGS", FLAG_SETS[0]) == "portable")


def numpy_dispatch():
    """Every extension NumPy's build may dispatch to (those the CPU lacks included)."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:      # pragma: no cover - NumPy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__
    return list(__cpu_dispatch__)


def pinned_environment(environ=None):
    """``environ`` (default this process's) with the pinning variables added."""
    env = dict(os.environ if environ is None else environ)
    tunables = env.get("GLIBC_TUNABLES")
    env["GLIBC_TUNABLES"] = GLIBC_MASK if not tunables else f"{tunables}:{GLIBC_MASK}"
    env["NPY_DISABLE_CPU_FEATURES"] = " ".join(numpy_dispatch())
    env[PIN_VAR] = "1"
    return env


def exec_pinned(argv):
    """Start ``python -m mlmp_brian ARGV`` again, pinned, in place of this process
    (returns only where pinning does not apply or the process is pinned already)."""
    if os.environ.get(PIN_VAR) or not applies():
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", "mlmp_brian", *argv],
              pinned_environment())


def state():
    """What this process pinned, for the record beside a result."""
    return {"pinned": os.environ.get(PIN_VAR) == "1",
            "glibc_tunables": os.environ.get("GLIBC_TUNABLES"),
            "npy_disable_cpu_features": os.environ.get("NPY_DISABLE_CPU_FEATURES")}
