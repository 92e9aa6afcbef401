"""Running a sweep on Dask: one run per task, resumable, failures recorded.

:func:`execute_run` runs one job on a worker, into ``runs/.tmp-*``, and renames
the folder to ``runs/NAME`` once its ``result.json`` is complete (failed runs
included), so that an interrupted sweep resumes where it stopped.  A run
executes in the Dask worker itself (isolation ``worker``: a crash costs the
worker, which Dask restarts, and the run is recorded as failed) or in a fresh
``python -m mlmp_brian.tasks`` child (isolation ``process``: a crash or a
timeout costs one run).  Runs that can share one Brian2 network go to a worker
in chunks instead (:mod:`mlmp_brian.sweep_batch`), each run still published into
its own folder.  :func:`run_sweep` is the driver.
"""
import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.sweep_file import Metric, has_path
from mlmp_brian.tasks import child_failure, get_task

_RESULT = "result.json"


def _die_with_parent():
    """In a child process: get SIGKILL when the worker that started it dies (Linux)."""
    try:
        import ctypes
        import signal
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover - distributed is a dependency
    _WorkerPlugin = object


class PrepareWorker(_WorkerPlugin):
    """Worker plugin: import Brian2 in the worker's main thread.

    Brian2 installs a SIGINT handler on import, which Python allows only in the
    main thread; the runs themselves execute in the worker's task thread.
    """

    name = "mlmp-prepare"

    def setup(self, worker):
        import brian2  # noqa: F401

    def teardown(self, worker):
        pass


def _worker_label():
    try:
        from distributed import get_worker
        name = get_worker().name
    except (ImportError, ValueError):
        name = f"pid{os.getpid()}"
    return f"{socket.gethostname()}-w{name}"


def finished(out, name, folder="runs"):
    """The stored record of a finished run in ``out/folder/name``, or None."""
    path = Path(out) / folder / name / _RESULT
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def _publish(tmp, final):
    """Rename a finished run folder into place; the first complete one wins."""
    try:
        os.rename(tmp, final)
    except OSError:
        if (Path(final) / _RESULT).is_file():   # another attempt finished first
            shutil.rmtree(tmp, ignore_errors=True)
            return
        shutil.rmtree(final, ignore_errors=True)   # an incomplete leftover
        os.rename(tmp, final)


def record_failure(out, name, params, seed, reason, attempts=0, folder="runs"):
    """Write the record of a run that never reported back (its worker died)."""
    from mlmp_brian.provenance import write_json
    runs = Path(out) / folder
    tmp = runs / f".tmp-{name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    record = {"name": name, "status": "failed", "reason": reason, "seed": seed,
              "parameters": params, "metrics": {}, "elapsed_s": None, "attempts": attempts,
              "worker": None}
    write_json(tmp / _RESULT, record)
    _publish(tmp, runs / name)
    return record


def _in_child(job, tmp, cache):
    """One attempt in a fresh ``python -m mlmp_brian.tasks`` process: (status, reason,
    summary).  A timeout or a crash of the child costs this run only."""
    spec_path = tmp / "run.json"
    spec_path.write_text(json.dumps({k: job[k] for k in ("task", "base", "params", "seed")}
                                    | {"run_dir": str(tmp)}, default=str), encoding="utf-8")
    env = dict(os.environ) if cache is None else dict(os.environ, MLMP_BRIAN_CACHE=str(cache))
    try:
        with open(tmp / "stderr.txt", "w", encoding="utf-8") as err:
            proc = subprocess.run([sys.executable, "-m", "mlmp_brian.tasks", str(spec_path)],
                                  stdout=subprocess.DEVNULL, stderr=err, env=env,
                                  preexec_fn=_die_with_parent, timeout=job["timeout_s"] or None)
    except subprocess.TimeoutExpired:
        return "failed", f"timeout after {job['timeout_s']} s", {}
    if proc.returncode:
        return "failed", child_failure(proc.returncode,
                                       (tmp / "stderr.txt").read_text(encoding="utf-8")), {}
    return "done", None, json.loads((tmp / "summary.json").read_text(encoding="utf-8"))


def _in_worker(job, tmp, cache):
    """One attempt inside this worker process: (status, reason, summary)."""
    from mlmp_brian import engine
    from mlmp_brian.tasks import run_task
    engine.configure(cache_dir=None if cache is None else str(cache))
    try:
        return "done", None, run_task(job["task"], job["base"], job["params"], job["seed"], tmp,
                                      timeout_s=job["timeout_s"] or None)
    except Exception as exc:   # a failed run is a result, not a crash of the sweep
        return "failed", f"{type(exc).__name__}: {exc}", {}


