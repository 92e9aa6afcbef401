"""The Optuna study: its sampler and storage, one generation at a time, resumable.

:func:`run_study` asks a whole generation (``population`` trials) at once,
submits all their walks to Dask through the sweep machinery
(:func:`mlmp_brian.sweep_run.submit_runs`: per-run folders
``DIR/runs/trial-NNNN/WALK-seed=S/``, failure records) and tells each trial as
soon as its walks are in.  The study lives in a database (SQLite ``DIR/study.db``
unless another Optuna storage URL is given); a rerun continues it: a trial left
RUNNING by a killed or interrupted process is completed from its finished walks
(only the missing walks run) and told with the same number.
"""
import json
import warnings
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.tune.objective import WALK_METRICS, trial_values

#: the trial's user attributes written by the tuner
ATTR_GENERATION = "generation"
ATTR_REASON = "reason"
ATTR_INFEASIBLE = "infeasible"
ATTR_WALKS = "walk_scores"


def default_storage(out):
    """``sqlite:///DIR/study.db`` (an absolute path)."""
    return f"sqlite:///{(Path(out) / 'study.db').resolve()}"


def distributions(tune):
    """The Optuna distribution of each searched key."""
    from optuna.distributions import FloatDistribution
    return {p.key: FloatDistribution(p.low, p.high, log=p.log) for p in tune.parameters}


def make_sampler(tune, x0):
    """The sampler the tune file names, seeded with ``[tune] seed``.

    CMA-ES gets ``popsize = population``, ``x0`` and the search space up front
    (Optuna's CmaEsSampler otherwise learns it from finished trials, so that the
    first generation would be random), and no random start-up trials.
    """
    import optuna
    if tune.sampler == "cmaes":
        space = distributions(tune)

        class KnownSpaceCmaEs(optuna.samplers.CmaEsSampler):
            def infer_relative_search_space(self, study, trial):
                return dict(space)

        with warnings.catch_warnings():   # x0 is deprecated in Optuna 4.9, kept until 6
            warnings.simplefilter("ignore", FutureWarning)
            return KnownSpaceCmaEs(x0=dict(x0), seed=tune.seed, popsize=tune.population,
                                   n_startup_trials=0)
    if tune.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=tune.population, seed=tune.seed)
    if tune.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=tune.seed)
    return optuna.samplers.RandomSampler(seed=tune.seed)


def _search(tune):
    return {"sampler": tune.sampler, "directions": tune.score.directions,
            "parameters": {p.key: [p.low, p.high, p.log] for p in tune.parameters}}


def open_study(tune, storage, x0):
    """Create the study, or load the one of the same name (a rerun continues it).

    Raises
    ------
    InputError
        The stored study searches other parameters, bounds or directions.
    """
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        study = optuna.create_study(study_name=tune.name, storage=storage,
                                    load_if_exists=True, directions=tune.score.directions,
                                    sampler=make_sampler(tune, x0))
    except Exception as exc:   # a bad URL, a missing driver, a database that refuses
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise InputError(f"cannot open the study in {storage}: {type(exc).__name__}: "
                         f"{first}", "--storage") from None
    stored = study.user_attrs.get("search")
    if stored is None:
        study.set_user_attr("search", _search(tune))
        study.set_user_attr("x0", dict(x0))
    elif json.loads(json.dumps(_search(tune))) != stored:
        raise InputError(f"the study {tune.name!r} in {storage} searches something else "
                         f"({json.dumps(stored)}); use another --out or --storage", "--storage")
    return study


def trial_folder(number):
    """The folder of a trial's walks, under DIR: ``runs/trial-NNNN``."""
    return f"runs/trial-{number:04d}"


def recorded_metrics(tune):
    """The summary fields kept in each walk's record (and trials.parquet)."""
    return list(dict.fromkeys(list(WALK_METRICS) + tune.score.metrics()))


