"""A walk compiled for the native CPU against one compiled for baseline x86-64 (issue 21).

Brian2 builds its Cython code with ``-march=native -ffast-math`` by default, so
the arithmetic, and a chaotic walk's fate, can differ between CPUs.
``MLMP_BRIAN_FLAGS=portable`` (:data:`mlmp_brian.engine.PORTABLE_FLAGS`:
``-march=x86-64 -fno-fast-math -ffp-contract=off``) builds for any x86-64.  This
runs the same ``mlmp walk`` (``--duration`` s, seed ``--seed``) in child processes:

- ``native``: the default flags;
- ``portable``: the portable flags;
- ``portable+nosimd``: the portable flags with NumPy's SIMD dispatch restricted
  (``NPY_DISABLE_CPU_FEATURES``: every extension NumPy dispatches to beyond its
  baseline SSE3 switched off), standing in for an older CPU,

each into its own fresh compiled-code cache, first once to compile (not timed),
then ``--repeat`` times, alternating.  It prints each run's real-time factor, the
ratio of the medians against ``native``, and whether the summaries (without the
wall-clock fields and the compiler record) are equal between the builds.

Run: ``python benchmarks/bench_compiler_flags.py [--duration 20] [--repeat 2]``.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path



def npy_off():
    """NumPy's dispatched SIMD extensions this CPU has (switched off for "nosimd"; the
    baseline ones cannot be)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return " ".join(f for f in __cpu_dispatch__ if __cpu_features__.get(f))

#: summary fields that differ between any two runs (clock, build record)
CLOCK = {"wall_s", "real_time_factor", "compiler", "versions"}


def walk(flags, env_extra, cache, out, duration, seed):
    env = dict(os.environ, MLMP_BRIAN_FLAGS=flags, MLMP_BRIAN_CACHE=cache, CI="true",
               **env_extra)
    subprocess.run([sys.executable, "-m", "mlmp_brian", "walk", "--duration", str(duration),
                    "--seed", str(seed), "--out", out], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads((Path(out) / "summary.json").read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    builds = {"native": ("native", {}), "portable": ("portable", {}),
              "portable+nosimd": ("portable", {"NPY_DISABLE_CPU_FEATURES": npy_off()})}
    rtf = {b: [] for b in builds}
    summaries = {}
    with tempfile.TemporaryDirectory() as tmp:
        for b, (flags, extra) in builds.items():      # compile into fresh caches
            cache = os.path.join(tmp, f"cache-{flags}")
            walk(flags, extra, cache, os.path.join(tmp, f"warm-{b}"), 1.0, args.seed)
        for k in range(args.repeat):
            for b, (flags, extra) in builds.items():
                s = walk(flags, extra, os.path.join(tmp, f"cache-{flags}"),
                         os.path.join(tmp, f"{b}-{k}"), args.duration, args.seed)
                rtf[b].append(s["real_time_factor"])
                summaries[b] = {key: v for key, v in s.items() if key not in CLOCK}
                if k == 0:
                    print(json.dumps({"build": b, "flags": s["compiler"]["extra_compile_args"],
                                      "fell": s["fell"], "distance_m": s["distance_m"]}))
                print(json.dumps({"build": b, "repeat": k, "real_time_factor":
                                  round(s["real_time_factor"], 3)}), flush=True)
    base = statistics.median(rtf["native"])
    print(json.dumps({
        "rtf_ratio_to_native": {b: round(statistics.median(v) / base, 3) for b, v in rtf.items()},
        "summary_equal_to_native": {b: summaries[b] == summaries["native"] for b in builds},
        "portable_equal_to_portable_nosimd": summaries["portable"] == summaries["portable+nosimd"],
        "distance_m": {b: summaries[b]["distance_m"] for b in builds},
        "duration_s": args.duration, "seed": args.seed}))


if __name__ == "__main__":
    main()