def _record(job, status, reason, summary, attempts, elapsed, label, prov=None):
    """The ``result.json`` of a run: status, reason, metrics and provenance (``prov``:
    :func:`~mlmp_brian.provenance.provenance` made once for a chunk of runs); and
    ``job["batch"]``, the chunk it ran in, if any."""
    from mlmp_brian.provenance import provenance
    prov = prov or provenance()
    metrics = [Metric(*m) for m in job["metrics"]]
    values = {}
    if status == "done":
        summary = summary if isinstance(summary, dict) else {}
        values = {m.name: m.value(summary) for m in metrics}
        missing = [m.field for m in metrics if values[m.name] is None
                   and not has_path(summary, m.field)]
        if missing:
            status, reason, values = "failed", f"summary has no field {missing[0]!r}", {}
    record = {"name": job["name"], "status": status, "reason": reason, "seed": job["seed"],
              "parameters": job["params"], "metrics": values,
              "elapsed_s": round(elapsed, 3), "attempts": attempts, "worker": label,
              "provenance": dict(prov, seed=job["seed"],
                                 parameters=dict(job["base"], **job["params"]),
                                 task=job["task"])}
    if job.get("batch"):
        record["batch"] = job["batch"]
    return record


def execute_run(job):
    """Run one job and store its record; never raises for a failed run.

    ``job`` holds ``out``, ``name``, ``task``, ``base``, ``params``, ``seed``,
    ``metrics`` (list of [name, field, invert]), ``isolation``, ``timeout_s``,
    ``retries`` and ``cache_root`` (:func:`worker_cache`); optionally ``folder`` (default ``runs``, the
    folder under ``out`` that holds the run folders).  The run writes into
    ``out/runs/.tmp-NAME-*`` and the folder is renamed to ``out/runs/NAME`` once
    its ``result.json`` is complete, failed runs included.
    """
    from mlmp_brian.provenance import write_json
    out = Path(job["out"])
    folder = job.get("folder", "runs")
    done = finished(out, job["name"], folder)
    if done is not None:
        return done
    label = _worker_label()
    cache = worker_cache(job["cache_root"])
    attempt = _in_child if job["isolation"] == "process" else _in_worker
    attempts = 0
    t0 = time.perf_counter()
    while True:
        attempts += 1
        tmp = out / folder / f".tmp-{job['name']}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir(parents=True)
        status, reason, summary = attempt(job, tmp, cache)
        if status == "done" or attempts > job["retries"] or "timeout" in (reason or ""):
            break
        shutil.rmtree(tmp, ignore_errors=True)
    record = _record(job, status, reason, summary, attempts, time.perf_counter() - t0, label)
    write_json(tmp / _RESULT, record)
    _publish(tmp, out / folder / job["name"])
    return record


def submit_runs(client, jobs):
    """Submit one :func:`execute_run` per job (dicts as it takes); returns {future: job}."""
    return {client.submit(execute_run, job, key=f"run-{job['name']}-{uuid.uuid4().hex[:6]}",
                          pure=False): job for job in jobs}


def result_of(future, job, retries=1):
    """The record of a finished future; a run whose worker died (or that never reported)
    is recorded as failed with the reason."""
    from distributed import KilledWorker
    args = (job["out"], job["name"], job["params"], job["seed"])
    folder = job.get("folder", "runs")
    try:
        return future.result()
    except KilledWorker as exc:
        return record_failure(*args, f"worker died running it ({exc})", retries + 1, folder)
    except Exception as exc:   # the run never reported: record why
        return record_failure(*args, f"{type(exc).__name__}: {exc}", folder=folder)


def prepare_workers(client):
    """Make every worker (restarted ones too) import Brian2 in its main thread: the runs
    and the compiler flags of their records need it."""
    client.register_plugin(PrepareWorker(), name=PrepareWorker.name)


# ---------------------------------------------------------------- the driver

def worker_cache(cache_root):
    """The Brian2 cache of a worker on this host: ``cache_root/HOST`` (one per host, as a
    shared file system's workers need), or None: the cache every other run of the host
    uses (Brian2's, or ``MLMP_BRIAN_CACHE``), so code a walk or another sweep compiled
    is not compiled again.  Workers of one host share it safely: Brian2 compiles each
    module under a file lock."""
    return None if cache_root is None else Path(cache_root) / socket.gethostname()


