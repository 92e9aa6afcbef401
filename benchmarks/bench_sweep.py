"""Benchmark of the sweep machinery: N runs on a 2-worker Dask cluster vs one after another.

    python benchmarks/bench_sweep.py                 # 8 walks of 5 s (task 'walk')
    python benchmarks/bench_sweep.py --task cell     # 8 RG cells of 30 s
    python benchmarks/bench_sweep.py --task cell --batch-vs-single --runs 208 --repeat 2

``--batch-vs-single`` times instead the same cell sweep on the same 2-worker
cluster settings run one run per task (``batch = 1``) and in chunks (the
default plan, :mod:`mlmp_brian.sweep_batch`), alternating, and prints the wall
times, their ratio (median over repeats) and whether every run's metrics agree
(to 1e-9).

Both sides run the same runs through the same task code
(:func:`mlmp_brian.tasks.run_task`): the sequential side in this process, one
after another; the sweep side through ``run_sweep`` on an embedded local
cluster (cluster start-up, scheduling, per-run records and the aggregation
included).  A walk runs in-process (``mlmp_brian.experiments.walk.run_walk``)
on both sides, as the sweep's workers run it.  Printed: both wall times, the speed-up, and the batch
overhead per run, ``(workers * T_sweep - T_sequential) / N`` core-seconds: what
the machinery costs on top of the work itself.

The Brian2 code is compiled before timing (one untimed run here; the workers'
cache is warm after any earlier run of the host, else the first
run of each worker compiles and the overhead says so).
"""
import argparse
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

from mlmp_brian.sweep import load_sweep, run_sweep
from mlmp_brian.tasks import run_task


def sweep_text(task, runs, duration):
    if task == "walk":
        forces = ", ".join(str(2.0 * i) for i in range(runs))
        return f"""
[sweep]
name = "bench_walk"
task = "walk"
metrics = ["distance_m", {{ name = "survived", from = "fell", invert = true }}]
[base]
scenario = "flat"
duration = {duration}
[vary.grid]
"push.force" = [{forces}]      # N, a small push at t = 3 s: eight different walks
"push.time" = [3.0]
"""
    sigmas = ", ".join(f"{3.0 + 0.25 * i:.2f}" for i in range(runs))
    return f"""
[sweep]
name = "bench_cell"
task = "cell"
metrics = ["period_s", "amplitude"]
[base]
duration = {duration}
[vary.grid]
sigma_s = [{sigmas}]
"""


def cell_map_text(runs, duration, batch):
    """A row of the Fig. 5 map: ``runs`` cells over sigma_s in [0, 10], the map's kick."""
    return f"""
[sweep]
name = "bench_batch"
task = "cell"
metrics = ["period_s", "amplitude", "final_V"]
{"" if batch is None else f"batch = {batch}"}
[base]
duration = {duration}
pulses = ["1.0:1.08:1.0"]
params = {{ tau_m = "0.1 second", tau_s = "2 second" }}
[vary.grid]
sigma_s = {{ start = 0.0, stop = 10.0, num = {runs} }}
"""


