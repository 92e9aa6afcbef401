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


#: how far (m) the CoM must go on within :data:`AGAIN_WITHIN_S` of a push's end
AGAIN_DISTANCE_M = 0.3
AGAIN_WITHIN_S = 10.0


def gait_phase(t, landings):
    """Fraction of the stride at time ``t`` (s): the time since the last left landing
    over the stride (that landing to the next left one; without a next one, the
    stride before).  Landings of one foot in a row (the sole bouncing within one
    stance) count once, at the first.  None before the second left landing, and None
    when there is no later left landing and the stride in progress has already
    lasted longer than the one before (the gait stopped: no phase to tell)."""
    steps = []
    for tl, foot in landings:
        if not steps or steps[-1][1] != foot:
            steps.append((tl, foot))
    left = [tl for tl, foot in steps if foot == 0]
    before = [tl for tl in left if tl <= t]
    if not before:
        return None
    k = left.index(before[-1])
    if k + 1 < len(left):
        stride = left[k + 1] - left[k]
    elif k >= 1:
        stride = left[k] - left[k - 1]
        if t - left[k] > stride:
            return None
    else:
        return None
    return (t - left[k]) / stride if stride > 0 else None


def disturbances(config):
    """(start s, end s) of every push and ball of a :class:`LoopConfig` (a ball acts
    when it reaches the torso)."""
    from mlmp_brian.perturbations import ball_arrival_s
    out = [(s, s + d) for _, d, s, _ in config.pushes]
    out += [(ball_arrival_s(b),) * 2 for b in config.balls]
    return sorted(out)


def push_outcome(rec, facts, windows):
    """What the disturbances did (the summary's fields of a pushed walk).

    ``windows``: (start s, end s) of each push or ball (:func:`disturbances`).
    ``upright_5s_after_push``: no fall up to 5 s after the last one's end (and the
    run got there); ``walking_again``: the CoM at least :data:`AGAIN_DISTANCE_M`
    further forward (+x) within :data:`AGAIN_WITHIN_S` of that end, and no fall by
    then (the run got there); ``distance_after_push_m``: the CoM's x at the end of the walk (or at its
    fall) less at that end; ``push_phase``: :func:`gait_phase` at the first one's start.
    """
    import numpy as np
    end = max(e for _, e in windows)
    t, x = np.asarray(rec["t"], float), np.asarray(rec["com"][:, 0], float)
    fell = facts["fall_time_s"]
    stop = len(t) if fell is None else int(np.searchsorted(t, fell))
    k0 = min(int(np.searchsorted(t, end)), max(stop - 1, 0))
    window = slice(k0, min(stop, int(np.searchsorted(t, end + AGAIN_WITHIN_S, "right"))))
    again = bool(stop > k0 and x[window].max() - x[k0] >= AGAIN_DISTANCE_M)
    return {"upright_5s_after_push": standing_after(facts, end + 5.0),
            "walking_again": again and standing_after(facts, end + AGAIN_WITHIN_S),
            "distance_after_push_m": float(x[stop - 1] - x[k0]) if stop > k0 else 0.0,
            "push_phase": gait_phase(min(s for s, _ in windows), facts["landings"])}
