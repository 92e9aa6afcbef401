"""Sweeps on a real local Dask cluster (two worker processes), with the fast 'cell' task.

The workers compile into the host's usual Brian2 cache, the one the tests' own
process uses (or into ``MLMP_TEST_SWEEP_CACHE/HOST``), so that the Cython code is
compiled once per machine, not once per test.
"""
import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from mlmp_brian import cli
from mlmp_brian.errors import InputError
from mlmp_brian.sweep import load_sweep, run_sweep, shipped_sweeps

CACHE = os.environ.get("MLMP_TEST_SWEEP_CACHE")     # None: the host's cache


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _cell_sweep(tmp_path, n_s=2, n_f=2, repeats=2, duration=2.0, extra=""):
    return _write(tmp_path, f"""
[sweep]
name = "t"
task = "cell"
repeats = {repeats}
metrics = ["period_s", "amplitude", "final_V"]
{extra}
[base]
duration = {duration}
pulses = ["0.2:0.28:1.0"]

[vary.grid]
sigma_s = {{ start = 2.0, stop = 4.6, num = {n_s} }}
sigma_f = {{ start = 1.0, stop = 2.0, num = {n_f} }}
""")


def _finished(out):
    runs = Path(out) / "runs"
    return sorted(p.name for p in runs.iterdir()
                  if not p.name.startswith(".") and (p / "result.json").is_file())


def test_shipped_sweeps_are_valid():
    paths = shipped_sweeps()
    names = {p.stem for p in paths}
    assert {"fig5_map", "push_robustness", "slope"} <= names
    for p in paths:
        s = load_sweep(p)                       # validates every key and value, runs nothing
        assert len(s.runs) > 0
        assert len({r.name for r in s.runs}) == len(s.runs)
    fig5 = load_sweep("fig5_map")
    assert fig5.task == "cell" and len(fig5.runs) >= 1000
    push = load_sweep("push_robustness")
    assert set(push.axes["reflex"]) == {True, False}
    assert set(push.axes["phase_resetting"]) == {True, False}
    assert set(push.axes["push.direction"]) == {0, 180}
    slope = load_sweep("slope")
    assert min(slope.axes["slope"]) == -12.0 and max(slope.axes["slope"]) == 14.0
    assert slope.axes["descending"] == [False, True]         # the controller off and on
    # the walk studies run the default circuit (nao_walking): no base network
    for name in ("slope", "push_robustness", "push_robustness_quick"):
        assert "network" not in load_sweep(name).base, name


def test_expansion_grid_list_random_seeds(tmp_path):
    p = _write(tmp_path, """
[sweep]
task = "cell"
seeds = [3, 7]
metrics = ["amplitude"]
[vary.grid]
sigma_s = [2.0, 3.0, 4.0]
[vary.list]
tau_m = ["50 ms", "100 ms"]
A_f = [4, 5]
[vary.random]
samples = 4
seed = 11
sigma_f = { low = 1.0, high = 2.0 }
""")
    s = load_sweep(p)
    assert len(s.runs) == 3 * 2 * 4 * 2
    assert {r.seed for r in s.runs} == {3, 7}
    again = load_sweep(p)
    assert [r.params for r in again.runs] == [r.params for r in s.runs]  # seeded samples
    for r in s.runs:   # list columns are taken row by row, never crossed
        assert (r.params["tau_m"], r.params["A_f"]) in {("50 ms", 4), ("100 ms", 5)}
        assert 1.0 <= r.params["sigma_f"] <= 2.0


