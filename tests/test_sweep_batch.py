"""Batched sweeps: chunks of runs in one Brian2 network give each run what a single run
gives; a chunk that dies fails only its runs, which are retried singly; resume.

The Dask tests use a real local cluster of two worker processes and the per-worker
cache of tests/test_sweep.py (the host's, or ``MLMP_TEST_SWEEP_CACHE``).
"""
import json
import math
import os
import signal
import time
from pathlib import Path

import pandas as pd
import pytest

from mlmp_brian.errors import InputError
from mlmp_brian.network import load_network
from mlmp_brian.sweep import load_sweep, run_sweep
from mlmp_brian.sweep_batch import chunk_size, plan
from mlmp_brian.tasks import CellTask, NetworkTask, run_task
from test_sweep import _cell_sweep, _write, sweep_beside_cluster   # tests/test_sweep.py's

CACHE = os.environ.get("MLMP_TEST_SWEEP_CACHE")     # None: the host's cache
TOL = 1e-9


def _same(a, b, where=""):
    """Equal JSON values, numbers within TOL (relative or absolute)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (int, float)) and not isinstance(a, bool) and a is not None:
        assert isinstance(b, (int, float)), where
        assert math.isclose(a, b, rel_tol=TOL, abs_tol=TOL), (where, a, b)
    else:
        assert a == b, (where, a, b)


def _files(d):
    return {p.name: p.read_bytes() for p in d.iterdir() if p.name != "summary.json"}


def _batch_against_single(task, base, params_list, seed, tmp_path):
    """Run ``params_list`` as one batch of ``task`` and one by one; assert each run's
    summary equal (to 1e-9) and its recording equal byte for byte; the summaries."""
    write = task.run_batch(base, params_list, seed)
    summaries = []
    for k, params in enumerate(params_list):
        batch, single = tmp_path / f"batch{k}", tmp_path / f"single{k}"
        batch.mkdir()
        single.mkdir()
        summary = write(k, batch)
        summaries.append(run_task(task.name, base, params, seed, single))
        _same(summaries[-1], summary, f"run {k}")
        assert _files(single) == _files(batch) != {}
    return summaries


def test_cell_batch_equals_single_runs(tmp_path):
    """Cells of one group, parameters given as numbers and with units, against one
    run each: the same summary (to 1e-9) and the same trace file, byte for byte."""
    base = {"duration": 12.0, "pulses": ["1.0:1.08:1.0"], "params": {"tau_s": "2 second"}}
    params_list = [{"sigma_s": s, "tau_m": tm}
                   for s, tm in ((0.5, "100 ms"), (2.0, "0.08 second"), (4.6, 0.12),
                                 (7.5, "100 ms"), (9.0, "50 ms"))]
    summaries = _batch_against_single(CellTask(), base, params_list, 0, tmp_path)
    assert len({s["period_s"] for s in summaries}) > 2   # the runs differ


def test_a_coarser_trace_keeps_the_rows_and_the_summary(tmp_path):
    """``trace_dt``: trace.csv takes every 10th row of the full trace, the summary is
    the full trace's; batched and single runs alike; a trace_dt that is no multiple of
    dt is one error naming the key."""
    import numpy as np
    from mlmp_brian.errors import InputError
    full = {"duration": 6.0, "pulses": ["1.0:1.08:1.0"]}
    coarse = dict(full, trace_dt=0.01)
    params = {"sigma_s": 4.6}
    rows = {}
    for name, base in (("full", full), ("coarse", coarse)):
        (tmp_path / name).mkdir()
        rows[name] = run_task("cell", base, params, 0, tmp_path / name)
    a = np.loadtxt(tmp_path / "full" / "trace.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "coarse" / "trace.csv", delimiter=",", skiprows=1)
    assert len(a) == 6000 and len(b) == 600
    np.testing.assert_array_equal(b, a[::10])
    assert rows["full"] == rows["coarse"]
    _batch_against_single(CellTask(), coarse, [params, {"sigma_s": 2.0}], 0, tmp_path)
    for bad in (0.0105, 0.0005, "10 ms"):
        with pytest.raises(InputError, match="base.trace_dt"):
            CellTask().check_base(dict(full, trace_dt=bad), "s.toml")


def test_network_batch_equals_single_runs(tmp_path):
    """Replicas of a six-joint circuit with a network-wide and a per-joint swept
    parameter against single builds: same energies, periods, amplitudes and angles."""
    task = NetworkTask()
    joint = load_network("nao_walking").joint_names[1]
    base = {"network": "nao_walking", "duration": 3.0, "set": {"PF.alpha": 0.3}}
    params_list = [{"RG.sigma_s": s, f"{joint}.RG.sigma_f": f}
                   for s, f in ((3.0, 1.5), (4.6, 1.2), (5.5, 1.8))]
    assert task.batchable(base, list(params_list[0]))
    summaries = _batch_against_single(task, base, params_list, 3, tmp_path)
    assert len({s["energy"][joint] for s in summaries}) == 3


def test_what_can_share_a_network(tmp_path):
    net = NetworkTask()
    base = {"network": "one_joint", "set": {"RG.sigma_f": 1.4}}
    assert net.batchable(base, ["RG.sigma_s", "joint.PF.alpha", "MN.theta"])
    for key in ("joint.M", "joint.posture", "RG.sigma_f", "*.RG.sigma_s", "PF.n_in"):
        assert not net.batchable(base, ["RG.sigma_s", key]), key
    cell = CellTask()
    assert cell.batchable({}, ["sigma_s"])
    noisy = tmp_path / "noisy.eqs"
    text = (Path(load_network("one_joint").models["RG"].path).read_text()
            .replace("/ tau_m : 1", "/ tau_m + 0.01 * xi / sqrt(tau_m) : 1", 1))
    assert "xi" in text
    noisy.write_text(text)
    assert not cell.batchable({"model": str(noisy)}, ["sigma_s"])   # draws per cell
    net_file = tmp_path / "noisy_net.toml"
    net_file.write_text(f'[network]\nname = "noisy"\nextends = "one_joint"\n'
                        f'[populations]\nRG = "{noisy}"\n')
    assert net.batchable({"network": "one_joint"}, ["RG.sigma_s"])
    assert not net.batchable({"network": str(net_file)}, ["RG.sigma_s"])


def _sweep(tmp_path, extra="", rows=None, repeats=1, duration=4.0):
    """test_sweep's cell sweep (8 sigma_s values x seeds), or its ``[vary.list]`` rows."""
    p = _cell_sweep(tmp_path, n_s=8, n_f=1, repeats=repeats, duration=duration, extra=extra)
    if rows is not None:
        p.write_text(p.read_text().split("[vary.grid]")[0] + "[vary.list]\n" + rows)
    return p


