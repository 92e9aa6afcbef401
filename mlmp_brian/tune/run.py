"""The driver of ``mlmp tune``: check, run the study generation by generation, write.

:func:`run_tune` checks the tune file against its circuits before anything is
created, opens (or continues) the study, runs generations until the budget of
trials is spent, and writes ``best.toml``, ``trials.parquet``, the plots and
``tune.json``.  Ctrl-C or a killed process loses no finished trial: told trials
are in the database, finished walks in their folders; the next run completes
the trials left RUNNING from those walks.
"""
import time
from pathlib import Path

from mlmp_brian.tune import outputs
from mlmp_brian.tune.check import check_tune, initial_point
from mlmp_brian.tune.study import (default_storage, next_batch, open_study, run_generation,
                                   walk_jobs)


def _progress_text(study, tune):
    from optuna.trial import TrialState
    trials = study.get_trials(deepcopy=False)
    ok = [t for t in trials
          if t.state == TrialState.COMPLETE and not t.user_attrs.get("infeasible")]
    maximize = tune.score.objectives[0].direction == "maximize"
    best = (max if maximize else min)((t.values[0] for t in ok), default=None)
    return {"best": "none" if best is None else f"{best:.4g}",
            "failed": sum(t.state == TrialState.FAIL for t in trials)}


def _loop(client, study, tune, expanded, out, budget, retries, cache_root, shown):
    """Generations until ``budget`` trials have ended; returns the trials run here."""
    told = []

    def on_told(trial, outcome):
        told.append(trial.number)
        shown.update(1)
        shown.set_postfix(**_progress_text(study, tune))

    def jobs_of(trial):
        return walk_jobs(tune, expanded, trial, out, retries, cache_root)

    while True:
        batch = next_batch(study, tune, budget)
        if not batch:
            return told
        run_generation(client, study, tune, batch, jobs_of, on_told)


def _optimiser_versions():
    from importlib import metadata
    out = {}
    for name in ("optuna", "cmaes", "sqlalchemy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def write_outputs(study, tune, out, command):
    """``trials.parquet``, ``convergence.png``, ``importance.png``, ``best.toml``; returns
    (frame, paths)."""
    from mlmp_brian.tune.best_file import write_best
    from mlmp_brian.tune.keys import set_keys
    from mlmp_brian.network import load_network
    frame = outputs.trials_frame(study, tune, out)
    paths = {"study": study._storage.url if hasattr(study._storage, "url") else None,
             "trials": outputs.write_parquet(frame, out / "trials.parquet")}
    row = outputs.best_row(frame, tune)
    if row is not None:
        spec = load_network(tune.base)
        values = {k: float(row[f"param.{p.key}"]) for p in tune.parameters
                  for k in set_keys(spec, p.key)}
        col = "score" if "score" in frame else tune.score.objectives[0].name
        paths["best"] = write_best(out / "best.toml", tune.base, values,
                                   outputs.best_header(tune, command, row, col),
                                   name=f"{tune.name}-best")
    # the plots last: the table and best.toml are written whatever a plot does
    paths["convergence"] = outputs.plot_convergence(frame, tune, out / "convergence.png")
    paths["importance"] = outputs.plot_importance(study, tune, out / "importance.png")
    return frame, {k: v for k, v in paths.items() if v is not None}


def run_tune(tune, out, workers=None, scheduler=None, storage=None, trials=None, retries=1,
             cache_root=None, progress=None, command="mlmp tune", log=print):
    """Run (or continue) the study of ``tune`` into ``out``.

    Parameters
    ----------
    tune : Tune
        A loaded tune file (:func:`mlmp_brian.tune.load_tune`).
    out : str or Path
        The output folder (``study.db``, ``runs/``, the results).
    workers, scheduler : optional
        The local cluster's worker count, or the address of a Dask scheduler.
    storage : str, optional
        An Optuna storage URL (default ``sqlite:///OUT/study.db``).
    trials : int, optional
        The budget, trials in all (default the file's ``[tune] trials``).
    progress : bool, optional
        None: a bar unless :func:`mlmp_brian.progress.quiet`.

    Returns
    -------
    dict
        The JSON summary (best score and parameters, trial counts, paths).
    """
    from mlmp_brian.progress import bar
    from mlmp_brian.provenance import output_folder, provenance
    from mlmp_brian.sweep_run import dask_client, prepare_workers
    expanded = check_tune(tune)        # before anything is created
    x0, x0_from = initial_point(tune)
    out = Path(output_folder(out)).resolve()
    budget = int(trials or tune.trials)
    url = storage or default_storage(out)
    study = open_study(tune, url, x0)
    cache_root = None if cache_root is None else str(cache_root)
    t0 = time.perf_counter()
    done_before = sum(t.state.name in ("COMPLETE", "FAIL") for t in study.get_trials())
    walks = sum(len(w.seeds) for w in tune.walks)
    log(f"tune {tune.name}: {tune.sampler}, {budget} trials of {walks} walks, {done_before} "
        f"finished before; study {url}")
    told = []
    try:
        if done_before < budget:
            with dask_client(workers, scheduler, retries) as client, \
                    bar(budget, desc=f"tune {tune.name}", unit="trial", enabled=progress,
                        initial=min(done_before, budget)) as shown:
                prepare_workers(client)
                told = _loop(client, study, tune, expanded, out, budget, retries, cache_root,
                             shown)
    finally:
        frame, paths = write_outputs(study, tune, out, command)
        result = outputs.summary(study, tune, frame, out, paths)
        result.update(told_here=len(told), elapsed_s=round(time.perf_counter() - t0, 2),
                      budget=budget)
        outputs.write_json_file(out / "tune.json", dict(
            result, tune_file=str(Path(tune.path).resolve()), tune_text=tune.text,
            command=command, storage=url, x0=x0, x0_from=x0_from,
            provenance=provenance(seed=tune.seed, parameters=result["best_params"],
                                  sampler=tune.sampler, population=tune.population,
                                  optimiser=_optimiser_versions())))
    return result

