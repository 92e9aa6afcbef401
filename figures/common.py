"""Shared helpers of the figure scripts: building, measuring, writing.

Every figure writes ``NAME.png``, the data behind it (``NAME.npz`` or ``.csv``)
and ``NAME.json`` (the measured numbers and provenance).
"""
from pathlib import Path

import numpy as np

#: E (extensor) blue, F (flexor) red, as in the paper's Fig. 6
COLOR_E = "tab:blue"
COLOR_F = "tab:red"


def setup():
    """Configure Brian2 once (Cython target, cached) before anything is built."""
    from mlmp_brian import engine
    engine.configure()


def pyplot():
    """matplotlib with the non-interactive Agg backend (figures never open windows)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def single_cells(n, network="one_joint", name="cpg"):
    """``n`` isolated Rowat–Selverston cells: the one-joint circuit, replicated, with
    its RG -> RG mutual inhibition set to zero, so that each RG-E cell is one cell."""
    from mlmp_brian.network import build, load_network
    cpg = build(load_network(network), replicas=n, name=name)
    cpg.synapses[("RG", "RG")].w = 0.0
    return cpg


def write_outputs(out_dir, name, fig, summary, parameters, arrays=None, csv=None):
    """Write ``NAME.png``, ``NAME.npz`` (``arrays``) or ``NAME.csv`` and ``NAME.json``.

    Parameters
    ----------
    csv : tuple (header list, 2-D array), optional
    """
    from mlmp_brian.provenance import atomic_path, provenance, write_json
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"png": out / f"{name}.png", "json": out / f"{name}.json"}
    with atomic_path(files["png"]) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    if arrays is not None:
        files["data"] = out / f"{name}.npz"
        with atomic_path(files["data"]) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)
    if csv is not None:
        header, table = csv
        files["data"] = out / f"{name}.csv"
        with atomic_path(files["data"]) as tmp:
            np.savetxt(tmp, np.asarray(table), delimiter=",", header=",".join(header),
                       comments="", fmt="%.6g")
    write_json(files["json"], {"figure": name, "summary": summary,
                               "files": {k: v.name for k, v in files.items()},
                               "provenance": provenance(seed=None, parameters=parameters)})
    return files


def crossing_times(t, x, level=0.0):
    """Times (linear interpolation) at which ``x`` crosses ``level`` upwards."""
    x = np.asarray(x) - level
    k = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


def period(t, x, t_from=0.0):
    """Mean period (s) of the upward zero crossings of ``x - mean(x)`` after ``t_from``;
    NaN if fewer than three crossings."""
    m = t >= t_from
    tc = crossing_times(t[m], x[m], np.mean(x[m]))
    return float(np.mean(np.diff(tc))) if len(tc) >= 3 else float("nan")


def duty_cycle(t, x, level, t_from=0.0):
    """Fraction of time (after ``t_from``) that ``x`` spends above ``level``."""
    m = t >= t_from
    return float(np.mean(np.asarray(x)[m] > level))
