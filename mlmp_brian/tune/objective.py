"""Scoring: a walk's summary -> its score; a trial's walks -> its value(s).

A walk scores ``sum(weight * metric)`` per objective; a fall at time ``t`` of a
walk of ``duration`` costs ``fall_penalty * (duration - t) / duration`` (taken
from the score when maximising, added when minimising), so an early fall costs
more than a late one and a walk that stays up costs nothing.  A trial's value is
the mean over its walks.  A constraint outside its bounds in any walk makes the
trial infeasible: it is told the worst value :data:`INFEASIBLE` (finite, so
that CMA-ES can rank it) and the reason is kept.  A walk that failed (crash,
timeout, NaN) fails its trial; a fall is no failure, it is scored.
"""
import math

#: the numeric fields of a walk's ``summary.json`` (``experiments.walk.summary_of``) a
#: score may read; ``fell`` counts as 0/1, ``fall_time_s`` is None without a fall
WALK_METRICS = ("simulated_s", "fell", "fall_time_s", "distance_m", "mean_speed_mps",
                "lateral_drift_m", "heading_change_deg", "steps", "step_length_m",
                "cadence_steps_per_s", "slope_deg", "wall_s", "real_time_factor",
                "phase_resets", "walking_time_s", "total_mass_kg")
#: written only by walks with a push
PUSH_METRICS = ("upright_5s_after_push", "walking_again", "distance_after_push_m")
#: the magnitude told for an infeasible trial (the worst possible, but finite)
INFEASIBLE = 1.0e9


class WalkFailed(Exception):
    """A walk's record that cannot be scored (failed run, missing or NaN metric)."""


def worst(direction):
    """The value told for an infeasible trial."""
    return -INFEASIBLE if direction == "maximize" else INFEASIBLE


def _value(metrics, name):
    v = metrics.get(name)
    if isinstance(v, bool):
        return float(v)
    if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise WalkFailed(f"metric {name} is {v!r}")
    return float(v)


def fall_cost(metrics, duration, penalty):
    """``penalty * (duration - t) / duration`` for a fall at ``t`` s, else 0."""
    t = metrics.get("fall_time_s")
    if not metrics.get("fell") or t is None or not penalty:
        return 0.0
    return penalty * max(0.0, duration - float(t)) / duration


def walk_scores(metrics, score, duration):
    """One walk's score per objective (list), from its metrics.

    Raises
    ------
    WalkFailed
        A weighted metric is missing, None or NaN.
    """
    cost = fall_cost(metrics, duration, score.fall_penalty)
    out = []
    for o in score.objectives:
        s = sum(w * _value(metrics, m) for m, w in o.weights.items())
        out.append(s - cost if o.direction == "maximize" else s + cost)
    return out


def violation(metrics, score):
    """Why a walk breaks a constraint (a string), or None."""
    for metric, lo, hi in score.constraints:
        v = metrics.get(metric)
        if isinstance(v, bool):
            v = float(v)
        if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
            return f"{metric} is {v!r} (constraint {_bounds(lo, hi)})"
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            return f"{metric} = {v:.6g} outside {_bounds(lo, hi)}"
    return None


def _bounds(lo, hi):
    return " and ".join(x for x in (f">= {lo:g}" if lo is not None else "",
                                     f"<= {hi:g}" if hi is not None else "") if x)


def trial_values(records, score, durations):
    """A trial's outcome from its walks' records.

    Parameters
    ----------
    records : dict
        Walk run name -> its ``result.json`` record (``status``, ``reason``, ``metrics``).
    score : Score
    durations : dict
        Walk run name -> its duration (s).

    Returns
    -------
    dict
        ``state`` (``"COMPLETE"`` or ``"FAIL"``), ``values`` (one per objective, None
        if failed), ``reason`` (why failed or infeasible, else None), ``infeasible``
        and ``walks`` (run name -> its scores).
    """
    per_walk, reason, infeasible = {}, None, False
    for name, rec in records.items():
        if rec.get("status") != "done":
            return _failed(f"walk {name}: {rec.get('reason') or 'failed'}")
        try:
            per_walk[name] = walk_scores(rec.get("metrics", {}), score, durations[name])
        except WalkFailed as exc:
            return _failed(f"walk {name}: {exc}")
        why = violation(rec.get("metrics", {}), score)
        if why and not infeasible:
            infeasible, reason = True, f"infeasible: walk {name}: {why}"
    if infeasible:
        values = [worst(d) for d in score.directions]
    else:
        values = [sum(v[k] for v in per_walk.values()) / len(per_walk)
                  for k in range(len(score.objectives))]
    return {"state": "COMPLETE", "values": values, "reason": reason, "infeasible": infeasible,
            "walks": per_walk}


def _failed(reason):
    return {"state": "FAIL", "values": None, "reason": reason, "infeasible": False, "walks": {}}
