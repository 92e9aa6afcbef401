"""Benchmark of ``mlmp tune``: trials per hour on 2 workers vs 1, and the tuner's overhead.

    python benchmarks/bench_tune.py                      # 8 trials, 2 walks of 4 s each
    python benchmarks/bench_tune.py --trials 16 --duration 6

Both sides run the same study (same CMA-ES seed, so the same trials and walks)
through :func:`mlmp_brian.tune.run_tune` on an embedded local cluster, first on
one worker, then on ``--workers``, in this one run.  Printed: the wall times,
trials per hour and their ratio (goal >= 1.8 on 2 workers); and the tuner's
overhead per trial against the walks' own time (goal < 5 %): the sampler and
database (ask and tell, timed around the calls), the outputs, and everything
that is not a walk (wall time on one worker minus the walks' time inside the
worker, which includes the cluster's start-up and the scheduling).

The Brian2 code is compiled before timing: an untimed warm-up study of short
walks on ``--workers`` workers fills the workers' cache (the host's, or ``--cache-dir``).
The load average is printed before and after: on a machine whose cores are busy
with other work, the walks inside the workers slow down on the many-worker side
(compare "walks per trial" of the two sides) and the ratio says so.
"""
import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from mlmp_brian.tune import load_tune, run_tune

TEXT = """
[tune]
name = "bench"
network = "nao_walking"
sampler = "cmaes"
trials = {trials}
population = {population}
seed = 0
[parameters]
"HipPitch.PF.alpha" = {{ low = 0.03, high = 0.08 }}
"KneePitch.PF.alpha" = {{ low = 0.02, high = 0.08, log = true }}
[[walks]]
scenario = "flat"
duration = {duration}
seeds = [{seeds}]
[score]
weights = {{ distance_m = 10.0, lateral_drift_m = -5.0 }}
fall_penalty = 2.0
"""


class Timer:
    """Wraps a function and adds up the wall time spent in it."""

    def __init__(self, module, name):
        self.module, self.name, self.total = module, name, 0.0
        self.inner = getattr(module, name)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return self.inner(*args, **kwargs)
            finally:
                self.total += time.perf_counter() - t0
        setattr(module, name, timed)

    def restore(self):
        setattr(self.module, self.name, self.inner)


def one_side(path, out, workers, cache):
    """Run the study on ``workers``; returns (wall s, walk s inside workers, timers)."""
    import mlmp_brian.tune.run as run_mod
    import mlmp_brian.tune.study as study_mod
    timers = {"ask": Timer(run_mod, "next_batch"), "tell": Timer(study_mod, "tell"),
              "outputs": Timer(run_mod, "write_outputs")}
    try:
        t0 = time.perf_counter()
        result = run_tune(load_tune(path), out, workers=workers, cache_root=cache,
                          progress=False, log=lambda m: print("  " + m, file=sys.stderr))
        wall = time.perf_counter() - t0
    finally:
        for t in timers.values():
            t.restore()
    walks = sum(json.loads(p.read_text())["elapsed_s"]
                for p in Path(out).glob("runs/trial-*/*/result.json"))
    if result["complete"] + result["failed"] != result["trials"]:
        print(f"warning: {result}", file=sys.stderr)
    return wall, walks, {k: t.total for k, t in timers.items()}, result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--population", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=2, help="walks per trial")
    ap.add_argument("--duration", type=float, default=4.0, help="s of model time per walk")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache-dir", default=None)
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench_tune_"))
    try:
        path = work / "bench.toml"
        path.write_text(TEXT.format(trials=args.trials, population=args.population,
                                    duration=args.duration,
                                    seeds=", ".join(str(s) for s in range(args.seeds))))
        warm = work / "warm.toml"       # compile on every worker, untimed
        warm.write_text(TEXT.format(trials=args.workers, population=max(2, args.workers),
                                    duration=0.5, seeds="0"))
        one_side(warm, work / "warm", args.workers, args.cache_dir)
        load0 = os.getloadavg()

        w1, walks1, t1, r1 = one_side(path, work / "one", 1, args.cache_dir)
        wn, walksn, tn, rn = one_side(path, work / "many", args.workers, args.cache_dir)
        n = args.trials
        per_hour_1, per_hour_n = 3600 * n / w1, 3600 * n / wn
        walk_per_trial = walks1 / n
        tuner = (t1["ask"] + t1["tell"]) / n
        print(f"study: {n} trials ({args.population} per generation) of {args.seeds} walks "
              f"of {args.duration:g} s, CMA-ES; best {r1['best_score']:.4g} (1 worker), "
              f"{rn['best_score']:.4g} ({args.workers} workers)")
        print(f"1 worker               : {w1:8.2f} s  {per_hour_1:8.1f} trials/hour")
        print(f"{args.workers} workers              : {wn:8.2f} s  {per_hour_n:8.1f} trials/hour")
        print(f"ratio                  : {per_hour_n / per_hour_1:8.2f}  (goal >= 1.8 on 2)")
        print(f"walks per trial        : {walk_per_trial:8.2f} s (1 worker), {walksn / n:.2f} s "
              f"({args.workers} workers), inside the workers")
        print(f"ask + tell per trial   : {tuner:8.3f} s  = {100 * tuner / walk_per_trial:5.2f} % "
              "of the walks' time (goal < 5 %)")
        print(f"outputs (once per run) : {t1['outputs']:8.2f} s  = "
              f"{100 * t1['outputs'] / n / walk_per_trial:5.2f} % per trial")
        print(f"all but the walks      : {(w1 - walks1) / n:8.2f} s per trial = "
              f"{100 * (w1 - walks1) / walks1:5.2f} %  (1 worker: cluster start, scheduling, "
              "ask/tell, outputs)")
        print(f"load average           : {load0[0]:.2f} before, {os.getloadavg()[0]:.2f} after "
              f"({os.cpu_count()} cores)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
