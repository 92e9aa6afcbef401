"""``mlmp tune``: tune files, scoring, best.toml, the study's bookkeeping, resuming.

The fast tests build studies by hand (records written as the sweep machinery
writes them, no walk); one in-process 1 s walk checks the list of summary
fields a score may read; the slow test runs a tiny CMA-ES study on a real
2-worker Dask cluster, kills a worker mid-trial and reruns.
"""
import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mlmp_brian import cli
from mlmp_brian.errors import InputError
from mlmp_brian.network import load_network
from mlmp_brian.tune import check_tune, load_tune, shipped_tunes
from mlmp_brian.tune.keys import set_keys
from mlmp_brian.tune.objective import (INFEASIBLE, PUSH_METRICS, WALK_METRICS, fall_cost,
                                       trial_values)

GOOD = """
[tune]
network = "nao_walking_paper"
sampler = "cmaes"
trials = 4
population = 2
seed = 0
[parameters]
"HipPitch.PF.alpha" = { low = 0.01, high = 0.03 }
"RG.tau_m" = { low = 0.05, high = 0.1, log = true }
[[walks]]
scenario = "flat"
duration = 1.0
seeds = [0]
[score]
weights = { distance_m = 10.0, lateral_drift_m = -5.0 }
fall_penalty = 2.0
constraints = [ { metric = "steps", min = 1 } ]
"""


