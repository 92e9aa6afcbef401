"""Sweeps: many runs of one task over parameter values and seeds, on Dask.

A sweep file (TOML) names a task and its fixed settings, the values to vary and
the metrics to collect::

    [sweep]
    name = "cell_map"
    task = "cell"                 # cell | network | walk
    repeats = 2                   # seeds seed, seed + 1, ...
    seed = 0
    metrics = ["period_s", "amplitude"]

    [base]                        # the task's fixed settings
    duration = 10.0

    [vary.grid]                   # every combination
    sigma_s = [2.0, 4.6]
    sigma_f = { start = 1.0, stop = 2.0, num = 3 }

    [vary.list]                   # values taken together, row by row
    [vary.random]                 # seeded random samples
    samples = 10
    seed = 1
    tau_m = { low = 0.05, high = 0.2 }

The runs are the product of the grid, the list rows, the random samples and
the seeds.  Everything is checked before any run (unknown keys and unknown
parameters are errors naming the file and key).

Steps, each its own function: :func:`load_sweep` (read, validate, expand),
:func:`execute_run` (one run, on a worker: into ``runs/.tmp-*``, then renamed
to ``runs/NAME``), :func:`run_sweep` (the Dask driver: skips finished runs,
records crashed ones as failed), :func:`aggregate` (``results.parquet``) and
:func:`plot_results` (heat maps and curves).
"""
import contextlib
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mlmp_brian.errors import InputError
from mlmp_brian.tasks import _reason, get_task

_TOP_KEYS = {"sweep", "base", "vary", "plot"}
_SWEEP_KEYS = {"name", "description", "task", "repeats", "seed", "seeds", "metrics",
               "isolation", "timeout_s"}
_VARY_KEYS = {"grid", "list", "random"}
_PLOT_KEYS = {"kind", "x", "y", "metric", "group", "title", "where"}
_RESULT = "result.json"
_NAME_OK = re.compile(r"[^A-Za-z0-9._=+-]")


@dataclass
class Run:
    """One run of a sweep: swept values, seed, and the folder name made from them."""

    name: str
    params: dict
    seed: int


@dataclass
class Metric:
    """A column of the results table taken from a summary field (dotted path)."""

    name: str
    field: str
    invert: bool = False

    def value(self, summary):
        v = summary
        for part in self.field.split("."):
            if not isinstance(v, dict) or part not in v:
                return None
            v = v[part]
        if self.invert and v is not None:
            return not bool(v)
        return v


@dataclass
class Sweep:
    """A validated sweep file and its expanded runs."""

    path: Path
    name: str
    description: str
    task: str
    base: dict
    axes: dict            # swept key -> list of distinct values, in file order
    runs: list
    metrics: list
    isolation: str
    timeout_s: float
    plots: list = field(default_factory=list)
    text: str = ""

    @property
    def keys(self):
        return list(self.axes)


def _read(path):
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("sweep file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the sweep file: {exc}", path) from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", path) from None


def _unknown(table, allowed, src, where):
    if not isinstance(table, dict):
        raise InputError(f"expected a table, got {type(table).__name__}", src, where.rstrip("."))
    bad = sorted(set(table) - set(allowed))
    if bad:
        raise InputError(f"unknown key {bad[0]!r}; expected one of {', '.join(sorted(allowed))}",
                         src, f"{where}{bad[0]}")


def _values(spec, src, key):
    """A list of values, or ``{start, stop, num}`` / ``{start, stop, step}`` (inclusive)."""
    if isinstance(spec, list):
        if not spec:
            raise InputError("expected at least one value", src, key)
        for v in spec:
            if isinstance(v, (dict, list)):
                raise InputError(f"expected numbers, strings or booleans, got {v!r}", src, key)
        return list(spec)
    if isinstance(spec, dict):
        _unknown(spec, {"start", "stop", "num", "step"}, src, f"{key}.")
        try:
            start, stop = float(spec["start"]), float(spec["stop"])
        except (KeyError, TypeError, ValueError):
            raise InputError("expected numbers start and stop, and num or step", src,
                             key) from None
        if ("num" in spec) == ("step" in spec):
            raise InputError("give exactly one of num and step", src, key)
        if "num" in spec:
            num = spec["num"]
            if not isinstance(num, int) or isinstance(num, bool) or num < 1:
                raise InputError("expected a positive integer", src, f"{key}.num")
            vals = np.linspace(start, stop, num)
        else:
            step = spec["step"]
            if not isinstance(step, (int, float)) or step == 0 or (stop - start) * step < 0:
                raise InputError("expected a step going from start towards stop", src,
                                 f"{key}.step")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            vals = start + step * np.arange(n)
        return [round(float(v), 12) for v in vals]
    raise InputError("expected a list of values or {start, stop, num}", src, key)


