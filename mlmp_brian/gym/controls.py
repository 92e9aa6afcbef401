"""The environment's actions: descending controls, each a network parameter with bounds.

An action is one value per :class:`Control`: a parameter key of the network
(``JOINT.POP.param``, the joint a glob such as ``*AnklePitch`` that sets both
sides; see ``--at`` in docs/cli.md) and its bounds.  The default set
(:func:`default_controls`) is the paper's descending controls for every
joint group of the walking circuit: PF ``alpha_MLR`` and ``theta_MLR``
(eqs. 9-10) and RG ``sigma_s``, ``sigma_f`` (eqs. 5-7).
"""
import math
from dataclasses import dataclass

import numpy as np

from mlmp_brian.errors import InputError

#: the default controls of each joint group: (population.parameter, low, high)
DEFAULT_BOUNDS = (("PF.alpha_MLR", 0.0, 2.0),      # PF slope factor (1: the file's gait)
                  ("PF.theta_MLR", -1.0, 1.0),     # PF threshold: + extension, - flexion
                  ("RG.sigma_s", 0.0, 25.0),       # slow conductance (17.5: the walk)
                  ("RG.sigma_f", 0.0, 25.0))       # fast conductance
#: the joint groups the default set controls (both sides each)
DEFAULT_GROUPS = ("HipPitch", "HipRoll", "KneePitch", "AnklePitch", "AnkleRoll")


@dataclass(frozen=True)
class Control:
    """One action component: a network parameter ``key`` kept in ``[low, high]``."""

    key: str
    low: float
    high: float


def default_controls(groups=DEFAULT_GROUPS):
    """The paper's four descending controls for each joint group (both sides)."""
    return [Control(f"*{g}.{param}", lo, hi) for g in groups for param, lo, hi in DEFAULT_BOUNDS]


def as_controls(items, source="controls"):
    """A list of :class:`Control` from ``Control`` objects or ``(key, low, high)`` tuples.

    Raises
    ------
    InputError
        An item that is not a key with finite bounds ``low < high``, or a key twice.
    """
    out = []
    for n, item in enumerate(items):
        try:
            key, low, high = (item.key, item.low, item.high) if isinstance(item, Control) else item
            low, high = float(low), float(high)
        except (TypeError, ValueError):
            raise InputError(f"expected (key, low, high), got {item!r}", source, n) from None
        if not (isinstance(key, str) and math.isfinite(low) and math.isfinite(high)
                and low < high):
            raise InputError(f"expected a key and finite bounds low < high, got {item!r}",
                             source, key if isinstance(key, str) else n)
        out.append(Control(key, low, high))
    keys = [c.key for c in out]
    for k in keys:
        if keys.count(k) > 1:
            raise InputError("a key controlled twice", source, k)
    if not out:
        raise InputError("expected at least one control", source)
    return out


class ControlWriter:
    """Write an action into a closed loop's network arrays.

    Parameters
    ----------
    loop : ClosedLoop
        The built loop (its schedule resolves and checks each key now).
    controls : list of Control
    """

    def __init__(self, loop, controls):
        self.controls = controls
        self.schedule = loop.schedule
        self._writes = [loop.schedule.writes(c.key, "controls") for c in controls]
        self.low = np.array([c.low for c in controls], dtype=np.float32)
        self.high = np.array([c.high for c in controls], dtype=np.float32)

    def current(self):
        """The value each control has now in the network (the first cell it writes),
        float64: written back, the values are the network's own to the last bit."""
        out = []
        for writes in self._writes:
            arr, sel, _ = writes[0]
            out.append(float(np.asarray(arr[sel]).ravel()[0]))
        return np.array(out)

    def write(self, action):
        """Write one action (clipped to the bounds); returns the values written."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (len(self.controls),):
            raise InputError(f"expected an action of shape ({len(self.controls)},), got "
                             f"{a.shape}", "action")
        if not np.all(np.isfinite(a)):
            raise InputError("the action has a non-finite value", "action")
        a = np.clip(a, self.low, self.high)
        for writes, value in zip(self._writes, a):
            self.schedule.write(writes, float(value))
        return a
