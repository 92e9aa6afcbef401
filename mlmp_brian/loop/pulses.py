"""Pulses of injected current: the one mechanism of every run.

A :class:`Pulses` schedule holds rectangular pulses, each a vector of currents
(model units, one per RG cell or stimulus channel) from ``start`` to ``end``
(s).  The closed loop asks it for the current at every control tick
(:meth:`Pulses.current`, written into the RG layer's ``i_drive``); the
open-loop runs render it once on their time grid (:meth:`Pulses.render`) into
the values of a Brian2 ``TimedArray``
(:func:`mlmp_brian.simulate.stimulus_array`).  Both use the same rule: a pulse
is on at time ``t`` when ``start - EPS <= t < end - EPS``, and the pulses on
at one time add up in the order they were added.
"""
import numpy as np

#: a time this close before a pulse's start or end counts as at it (s): the
#: control and integration grids (k * dt) carry rounding errors of ~1e-16 s
EPS = 1e-9


class Pulses:
    """A schedule of rectangular current pulses.

    Parameters
    ----------
    n : int
        Length of each pulse's current vector (RG cells or stimulus channels).
    """

    def __init__(self, n):
        self.n = int(n)
        self._items = []           # (start s, end s, current vector)

    def __len__(self):
        return len(self._items)

    def add(self, start, end, values):
        """Inject ``values`` (model units, shape (n,)) from ``start`` until ``end`` (s)."""
        values = np.asarray(values, dtype=float)
        if values.shape != (self.n,):
            raise ValueError(f"a pulse needs {self.n} values, got shape {values.shape}")
        self._items.append((start, end, values))

    def clear(self):
        """Drop every pulse (a motor-program switch overrides the resets under way)."""
        self._items = []

    def current(self, t, out):
        """Write the summed current at time ``t`` (s) into ``out`` (shape (n,)).

        Pulses that have ended are dropped, so ``t`` must not go back."""
        out[:] = 0.0
        if self._items:
            self._items = [x for x in self._items if t < x[1] - EPS]
            for start, _end, values in self._items:
                if start - EPS <= t:
                    out[:] += values
        return out

    def render(self, times):
        """The summed current at each of ``times`` (s): shape (len(times), n)."""
        times = np.asarray(times, dtype=float)
        out = np.zeros((len(times), self.n))
        for start, end, values in self._items:
            out[(times >= start - EPS) & (times < end - EPS)] += values
        return out