def _random(table, src):
    """Seeded uniform samples: ``samples``, ``seed`` and ``KEY = {low, high[, log]}``."""
    where = "vary.random"
    samples = table.get("samples")
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise InputError("expected a positive integer", src, f"{where}.samples")
    seed = table.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise InputError("expected an integer", src, f"{where}.seed")
    rng = np.random.default_rng(seed)
    columns = {}
    for key, spec in table.items():
        if key in ("samples", "seed"):
            continue
        _unknown(spec, {"low", "high", "log"}, src, f"{where}.{key}.")
        try:
            low, high = float(spec["low"]), float(spec["high"])
        except (KeyError, TypeError, ValueError):
            raise InputError("expected {low = NUMBER, high = NUMBER}", src,
                             f"{where}.{key}") from None
        if not high > low:
            raise InputError("expected low < high", src, f"{where}.{key}")
        if spec.get("log", False):
            if low <= 0:
                raise InputError("log sampling needs low > 0", src, f"{where}.{key}")
            col = np.exp(rng.uniform(math.log(low), math.log(high), samples))
        else:
            col = rng.uniform(low, high, samples)
        columns[key] = [float(f"{v:.6g}") for v in col]
    if not columns:
        raise InputError("no parameter to sample (KEY = {low, high})", src, where)
    return [dict(zip(columns, row)) for row in zip(*columns.values())]