def _write(tmp_path, text, name="t.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


BAD = {   # what is changed -> (replace this, by that, the key the error names)
    "unknown key": ('seed = 0', 'seed = 0\nsed = 1', "tune.sed"),
    "bounds reversed": ('low = 0.01, high = 0.03', 'low = 0.03, high = 0.01',
                        "parameters.HipPitch.PF.alpha"),
    "log with low <= 0": ('low = 0.05, high = 0.1, log', 'low = 0.0, high = 0.1, log',
                          "parameters.RG.tau_m.low"),
    "unknown --set key": ('"RG.tau_m"', '"RG.tau_q"', "parameters.RG.tau_q"),
    "unknown joint": ('"HipPitch.PF.alpha"', '"Elbow.PF.alpha"', "parameters.Elbow.PF.alpha"),
    "a walk's --set key": ('seeds = [0]', 'seeds = [0]\nset = { "PF.beta" = 1 }',
                           "walks[0].set.PF.beta"),
    "metric no walk writes": ('distance_m = 10.0', 'distance_mm = 10.0',
                              "score.weights.distance_mm"),
    "push metric without a push": ('metric = "steps"', 'metric = "upright_5s_after_push"',
                                   "score.constraints[0].metric"),
    "empty battery": ('[[walks]]\nscenario = "flat"\nduration = 1.0\nseeds = [0]', '',
                      "walks"),
    "nsga2 without objectives": ('sampler = "cmaes"', 'sampler = "nsga2"', "tune.sampler"),
    # slope_modulation: gone with issue 20 (the descending controller: descending, speed)
    "unknown walk option": ('duration = 1.0', 'duration = 1.0\nslope_modulation = true',
                            "walks[0].slope_modulation"),
    "speed not positive": ('duration = 1.0', 'duration = 1.0\nspeed = -0.05', "walks[0].speed"),
    "descending not a flag": ('duration = 1.0', 'duration = 1.0\ndescending = 1',
                              "walks[0].descending"),
    "bad push": ('seeds = [0]', 'seeds = [0]\npush = ["x"]', "walks[0].push[0]"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_tune_file_is_one_line_exit_2_before_anything(tmp_path, capsys, case):
    old, new, key = BAD[case]
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new))
    out = tmp_path / "out"
    for extra in (["--check"], ["--workers", "1"]):
        status = cli.main(["tune", str(path), "--out", str(out)] + extra)
        err = capsys.readouterr().err.strip()
        assert status == 2, err
        assert len(err.splitlines()) == 1, err
        assert str(path) in err and f": {key}: " in err, err
        assert not out.exists()          # no study.db, no walk folder


@pytest.mark.parametrize("old, new, key", [
    ('"HipPitch.PF.alpha"', '"KneePitch.PF.theta_MLR"', "parameters.KneePitch.PF.theta_MLR"),
    ('seeds = [0]', 'seeds = [0]\nset = { "*HipPitch.PF.alpha_MLR" = 1.0 }',
     "walks[0].set.*HipPitch.PF.alpha_MLR"),
])
def test_a_key_the_descending_controller_sets_is_refused_while_it_runs(tmp_path, capsys, old,
                                                                        new, key):
    """The controller sets it at every tick, so searching or setting it changes nothing:
    one line naming the key; with the walks' controller off the file checks."""
    text = GOOD.replace('"nao_walking_paper"', '"nao_walking"').replace(old, new)
    assert cli.main(["tune", str(_write(tmp_path, text)), "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f": {key}: " in err, err
    assert "descending = false" in err
    off = text.replace("duration = 1.0", "duration = 1.0\ndescending = false")
    assert cli.main(["tune", str(_write(tmp_path, off, "off.toml")), "--check"]) == 0


def test_good_file_checks_and_expands_pairs_and_globs(tmp_path, capsys):
    path = _write(tmp_path, GOOD.replace('"RG.tau_m"', '"*AnklePitch.PF.alpha"')
                  .replace("low = 0.05, high = 0.1", "low = 6.0, high = 20.0"))
    assert cli.main(["tune", str(path), "--out", str(tmp_path / "o"), "--check"]) == 0
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line["parameters"] == {"HipPitch.PF.alpha": ["LHipPitch.PF.alpha",
                                                        "RHipPitch.PF.alpha"],
                                  "*AnklePitch.PF.alpha": ["LAnklePitch.PF.alpha",
                                                           "RAnklePitch.PF.alpha"]}
    # x0: the base circuit's values (networks/nao_walking_paper.toml: hip pitch PF alpha
    # 0.02, ankle pitch 12.0)
    assert line["x0"]["HipPitch.PF.alpha"] == pytest.approx(0.02)
    assert line["x0"]["*AnklePitch.PF.alpha"] == pytest.approx(12.0)
    assert line["x0_from"] == {"HipPitch.PF.alpha": "base", "*AnklePitch.PF.alpha": "base"}
    assert not (tmp_path / "o").exists()


def test_a_walk_sets_the_descending_controller_and_the_target_speed(tmp_path):
    """[[walks]] keys descending and speed are mlmp walk's --no-descending and --speed:
    they reach the walk's options, the scenario's default where a walk leaves them."""
    from mlmp_brian.tasks import WalkTask
    text = GOOD.replace("seeds = [0]\n", "seeds = [0]\n[[walks]]\nname = 'slow-off'\n"
                        "scenario = 'uphill'\nduration = 1.0\ndescending = false\n"
                        "speed = 0.05\n")
    tune = load_tune(_write(tmp_path, text))
    check_tune(tune)
    flat, off = (WalkTask().options(w.base, {}, 0) for w in tune.walks)
    assert (flat.descending, flat.speed) == (None, None)
    assert (off.descending, off.speed, off.scenario) == (False, 0.05, "uphill")


def test_pair_base_name_is_the_mirror_rules_two_joints():
    spec = load_network("nao_walking")
    assert set_keys(spec, "HipPitch.PF.alpha") == ["LHipPitch.PF.alpha", "RHipPitch.PF.alpha"]
    assert set_keys(spec, "LHipPitch.PF.alpha") == ["LHipPitch.PF.alpha"]
    assert set_keys(spec, "RG.tau_m") == ["RG.tau_m"]
    assert set_keys(spec, "*Knee*.M") == ["LKneePitch.M", "RKneePitch.M"]


def test_shipped_tune_files_are_valid():
    paths = shipped_tunes()
    assert "example" in {p.stem for p in paths}
    for p in paths:
        check_tune(load_tune(p))


# ------------------------------------------------------------------ the objective

def _rec(status="done", **metrics):
    base = {"distance_m": 1.0, "lateral_drift_m": 0.1, "fell": False, "fall_time_s": None,
            "steps": 5}
    return {"status": status, "reason": None if status == "done" else "crash",
            "metrics": dict(base, **metrics)}


def test_weights_fall_penalty_and_mean_over_walks(tmp_path):
    score = load_tune(_write(tmp_path, GOOD)).score
    out = trial_values({"a": _rec(), "b": _rec(distance_m=2.0, fell=True, fall_time_s=0.25)},
                       score, {"a": 1.0, "b": 1.0})
    a = 10 * 1.0 - 5 * 0.1
    b = 10 * 2.0 - 5 * 0.1 - 2.0 * (1.0 - 0.25) / 1.0      # an early fall costs 3/4 of 2
    assert out["state"] == "COMPLETE" and not out["infeasible"]
    assert out["walks"] == {"a": [pytest.approx(a)], "b": [pytest.approx(b)]}
    assert out["values"][0] == pytest.approx((a + b) / 2)
    assert fall_cost({"fell": True, "fall_time_s": 0.9}, 1.0, 2.0) < \
        fall_cost({"fell": True, "fall_time_s": 0.1}, 1.0, 2.0)
    assert fall_cost({"fell": False, "fall_time_s": None}, 1.0, 2.0) == 0.0


def test_minimize_adds_the_fall_penalty(tmp_path):
    score = load_tune(_write(tmp_path, GOOD.replace("[score]",
                                                    '[score]\ndirection = "minimize"'))).score
    out = trial_values({"a": _rec(fell=True, fall_time_s=0.5)}, score, {"a": 1.0})
    assert out["values"][0] == pytest.approx(10 - 0.5 + 1.0)


def test_constraint_makes_the_trial_infeasible_with_the_reason(tmp_path):
    score = load_tune(_write(tmp_path, GOOD)).score
    out = trial_values({"a": _rec(), "b": _rec(steps=0)}, score, {"a": 1.0, "b": 1.0})
    assert out["state"] == "COMPLETE" and out["infeasible"]
    assert out["values"] == [-INFEASIBLE]
    assert "walk b" in out["reason"] and "steps" in out["reason"]


def test_failed_walk_or_nan_metric_fails_the_trial(tmp_path):
    score = load_tune(_write(tmp_path, GOOD)).score
    out = trial_values({"a": _rec(), "b": _rec(status="failed")}, score, {"a": 1, "b": 1})
    assert out["state"] == "FAIL" and "walk b: crash" in out["reason"]
    out = trial_values({"a": _rec(distance_m=float("nan"))}, score, {"a": 1})
    assert out["state"] == "FAIL" and "distance_m" in out["reason"]


def test_walk_metrics_are_fields_of_a_real_walk_summary(tmp_path):
    from mlmp_brian.experiments.walk import WalkOptions, run_walk
    summary = run_walk(WalkOptions(scenario="flat", duration=1.0, seed=0), tmp_path / "w",
                       progress=lambda total, label: _Quiet())
    for m in WALK_METRICS:
        assert m in summary, m
        assert summary[m] is None or isinstance(summary[m], (bool, int, float)), m
    assert not set(PUSH_METRICS) & set(summary)      # written by pushed walks only


class _Quiet:
    def update(self, n=1):
        pass

    def close(self):
        pass


# ------------------------------------------------------------------ best.toml

def _effective(spec):
    """Every joint's value of every population parameter, M, posture and range."""
    out = {}
    for j in spec.joints:
        for pop, model in spec.models.items():
            for n, default in model.parameters.items():
                v = j.parameters.get(pop, {}).get(n, spec.parameters.get(pop, {}).get(n, default))
                out[(j.name, pop, n)] = float(np.asarray(v))
        out[(j.name, "M")], out[(j.name, "posture")] = j.M, j.posture
        out[(j.name, "range")] = tuple(float(x) for x in j.range)
    return out


@pytest.mark.parametrize("base", ["nao_walking_paper", "nao_walking", "one_joint"])
def test_best_toml_loads_as_the_base_with_the_overrides(tmp_path, base):
    from mlmp_brian.tune.best_file import write_best
    spec = load_network(base)
    j0 = spec.joint_names[0]
    values = {"RG.tau_m": 0.0811, "PF.alpha": 0.031, f"{j0}.PF.theta": 0.2,
              f"{j0}.posture": 0.11, f"{j0}.M": 0.9, "RG.sigma_s": 4.1}
    if base != "one_joint":
        values.update(set_keys_values(spec, "HipPitch.PF.alpha", 0.021))
    path = write_best(tmp_path / "out" / "best.toml", base, values, ["a header"])
    assert path.read_text().startswith("# a header\n")
    assert _effective(load_network(path)) == _effective(load_network(base, overrides=values))


def test_best_toml_writes_descending_values_and_map_points(tmp_path):
    """A search of the descending controller's values (two points of one map, a point of
    another, a scalar and an estimate key) writes a file that loads as the overrides."""
    from mlmp_brian.tune.best_file import write_best
    values = {"descending.controls.ankle_theta.slope.value.2": -0.7,
              "descending.controls.ankle_theta.slope.value.0": 0.2,
              "descending.controls.hip_swing.speed.factor.1": 0.8,
              "descending.speed": 0.1, "descending.slope_estimate.time_constant": 0.4}
    path = write_best(tmp_path / "best.toml", "nao_walking", values, ["a header"])
    got = load_network(path).descending
    want = load_network("nao_walking", overrides=values).descending
    assert got["controls"]["ankle_theta"]["slope"]["value"].tolist() == [0.2, 0.0, -0.7]
    assert got["controls"]["hip_swing"]["speed"]["factor"][1] == 0.8
    for name, c in want["controls"].items():
        for which in ("slope", "speed"):
            if c[which] is not None:
                for field, a in c[which].items():
                    assert got["controls"][name][which][field].tolist() == a.tolist(), name
    assert got["speed"] == 0.1 and got["estimate"]["time_constant"] == 0.4


def set_keys_values(spec, key, value):
    return {k: value for k in set_keys(spec, key)}


# ------------------------------------------------------------------ the study's bookkeeping

def _fake_walks(tune, trial, out, status="done", **metrics):
    """Write the records the sweep machinery would write for a trial's walks."""
    from mlmp_brian.provenance import write_json
    from mlmp_brian.tune.study import trial_folder
    recs = {}
    for w in tune.walks:
        for s in w.seeds:
            rec = dict(_rec(status, **metrics), name=w.run_name(s), seed=s)
            d = Path(out) / trial_folder(trial.number) / w.run_name(s)
            d.mkdir(parents=True)
            write_json(d / "result.json", rec)
            recs[w.run_name(s)] = {"record": rec, "duration": w.duration}
    return recs


def test_rerun_completes_running_trials_and_writes_everything(tmp_path):
    from mlmp_brian.tune.run import write_outputs
    from mlmp_brian.tune.study import default_storage, next_batch, open_study, tell
    tune = load_tune(_write(tmp_path, GOOD))
    out = tmp_path / "out"
    out.mkdir()
    study = open_study(tune, default_storage(out), {"HipPitch.PF.alpha": 0.02,
                                                    "RG.tau_m": 0.07})
    first = next_batch(study, tune, budget=4)
    assert [t.number for t in first] == [0, 1]
    tell(study, first[0], _fake_walks(tune, first[0], out, distance_m=0.5), tune)
    # trial 1 is left RUNNING (its process was killed): a new process resumes it
    again = open_study(tune, default_storage(out), {"HipPitch.PF.alpha": 0.02,
                                                    "RG.tau_m": 0.07})
    batch = next_batch(again, tune, budget=4)
    assert [t.number for t in batch] == [1]           # the survivor first, alone
    assert batch[0].params == first[1].params
    tell(again, batch[0], _fake_walks(tune, batch[0], out, status="failed"), tune)
    batch = next_batch(again, tune, budget=3)
    assert [t.number for t in batch] == [2]           # then new trials, within the budget
    tell(again, batch[0], _fake_walks(tune, batch[0], out, steps=0), tune)
    frame, paths = write_outputs(again, tune, out, "mlmp tune t.toml --out out")
    assert list(frame["state"]) == ["COMPLETE", "FAIL", "COMPLETE", "RUNNING"][:len(frame)]
    assert frame.loc[1, "reason"].startswith("walk flat-seed=0: crash")
    assert frame.loc[2, "infeasible"] and "steps" in frame.loc[2, "reason"]
    table = pd.read_parquet(out / "trials.parquet")
    for col in ("number", "generation", "state", "score", "reason", "infeasible",
                "param.HipPitch.PF.alpha", "param.RG.tau_m", "flat-seed=0.status",
                "flat-seed=0.distance_m", "flat-seed=0.fell"):
        assert col in table, col
    assert list(table["generation"]) == [0, 0, 1]
    assert table.loc[0, "score"] == pytest.approx(10 * 0.5 - 0.5)
    best = (out / "best.toml").read_text()
    assert "trial 0" in best and "command: mlmp tune t.toml" in best
    assert _effective(load_network(out / "best.toml")) == _effective(load_network(
        "nao_walking_paper", overrides={
            "LHipPitch.PF.alpha": table.loc[0, "param.HipPitch.PF.alpha"],
            "RHipPitch.PF.alpha": table.loc[0, "param.HipPitch.PF.alpha"],
            "RG.tau_m": table.loc[0, "param.RG.tau_m"]}))
    for name in ("convergence.png", "importance.png"):
        assert (out / name).stat().st_size > 1000
    assert next_batch(again, tune, budget=3) == []    # the budget is spent


def test_a_study_of_other_parameters_is_refused(tmp_path):
    from mlmp_brian.tune.study import default_storage, open_study
    tune = load_tune(_write(tmp_path, GOOD))
    out = tmp_path / "out"
    out.mkdir()
    open_study(tune, default_storage(out), {"HipPitch.PF.alpha": 0.02, "RG.tau_m": 0.07})
    other = load_tune(_write(tmp_path, GOOD.replace("high = 0.03", "high = 0.04")))
    with pytest.raises(InputError, match="searches something else"):
        open_study(other, default_storage(out), {"HipPitch.PF.alpha": 0.02, "RG.tau_m": 0.07})


def test_cmaes_first_generation_starts_at_x0_and_learns_from_the_stored_trials(tmp_path):
    """The search space is known up front: generation 0 is CMA-ES around x0 (not random
    start-up trials); a new process restores the CMA state from the stored trials."""
    from mlmp_brian.tune.study import default_storage, next_batch, open_study, tell
    tune = load_tune(_write(tmp_path, GOOD.replace("population = 2", "population = 4")
                            .replace("trials = 4", "trials = 12")))
    out = tmp_path / "out"
    out.mkdir()
    x0 = {"HipPitch.PF.alpha": 0.012, "RG.tau_m": 0.095}
    study = open_study(tune, default_storage(out), x0)
    gen0 = next_batch(study, tune, budget=12)
    assert all(t.system_attrs.get("cma:generation") == 0 for t in gen0)
    # around x0 (the low corner), not uniform over the bounds
    assert np.mean([t.params["HipPitch.PF.alpha"] for t in gen0]) < 0.02
    for t in gen0:   # the score rewards a high alpha
        tell(study, t, _fake_walks(tune, t, out, distance_m=100 * t.params[
            "HipPitch.PF.alpha"]), tune)
    resumed = open_study(tune, default_storage(out), x0)
    gen1 = next_batch(resumed, tune, budget=12)
    assert all(t.system_attrs.get("cma:generation") == 1 for t in gen1)
    assert all(t.user_attrs["generation"] == 1 for t in gen1)


# ------------------------------------------------------------------ a real cluster

def _walk_results(out):
    return {p.parent.relative_to(out).as_posix(): p.stat().st_mtime_ns
            for p in Path(out).glob("runs/trial-*/*/result.json")}


@pytest.mark.slow       # 39 s with warm caches, 125 s when its workers compile
def test_killing_a_worker_mid_trial_loses_no_trial(tmp_path):
    """A tiny CMA-ES study (2 parameters, 1 s walks, 2 generations of 2) on 2 workers;
    one worker is killed while walks run; the rerun accounts for every trial and
    redoes no finished walk."""
    from distributed import Client, LocalCluster

    from mlmp_brian.tune import run_tune
    cache = os.environ.get("MLMP_TEST_SWEEP_CACHE")
    tune = load_tune(_write(tmp_path, GOOD.replace("seeds = [0]", "seeds = [0, 1]")))
    check_tune(tune)     # Brian2 is imported in the main thread (its signal handler)
    out = tmp_path / "out"
    result = {}

    def study():
        try:
            result.update(run_tune(tune, out, scheduler=cluster.scheduler_address,
                                   cache_root=cache, progress=False, log=lambda m: None))
        except Exception as exc:     # shown by the assertion below
            result["error"] = repr(exc)

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        t = threading.Thread(target=study)
        t.start()
        deadline = time.time() + 240
        while len(_walk_results(out)) < 2 and time.time() < deadline and not result:
            time.sleep(0.2)
        assert "error" not in result, result
        assert len(_walk_results(out)) < 8, "the study ended before the kill"
        os.kill(list(client.run(os.getpid).values())[0], signal.SIGKILL)
        t.join(400)
        assert not t.is_alive()
    assert "error" not in result, result
    assert result["trials"] == 4 and result["running"] == 0
    assert result["complete"] + result["failed"] == 4
    before = _walk_results(out)
    again = run_tune(tune, out, workers=2, cache_root=cache, progress=False,
                     log=lambda m: None)
    assert again["told_here"] == 0 and again["trials"] == 4
    assert _walk_results(out) == before                 # no finished walk redone
    table = pd.read_parquet(out / "trials.parquet")
    assert set(table["state"]) <= {"COMPLETE", "FAIL"}
    assert table.loc[table.state == "FAIL", "reason"].notna().all()
    assert (out / "best.toml").is_file() or again["complete"] == 0
    extended = run_tune(tune, out, workers=2, trials=6, cache_root=cache, progress=False,
                        log=lambda m: None)
    assert extended["trials"] == 6 and extended["told_here"] == 2
    assert all(v == before[k] for k, v in _walk_results(out).items() if k in before)


MULTI = GOOD.replace('sampler = "cmaes"', 'sampler = "nsga2"').replace(
    'weights = { distance_m = 10.0, lateral_drift_m = -5.0 }',
    'objectives = [ { name = "far", weights = { distance_m = 1 } },\n'
    '  { name = "straight", weights = { lateral_drift_m = 1 }, direction = "minimize" } ]')


@pytest.mark.parametrize("text, columns", [
    (MULTI, ["far", "straight"]),
    (GOOD.replace('sampler = "cmaes"', 'sampler = "tpe"'), ["score"]),
    (GOOD.replace('sampler = "cmaes"', 'sampler = "random"'), ["score"]),
    # CMA-ES on one parameter: Optuna 5.1 runs the full CMA on 1-D
    (GOOD.replace('"RG.tau_m" = { low = 0.05, high = 0.1, log = true }', ''), ["score"])])
def test_every_sampler_runs_generations_and_writes_its_table(tmp_path, text, columns):
    from mlmp_brian.tune.run import write_outputs
    from mlmp_brian.tune.study import default_storage, next_batch, open_study, tell
    tune = load_tune(_write(tmp_path, text))
    check_tune(tune)
    out = tmp_path / "out"
    out.mkdir()
    study = open_study(tune, default_storage(out), {p.key: p.low for p in tune.parameters})
    for _ in range(2):
        for t in next_batch(study, tune, budget=4):
            tell(study, t, _fake_walks(tune, t, out, distance_m=t.params[
                "HipPitch.PF.alpha"]), tune)
    frame, paths = write_outputs(study, tune, out, "mlmp tune t.toml --out out")
    assert list(frame["state"]) == ["COMPLETE"] * 4 and set(columns) <= set(frame)
    assert list(frame["generation"]) == [0, 0, 1, 1]
    if tune.sampler == "cmaes":
        assert list(frame["cma_generation"]) == [0, 0, 1, 1]
    assert (out / "best.toml").is_file()
    if tune.score.multi:    # the best in the first objective
        best = int(frame.loc[frame["far"].idxmax(), "number"])
        assert f"# trial {best}, generation" in (out / "best.toml").read_text()


def test_check_needs_no_out_but_a_run_does(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["tune", "example", "--check"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["tune"] == "example"
    assert cli.main(["tune", "example"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]
    assert list(tmp_path.iterdir()) == []            # nothing created


PROGRAM = """
[tune]
network = "nao_walking"
trials = 4
population = 2
[parameters]
"programs.recovery.joints.LHipPitch.PF.alpha_MLR" = { low = 30.0, high = 300.0, log = true }
"programs.recovery.joints.*AnklePitch.SN.VF.alpha" = { low = 0.8, high = 8.0, log = true }
[[walks]]
scenario = "push"
seeds = [0]
[score]
weights = { distance_m = 1.0 }
"""


def test_a_tune_file_searches_the_recovery_program(tmp_path):
    """The recovery program's values are --set keys a tune file searches (the retired
    push circuit's tune file searched them: docs/lab-notes/2026-12-17-retired-circuits/);
    a glob names both ankles."""
    tune = load_tune(_write(tmp_path, PROGRAM))
    expanded = check_tune(tune)
    keys = {k for e in expanded.values() for v in e.values() for k in v}
    assert "programs.recovery.joints.LHipPitch.PF.alpha_MLR" in keys
    assert {"programs.recovery.joints.LAnklePitch.SN.VF.alpha",
            "programs.recovery.joints.RAnklePitch.SN.VF.alpha"} <= keys


LAB_NOTES = Path(__file__).resolve().parents[1] / "docs" / "lab-notes"
#: the searches kept with lab notes (the retired circuits', the front push's)
RECORDED = sorted(LAB_NOTES.glob("*/networks/tunes/*.toml"))


def test_the_lab_notes_keep_their_searches():
    names = {(p.parts[-4], p.stem) for p in RECORDED}
    assert ("2026-12-17-retired-circuits", "nao_walking_push") in names
    assert ("2026-12-25-front-push", "nao_walking_recovery_front") in names


@pytest.mark.parametrize("path", RECORDED, ids=lambda p: f"{p.parts[-4]}/{p.stem}")
def test_the_recorded_searches_still_check(path):
    """Every search ships: the tune files kept with lab notes (the retired circuits', a
    search not adopted) find their circuits in the record's own networks/ folder (the
    tune file's parent) and pass the check."""
    tune = load_tune(path)
    check_tune(tune)
    assert Path(tune.base).parent == path.parent.parent