def test_plan_and_the_batch_key(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, repeats=2))              # 16 runs, 2 seeds
    assert sweep.batch is None
    assert plan(sweep, sweep.runs, 2) == ([], sweep.runs)       # too small: single runs
    chunks, singles = plan(sweep, sweep.runs, 1)                # 1 worker: 2 chunks of 8
    assert [len(c) for c in chunks] == [8, 8] and singles == []
    fig5 = load_sweep("fig5_map")
    assert chunk_size(fig5, 1066, 2) == 178                     # 6 chunks: 3 per worker
    assert chunk_size(fig5, 1066, 1) == 214 and chunk_size(fig5, 1066, 64) == 9
    assert chunk_size(fig5, 1066, 100) == 1                     # chunks of 6: too small
    chunks, singles = plan(fig5, fig5.runs, 2)
    assert sorted({len(c) for c in chunks}) == [177, 178] and len(chunks) == 6
    assert sorted(r.name for c in chunks for r in c) == sorted(r.name for r in fig5.runs)
    chunks, singles = plan(load_sweep(_sweep(tmp_path, "batch = 3", repeats=2)),
                           sweep.runs, 2)
    assert sorted(len(c) for c in chunks) == [2, 2, 3, 3, 3, 3] and singles == []
    for c in chunks:
        assert len({r.seed for r in c}) == 1                    # one seed per network
    one = load_sweep(_sweep(tmp_path, "batch = 1"))
    assert plan(one, one.runs, 2) == ([], one.runs)                   # today's behaviour
    walk = _write(tmp_path, "[sweep]\ntask = 'walk'\nmetrics = ['distance_m']\n[base]\n"
                            "scenario = 'flat'\n", "walk.toml")
    assert load_sweep(walk).batch == 1
    for extra, needle in (("batch = 0", "sweep.batch"), ("batch = 2.5", "sweep.batch"),
                          ("batch = 4\nisolation = 'process'", "isolation 'worker'")):
        with pytest.raises(InputError, match=needle):
            load_sweep(_sweep(tmp_path, extra))
    with pytest.raises(InputError, match="task 'cell' or 'network'"):
        load_sweep(_write(tmp_path, walk.read_text().replace("[base]", "batch = 4\n[base]"),
                          "walk4.toml"))


def _records(out):
    runs = Path(out) / "runs"
    return {p.name: (json.loads((p / "result.json").read_text()),
                     json.loads((p / "summary.json").read_text())
                     if (p / "summary.json").is_file() else None)
            for p in runs.iterdir() if not p.name.startswith(".")}


def _run(sweep, out, **kw):
    return run_sweep(sweep, out, workers=2, cache_root=CACHE, progress=False,
                     log=lambda m: None, **kw)