def _metrics(items, src):
    if not isinstance(items, list) or not items:
        raise InputError("expected a list of summary fields (strings or "
                         "{name, from, invert})", src, "sweep.metrics")
    out = []
    for n, m in enumerate(items):
        if isinstance(m, str):
            out.append(Metric(m, m))
        elif isinstance(m, dict):
            _unknown(m, {"name", "from", "invert"}, src, f"sweep.metrics[{n}].")
            if not isinstance(m.get("from"), str):
                raise InputError("expected from = 'SUMMARY.FIELD'", src, f"sweep.metrics[{n}]")
            out.append(Metric(str(m.get("name", m["from"])), m["from"],
                              bool(m.get("invert", False))))
        else:
            raise InputError("expected a string or a table", src, f"sweep.metrics[{n}]")
    names = [m.name for m in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InputError(f"metric {sorted(dup)[0]!r} given twice", src, "sweep.metrics")
    return out


def _fmt(value):
    if isinstance(value, float):
        return repr(value) if value != int(value) or abs(value) >= 1e15 else str(int(value))
    return str(value)


def run_name(params, seed):
    """Folder name of a run: ``key=value_..._seed=S``, safe for any file system."""
    parts = [f"{k}={_fmt(v)}" for k, v in params.items()] + [f"seed={seed}"]
    name = _NAME_OK.sub("-", "_".join(parts))
    if len(name) > 150:   # keep names short; a hash keeps them unique
        digest = hashlib.sha1(json.dumps([params, seed], sort_keys=True,
                                         default=str).encode()).hexdigest()[:12]
        name = name[:130] + "_" + digest
    return name


def load_sweep(path, check=True):
    """Read, validate and expand a sweep file.

    Parameters
    ----------
    path : str or Path
        The sweep file (or the name of a shipped one in ``networks/sweeps``).
    check : bool
        Also check every swept value against the task's network or model.

    Raises
    ------
    InputError
        For anything malformed, naming the file and key.
    """
    path = find_sweep(path)
    data, text = _read(path)
    src = str(path)
    _unknown(data, _TOP_KEYS, src, "")
    head = data.get("sweep")
    if head is None:
        raise InputError("missing the [sweep] table (task, metrics, ...)", src, "sweep")
    _unknown(head, _SWEEP_KEYS, src, "sweep.")
    task = get_task(head.get("task"), src)
    base = data.get("base", {})
    _unknown(base, task.base_keys, src, "base.")

    if "seeds" in head and ("repeats" in head or "seed" in head):
        raise InputError("give seeds = [...] or repeats and seed, not both", src, "sweep.seeds")
    if "seeds" in head:
        seeds = head["seeds"]
        if (not isinstance(seeds, list) or not seeds or
                not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)):
            raise InputError("expected a list of integers", src, "sweep.seeds")
        if len(set(seeds)) != len(seeds):
            raise InputError("seeds repeat", src, "sweep.seeds")
    else:
        repeats, seed0 = head.get("repeats", 1), head.get("seed", 0)
        if not isinstance(repeats, int) or isinstance(repeats, bool) or repeats < 1:
            raise InputError("expected a positive integer", src, "sweep.repeats")
        if not isinstance(seed0, int) or isinstance(seed0, bool):
            raise InputError("expected an integer", src, "sweep.seed")
        seeds = [seed0 + i for i in range(repeats)]

    vary = data.get("vary", {})
    _unknown(vary, _VARY_KEYS, src, "vary.")
    grid = {}
    for key, spec in vary.get("grid", {}).items():
        grid[key] = _values(spec, src, f"vary.grid.{key}")
    list_rows = [{}]
    if "list" in vary:
        lists = {k: _values(v, src, f"vary.list.{k}") for k, v in vary["list"].items()}
        lengths = {len(v) for v in lists.values()}
        if len(lengths) > 1:
            raise InputError("the lists of [vary.list] must have the same length (they are "
                             "taken row by row)", src, "vary.list")
        if lists:
            list_rows = [dict(zip(lists, row)) for row in zip(*lists.values())]
    random_rows = [{}]
    if "random" in vary:
        _unknown(vary["random"], set(vary["random"]), src, "vary.random.")
        random_rows = _random(vary["random"], src)
    seen = {}
    for where, keys in (("grid", grid), ("list", list_rows[0]), ("random", random_rows[0])):
        for k in keys:
            if k in seen:
                raise InputError(f"{k!r} is varied in both [vary.{seen[k]}] and "
                                 f"[vary.{where}]", src, f"vary.{where}.{k}")
            seen[k] = where

    runs = []
    for g in itertools.product(*grid.values()):
        for lr in list_rows:
            for rr in random_rows:
                params = dict(zip(grid, g), **lr, **rr)
                for s in seeds:
                    runs.append(Run(run_name(params, s), params, s))
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError(f"two runs have the same parameters and seed ({dup})", src, "vary")
    axes = {}
    for r in runs:
        for k, v in r.params.items():
            vals = axes.setdefault(k, [])
            if v not in vals:
                vals.append(v)

    metrics = _metrics(head.get("metrics"), src)
    isolation = head.get("isolation", task.isolation)
    if isolation not in ("worker", "process"):
        raise InputError("expected 'worker' (run inside the Dask worker) or 'process' (a "
                         "fresh process per run)", src, "sweep.isolation")
    if task.name == "walk":
        isolation = "process"   # the walk always runs in its own process
    timeout = head.get("timeout_s", 0)
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or timeout < 0:
        raise InputError("expected a number of seconds (0: no limit)", src, "sweep.timeout_s")

    plots = []
    for n, p in enumerate(data.get("plot", [])):
        where = f"plot[{n}]"
        _unknown(p, _PLOT_KEYS, src, where + ".")
        kind = p.get("kind")
        if kind not in ("heatmap", "curve"):
            raise InputError("expected kind = 'heatmap' or 'curve'", src, f"{where}.kind")
        need = ("x", "y", "metric") if kind == "heatmap" else ("x", "metric")
        for k in need:
            if k not in p:
                raise InputError(f"a {kind} needs {k}", src, where)
        for k in ("x", "y"):
            if k in p and p[k] not in axes:
                raise InputError(f"{p[k]!r} is not a swept parameter (swept: "
                                 f"{', '.join(axes) or 'none'})", src, f"{where}.{k}")
        group = p.get("group", [])
        group = [group] if isinstance(group, str) else group
        for g in group:
            if g not in axes:
                raise InputError(f"{g!r} is not a swept parameter", src, f"{where}.group")
        if p["metric"] not in [m.name for m in metrics]:
            raise InputError(f"{p['metric']!r} is not one of the metrics", src,
                             f"{where}.metric")
        where_ = p.get("where", {})
        _unknown(where_, set(axes), src, f"{where}.where.")
        for k, v in where_.items():
            if v not in axes[k]:
                raise InputError(f"{k} never takes the value {v!r}", src, f"{where}.where.{k}")
        plots.append(dict(p, group=list(group), where=dict(where_)))

    sweep = Sweep(path, str(head.get("name", path.stem)), str(head.get("description", "")),
                  task.name, base, axes, runs, metrics, isolation, float(timeout), plots, text)
    if check:
        check_sweep(sweep)
    return sweep