def walk_jobs(tune, expanded, trial, out, retries, cache_root):
    """The :func:`~mlmp_brian.sweep_run.execute_run` jobs of one trial's walks."""
    metrics = [[m, m, False] for m in recorded_metrics(tune)]
    jobs = []
    for walk in tune.walks:
        net = walk.base["network"]
        params = {k: float(trial.params[p.key]) for p in tune.parameters
                  for k in expanded[p.key][net]}
        for seed in walk.seeds:
            jobs.append({"out": str(Path(out).resolve()), "folder": trial_folder(trial.number),
                         "name": walk.run_name(seed), "task": "walk", "base": walk.base,
                         "params": params, "seed": int(seed), "metrics": metrics,
                         "isolation": tune.isolation, "timeout_s": tune.timeout_s,
                         "retries": int(retries), "cache_root": cache_root,
                         "trial": trial.number, "duration": walk.duration})
    return jobs


def _states():
    from optuna.trial import TrialState
    return TrialState


def next_batch(study, tune, budget):
    """The trials to run now: those left RUNNING by an earlier process (alone, so that
    their sampler generation completes before the next is asked), else a new generation
    of ``population`` trials (asked now), within ``budget``."""
    TrialState = _states()
    trials = study.get_trials(deepcopy=False)
    running = [t for t in trials if t.state == TrialState.RUNNING]
    for t in [t for t in running if set(t.params) != set(tune.keys)]:
        # killed between creating the trial and storing its parameters: nothing to resume
        study._storage.set_trial_user_attr(t._trial_id, ATTR_REASON, "interrupted before "
                                           "its parameters were stored")
        study.tell(t.number, state=TrialState.FAIL, skip_if_finished=True)
        running.remove(t)
        trials = study.get_trials(deepcopy=False)
    if running:
        return running
    ended = sum(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in trials)
    n_new = min(tune.population, budget - ended)
    generation = 1 + max([t.user_attrs.get(ATTR_GENERATION, -1) for t in trials], default=-1)
    dists = distributions(tune)
    new = []
    for _ in range(max(0, n_new)):
        trial = study.ask(fixed_distributions=dists)
        trial.set_user_attr(ATTR_GENERATION, generation)
        new.append(study._storage.get_trial(trial._trial_id))
    return running + new


def tell(study, trial, records, tune):
    """Score a trial from its walks' records and tell the study; returns the outcome."""
    durations = {name: rec["duration"] for name, rec in records.items()}
    outcome = trial_values({n: r["record"] for n, r in records.items()}, tune.score, durations)
    storage = study._storage
    storage.set_trial_user_attr(trial._trial_id, ATTR_REASON, outcome["reason"])
    storage.set_trial_user_attr(trial._trial_id, ATTR_INFEASIBLE, outcome["infeasible"])
    storage.set_trial_user_attr(trial._trial_id, ATTR_WALKS, outcome["walks"])
    if outcome["state"] == "FAIL":
        study.tell(trial.number, state=_states().FAIL, skip_if_finished=True)
    else:
        values = outcome["values"]
        study.tell(trial.number, values[0] if len(values) == 1 else values,
                   skip_if_finished=True)
    return outcome


def run_generation(client, study, tune, batch, jobs_of, on_told):
    """Run every walk of ``batch`` at once; tell each trial when its walks are in."""
    from distributed import as_completed

    from mlmp_brian.sweep_run import result_of, submit_runs
    jobs = [job for trial in batch for job in jobs_of(trial)]
    pending = {t.number: {j["name"] for j in jobs if j["trial"] == t.number} for t in batch}
    by_number = {t.number: t for t in batch}
    records = {t.number: {} for t in batch}
    futures = submit_runs(client, jobs)
    for future in as_completed(futures):
        job = futures[future]
        rec = result_of(future, job, job["retries"])
        n = job["trial"]
        records[n][job["name"]] = {"record": rec, "duration": job["duration"]}
        pending[n].discard(job["name"])
        if not pending[n]:
            on_told(by_number[n], tell(study, by_number[n], records[n], tune))