@contextlib.contextmanager
def dask_client(workers=None, scheduler=None, retries=1, timeout_s=5.0):
    """A Dask client: on ``scheduler`` if given, else on an embedded local cluster.

    The local cluster has ``workers`` single-threaded worker processes (default:
    one per core).  A scheduler that does not answer within ``timeout_s``
    raises :class:`InputError`.
    """
    import logging

    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else ""
            raise InputError(f"no Dask scheduler answers at {scheduler!r} "
                             f"({type(exc).__name__}: {first})", "--scheduler") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    # a worker that dies while running a run is retried on another `retries` times
    with dask.config.set({"distributed.scheduler.allowed-failures": int(retries)}):
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                          dashboard_address=":0", silence_logs=logging.CRITICAL) as cluster:
            with Client(cluster) as client:
                yield client


def dashboard(client):
    """The dashboard address, or why there is none."""
    services = client.scheduler_info().get("services", {})
    if "dashboard" in services:
        return client.dashboard_link
    return "none (the Dask dashboard needs bokeh>=3.1: pip install bokeh)"


def pending_runs(sweep, out, retry_failed=False):
    """The runs without a finished record (and the failed ones, if ``retry_failed``)."""
    todo = []
    for r in sweep.runs:
        rec = finished(out, r.name)
        if rec is None:
            todo.append(r)
        elif retry_failed and rec.get("status") != "done":
            shutil.rmtree(Path(out) / "runs" / r.name, ignore_errors=True)
            todo.append(r)
    return todo


def run_job(sweep, run, out, retries, cache_root):
    """The :func:`execute_run` job of one run of ``sweep``."""
    return {"out": str(Path(out).resolve()), "name": run.name, "task": sweep.task,
            "base": sweep.base, "params": run.params, "seed": run.seed,
            "metrics": [[m.name, m.field, m.invert] for m in sweep.metrics],
            "isolation": sweep.isolation, "timeout_s": sweep.timeout_s,
            "retries": int(retries), "cache_root": cache_root}


def _prepare_out(sweep, out):
    """The output folder with ``runs/``, a copy of the sweep file, no stale attempts."""
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    for stale in runs_dir.glob(".tmp-*"):   # attempts of an interrupted sweep
        shutil.rmtree(stale, ignore_errors=True)
    (out / "sweep.toml").write_text(sweep.text, encoding="utf-8")


def run_sweep(sweep, out, workers=None, scheduler=None, retries=1, retry_failed=False,
              cache_root=None, progress=None, log=print):
    """Run every unfinished run of ``sweep`` into ``out``; aggregate and plot.

    ``progress`` None shows a bar unless :func:`mlmp_brian.progress.quiet`.

    Returns
    -------
    dict
        ``total``, ``skipped`` (finished before), ``executed``, ``done``,
        ``failed``, ``missing`` (of all runs), ``elapsed_s``, ``table`` and ``plots``.
    """
    from mlmp_brian.sweep_batch import collect, submit_sweep
    from mlmp_brian.sweep_results import aggregate, plot_results
    out = Path(out)
    _prepare_out(sweep, out)
    todo = pending_runs(sweep, out, retry_failed)
    stats = {"total": len(sweep.runs), "skipped": len(sweep.runs) - len(todo), "executed": 0}
    t0 = time.perf_counter()
    log(f"sweep {sweep.name}: {len(sweep.runs)} runs, {stats['skipped']} finished before, "
        f"{len(todo)} to run")
    if todo:
        cache_root = None if cache_root is None else str(cache_root)
        with dask_client(workers, scheduler, retries) as client:
            log(f"dask: {len(client.scheduler_info().get('workers', {}))} workers, "
                f"dashboard: {dashboard(client)}")
            prepare_workers(client)
            futures = submit_sweep(client, sweep, todo, out, retries, cache_root, log)
            stats["executed"] = collect(client, futures, retries, progress)
    table = aggregate(sweep, out)
    for status in ("done", "failed", "missing"):
        stats[status] = int((table["status"] == status).sum())
    stats["elapsed_s"] = round(time.perf_counter() - t0, 2)
    stats["table"] = str(out / "results.parquet")
    stats["plots"] = [str(p) for p in plot_results(sweep, table, out)]
    return stats