def batch_vs_single(args, duration, work):
    """Alternate the sweep with ``batch = 1`` and batched; print times, ratio, agreement."""
    import statistics
    sweeps = {}
    for label, batch in (("single", 1), ("batched", None)):
        path = work / f"{label}.toml"
        path.write_text(cell_map_text(args.runs, duration, batch), encoding="utf-8")
        sweeps[label] = load_sweep(path)
    times = {"single": [], "batched": []}
    metrics = {}
    for rep in range(args.repeat):
        for label, sweep in sweeps.items():
            out = work / f"{label}-{rep}"
            t0 = time.perf_counter()
            stats = run_sweep(sweep, out, workers=args.workers, cache_root=args.cache_dir,
                              progress=False, log=lambda m: print("  " + m, file=sys.stderr))
            times[label].append(time.perf_counter() - t0)
            assert stats["done"] == args.runs, stats
            metrics[label] = {r.name: json.loads((out / "runs" / r.name / "result.json")
                                                 .read_text())["metrics"] for r in sweep.runs}
    worst = max(0.0 if a == b else abs(a - b) if None not in (a, b) else math.inf
                for name, m in metrics["single"].items() for k, a in m.items()
                for b in [metrics["batched"][name][k]])
    print(f"cell sweep, {args.runs} runs of {duration:g} s model time, {args.workers} workers, "
          f"{args.repeat} repeats (alternating)")
    for label, ts in times.items():
        print(f"{label:8s}: " + ", ".join(f"{t:.2f}" for t in ts) + " s")
    ratios = [b / s for s, b in zip(times["single"], times["batched"])]
    print("ratio batched/single: " + ", ".join(f"{r:.3f}" for r in ratios)
          + f"  (median {statistics.median(ratios):.3f})")
    print(f"largest metric difference batched vs single: {worst:.3g} (goal <= 1e-9)")


def parser():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", choices=("walk", "cell"), default="walk")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=None,
                    help="model time per run in s (default 5 for walk, 30 for cell)")
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--batch-vs-single", action="store_true",
                    help="cell task: time batch = 1 against the batched plan")
    ap.add_argument("--repeat", type=int, default=1, help="repeats of --batch-vs-single")
    return ap


def main(argv=None):
    ap = parser()
    args = ap.parse_args(argv)
    duration = args.duration or (5.0 if args.task == "walk" else 30.0)
    work = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        if args.batch_vs_single:
            if args.task != "cell":
                ap.error("--batch-vs-single times the cell task (--task cell)")
            return batch_vs_single(args, duration, work)
        path = work / "bench.toml"
        path.write_text(sweep_text(args.task, args.runs, duration), encoding="utf-8")
        sweep = load_sweep(path)
        assert len(sweep.runs) == args.runs

        warm = work / "warm"
        warm.mkdir()
        run_task(sweep.task, sweep.base, sweep.runs[0].params, 0, warm)   # compile, untimed

        seq_dir = work / "sequential"
        t0 = time.perf_counter()
        seq = []
        for r in sweep.runs:
            d = seq_dir / r.name
            d.mkdir(parents=True)
            t1 = time.perf_counter()
            run_task(sweep.task, sweep.base, r.params, r.seed, d)
            seq.append(time.perf_counter() - t1)
        t_seq = time.perf_counter() - t0

        out = work / "sweep"
        t0 = time.perf_counter()
        stats = run_sweep(sweep, out, workers=args.workers, cache_root=args.cache_dir,
                          progress=False, log=lambda m: print("  " + m, file=sys.stderr))
        t_sweep = time.perf_counter() - t0
        inside = [json.loads((out / "runs" / r.name / "result.json").read_text())["elapsed_s"]
                  for r in sweep.runs]
        if stats["done"] != args.runs:
            print(f"warning: {stats['failed']} runs failed", file=sys.stderr)

        n = args.runs
        print(f"task {args.task}, {n} runs of {duration:g} s model time, "
              f"{args.workers} workers")
        print(f"sequential, one process : {t_seq:8.2f} s  ({t_seq / n:.2f} s per run, "
              f"min {min(seq):.2f} max {max(seq):.2f})")
        print(f"sweep on Dask           : {t_sweep:8.2f} s  (runs took {sum(inside) / n:.2f} s "
              "each inside the workers)")
        print(f"speed-up                : {t_seq / t_sweep:8.2f}  (ideal {args.workers})")
        print(f"batch overhead per run  : {(args.workers * t_sweep - t_seq) / n:8.2f} "
              "core-s  ((workers x T_sweep - T_seq) / N)")
        print(f"  of which inside a run : {(sum(inside) - t_seq) / n:8.2f} s  (first-run "
              "imports/compiles in the workers, records)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
