"""Batched sweeps: runs that share a circuit go to a worker in chunks, one network each.

:func:`plan` splits a sweep's pending runs into chunks: runs of one seed whose
swept names the task can give one cell or replica each
(:meth:`~mlmp_brian.tasks.CellTask.batchable`; :mod:`mlmp_brian.task_batch`), at
most ``[sweep] batch`` runs a chunk, and enough chunks to give every worker
several (resume and the end of the sweep stay granular).  The others stay
single runs (:func:`~mlmp_brian.sweep_run.execute_run`).

:func:`execute_chunk` is one Dask task: it simulates the chunk's runs as one
Brian2 network, then writes each run into ``runs/.tmp-NAME-*`` and renames it to
``runs/NAME`` with its ``result.json``, as a single run does, so a chunk that
stops half-way leaves whole runs.  A chunk that dies fails only its unfinished
runs, which the driver (:func:`collect`) then submits singly, today's path: a
Python exception comes back as the list to retry; a killed worker leaves the
chunk's marker folder ``runs/.tmp-chunk-*``, so the attempt Dask makes on
another worker sends its runs back at once instead of dying again (or Dask
gives up, ``KilledWorker``, and the driver retries what is unfinished).
"""
import math
import os
import shutil
import time
import uuid
from pathlib import Path

import numpy as np

from mlmp_brian.sweep_run import (_RESULT, _publish, _record, _worker_label, finished,
                                  result_of, run_job, submit_runs, worker_cache)
from mlmp_brian.tasks import get_task

#: the planner's chunks when the sweep file gives no ``batch``: at least
#: CHUNKS_PER_WORKER per worker and the same number for every worker, at most
#: AUTO_MAX runs each, and none below AUTO_MIN runs (a smaller sweep runs one run per
#: task, as without batching).  A chunk's network costs ~1-3 s of its own at 30 s of
#: model time (building the state updater, Brian2's per-step calls; measured on
#: fig5_map), so fewer, larger chunks are faster; two per worker still leave every
#: worker work and an interruption loses at most one chunk per worker.
CHUNKS_PER_WORKER = 2
AUTO_MAX = 256
AUTO_MIN = 8


def chunk_size(sweep, n_runs, n_workers):
    """The largest chunk for ``n_runs`` runs on ``n_workers`` workers: the sweep file's
    ``batch``, else the planner's (see :data:`CHUNKS_PER_WORKER`); 1: no chunks."""
    if sweep.batch is not None:
        return sweep.batch
    n_workers = max(n_workers, 1)
    chunks = max(CHUNKS_PER_WORKER * n_workers, math.ceil(n_runs / AUTO_MAX))
    size = math.ceil(n_runs / (math.ceil(chunks / n_workers) * n_workers))
    return size if size >= AUTO_MIN else 1


def plan(sweep, todo, n_workers):
    """Split the runs ``todo`` into chunks and single runs.

    Parameters
    ----------
    sweep : mlmp_brian.sweep_file.Sweep
    todo : list of Run
        The runs to execute.
    n_workers : int
        Workers of the cluster (the chunks' size: :func:`chunk_size`).

    Returns
    -------
    chunks : list of list of Run
        Runs of one seed and the same swept names, two or more each, of sizes that
        differ by at most one within a group.
    singles : list of Run
    """
    size = chunk_size(sweep, len(todo), n_workers)
    if size < 2 or len(todo) < 2 or not get_task(sweep.task).batchable(sweep.base,
                                                                       sweep.keys):
        return [], list(todo)
    groups = {}
    for r in todo:   # one seed per network: brian2.seed is set once per chunk
        groups.setdefault((r.seed, tuple(r.params)), []).append(r)
    chunks, singles = [], []
    for runs in groups.values():
        for part in np.array_split(np.arange(len(runs)), math.ceil(len(runs) / size)):
            if len(part) > 1:
                chunks.append([runs[i] for i in part])
            else:
                singles.extend(runs[i] for i in part)
    return chunks, singles


def _write_run(job, k, write, share, prov, label, batch):
    """Write run ``k`` of a simulated chunk into its tmp folder, then publish it."""
    from mlmp_brian.provenance import write_json
    runs = Path(job["out"]) / "runs"
    tmp = runs / f".tmp-{job['name']}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    t0 = time.perf_counter()
    try:
        summary = write(k, tmp)
        write_json(tmp / "summary.json", summary)
        record = _record(dict(job, batch=dict(batch, index=k)), "done", None, summary, 1,
                         share + time.perf_counter() - t0, label, prov)
        write_json(tmp / _RESULT, record)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _publish(tmp, runs / job["name"])
    return record