def check_sweep(sweep):
    """Check every swept value and every metric against the task, before any run."""
    task = get_task(sweep.task)
    task.check_params(sweep.base, sweep.axes, str(sweep.path))
    known = task.metric_names(sweep.base)
    if known is not None:
        for m in sweep.metrics:
            if m.field not in known:
                raise InputError(f"the {sweep.task} summary has no field {m.field!r} "
                                 f"(fields: {', '.join(sorted(known))})", sweep.path,
                                 "sweep.metrics")


def find_sweep(name_or_path):
    """A path, or the name of a shipped sweep (``networks/sweeps/NAME.toml``)."""
    from mlmp_brian.resources import networks_dir
    p = Path(name_or_path)
    if not p.exists() and p.suffix == "":
        shipped = networks_dir() / "sweeps" / f"{p.name}.toml"
        if shipped.is_file():
            return shipped
    return p


def shipped_sweeps():
    """Paths of the sweep files shipped with the package."""
    from mlmp_brian.resources import networks_dir
    return sorted((networks_dir() / "sweeps").glob("*.toml"))


# ---------------------------------------------------------------- one run, on a worker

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


def finished(out, name):
    """The stored record of a finished run, or None."""
    path = Path(out) / "runs" / name / _RESULT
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


def record_failure(out, name, params, seed, reason, attempts=0):
    """Write the record of a run that never reported back (its worker died)."""
    from mlmp_brian.provenance import write_json
    runs = Path(out) / "runs"
    tmp = runs / f".tmp-{name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    record = {"name": name, "status": "failed", "reason": reason, "seed": seed,
              "parameters": params, "metrics": {}, "elapsed_s": None, "attempts": attempts,
              "worker": None}
    write_json(tmp / _RESULT, record)
    _publish(tmp, runs / name)
    return record