def test_batched_sweep_equals_single_sweep_and_resumes(tmp_path):
    """The same sweep with batch = 1 and in chunks: the same results table, records and
    summaries; an interrupted batched sweep (a chunk stopped half-way: some runs
    published, a stale attempt and the dead chunk's marker left) resumes with the rest."""
    single = load_sweep(_sweep(tmp_path, "batch = 1", repeats=2))
    batched = load_sweep(_sweep(tmp_path, "batch = 4", repeats=2))
    s1 = _run(single, tmp_path / "one")
    s2 = _run(batched, tmp_path / "many")
    assert s1["done"] == s2["done"] == 16
    one, many = _records(tmp_path / "one"), _records(tmp_path / "many")
    assert set(one) == set(many) == {r.name for r in batched.runs}
    chunks = set()
    for name, (rec, summary) in many.items():
        _same(one[name][1], summary, name)
        _same(one[name][0]["metrics"], rec["metrics"], name)
        assert "batch" not in one[name][0]
        assert rec["batch"]["size"] == 4 and 0 <= rec["batch"]["index"] < 4
        chunks.add(rec["batch"]["chunk"])
    assert len(chunks) == 4
    t1, t2 = (pd.read_parquet(tmp_path / d / "results.parquet") for d in ("one", "many"))
    pd.testing.assert_frame_equal(t1.drop(columns="elapsed_s"), t2.drop(columns="elapsed_s"))
    # interrupt: one chunk published two of its four runs, then died
    runs = tmp_path / "many" / "runs"
    victim = sorted(chunks)[0]
    lost = sorted(n for n, (rec, _) in many.items()
                  if rec["batch"]["chunk"] == victim and rec["batch"]["index"] >= 2)
    assert len(lost) == 2
    for n in lost:
        (runs / n / "result.json").rename(runs / n / "partial.json")
        (runs / n).rename(runs / f".tmp-{n}-deadbeef")
    (runs / ".tmp-chunk-dead").mkdir()
    again = _run(batched, tmp_path / "many")
    assert again["skipped"] == 14 and again["executed"] == 2 and again["done"] == 16
    assert not list(runs.glob(".tmp-*"))
    resumed = _records(tmp_path / "many")
    for n in lost:
        _same(one[n][1], resumed[n][1], n)
        assert resumed[n][0]["batch"]["size"] == 2                     # a chunk of the two
    for n in set(many) - set(lost):
        assert resumed[n][0] == many[n][0]                             # not run again


def test_chunk_that_raises_retries_its_runs_singly(tmp_path):
    """One run of a chunk blows up (non-finite V with tau_m = 1 us at dt = 1 ms): its
    chunk fails, its runs are retried one by one; the bad run is a failed row with the
    reason, its chunk-mates done, the other chunk untouched."""
    rows = ('sigma_s = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]\n'
            'tau_m = ["100 ms", "100 ms", "1 us", "100 ms", "100 ms", "100 ms", "100 ms", '
            '"100 ms"]\n')
    sweep = load_sweep(_sweep(tmp_path, "batch = 4", rows=rows))
    stats = _run(sweep, tmp_path / "out")
    assert stats["done"] == 7 and stats["failed"] == 1 and stats["missing"] == 0
    recs = _records(tmp_path / "out")
    bad = next(n for n in recs if "tau_m=1-us" in n)
    assert recs[bad][0]["status"] == "failed" and "non-finite" in recs[bad][0]["reason"]
    retried = {n for n, (rec, _) in recs.items() if "retried_singly" in rec.get("batch", {})}
    assert bad in retried and len(retried) == 4
    for n in retried:
        assert "SimulationFailed" in recs[n][0]["batch"]["retried_singly"]
    for n in set(recs) - retried:
        assert recs[n][0]["batch"]["size"] == 4 and recs[n][0]["status"] == "done"
    chunk = {recs[n][0]["batch"]["chunk"] for n in retried}
    assert len(chunk) == 1 and chunk.isdisjoint(recs[n][0]["batch"]["chunk"]
                                                 for n in set(recs) - retried)


def _markers(runs):
    out = {}
    for m in runs.glob(".tmp-chunk-*"):
        try:
            out[m.name] = int((m / "worker.pid").read_text())
        except (OSError, ValueError):
            pass
    return out


def test_killed_chunk_retries_its_runs_singly(tmp_path):
    """The worker running a chunk is killed: that chunk's unfinished runs run singly
    and are recorded; the other chunk's runs are not touched."""
    sweep = load_sweep(_sweep(tmp_path, "batch = 6", repeats=1, duration=80.0,
                              rows="sigma_s = [1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, "
                                   "5.5, 6.0, 6.5, 7.0]\n"))
    out = tmp_path / "out"
    result = {}
    with sweep_beside_cluster(sweep, out, result) as (client, t):
        deadline = time.time() + 150
        while len(_markers(out / "runs")) < 2 and time.time() < deadline:
            time.sleep(0.05)
        markers = _markers(out / "runs")
        assert len(markers) == 2, "the chunks did not start"
        victim_chunk, pid = sorted(markers.items())[0]
        assert pid in client.run(os.getpid).values()
        os.kill(pid, signal.SIGKILL)
        t.join(300)
        assert not t.is_alive()
    assert result["total"] == 12 and result["done"] == 12 and result["missing"] == 0
    recs = _records(out)
    killed = {n for n, (rec, _) in recs.items()
              if rec["batch"]["chunk"] == victim_chunk.removeprefix(".tmp-")}
    retried = {n for n, (rec, _) in recs.items() if "retried_singly" in rec["batch"]}
    assert retried and retried <= killed                # only the dead chunk's runs
    for n in retried:
        assert recs[n][0]["batch"]["size"] == 1
    others = set(recs) - killed
    assert len(others) == 6
    for n in others:
        assert recs[n][0]["batch"]["size"] == 6 and recs[n][0]["attempts"] == 1
