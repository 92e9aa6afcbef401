"""Gait measures of a closed-loop recording: distance, speed, steps, drift, heading.

All functions take plain arrays (a recording from :mod:`mlmp_brian.recording`)
and return numbers in SI units, so they can be tested on synthetic data.
"""
import math

import numpy as np

#: a landing counts as a step if the foot was off the ground at least this long (s)
MIN_SWING_S = 0.05


def landings(t, contact, min_swing_s=MIN_SWING_S):
    """Times and feet of the foot landings.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time (s).
    contact : ndarray of bool, shape (n, 2)
        Left / right sole touches the ground.
    min_swing_s : float
        A landing needs at least this long in the air before it (s); shorter
        breaks of contact are chatter of a sole rolling on its edge.

    Returns
    -------
    list of (float, int)
        ``(time s, foot)`` with foot 0 left and 1 right, in time order.
    """
    t = np.asarray(t, dtype=float)
    contact = np.asarray(contact, dtype=bool)
    out = []
    for foot in (0, 1):
        c = contact[:, foot]
        lift = None
        for k in range(1, len(c)):
            if c[k - 1] and not c[k]:
                lift = t[k]
            elif not c[k - 1] and c[k] and lift is not None:
                if t[k] - lift >= min_swing_s:
                    out.append((float(t[k]), foot))
                lift = None
    out.sort()
    return out


def alternating_steps(landing_list):
    """The landings that are steps: each foot's first landing after the other foot's.

    A step runs from one foot's landing to the other foot's (the textbook
    definition), so a foot that lifts and lands again before the other foot has
    landed (a hop, or a shuffle on one foot) makes no new step.

    Parameters
    ----------
    landing_list : list of (float, int)
        ``(time s, foot)`` in time order, as :func:`landings` returns.

    Returns
    -------
    list of (float, int)
        The subset that alternates feet, in time order.
    """
    out = []
    for tl, foot in landing_list:
        if not out or out[-1][1] != foot:
            out.append((tl, foot))
    return out


def walking_direction(slope_deg):
    """Unit vector of "forward along the ground": +x, tilted up a positive slope."""
    a = math.radians(slope_deg)
    return np.array([math.cos(a), 0.0, math.sin(a)])


def gait_summary(t, com, torso_rpy, contact, slope_deg=0.0, fall_time_s=None):
    """The walk's measures up to the fall (or the end of the run).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time (s).
    com : ndarray, shape (n, 3)
        Whole-body centre of mass (m).
    torso_rpy : ndarray, shape (n, 3)
        Torso roll, pitch, yaw (rad).
    contact : ndarray of bool, shape (n, 2)
    slope_deg : float
        Ground slope; distance is measured along it.
    fall_time_s : float, optional
        If the robot fell, only the time before counts.

    Returns
    -------
    dict
        ``distance_m`` (forward along the walking direction, along the slope on
        a slope), ``mean_speed_mps``, ``lateral_drift_m`` (absolute sideways
        displacement), ``heading_change_deg``, ``steps`` (landings that alternate feet, see
        :func:`alternating_steps`), ``step_length_m``
        (distance per step), ``cadence_steps_per_s``, ``walking_time_s``.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return {"distance_m": 0.0, "mean_speed_mps": 0.0, "lateral_drift_m": 0.0,
                "heading_change_deg": 0.0, "steps": 0, "step_length_m": None,
                "cadence_steps_per_s": 0.0, "walking_time_s": 0.0}
    end = len(t) - 1
    if fall_time_s is not None:
        end = int(np.clip(np.searchsorted(t, fall_time_s), 1, len(t) - 1))
    com = np.asarray(com, dtype=float)
    disp = com[end] - com[0]
    u = walking_direction(slope_deg)
    distance = float(disp @ u)
    lateral = float(abs(disp[1]))
    yaw = np.unwrap(np.asarray(torso_rpy, dtype=float)[:end + 1, 2])
    heading = math.degrees(yaw[-1] - yaw[0])
    duration = float(t[end] - t[0]) + float(t[1] - t[0])
    steps = alternating_steps(landings(t[:end + 1], np.asarray(contact)[:end + 1]))
    n = len(steps)
    return {
        "distance_m": distance,
        "mean_speed_mps": distance / duration if duration > 0 else 0.0,
        "lateral_drift_m": lateral,
        "heading_change_deg": heading,
        "steps": n,
        "step_length_m": distance / n if n else None,
        "cadence_steps_per_s": n / duration if duration > 0 else 0.0,
        "walking_time_s": duration,
    }
