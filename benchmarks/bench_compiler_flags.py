"""Does a walk's summary depend on the CPU?  The builds of one walk (issue 21).

The closed loop is chaotic in the last bits, so a walk's fate follows its
arithmetic.  By default the ``mlmp`` command builds portable code
(:data:`mlmp_brian.engine.PORTABLE_FLAGS`: ``-march=x86-64 -fno-fast-math
-ffp-contract=off``) and pins the libraries' run-time CPU dispatch, glibc's libm and
NumPy's SIMD loops, to their baseline code (:mod:`mlmp_brian.cpu_pin`).  This runs
the same ``mlmp walk`` (``--duration`` s, seed ``--seed``) in child processes, as:

- ``portable``: the default, what any x86-64 CPU computes;
- ``portable, native code``: Brian2's code built for this CPU's own extensions
  (``-march=native``) with the portable IEEE arithmetic, pinned: one machine standing
  in for a CPU with other extensions, as far as the compiled code goes;
- ``portable, unpinned``: the portable code with the libraries left to pick their
  variants for this CPU (what the package did before the pin);
- ``native (Brian2's flags)``: ``MLMP_BRIAN_FLAGS=native``, Brian2's
  ``-march=native -ffast-math``, unpinned,

each into its own fresh compiled-code cache, first once to compile (not timed),
then ``--repeat`` times, alternating.  It prints each run's real-time factor, the
ratio of the medians against ``portable``, and whether each summary (without the
wall-clock fields and the build record) equals the portable one.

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

from mlmp_brian.cpu_pin import PIN_VAR, pinned_environment
from mlmp_brian.engine import PORTABLE_FLAGS

#: summary fields that differ between any two runs (clock, build record)
CLOCK = {"wall_s", "real_time_factor", "compiler", "versions"}
#: a child that runs ``mlmp`` with the portable flag set replaced by FLAGS (argv[1])
CHILD = ("import json, sys; from mlmp_brian import engine; "
         "engine.PORTABLE_FLAGS[:] = json.loads(sys.argv[1]); "
         "from mlmp_brian.cli import main; sys.exit(main(sys.argv[2:]))")


def builds():
    """name -> (MLMP_BRIAN_FLAGS, pinned, flags replacing the portable ones or None)"""
    plain = [f for f in PORTABLE_FLAGS if not f.startswith(("-march", "-mtune"))]
    return {
        "portable": ("portable", True, None),
        "portable, native code": ("portable", True, plain[:2] + ["-march=native"] + plain[2:]),
        "portable, unpinned": ("portable", False, None),
        "native (Brian2's flags)": ("native", False, None),
    }


def walk(build, cache, out, duration, seed):
    flags, pinned, replace = build
    env = dict(os.environ, MLMP_BRIAN_FLAGS=flags, MLMP_BRIAN_CACHE=cache, CI="true")
    for name in (PIN_VAR, "NPY_DISABLE_CPU_FEATURES", "GLIBC_TUNABLES"):
        env.pop(name, None)
    # pinned: the variables the command sets itself; unpinned: marked so it does not
    env = pinned_environment(env) if pinned else dict(env, **{PIN_VAR: "0"})
    args = ["walk", "--duration", str(duration), "--seed", str(seed), "--out", out]
    cmd = ([sys.executable, "-c", CHILD, json.dumps(replace), *args] if replace
           else [sys.executable, "-m", "mlmp_brian", *args])
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return json.loads((Path(out) / "summary.json").read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    table = builds()
    rtf = {b: [] for b in table}
    summaries = {}
    with tempfile.TemporaryDirectory() as tmp:
        caches = {b: os.path.join(tmp, f"cache-{k}") for k, b in enumerate(table)}
        for b, build in table.items():                  # compile into fresh caches
            walk(build, caches[b], os.path.join(tmp, f"warm-{caches[b][-1]}"), 1.0, args.seed)
        for k in range(args.repeat):
            for b, build in table.items():
                s = walk(build, caches[b], os.path.join(tmp, f"run-{caches[b][-1]}-{k}"),
                         args.duration, args.seed)
                rtf[b].append(s["real_time_factor"])
                summaries[b] = {key: v for key, v in s.items() if key not in CLOCK}
                if k == 0:
                    print(json.dumps({"build": b, "flags": s["compiler"]["extra_compile_args"],
                                      "fell": s["fell"], "distance_m": s["distance_m"]}))
                print(json.dumps({"build": b, "repeat": k, "real_time_factor":
                                  round(s["real_time_factor"], 3)}), flush=True)
    base = statistics.median(rtf["portable"])
    print(json.dumps({
        "rtf_ratio_to_portable": {b: round(statistics.median(v) / base, 3)
                                  for b, v in rtf.items()},
        "summary_equal_to_portable": {b: summaries[b] == summaries["portable"] for b in table},
        "distance_m": {b: summaries[b]["distance_m"] for b in table},
        "duration_s": args.duration, "seed": args.seed}))


if __name__ == "__main__":
    main()
