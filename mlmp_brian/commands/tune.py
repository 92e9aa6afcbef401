"""``mlmp tune``: search a circuit's values (Optuna) with walks on Dask, resumable."""
import argparse

_EPILOG = """\
examples:
  mlmp tune networks/tunes/example.toml --out /tmp/ex --workers 2   # a few minutes
  mlmp tune example --out /tmp/ex --workers 2 --trials 24           # continue, larger budget
  mlmp tune big.toml --out /shared/big --scheduler tcp://head:8786 \\
      --storage postgresql://user@db/tune
  mlmp tune big.toml --check                                        # validate only

Each generation (population trials) is asked at once and all its walks run on
Dask at the same time; each walk writes DIR/runs/trial-NNNN/WALK-seed=S/
(result.json, summary.json, recording).  The study lives in DIR/study.db
(SQLite) unless --storage; running the same command again continues it:
finished trials and walks are kept, a trial left running by a killed process
is completed from its finished walks.  At the end: DIR/best.toml (a network
file extending the base with the best values), DIR/trials.parquet,
DIR/convergence.png, DIR/importance.png, DIR/tune.json (provenance).  The last
line on stdout is a JSON summary.  File format: docs/tuning.md.
"""


def register(sub):
    p = sub.add_parser("tune", help="search a circuit's values with Optuna (CMA-ES, NSGA-II), "
                                    "walks on Dask, resumable",
                       description="Run (or continue) the search of a tune file: Optuna asks a "
                                   "generation of trials, their walks run on Dask, and the best "
                                   "values are written as a network file.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE", help="tune file (TOML) or name of a shipped one "
                                                "(networks/tunes/NAME.toml)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (required unless --check)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use an existing Dask scheduler (tcp://host:8786) instead")
    p.add_argument("--storage", default=None, metavar="URL",
                   help="Optuna storage URL (default sqlite:///DIR/study.db)")
    p.add_argument("--trials", type=int, default=None, metavar="N",
                   help="the budget, trials in all (default the file's [tune] trials); a "
                        "larger N continues a finished study")
    p.add_argument("--retries", type=int, default=1, metavar="K",
                   help="extra attempts of a walk whose worker died (default 1)")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="compile the workers' Brian2 code into DIR/HOST, one cache per "
                        "host (default: the host's usual cache, shared with mlmp walk)")
    p.add_argument("--check", action="store_true",
                   help="only validate the file (keys, bounds, --set keys, metrics); runs "
                        "nothing, creates nothing")
    p.set_defaults(func=run)


def _command(args):
    """The command as typed (for best.toml's header), else rebuilt from the options."""
    import shlex
    import sys
    argv = sys.argv[1:]
    if "tune" in argv and args.file in argv:
        return "mlmp " + shlex.join(argv[argv.index("tune"):])
    extra = [f"--{k.replace('_', '-')}={v}" for k, v in vars(args).items()
             if k in ("workers", "scheduler", "storage", "trials") and v is not None]
    return shlex.join(["mlmp", "tune", args.file, "--out", args.out] + extra)


def run(args):
    import sys
    from mlmp_brian.errors import InputError
    from mlmp_brian.provenance import dumps_line
    from mlmp_brian.tune import check_tune, initial_point, load_tune, run_tune
    if args.workers is not None and args.workers < 1:
        raise InputError("expected at least one worker", "--workers")
    if args.workers is not None and args.scheduler:
        raise InputError("--workers sizes the local cluster; not with --scheduler", "--workers")
    if args.trials is not None and args.trials < 1:
        raise InputError("expected N >= 1", "--trials")
    if args.retries < 0:
        raise InputError("expected K >= 0", "--retries")
    if args.out is None and not args.check:
        raise InputError("expected an output folder (--out DIR; only --check runs without)",
                         "--out")
    tune = load_tune(args.file)
    if args.check:
        expanded = check_tune(tune)
        x0, where = initial_point(tune)
        print(dumps_line({"tune": tune.name, "sampler": tune.sampler,
                          "trials": args.trials or tune.trials, "population": tune.population,
                          "walks_per_trial": sum(len(w.seeds) for w in tune.walks),
                          "parameters": {k: sorted({x for v in e.values() for x in v})
                                         for k, e in expanded.items()},
                          "x0": x0, "x0_from": where}))
        return 0

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    command = _command(args)
    result = run_tune(tune, args.out, workers=args.workers, scheduler=args.scheduler,
                      storage=args.storage, trials=args.trials, retries=args.retries,
                      cache_root=args.cache_dir, command=command, log=log)
    print(dumps_line(result))
    return 0 if result["complete"] > 0 else 1