def execute_run(job):
    """Run one job and store its record; never raises for a failed run.

    ``job`` holds ``out``, ``name``, ``task``, ``base``, ``params``, ``seed``,
    ``metrics`` (list of [name, field, invert]), ``isolation``, ``timeout_s``,
    ``retries`` and ``cache_root``.  The run writes into
    ``out/runs/.tmp-NAME-*`` and the folder is renamed to ``out/runs/NAME`` once
    its ``result.json`` is complete, failed runs included.
    """
    from mlmp_brian.provenance import provenance, write_json
    from mlmp_brian.tasks import run_task
    out = Path(job["out"])
    done = finished(out, job["name"])
    if done is not None:
        return done
    label = _worker_label()
    cache = Path(job["cache_root"]) / label
    metrics = [Metric(*m) for m in job["metrics"]]
    attempts = 0
    t0 = time.perf_counter()
    while True:
        attempts += 1
        tmp = out / "runs" / f".tmp-{job['name']}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir(parents=True)
        status, reason, summary = "done", None, {}
        task = get_task(job["task"])
        if job["isolation"] == "process" and getattr(task, "own_process", False):
            # the task runs in its own child already (mlmp walk): start it from here
            # rather than from a second child process (that costs an interpreter start)
            env = dict(os.environ, MLMP_BRIAN_CACHE=str(cache))
            try:
                summary = task.run(job["base"], job["params"], job["seed"], tmp, env=env,
                                   timeout=job["timeout_s"] or None,
                                   preexec_fn=_die_with_parent)
            except subprocess.TimeoutExpired:
                status, reason = "failed", f"timeout after {job['timeout_s']} s"
            except Exception as exc:   # a failed run is a result, not a crash of the sweep
                status, reason = "failed", str(exc) or type(exc).__name__
        elif job["isolation"] == "process":
            spec_path = tmp / "run.json"
            spec_path.write_text(json.dumps({k: job[k] for k in ("task", "base", "params",
                                                                 "seed")}
                                            | {"run_dir": str(tmp)}, default=str),
                                 encoding="utf-8")
            env = dict(os.environ, MLMP_BRIAN_CACHE=str(cache))
            try:
                with open(tmp / "stderr.txt", "w", encoding="utf-8") as err:
                    proc = subprocess.run([sys.executable, "-m", "mlmp_brian.tasks",
                                           str(spec_path)], stdout=subprocess.DEVNULL,
                                          stderr=err, env=env, preexec_fn=_die_with_parent,
                                          timeout=job["timeout_s"] or None)
                code = proc.returncode
            except subprocess.TimeoutExpired:
                code, status, reason = None, "failed", f"timeout after {job['timeout_s']} s"
            if code:
                status = "failed"
                reason = _reason(code, (tmp / "stderr.txt").read_text(encoding="utf-8"))
            elif code == 0:
                summary = json.loads((tmp / "summary.json").read_text(encoding="utf-8"))
        else:
            from mlmp_brian import engine
            engine.configure(cache_dir=str(cache))
            try:
                summary = run_task(job["task"], job["base"], job["params"], job["seed"], tmp)
            except Exception as exc:   # a failed run is a result, not a crash of the sweep
                status, reason = "failed", f"{type(exc).__name__}: {exc}"
        if status == "done" or attempts > job["retries"] or "timeout" in (reason or ""):
            break
        shutil.rmtree(tmp, ignore_errors=True)
    if status == "done":
        summary = summary if isinstance(summary, dict) else {}
        values = {m.name: m.value(summary) for m in metrics}
        missing = [m.field for m in metrics if values[m.name] is None
                   and not _has_path(summary, m.field)]
        if missing:
            status, reason = "failed", f"summary has no field {missing[0]!r}"
    else:
        values = {}
    record = {"name": job["name"], "status": status, "reason": reason, "seed": job["seed"],
              "parameters": job["params"], "metrics": values,
              "elapsed_s": round(time.perf_counter() - t0, 3), "attempts": attempts,
              "worker": label,
              "provenance": provenance(seed=job["seed"],
                                       parameters=dict(job["base"], **job["params"]),
                                       task=job["task"])}
    write_json(tmp / _RESULT, record)
    _publish(tmp, out / "runs" / job["name"])
    return record


def _has_path(summary, dotted):
    v = summary
    for part in dotted.split("."):
        if not isinstance(v, dict) or part not in v:
            return False
        v = v[part]
    return True


# ---------------------------------------------------------------- the driver

def default_cache_root():
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "mlmp-brian", "sweep-workers")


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
            raise InputError(f"no Dask scheduler answers at {scheduler!r} "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})",
                             "--scheduler") from None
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


def _quiet():
    return os.environ.get("CI", "").lower() in ("1", "true", "yes") or not sys.stderr.isatty()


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


