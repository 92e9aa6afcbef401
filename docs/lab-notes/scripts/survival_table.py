"""The largest push impulse survived at every gait phase, per direction (issue 21 item 3).

Reads the table of ``mlmp sweep networks/sweeps/survival_maps.toml`` and prints, for
each push direction and with the recovery program on and off, per push time the
largest impulse (force x duration) up to which every impulse tried left the robot
upright 5 s later, and the smallest of those over the phases: the largest impulse
survived at every phase, in N s and in N s per kg of the robot's mass
(SIMBICON-style).  As Markdown; with ``--figure PNG`` it also draws the eight maps
(direction x recovery program on/off) in one figure.

Run: ``python docs/lab-notes/scripts/survival_table.py DIR/results.parquet [--figure PNG]``
"""
import argparse

import numpy as np
import pandas as pd

NAMES = {0: "behind", 90: "the left", 180: "the front", 270: "the right"}


def envelope(rows):
    """The largest impulse up to which every impulse tried stood (0 if the smallest fell)."""
    best = 0.0
    for impulse, up in sorted(zip(rows["impulse"], rows["upright_5s_after_push"])):
        if not up:
            break
        best = impulse
    return best


def figure(t, path):
    """The maps: upright 5 s later (green) or not (red), impulse x push time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    directions = sorted(t["push.direction"].unique())
    impulses = sorted(t["impulse"].unique())
    times = sorted(t["push.time"].unique())
    fig, axes = plt.subplots(2, len(directions), figsize=(3.2 * len(directions), 6.2),
                             sharex=True, sharey=True, squeeze=False)
    for row, reflex in enumerate((True, False)):
        for col, direction in enumerate(directions):
            ax = axes[row][col]
            g = t[(t["push.direction"] == direction) & (t["reflex"] == reflex)]
            grid = np.full((len(times), len(impulses)), np.nan)
            for _, r in g.iterrows():
                grid[times.index(r["push.time"]), impulses.index(r["impulse"])] = \
                    float(r["upright_5s_after_push"])
            ax.imshow(grid, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
            ax.set_xticks(range(len(impulses)), [f"{v:g}" for v in impulses])
            ax.set_yticks(range(len(times)), [f"{v:g}" for v in times])
            ax.set_title(f"from {NAMES.get(int(direction), direction)}, "
                         f"program {'on' if reflex else 'off'}", fontsize=9)
            if row == 1:
                ax.set_xlabel("impulse (N s), 0.1 s push")
            if col == 0:
                ax.set_ylabel("push time (s)")
    fig.suptitle("Upright 5 s after the push (green) or not (red); one walk per cell")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table")
    ap.add_argument("--figure", default=None)
    args = ap.parse_args(argv)
    t = pd.read_parquet(args.table)
    t = t[t.status == "done"].copy()
    t["impulse"] = t["push.force"] * t["push.duration"]
    t["upright_5s_after_push"] = t["upright_5s_after_push"].astype(float) > 0.5
    mass = float(t["total_mass_kg"].median())
    times = sorted(t["push.time"].unique())
    print(f"| from | recovery program | {' | '.join(f'{x:g} s' for x in times)} | "
          f"at every phase (N s) | (N s/kg) |")
    print("|---" * (len(times) + 4) + "|")
    for (direction, reflex), g in t.groupby(["push.direction", "reflex"]):
        per = [envelope(g[g["push.time"] == x]) for x in times]
        worst = min(per)
        print(f"| {NAMES.get(int(direction), direction)} | {'on' if reflex else 'off'} | "
              + " | ".join(f"{v:g}" for v in per) + f" | **{worst:g}** | {worst / mass:.3f} |")
    print(f"\nmass {mass:.3f} kg; {len(t)} walks; impulses tried: "
          f"{', '.join(f'{v:g}' for v in sorted(t['impulse'].unique()))} N s")
    if args.figure:
        figure(t, args.figure)


if __name__ == "__main__":
    main()
