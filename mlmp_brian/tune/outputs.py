"""What a study writes: ``trials.parquet``, ``best.toml``, the plots, ``tune.json``.

Every file is written to a temporary name and renamed, so that a file under its
final name is complete; each is rewritten from the study and the walk records
at the end of every run, so a rerun brings all of them up to date.
"""
import datetime
import json
import math
from pathlib import Path

from mlmp_brian.tune.study import (ATTR_GENERATION, ATTR_INFEASIBLE, ATTR_REASON,
                                   recorded_metrics, trial_folder)


def _record(out, number, run):
    from mlmp_brian.sweep_run import finished
    return finished(out, run, trial_folder(number)) or {}


def trials_frame(study, tune, out):
    """One row per trial: number, generation, state, score(s), parameters, reason and
    each walk's status and metrics (``WALK-seed=S.METRIC``)."""
    import pandas as pd
    names = [o.name for o in tune.score.objectives]
    metrics = recorded_metrics(tune)
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = {"number": t.number, "generation": t.user_attrs.get(ATTR_GENERATION),
               "cma_generation": t.system_attrs.get("cma:generation"),
               "state": t.state.name, "infeasible": bool(t.user_attrs.get(ATTR_INFEASIBLE)),
               "reason": t.user_attrs.get(ATTR_REASON)}
        values = t.values or [None] * len(names)
        row.update({n if len(names) > 1 else "score": v for n, v in zip(names, values)})
        row.update({f"param.{p.key}": t.params.get(p.key) for p in tune.parameters})
        for walk in tune.walks:
            for seed in walk.seeds:
                run = walk.run_name(seed)
                rec = _record(out, t.number, run)
                row[f"{run}.status"] = rec.get("status")
                for m in metrics:
                    v = (rec.get("metrics") or {}).get(m)
                    row[f"{run}.{m}"] = float(v) if isinstance(v, (bool, int, float)) else None
        rows.append(row)
    return pd.DataFrame(rows)


def write_parquet(frame, path):
    from mlmp_brian.provenance import atomic_path
    with atomic_path(path) as tmp:
        frame.to_parquet(tmp, index=False)
    return Path(path)


def feasible(frame, tune):
    """The COMPLETE, feasible rows."""
    return frame[(frame["state"] == "COMPLETE") & ~frame["infeasible"]]


def best_row(frame, tune):
    """The best feasible trial's row (for several objectives: the best in the first), or
    None."""
    ok = feasible(frame, tune)
    col = "score" if "score" in frame else tune.score.objectives[0].name
    if ok.empty:
        return None
    first = tune.score.objectives[0].direction
    return ok.loc[ok[col].idxmax() if first == "maximize" else ok[col].idxmin()]


def _save(fig, path):
    from mlmp_brian.provenance import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return Path(path)


def plot_convergence(frame, tune, path):
    """Best-so-far and median score of each generation (feasible trials)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator
    col = "score" if "score" in frame else tune.score.objectives[0].name
    maximize = tune.score.objectives[0].direction == "maximize"
    fig, ax = plt.subplots(figsize=(6, 4))
    ok = feasible(frame, tune)
    if ok.empty:
        ax.text(0.5, 0.5, "no feasible trial yet", ha="center", transform=ax.transAxes)
    else:
        by = ok.groupby("generation")[col]
        gens = sorted(by.groups)
        best = by.max() if maximize else by.min()
        so_far = best.cummax() if maximize else best.cummin()
        ax.plot(gens, so_far.loc[gens], "o-", label="best so far")
        ax.plot(gens, by.median().loc[gens], "s--", label="median of the generation")
        ax.legend()
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel(col)
    ax.set_title(f"{tune.name}: {tune.sampler}, {len(frame)} trials")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return Path(path)


def plot_importance(study, tune, path):
    """Optuna's parameter importances (its default evaluator, PED-ANOVA, deterministic);
    too few trials, or any other reason it cannot be computed, is said on the plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    fig, ax = plt.subplots(figsize=(6.5, 1.4 + 0.5 * len(tune.parameters)),
                           layout="constrained")   # long key names: the title over the figure
    try:
        target = (lambda t: t.values[0]) if tune.score.multi else None
        imp = optuna.importance.get_param_importances(study, target=target)
        if not imp:
            raise ValueError("no importance computed")
        keys = list(imp)[::-1]
        ax.barh(keys, [imp[k] for k in keys])
        ax.set_xlabel("importance (Optuna PED-ANOVA, sums to 1)")
    except Exception as exc:    # a plot never fails the study
        done = sum(t.state.name == "COMPLETE" for t in study.get_trials(deepcopy=False))
        ax.text(0.5, 0.5, f"too few trials for importances ({done} complete):\n"
                f"{str(exc)[:80]}", ha="center", va="center", transform=ax.transAxes,
                wrap=True)
        ax.set_axis_off()
    fig.suptitle(f"{tune.name}: parameter importance")
    _save(fig, path)
    plt.close(fig)
    return Path(path)


def best_header(tune, command, row, score_col):
    """The comment header of ``best.toml``."""
    date = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return [f"The best trial of the tune file {Path(tune.path).resolve()}",
            f"command: {command}",
            f"trial {int(row['number'])}, generation {row['generation']}, "
            f"{score_col} = {row[score_col]:.6g} ({tune.score.objectives[0].direction}; "
            f"mean over {sum(len(w.seeds) for w in tune.walks)} walks)",
            f"date: {date}", "Format: docs/network-file.md; search: docs/tuning.md."]


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v.item() if hasattr(v, "item") else v


def summary(study, tune, frame, out, paths):
    """The JSON summary: best score and parameters, trials done / failed, paths."""
    row = best_row(frame, tune)
    col = "score" if "score" in frame else tune.score.objectives[0].name
    counts = frame["state"].value_counts().to_dict() if not frame.empty else {}
    return {"tune": tune.name, "study": study.study_name,
            "best_score": None if row is None else _clean(row[col]),
            "best_trial": None if row is None else int(row["number"]),
            "best_params": {} if row is None else
            {p.key: _clean(row[f"param.{p.key}"]) for p in tune.parameters},
            "trials": len(frame), "complete": int(counts.get("COMPLETE", 0)),
            "failed": int(counts.get("FAIL", 0)), "running": int(counts.get("RUNNING", 0)),
            "infeasible": int(frame["infeasible"].sum()) if not frame.empty else 0,
            "paths": {k: str(v) for k, v in paths.items()}}


def write_json_file(path, data):
    from mlmp_brian.provenance import write_json
    return write_json(path, json.loads(json.dumps(data, default=str)))
