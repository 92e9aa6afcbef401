"""What a finished walk's recording says beyond the gait: the end of a terrain reached,
standing after a push, the Poincaré analysis of the torso's pitch (Figs. 10-11).

Used by :mod:`mlmp_brian.experiments.walk` (the summary) and
:mod:`mlmp_brian.walk_result` (a notebook's plots).
"""
from pathlib import Path


def reached_end_at(rec, terrain, fell_at):
    """First time (s) the CoM's x passed the terrain's last segment's start before any
    fall, or None (also on the plane, ``terrain`` None)."""
    import numpy as np
    if terrain is None or len(rec["t"]) == 0:
        return None
    past = rec["com"][:, 0] >= terrain.end_start
    if fell_at is not None:
        past &= rec["t"] < fell_at
    hits = np.flatnonzero(past)
    return float(rec["t"][hits[0]]) if len(hits) else None


def standing_after(facts, t):
    """Whether the robot had not fallen by time ``t`` (s) and the run reached it."""
    if facts["fall_time_s"] is not None:
        return facts["fall_time_s"] > t
    return facts["simulated_s"] >= t - 1e-9


def poincare_fit(rec, facts):
    """Figs. 10-11: the Poincaré analysis of torso pitch up to the fall; returns
    (its result, :func:`mlmp_brian.analysis.poincare.poincare`; the recording up to the fall)."""
    import numpy as np

    from mlmp_brian.analysis.poincare import poincare
    t = rec["t"]
    end = len(t)
    if facts["fall_time_s"] is not None:
        end = int(np.searchsorted(t, facts["fall_time_s"]))
    cut = {k: v[:end] if getattr(v, "ndim", 0) and len(v) == len(t) else v
           for k, v in rec.items()}
    return poincare(cut["t"], cut["torso_rpy"][:, 1]), cut


def poincare_summary(rec, facts, out=None):
    """The Poincaré analysis' summary fields; writes its plot into the folder ``out``
    (None: no plot)."""
    from mlmp_brian import walk_plots
    fp, cut = poincare_fit(rec, facts)
    if out is not None:
        walk_plots.poincare(cut, fp, Path(out) / "poincare.png",
                            "torso inclination (pitch): phase diagram, return map, cobweb")
    return {"r_star": fp["r_star"], "map_slope": fp["map_slope"], "returns": fp["returns"],
            "fitted": fp["fitted"], "residual_sd": fp["residual_sd"],
            "section": "torso pitch maxima (inclination velocity + to -)"}