def test_small_sweep_complete_and_table_matches(tmp_path):
    sweep = load_sweep(_cell_sweep(tmp_path))
    out = tmp_path / "out"
    stats = run_sweep(sweep, out, workers=2, cache_root=CACHE, progress=False,
                      log=lambda m: None)
    assert stats["total"] == stats["executed"] == stats["done"] == 8
    assert stats["failed"] == stats["missing"] == 0
    assert _finished(out) == sorted(r.name for r in sweep.runs)
    assert not list((out / "runs").glob(".tmp-*"))
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 8 and set(table["status"]) == {"done"}
    workers = set()
    for _, row in table.iterrows():
        run_dir = out / "runs" / row["name"]
        rec = json.loads((run_dir / "result.json").read_text())
        summary = json.loads((run_dir / "summary.json").read_text())
        trace = (run_dir / "trace.csv").read_text().splitlines()
        assert trace[0] == "t,V,q" and len(trace) > 1000   # the recording is there too
        assert rec["parameters"] == {"sigma_s": row["sigma_s"], "sigma_f": row["sigma_f"]}
        assert rec["seed"] == row["seed"]
        assert row["amplitude"] == pytest.approx(summary["amplitude"])
        assert row["final_V"] == pytest.approx(summary["final_V"])
        # the trace's last V is the summary's
        assert float(trace[-1].split(",")[1]) == pytest.approx(summary["final_V"], abs=1e-5)
        workers.add(rec["worker"])
    assert len(workers) == 2                                 # both processes worked
    assert (out / "heatmap_amplitude_sigma_s_sigma_f.png").stat().st_size > 1000
    # a second run of the same sweep executes nothing
    again = run_sweep(sweep, out, workers=2, cache_root=CACHE, progress=False,
                      log=lambda m: None)
    assert again["executed"] == 0 and again["skipped"] == 8 and again["done"] == 8


@contextlib.contextmanager
def sweep_beside_cluster(sweep, out, result, **kw):
    """Run ``sweep`` in a thread on a fresh local cluster of two workers; yields the
    client and the thread (``result`` gets run_sweep's stats)."""
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        t = threading.Thread(target=lambda: result.update(run_sweep(
            sweep, out, scheduler=cluster.scheduler_address, cache_root=CACHE,
            progress=False, log=lambda m: None, **kw)))
        t.start()
        yield client, t


def test_killing_a_worker_loses_no_run(tmp_path):
    sweep = load_sweep(_cell_sweep(tmp_path, n_s=3, n_f=2, repeats=2, duration=4.0))
    out = tmp_path / "out"
    result = {}
    with sweep_beside_cluster(sweep, out, result) as (client, t):
        deadline = time.time() + 150
        while (not (out / "runs").is_dir() or len(_finished(out)) < 2) and time.time() < deadline:
            time.sleep(0.2)
        assert len(_finished(out)) < len(sweep.runs), "sweep ended before the kill"
        pids = list(client.run(os.getpid).values())
        os.kill(pids[0], signal.SIGKILL)
        t.join(240)
        assert not t.is_alive()
    assert result["total"] == 12 and result["missing"] == 0
    assert result["done"] + result["failed"] == 12
    assert _finished(out) == sorted(r.name for r in sweep.runs)
    table = pd.read_parquet(out / "results.parquet")
    assert set(table["status"]) <= {"done", "failed"}
    assert table.loc[table.status == "failed", "reason"].notna().all()


def test_crashed_process_recorded_failed(tmp_path):
    """A run in its own process that dies by a signal is a failed run with the reason."""
    import psutil
    sweep = load_sweep(_cell_sweep(tmp_path, n_s=2, n_f=1, repeats=2, duration=20.0,
                                   extra='isolation = "process"'))
    out = tmp_path / "out"
    result = {}
    with sweep_beside_cluster(sweep, out, result, retries=0) as (client, t):
        pids = list(client.run(os.getpid).values())
        victim = None
        deadline = time.time() + 120
        while victim is None and time.time() < deadline:
            for pid in pids:
                for child in psutil.Process(pid).children(recursive=True):
                    try:        # a compiler child may have just exited (a zombie)
                        cmdline = " ".join(child.cmdline())
                    except psutil.Error:
                        continue
                    if "mlmp_brian.tasks" in cmdline:
                        victim = child
                        break
            time.sleep(0.1)
        assert victim is not None
        time.sleep(1.0)
        victim.send_signal(signal.SIGSEGV)
        t.join(300)
        assert not t.is_alive()
    assert result["missing"] == 0 and result["failed"] == 1 and result["done"] == 3
    table = pd.read_parquet(out / "results.parquet")
    reason = table.loc[table.status == "failed", "reason"].iloc[0]
    assert "SIGSEGV" in reason


