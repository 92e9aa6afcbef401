"""A sweep's results: the table of every run (``results.parquet``) and its plots.

:func:`aggregate` reads each run's ``result.json`` into one row (parameters,
seed, status, reason, metrics) and writes the table atomically;
:func:`plot_results` draws heat maps (mean over seeds) and curves (mean ± sd
over seeds; a yes/no metric such as ``survived`` as the fraction of seeds with its
95 % Wilson interval) of the ``[[plot]]`` tables, or defaults from the swept axes.
"""
from pathlib import Path

import numpy as np

from mlmp_brian.sweep_file import NAME_OK, fmt
from mlmp_brian.sweep_run import finished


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


def _where_suffix(p):
    return "".join(f"_{k}={fmt(v)}" for k, v in p.get("where", {}).items())


def _heatmap(fig, ax, sweep, sel, p):
    """Mean over seeds of ``p['metric']`` on the (x, y) grid; grey where no run is done.
    Returns the file name."""
    import matplotlib
    metric = p["metric"]
    xs, ys = sweep.axes[p["x"]], sweep.axes[p["y"]]
    grid = np.full((len(ys), len(xs)), np.nan)
    for (yv, xv), v in sel.groupby([p["y"], p["x"]])[metric].mean().items():
        grid[ys.index(yv), xs.index(xv)] = v
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap)
    step_x = max(1, len(xs) // 10)
    step_y = max(1, len(ys) // 10)
    ax.set_xticks(range(0, len(xs), step_x), [fmt(v) for v in xs[::step_x]])
    ax.set_yticks(range(0, len(ys), step_y), [fmt(v) for v in ys[::step_y]])
    ax.set_ylabel(p["y"])
    fig.colorbar(im, ax=ax, label=f"{metric} (mean over seeds; grey: none)")
    return f"heatmap_{metric}_{p['x']}_{p['y']}" + _where_suffix(p) + ".png"


def _is_rate(values):
    """Whether a metric is a yes/no per run (0/1, e.g. ``survived``): its curve is the
    fraction of seeds, with a binomial interval instead of a standard deviation."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    return v.size > 0 and bool(np.all((v == 0.0) | (v == 1.0)))


def wilson_interval(k, n, confidence=0.95):
    """The Wilson score interval (low, high) of ``k`` successes in ``n`` runs."""
    from scipy.stats import binomtest
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return ci.low, ci.high


def _label(sweep, group, value):
    """``group=value`` as the sweep file gives the value (``descending=false``, not 0)."""
    same = [a for a in sweep.axes.get(group, []) if a == value]
    v = same[0] if same else value
    return f"{group}={str(v).lower() if isinstance(v, bool) else fmt(v)}"


def _curve(ax, sweep, sel, p):
    """Mean ± sd over seeds of ``p['metric']`` against x, one line per group; a yes/no
    metric (:func:`_is_rate`) as the fraction of seeds with its 95 % Wilson interval.
    Returns the file name."""
    metric = p["metric"]
    groups = p["group"] or [k for k, v in sweep.axes.items() if k != p["x"] and len(v) > 1]
    xs = sweep.axes[p["x"]]
    pos, labels = _positions(xs)
    groups = [g for g in groups if g not in p.get("where", {})]
    rate = _is_rate(sel[metric])
    for key, sub in (sel.groupby(groups) if groups else [((), sel)]):
        key = key if isinstance(key, tuple) else (key,)
        stats = sub.groupby(p["x"])[metric].agg(["mean", "std", "count", "sum"])
        xi = [pos[xs.index(v)] for v in stats.index]
        order = np.argsort(xi)
        xi = np.asarray(xi)[order]
        mean = stats["mean"].to_numpy()[order]
        if rate:
            low, high = np.array([wilson_interval(k, n) for k, n in
                                  zip(stats["sum"].to_numpy()[order],
                                      stats["count"].to_numpy()[order])]).T
        else:
            std = np.nan_to_num(stats["std"].to_numpy()[order])
            low, high = mean - std, mean + std
        label = ", ".join(_label(sweep, g, v) for g, v in zip(groups, key)) or metric
        line, = ax.plot(xi, mean, "o-", label=label)
        ax.fill_between(xi, low, high, color=line.get_color(), alpha=0.2)
    if labels:
        ax.set_xticks(pos, labels)
    if rate:
        ax.set_ylim(-0.03, 1.03)
        ax.set_ylabel(f"{metric}: fraction of seeds (95 % Wilson interval)")
    else:
        ax.set_ylabel(f"{metric} (mean ± sd over seeds)")
    if groups:
        ax.legend(fontsize=7)
    name = f"curve_{metric}_{p['x']}" + (f"_by_{'_'.join(groups)}" if groups else "")
    return name + _where_suffix(p) + ".png"


def plot_results(sweep, df, out):
    """Heat maps (mean over seeds) and curves (mean ± sd over seeds); returns paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mlmp_brian.provenance import atomic_path
    paths = []
    ok = df[df["status"] == "done"]
    for p in sweep.plots or _default_plots(sweep):
        metric = p["metric"]
        sel = ok
        for k, v in p.get("where", {}).items():
            sel = sel[sel[k] == v]
        if sel.empty or not np.issubdtype(np.asarray(sel[metric]).dtype, np.number):
            continue
        fig, ax = plt.subplots(figsize=(6, 4.5))
        if p["kind"] == "heatmap":
            fname = _heatmap(fig, ax, sweep, sel, p)
        else:
            fname = _curve(ax, sweep, sel, p)
        ax.set_xlabel(p["x"])
        ax.set_title(p.get("title") or f"{sweep.name}: {metric}")
        fig.tight_layout()
        path = Path(out) / NAME_OK.sub("-", fname)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)
        paths.append(path)
    return paths
