"""Phase resetting (paper Sect. 4.3): a landing foot resets the rhythm.

The paper resets the RG cells when a foot lands with the centre of mass over
it, which keeps the CPG's phase locked to the body's.  Here a *landing* is a
foot's contact after at least :data:`MIN_SWING` s off the ground (so contact
chatter does not count); a landing arms the foot, and an armed foot resets as
soon as the CoM's ground projection lies in that foot's sole outline and at
least ``min_interval`` s have passed since its last reset.  A reset is a pulse
``+-amplitude * pattern`` into the RG cells for ``duration`` s (the pattern's
sign flips between the left and the right foot).  The run also starts with
the authors' anti-phase pulses (:meth:`PhaseReset.start_pulses`).
"""
import numpy as np

from mlmp_brian.geometry import point_in_polygon

#: a landing needs the foot off the ground for at least this long before (s)
MIN_SWING = 0.05


class PhaseReset:
    """Landing detection and reset pulses.

    Parameters
    ----------
    reset : dict
        The network's parsed ``[reset]`` table: ``amplitude`` (model units),
        ``duration``, ``start``, ``min_interval`` (s), ``polarity``,
        ``landing_mask`` and ``start_delay`` (s) per CPG joint.
    foot_polygon : callable
        Foot (0 left, 1 right) -> its sole outline on the ground now, shape
        (k, 2) in m, counter-clockwise (``NaoBody.foot_polygon``).

    Attributes
    ----------
    pattern : ndarray, shape (2 * n_joints,)
        Sign of the reset current into each RG cell (E then F of every joint).
    times : list of (float, int)
        (time s, foot) of every reset so far.
    """

    def __init__(self, reset, foot_polygon):
        self.reset = reset
        self.foot_polygon = foot_polygon
        polarity = reset["polarity"]
        self.pattern = np.repeat(polarity, 2) * np.tile([1.0, -1.0], len(polarity))
        self.landing_pattern = self.pattern * np.repeat(reset["landing_mask"], 2)
        self.times = []
        self._last = [-1e9, -1e9]          # s, the last reset of each foot
        self._airborne_since = [None, None]
        self._armed = [False, False]

    def start_pulses(self, pulses):
        """Add the initial anti-phase pulses to ``pulses`` (a
        :class:`~mlmp_brian.loop.pulses.Pulses`): one per group of joints with
        the same ``start_delay``, at ``start + delay``."""
        r = self.reset
        delay = np.repeat(r["start_delay"], 2)
        for d in np.unique(delay):
            start = r["start"] + d
            pulses.add(start, start + r["duration"],
                       self.pattern * r["amplitude"] * (delay == d))

    def step(self, sensors, t, pulses):
        """Look for landings at time ``t`` (s); add a reset pulse to ``pulses`` for
        each armed foot with the CoM over it.  Returns the feet that reset."""
        fired = []
        for foot in (0, 1):
            if not bool(sensors.contact[foot]):
                if self._airborne_since[foot] is None:
                    self._airborne_since[foot] = t
                continue
            if self._airborne_since[foot] is not None:     # it has just landed
                if t - self._airborne_since[foot] >= MIN_SWING:
                    self._armed[foot] = True
                self._airborne_since[foot] = None
            if self._armed[foot] and t - self._last[foot] >= self.reset["min_interval"] \
                    and point_in_polygon(sensors.com_projection, self.foot_polygon(foot)):
                sign = 1.0 if foot == 0 else -1.0
                pulses.add(t, t + self.reset["duration"],
                           sign * self.reset["amplitude"] * self.landing_pattern)
                self._armed[foot] = False
                self._last[foot] = t
                self.times.append((t, foot))
                fired.append(foot)
        return fired