def execute_chunk(chunk):
    """Run one chunk on a worker; never raises for a failed run.

    ``chunk`` holds ``id`` and ``jobs``: the :func:`~mlmp_brian.sweep_run.execute_run`
    jobs of its runs (one task, base and seed).  Each run's ``result.json`` records
    ``batch``: the chunk's ``id``, ``size``, the run's ``index`` and ``simulate_s``
    (the chunk's simulation, s); its ``elapsed_s`` is its share of the simulation
    plus its own outputs.

    Returns
    -------
    dict
        ``records`` (of the finished runs), ``retry`` (names of the runs to run
        singly) and ``reason`` (why, or None).
    """
    from mlmp_brian import engine
    from mlmp_brian.provenance import provenance
    first = chunk["jobs"][0]
    records = [rec for j in chunk["jobs"] if (rec := finished(j["out"], j["name"]))]
    jobs = [j for j in chunk["jobs"] if finished(j["out"], j["name"]) is None]
    marker = Path(first["out"]) / "runs" / f".tmp-{chunk['id']}"
    try:
        marker.mkdir()
    except FileExistsError:   # an earlier attempt died with its worker
        return {"records": records, "retry": [j["name"] for j in jobs],
                "reason": "the chunk's worker died running it"}
    (marker / "worker.pid").write_text(str(os.getpid()), encoding="utf-8")
    label = _worker_label()
    cache = worker_cache(first["cache_root"])
    engine.configure(cache_dir=None if cache is None else str(cache))
    done = len(records)
    try:
        if jobs:
            t0 = time.perf_counter()
            write = get_task(first["task"]).run_batch(first["base"],
                                                      [j["params"] for j in jobs],
                                                      first["seed"])
            simulated = time.perf_counter() - t0
            batch = {"chunk": chunk["id"], "size": len(jobs), "simulate_s": round(simulated, 3)}
            prov = provenance()   # versions and compiler flags: once for the chunk
            for k, job in enumerate(jobs):
                records.append(_write_run(job, k, write, simulated / len(jobs), prov, label,
                                          batch))
    except Exception as exc:   # a failed chunk is a list of runs to retry, not a crash
        return {"records": records, "retry": [j["name"] for j in jobs[len(records) - done:]],
                "reason": f"{type(exc).__name__}: {exc}"}
    finally:
        shutil.rmtree(marker, ignore_errors=True)
    return {"records": records, "retry": [], "reason": None}


def submit_sweep(client, sweep, todo, out, retries, cache_root, log=print):
    """Submit the chunks (:func:`execute_chunk`) and the single runs
    (:func:`~mlmp_brian.sweep_run.execute_run`) of the runs ``todo``.

    Returns
    -------
    dict
        future -> ``("chunk", chunk)`` or ``("run", job)``.
    """
    n_workers = len(client.scheduler_info().get("workers", {})) or 1
    chunks, singles = plan(sweep, todo, n_workers)
    if chunks:
        log(f"batched: {len(chunks)} chunks of {min(map(len, chunks))}-"
            f"{max(map(len, chunks))} runs, {len(singles)} single runs")
    futures = {}
    for runs in chunks:   # the large tasks first
        chunk = {"id": f"chunk-{uuid.uuid4().hex[:10]}",
                 "jobs": [run_job(sweep, r, out, retries, cache_root) for r in runs]}
        futures[client.submit(execute_chunk, chunk, key=chunk["id"], pure=False)] = \
            ("chunk", chunk)
    jobs = [run_job(sweep, r, out, retries, cache_root) for r in singles]
    futures.update({f: ("run", job) for f, job in submit_runs(client, jobs).items()})
    return futures


def _chunk_outcome(future, chunk):
    """(records, jobs to run singly) of a finished chunk future."""
    try:
        res = future.result()
        records, names, reason = res["records"], set(res["retry"]), res["reason"]
    except Exception as exc:   # KilledWorker, or the chunk never reported: what is left
        records = [rec for j in chunk["jobs"] if (rec := finished(j["out"], j["name"]))]
        names = {j["name"] for j in chunk["jobs"]} - {r["name"] for r in records}
        reason = f"{type(exc).__name__}: {exc}"
    retry = [dict(j, batch={"chunk": chunk["id"], "size": 1, "retried_singly": reason})
             for j in chunk["jobs"] if j["name"] in names]
    return records, retry


def collect(client, futures, retries, progress):
    """Wait for every chunk and run; submit singly the runs of a chunk that died; a run
    whose worker died is recorded as failed.  Returns the number of runs that came back.
    """
    from distributed import as_completed

    from mlmp_brian.progress import bar
    total = sum(len(item["jobs"]) if kind == "chunk" else 1 for kind, item in futures.values())
    futures = dict(futures)
    done = failed = 0
    pending = as_completed(list(futures))
    with bar(total, unit="run", enabled=progress) as shown:
        for f in pending:
            kind, item = futures.pop(f)
            if kind == "run":
                records = [result_of(f, item, retries)]
            else:
                records, retry = _chunk_outcome(f, item)
                for g, job in submit_runs(client, retry).items():
                    futures[g] = ("run", job)
                    pending.add(g)
            for rec in records:
                if rec.get("status") == "done":
                    done += 1
                else:
                    failed += 1
            shown.set_postfix(done=done, failed=failed, remaining=total - done - failed)
            shown.update(len(records))
    return done + failed
