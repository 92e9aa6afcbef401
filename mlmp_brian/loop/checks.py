"""Checks of a closed-loop run's state: a run that went wrong stops with a reason.

Each check returns ``None`` when all is well, else the reason (one line),
which the loop turns into a :class:`~mlmp_brian.errors.SimulationFailed`.
"""
import math

import numpy as np

#: the body counts as exploded beyond these values
MAX_SPEED = 50.0        # m/s of the torso
MAX_DISTANCE = 100.0    # m from the start
#: an RG membrane potential beyond this has diverged (the walking cells stay within +-10)
MAX_MEMBRANE = 1e4


def network_problem(angles, V):
    """NaN in the joint angle targets (rad) or the RG potentials ``V``, or a
    diverging ``V`` (beyond :data:`MAX_MEMBRANE`)."""
    # the common case in two reductions: NaN fails the comparison, and a sum of
    # finite angles is finite (one that overflows takes the full checks below)
    if np.abs(V).max() <= MAX_MEMBRANE and math.isfinite(angles.sum()):
        return None
    if not (np.all(np.isfinite(angles)) and np.all(np.isfinite(V))):
        return "non-finite values in the network (RG V or joint command)"
    if np.max(np.abs(V)) > MAX_MEMBRANE:
        return f"non-finite growth in the network: |RG V| > {MAX_MEMBRANE:g}"
    return None


def body_problem(sensors, last, first, control_dt):
    """NaN in the body's joint angles or CoM, or an exploding body: the torso
    faster than :data:`MAX_SPEED` since the ``last`` reading (``control_dt`` s
    before) or the CoM further than :data:`MAX_DISTANCE` from the ``first``."""
    s = sensors
    if not (math.isfinite(s.q.sum() + s.com.sum())
            or np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.com))):
        return "non-finite values in the body state"
    # in Python floats (cheaper than NumPy's scalars at every tick)
    speed = math.dist(s.base_position.tolist(), last.base_position.tolist()) / control_dt
    (x, y, _), (x0, y0, _) = s.com.tolist(), first.com.tolist()
    if math.hypot(x - x0, y - y0) > MAX_DISTANCE or speed > MAX_SPEED:
        return "the body exploded (torso speed or distance out of bounds)"
    return None