def run_sweep(sweep, out, workers=None, scheduler=None, retries=1, retry_failed=False,
              cache_root=None, progress=None, log=print):
    """Run every unfinished run of ``sweep`` into ``out``; aggregate and plot.

    Returns
    -------
    dict
        ``total``, ``skipped`` (finished before), ``executed``, ``done``,
        ``failed`` (of all runs), ``elapsed_s``, ``table`` and ``plots``.
    """
    from distributed import KilledWorker, as_completed
    from tqdm import tqdm
    out = Path(out)
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    for stale in runs_dir.glob(".tmp-*"):   # attempts of an interrupted sweep
        shutil.rmtree(stale, ignore_errors=True)
    (out / "sweep.toml").write_text(sweep.text, encoding="utf-8")
    todo = pending_runs(sweep, out, retry_failed)
    stats = {"total": len(sweep.runs), "skipped": len(sweep.runs) - len(todo), "executed": 0}
    t0 = time.perf_counter()
    log(f"sweep {sweep.name}: {len(sweep.runs)} runs, {stats['skipped']} finished before, "
        f"{len(todo)} to run")
    if todo:
        cache_root = str(cache_root or default_cache_root())
        metrics = [[m.name, m.field, m.invert] for m in sweep.metrics]
        with dask_client(workers, scheduler, retries) as client:
            log(f"dask: {len(client.scheduler_info().get('workers', {}))} workers, "
                f"dashboard: {dashboard(client)}")
            if sweep.isolation == "worker":   # restarted workers get it too
                client.register_plugin(PrepareWorker(), name=PrepareWorker.name)
            futures = {}
            for r in todo:
                job = {"out": str(out.resolve()), "name": r.name, "task": sweep.task,
                       "base": sweep.base, "params": r.params, "seed": r.seed,
                       "metrics": metrics, "isolation": sweep.isolation,
                       "timeout_s": sweep.timeout_s, "retries": int(retries),
                       "cache_root": cache_root}
                f = client.submit(execute_run, job, key=f"run-{r.name}-{uuid.uuid4().hex[:6]}",
                                  pure=False)
                futures[f] = r
            quiet = _quiet() if progress is None else not progress
            done = failed = 0
            with tqdm(total=len(todo), unit="run", disable=quiet, dynamic_ncols=True) as bar:
                for f in as_completed(futures):
                    r = futures[f]
                    try:
                        rec = f.result()
                    except KilledWorker as exc:
                        rec = record_failure(out, r.name, r.params, r.seed,
                                             f"worker died running it ({exc})", retries + 1)
                    except Exception as exc:   # the run never reported: record why
                        rec = record_failure(out, r.name, r.params, r.seed,
                                             f"{type(exc).__name__}: {exc}")
                    stats["executed"] += 1
                    if rec.get("status") == "done":
                        done += 1
                    else:
                        failed += 1
                    bar.set_postfix(done=done, failed=failed,
                                    remaining=len(todo) - done - failed)
                    bar.update(1)
    table = aggregate(sweep, out)
    stats["done"] = int((table["status"] == "done").sum())
    stats["failed"] = int((table["status"] == "failed").sum())
    stats["missing"] = int((table["status"] == "missing").sum())
    stats["elapsed_s"] = round(time.perf_counter() - t0, 2)
    stats["table"] = str(out / "results.parquet")
    stats["plots"] = [str(p) for p in plot_results(sweep, table, out)]
    return stats


# ---------------------------------------------------------------- aggregation and plots

def results_frame(sweep, out):
    """One row per run of the sweep: name, parameters, seed, status, reason, metrics."""
    import pandas as pd
    rows = []
    for r in sweep.runs:
        rec = finished(out, r.name)
        row = {"name": r.name, **r.params, "seed": r.seed}
        if rec is None:
            row.update(status="missing", reason="not run yet", elapsed_s=np.nan)
        else:
            row.update(status=rec.get("status"), reason=rec.get("reason"),
                       elapsed_s=rec.get("elapsed_s"))
        for m in sweep.metrics:
            v = (rec or {}).get("metrics", {}).get(m.name)
            row[m.name] = np.nan if v is None else v
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in list(sweep.axes) + [m.name for m in sweep.metrics]:
        if col in df and df[col].map(lambda v: isinstance(v, str)).any():
            df[col] = df[col].astype(str)   # one type per column for Parquet
        elif col in df and df[col].map(lambda v: isinstance(v, bool)).any():
            df[col] = df[col].astype(float)
    return df


def aggregate(sweep, out):
    """Write ``out/results.parquet`` (atomically) and return the table."""
    from mlmp_brian.provenance import atomic_path
    df = results_frame(sweep, out)
    with atomic_path(Path(out) / "results.parquet") as tmp:
        df.to_parquet(tmp, index=False, engine="pyarrow")
    return df