def _sweep_cmd(path, out):
    return [sys.executable, "-m", "mlmp_brian", "sweep", str(path), "--out", str(out),
            "--workers", "2"] + ([] if CACHE is None else ["--cache-dir", CACHE])


def test_interrupt_then_rerun_finishes_only_the_rest(tmp_path):
    path = _cell_sweep(tmp_path, n_s=4, n_f=2, repeats=2, duration=3.0)   # 16 runs
    out = tmp_path / "out"
    env = dict(os.environ, CI="true")
    proc = subprocess.Popen(_sweep_cmd(path, out), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 150
    while time.time() < deadline and proc.poll() is None:
        if (out / "runs").is_dir() and len(_finished(out)) >= 3:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    first = _finished(out)
    assert 3 <= len(first) < 16
    before = {n: (out / "runs" / n / "result.json").stat().st_ino for n in first}
    done = subprocess.run(_sweep_cmd(path, out), capture_output=True, text=True, env=env,
                          timeout=240)
    assert done.returncode == 0, done.stderr
    stats = json.loads(done.stdout.strip().splitlines()[-1])
    assert stats["skipped"] == len(first)
    assert stats["executed"] == 16 - len(first)
    assert stats["done"] == 16 and stats["missing"] == 0
    after = {n: (out / "runs" / n / "result.json").stat().st_ino for n in first}
    assert after == before                    # finished runs were not run again
    assert len(pd.read_parquet(out / "results.parquet")) == 16


@pytest.mark.parametrize("text, needle", [
    ("[sweep\ntask = 'cell'", "not valid TOML"),
    ("[sweep]\ntask = 'cell'\nmetrics = ['amplitude']\nrepeat = 2\n", "sweep.repeat"),
    ("[sweep]\ntask = 'cel'\nmetrics = ['amplitude']\n", "unknown task"),
    ("[sweep]\ntask = 'cell'\nmetrics = ['amplitude']\n[vary.grid]\nsigma_x = [1, 2]\n",
     "sigma_x"),
    ("[sweep]\ntask = 'cell'\nmetrics = ['amplitude']\n[vary.grid]\ntau_m = ['1 volt']\n",
     "tau_m"),
    ("[sweep]\ntask = 'cell'\nmetrics = ['periodd']\n", "periodd"),
    ("[sweep]\ntask = 'network'\nmetrics = ['energy.joint']\n[vary.grid]\n"
     "'RG.sigma_z' = [1]\n", "RG.sigma_z"),
    ("[sweep]\ntask = 'walk'\nmetrics = ['distance_m']\n[base]\nscenario = 'walk'\n"
     "[vary.grid]\nwobble = [1]\n", "wobble"),
    ("[sweep]\ntask = 'walk'\nmetrics = ['distance_m']\n[base]\nscenario = 'walk'\n"
     "network = 'no_such_circuit'\n", "base.network"),
    # a --set key is checked against the base's network, not the scenario's
    ("[sweep]\ntask = 'walk'\nmetrics = ['distance_m']\n[base]\nscenario = 'walk'\n"
     "network = 'one_joint'\n[vary.grid]\n'LHipPitch.PF.alpha' = [0.02]\n",
     "LHipPitch.PF.alpha"),
])
def test_bad_sweep_files_exit_2(tmp_path, capsys, text, needle):
    p = _write(tmp_path, text)
    with pytest.raises(InputError):
        load_sweep(p)
    status = cli.main(["sweep", str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert status == 2
    assert str(p) in err and needle in err
    assert not (tmp_path / "o").exists()        # nothing ran


def test_scheduler_that_does_not_answer_exits_2(tmp_path, capsys):
    import socket
    with socket.socket() as s:                 # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.time()
    status = cli.main(["sweep", str(_cell_sweep(tmp_path)), "--out", str(tmp_path / "o"),
                       "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert status == 2
    assert "--scheduler" in err and f"127.0.0.1:{port}" in err
    assert time.time() - t0 < 30


def test_walk_sweep_base_network_replaces_the_scenarios():
    from mlmp_brian.tasks import WalkTask
    task = WalkTask()
    base = {"scenario": "flat", "network": "nao_walking_paper"}
    task.check_params(base, {"LHipPitch.PF.alpha": [0.02]}, "sweep.toml")
    options = task.options(base, {"LHipPitch.PF.alpha": 0.02}, 3)
    assert options.network == "nao_walking_paper"
    assert options.settings == [("LHipPitch.PF.alpha", 0.02)] and options.seed == 3
    assert task.options({"scenario": "flat"}, {}, 3).network is None


def test_walk_task_options_are_the_walk_commands(tmp_path):
    """A swept push, switch, slope and speed become the WalkOptions that ``mlmp walk
    --push --no-reflex --slope --no-descending --speed`` gives; an unknown swept
    scenario names the sweep file."""
    from mlmp_brian.tasks import WalkTask
    task = WalkTask()
    options = task.options({"scenario": "push", "reflex": True, "push": ["5:0.1:2"]},
                           {"push.force": 30, "push.time": 4, "reflex": False, "slope": 2},
                           0)
    assert options.pushes == ["5:0.1:2", "30.0:0.1:4.0:0.0"]
    assert options.reflex is False and options.phase_resetting is None
    assert options.slope == 2.0 and options.duration is None
    assert options.descending is None and options.speed is None      # the scenario's
    # the descending controller's switch and target speed, as --no-descending --speed
    options = task.options({"scenario": "uphill", "descending": True},
                           {"descending": False, "speed": 0.05}, 0)
    assert options.descending is False and options.speed == 0.05
    with pytest.raises(InputError, match="vary.scenario"):
        task.check_params({"scenario": "flat"}, {"scenario": ["moonwalk"]}, "s.toml")


def test_walk_task_stops_at_its_timeout(tmp_path):
    """In the worker (no child process to kill) the walk stops between ticks: its
    summary says so and it simulated far less than the 20 s asked (no wall-clock
    assertion: the machines are shared)."""
    from mlmp_brian.errors import SimulationFailed
    from mlmp_brian.tasks import WalkTask
    with pytest.raises(SimulationFailed, match="timeout after 0.5 s"):
        WalkTask().run({"scenario": "flat", "duration": 20.0}, {}, 0, tmp_path,
                       timeout_s=0.5)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["simulated_s"] < 5.0


@pytest.mark.parametrize("table, key", [
    ('[vary.list]\n"*KneePitch.PF.theta_MLR" = [0.3, 0.4]\n', "vary.*KneePitch.PF.theta_MLR"),
    ('set = { "LHipPitch.PF.theta_MLR" = 0.1 }\n[vary.list]\n"LHipPitch.posture" = [-0.3]\n',
     "base.set.LHipPitch.PF.theta_MLR"),
])
def test_a_walk_sweep_of_a_key_the_controller_sets_exits_2(tmp_path, capsys, table, key):
    """A swept or set value the descending controller overwrites at every tick is an
    error naming the key (nothing runs); with ``descending = false`` it checks."""
    text = ("[sweep]\ntask = 'walk'\nmetrics = ['distance_m']\n[base]\nscenario = 'flat'\n"
            "duration = 1.0\n" + table)
    assert cli.main(["sweep", str(_write(tmp_path, text)), "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f": {key}: " in err and "descending = false" in err
    off = text.replace("duration = 1.0\n", "duration = 1.0\ndescending = false\n")
    assert cli.main(["sweep", str(_write(tmp_path, off)), "--check"]) == 0


def test_walk_sweep_with_a_malformed_base_network_exits_2_before_running(tmp_path, capsys):
    bad = tmp_path / "bad_net.toml"
    bad.write_text('[network]\nname = "bad"\nextends = "nao_walking"\nwobble = 1\n')
    p = _write(tmp_path, "[sweep]\ntask = 'walk'\nmetrics = ['distance_m']\n[base]\n"
                         f"scenario = 'flat'\nnetwork = '{bad}'\n")
    status = cli.main(["sweep", str(p), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert status == 2
    assert str(bad) in err and "wobble" in err
    assert not (tmp_path / "o").exists()        # nothing ran


def test_walk_sweep_runs_each_walk_once_and_records_a_bad_one(tmp_path):
    """The walk task: each run is one library walk inside the worker; a walk that
    fails (here, a ground slope the body refuses) is a failed row with its reason."""
    path = tmp_path / "walk.toml"
    path.write_text("""
[sweep]
name = "walk_small"
task = "walk"
metrics = ["simulated_s", { name = "survived", from = "fell", invert = true }]
[base]
scenario = "flat"
duration = 0.5
[vary.list]
slope = [0.0, 80.0]
""")
    out = tmp_path / "out"
    stats = run_sweep(load_sweep(path), out, workers=2, cache_root=CACHE, progress=False,
                      log=lambda *a: None)
    assert stats["total"] == 2 and stats["done"] == 1 and stats["failed"] == 1
    table = pd.read_parquet(out / "results.parquet").set_index("slope")
    assert table.loc[0.0, "status"] == "done"
    assert table.loc[0.0, "simulated_s"] == pytest.approx(0.5, abs=0.02)
    assert table.loc[80.0, "status"] == "failed" and "slope" in table.loc[80.0, "reason"]
    # the walk ran in the worker: its log sits in the run's folder, no child's run file
    run_dirs = [d for d in (out / "runs").iterdir() if not d.name.startswith(".")]
    assert len(run_dirs) == 2
    for d in run_dirs:
        assert (d / "walk.log").is_file() and not (d / "run.json").exists()


def test_sweep_check_needs_no_out(capsys):
    assert cli.main(["sweep", "course", "--check"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["runs"] == 20
    assert cli.main(["sweep", "course"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


def test_a_walk_sweep_sweeps_the_soles_torsional_friction():
    """``sole_spin`` (m) in ``vary`` as in ``[base]``; a bad value names its key."""
    from mlmp_brian.tasks import WalkTask
    task = WalkTask()
    task.check_params({"scenario": "flat"}, {"sole_spin": [0.0, 0.06]}, "s.toml")
    assert task.options({"scenario": "flat"}, {"sole_spin": 0.06}, 3).sole_spin == 0.06
    assert task.options({"scenario": "flat", "sole_spin": 0.05}, {}, 3).sole_spin == 0.05
    assert task.options({"scenario": "flat"}, {}, 3).sole_spin is None
    for values in ([-0.01], ["0.06"], [True]):
        with pytest.raises(InputError, match="vary.sole_spin"):
            task.check_params({"scenario": "flat"}, {"sole_spin": values}, "s.toml")


def test_a_yes_no_metric_is_drawn_as_a_rate_with_its_wilson_interval(tmp_path):
    """``survived`` is a fraction of seeds: its band is a binomial interval within [0, 1],
    not mean ± sd (which left [0, 1] with three seeds)."""
    import matplotlib
    matplotlib.use("Agg")
    import numpy as np
    from mlmp_brian.sweep_results import _is_rate, plot_results, wilson_interval
    low, high = wilson_interval(3, 3)
    assert low == pytest.approx(0.4385, abs=1e-4) and high == pytest.approx(1.0)
    low, high = wilson_interval(0, 10)
    assert low == pytest.approx(0.0, abs=1e-12) and high == pytest.approx(0.2775, abs=1e-4)
    assert _is_rate([0.0, 1.0, True, np.nan]) and not _is_rate([0.0, 0.5])
    sweep = load_sweep("slope")
    rows = [{"status": "done", "slope": s, "descending": d, "seed": k,
             "survived": float((k + int(s)) % 2), "distance_m": 0.1 * k,
             "mean_speed_mps": 0.01 * k}
            for s in sweep.axes["slope"] for d in (False, True) for k in range(3)]
    paths = plot_results(sweep, pd.DataFrame(rows), tmp_path)
    assert {p.name for p in paths} >= {"curve_survived_slope_by_descending.png",
                                       "curve_distance_m_slope_by_descending.png"}
    assert all(p.stat().st_size > 10_000 for p in paths)
