"""``mlmp sweep``: run a sweep file on Dask, resumable, and aggregate its results."""
import argparse

_EPILOG = """\
examples:
  mlmp sweep networks/sweeps/fig5_map.toml --out out/fig5        # local, one worker per core
  mlmp sweep push_robustness --out out/push --workers 2            # a shipped sweep by name
  mlmp sweep slope.toml --out /shared/slope --scheduler tcp://head:8786

Each run writes DIR/runs/NAME/ (result.json, the task's summary.json and its
recording), NAME made of its parameters and seed; running the same command
again skips finished runs.  A run that crashes (or kills its worker) is recorded
as failed with the reason.  At the end DIR/results.parquet holds one row per run
and DIR/*.png the heat maps and curves.  On an existing cluster DIR must be on a
file system that the workers share.  The last line on stdout is a JSON summary.
"""


def register(sub):
    p = sub.add_parser("sweep", help="run a sweep file (parameters x seeds) on Dask",
                       description="Run every run of a sweep file on a Dask cluster, skip the "
                                   "ones already finished, and write results.parquet and plots.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="sweep file (TOML) or name of a shipped sweep")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (required unless --check)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use an existing Dask scheduler (tcp://host:8786) instead")
    p.add_argument("--retries", type=int, default=1, metavar="K",
                   help="extra attempts of a run whose process or worker died (default 1)")
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the runs recorded as failed by an earlier sweep")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="compile the workers' Brian2 code into DIR/HOST, one cache per "
                        "host (default: the host's usual cache, shared with mlmp walk)")
    p.add_argument("--check", action="store_true",
                   help="only validate the file and print the number of runs")
    p.set_defaults(func=run)


def run(args):
    import sys
    from mlmp_brian.errors import InputError
    from mlmp_brian.provenance import dumps_line
    from mlmp_brian.sweep import load_sweep, run_sweep
    if args.workers is not None and args.workers < 1:
        raise InputError("expected at least one worker", "--workers")
    if args.retries < 0:
        raise InputError("expected K >= 0", "--retries")
    if args.workers is not None and args.scheduler:
        raise InputError("--workers sizes the local cluster; not with --scheduler", "--workers")
    if args.out is None and not args.check:
        raise InputError("expected an output folder (--out DIR; only --check runs without)",
                         "--out")
    sweep = load_sweep(args.file)
    if args.check:
        print(dumps_line({"sweep": sweep.name, "task": sweep.task, "runs": len(sweep.runs),
                          "parameters": sweep.keys}))
        return 0

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    stats = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                      retries=args.retries, retry_failed=args.retry_failed,
                      cache_root=args.cache_dir, log=log)
    print(dumps_line(stats))
    return 0 if stats["missing"] == 0 else 1