def _default_plots(sweep):
    varied = [k for k, v in sweep.axes.items() if len(v) > 1]
    plots = []
    for m in sweep.metrics:
        if len(varied) == 2:
            plots.append({"kind": "heatmap", "x": varied[0], "y": varied[1],
                          "metric": m.name, "group": []})
        elif len(varied) == 1:
            plots.append({"kind": "curve", "x": varied[0], "metric": m.name, "group": []})
    return plots


def _positions(values):
    """Numeric x positions of axis values, or their order for strings."""
    try:
        return [float(v) for v in values], None
    except (TypeError, ValueError):
        return list(range(len(values))), [str(v) for v in values]


def plot_results(sweep, df, out):
    """Heat maps (mean over seeds) and curves (mean ± std over seeds); returns paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mlmp_brian.provenance import atomic_path
    paths = []
    ok = df[df["status"] == "done"]
    for n, p in enumerate(sweep.plots or _default_plots(sweep)):
        metric = p["metric"]
        sel = ok
        for k, v in p.get("where", {}).items():
            sel = sel[sel[k] == v]
        if sel.empty or not np.issubdtype(np.asarray(sel[metric]).dtype, np.number):
            continue
        fig, ax = plt.subplots(figsize=(6, 4.5))
        if p["kind"] == "heatmap":
            xs, ys = sweep.axes[p["x"]], sweep.axes[p["y"]]
            grid = np.full((len(ys), len(xs)), np.nan)
            means = sel.groupby([p["y"], p["x"]])[metric].mean()
            for (yv, xv), v in means.items():
                grid[ys.index(yv), xs.index(xv)] = v
            cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
            im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto",
                           cmap=cmap)
            step_x = max(1, len(xs) // 10)
            step_y = max(1, len(ys) // 10)
            ax.set_xticks(range(0, len(xs), step_x), [_fmt(v) for v in xs[::step_x]])
            ax.set_yticks(range(0, len(ys), step_y), [_fmt(v) for v in ys[::step_y]])
            ax.set_ylabel(p["y"])
            fig.colorbar(im, ax=ax, label=f"{metric} (mean over seeds; grey: none)")
            fname = f"heatmap_{metric}_{p['x']}_{p['y']}"
            fname += "".join(f"_{k}={_fmt(v)}" for k, v in p.get("where", {}).items()) + ".png"
        else:
            groups = p["group"] or [k for k, v in sweep.axes.items()
                                    if k != p["x"] and len(v) > 1]
            xs = sweep.axes[p["x"]]
            pos, labels = _positions(xs)
            groups = [g for g in groups if g not in p.get("where", {})]
            for key, sub in (sel.groupby(groups) if groups else [((), sel)]):
                key = key if isinstance(key, tuple) else (key,)
                stats = sub.groupby(p["x"])[metric].agg(["mean", "std", "count"])
                xi = [pos[xs.index(v)] for v in stats.index]
                order = np.argsort(xi)
                xi = np.asarray(xi)[order]
                mean = stats["mean"].to_numpy()[order]
                std = np.nan_to_num(stats["std"].to_numpy()[order])
                label = ", ".join(f"{g}={_fmt(v)}" for g, v in zip(groups, key)) or metric
                line, = ax.plot(xi, mean, "o-", label=label)
                ax.fill_between(xi, mean - std, mean + std, color=line.get_color(), alpha=0.2)
            if labels:
                ax.set_xticks(pos, labels)
            ax.set_ylabel(f"{metric} (mean ± sd over seeds)")
            if groups:
                ax.legend(fontsize=7)
            fname = f"curve_{metric}_{p['x']}" + (f"_by_{'_'.join(groups)}" if groups else "")
            fname += "".join(f"_{k}={_fmt(v)}" for k, v in p.get("where", {}).items()) + ".png"
        ax.set_xlabel(p["x"])
        ax.set_title(p.get("title") or f"{sweep.name}: {metric}")
        fig.tight_layout()
        fname = _NAME_OK.sub("-", fname)
        with atomic_path(Path(out) / fname) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)
        paths.append(Path(out) / fname)
    return paths
