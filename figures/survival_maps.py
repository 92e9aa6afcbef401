"""Survival maps (issue 21 item 3): push impulse x gait phase, per direction, with and
without the recovery program; the largest impulse survived at every phase.

The paper pushes from behind once (34 N for 0.1 s, Sect. 5.3).  Here the shipped
sweep ``networks/sweeps/survival_maps.toml`` pushes the walking robot for 0.1 s with
0.5-6 N s, at six times 0.21 s apart over one stride, from behind, the left, the
front and the right, with the recovery program on and off (one seed per cell: the
phases differ).  It runs through :func:`mlmp_brian.sweep_run.run_sweep` into
``OUT/survival_maps_sweep``, so an interrupted figure resumes.  ``--quick`` runs
``survival_maps_quick.toml`` (two impulses at one time, from behind).

The figure draws one map per direction and program setting: upright 5 s after the
push (green) or not (red).  The JSON gives, per direction and setting and per push
time, the largest impulse up to which every impulse tried left the robot upright 5 s
later, and the smallest of those over the phases: the largest impulse survived at
every phase, in N s and in N s per kg of the robot (SIMBICON-style reporting).
"""
from pathlib import Path

import numpy as np

from . import common

NAME = "survival_maps"
#: push direction (deg from the heading) -> where the push comes from
FROM = {0: "behind", 90: "the left", 180: "the front", 270: "the right"}


def compute(quick=False, out_dir=".", workers=None):
    """Run (or resume) the sweep (2 local workers, 1 for ``quick``); return its table."""
    from mlmp_brian.sweep_file import find_sweep, load_sweep
    from mlmp_brian.sweep_results import results_frame
    from mlmp_brian.sweep_run import run_sweep
    sweep = load_sweep(find_sweep(NAME + ("_quick" if quick else "")))
    out = Path(out_dir) / f"{NAME}_sweep"
    run_sweep(sweep, out, workers=workers or (1 if quick else 2), log=lambda *a: None)
    df = results_frame(sweep, out)
    done = df[df["status"] == "done"].copy()
    done["impulse_ns"] = done["push.force"] * done["push.duration"]
    done["upright"] = done["upright_5s_after_push"].astype(float) > 0.5
    return {"table": done, "runs": int(len(df)), "done": int(len(done)),
            "failed": int((df["status"] == "failed").sum()), "sweep": sweep.name}


def envelope(impulses, upright):
    """The largest impulse up to which every impulse tried stood (0: the smallest fell)."""
    best = 0.0
    for impulse, up in sorted(zip(impulses, upright)):
        if not up:
            break
        best = float(impulse)
    return best


def summarize(data):
    """Per direction and recovery setting: the envelope per push time and its minimum."""
    t = data["table"]
    mass = float(t["total_mass_kg"].median())
    times = sorted(float(x) for x in t["push.time"].unique())
    rows = []
    for (direction, reflex), g in t.groupby(["push.direction", "reflex"]):
        per = [envelope(g.loc[g["push.time"] == x, "impulse_ns"],
                        g.loc[g["push.time"] == x, "upright"]) for x in times]
        rows.append({"direction_deg": float(direction),
                     "from": FROM.get(int(direction), f"{direction:g} deg"),
                     "recovery_program": bool(reflex), "per_push_time_ns": per,
                     "at_every_phase_ns": min(per), "at_every_phase_ns_per_kg": min(per) / mass,
                     "upright": int(g["upright"].sum()), "walks": int(len(g)),
                     "walking_again": int(g["walking_again"].fillna(0).astype(float).sum())})
    return {"sweep": data["sweep"], "runs": data["runs"], "done": data["done"],
            "failed": data["failed"], "total_mass_kg": mass, "push_times_s": times,
            "push_phases": [float(t.loc[t["push.time"] == x, "push_phase"].median())
                            for x in times],
            "impulses_ns": sorted(float(v) for v in t["impulse_ns"].unique()), "rows": rows}


def draw(data, out_dir):
    plt = common.pyplot()
    summary = summarize(data)
    t = data["table"]
    directions = sorted(t["push.direction"].unique())
    settings = sorted(t["reflex"].unique(), reverse=True)
    imp, times = summary["impulses_ns"], summary["push_times_s"]
    fig, axes = plt.subplots(len(settings), len(directions), squeeze=False, sharex=True,
                             sharey=True, figsize=(2.2 + 2.8 * len(directions),
                                                   1.2 + 2.6 * len(settings)))
    for row, reflex in enumerate(settings):
        for col, direction in enumerate(directions):
            ax = axes[row][col]
            g = t[(t["push.direction"] == direction) & (t["reflex"] == reflex)]
            grid = np.full((len(times), len(imp)), np.nan)
            for x, i, up in zip(g["push.time"], g["impulse_ns"], g["upright"]):
                grid[times.index(float(x)), imp.index(float(i))] = float(up)
            ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
            ax.set_xticks(range(len(imp)), [f"{v:g}" for v in imp])
            ax.set_yticks(range(len(times)), [f"{v:g}" for v in times])
            ax.set_title(f"from {FROM.get(int(direction), direction)}, program "
                         f"{'on' if reflex else 'off'}", fontsize=9)
            if row == len(settings) - 1:
                ax.set_xlabel("impulse (N s), 0.1 s push")
            if col == 0:
                ax.set_ylabel("push time (s)")
    fig.suptitle("Upright 5 s after the push (green) or not (red), one walk per cell",
                 fontsize=10)
    fig.tight_layout()
    columns = ["push_direction_deg", "recovery_program", "push_time_s", "push_phase",
               "impulse_ns", "upright_5s_after_push", "walking_again", "seed"]
    table = np.column_stack([t["push.direction"], t["reflex"].astype(float), t["push.time"],
                             t["push_phase"].astype(float), t["impulse_ns"],
                             t["upright"].astype(float),
                             t["walking_again"].fillna(0).astype(float), t["seed"]])
    files = common.write_outputs(out_dir, NAME, fig, summary, {"sweep": data["sweep"]},
                                 csv=(columns, table))
    plt.close(fig)
    return files


def main(out_dir, quick=False):
    return draw(compute(quick=quick, out_dir=out_dir), out_dir)
