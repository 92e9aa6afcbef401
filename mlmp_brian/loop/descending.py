"""The descending controller: the supraspinal level that steers the CPG.

The paper sets its descending controls by hand for each ground (Sect. 5.2.2:
alpha_MLR = -0.2, theta_MLR = 0.15 for the ankles at 11 deg).  Here the
controller sets them at every control tick from what the robot senses and what
it is asked, never from the simulator's ground truth:

- :class:`SlopeEstimator`: the ground slope along the heading from the
  inertial unit's torso pitch and the leg's joint angles.  NAO's hip, knee and
  ankle pitch axes are parallel, so the sole's pitch in the world is the
  torso's pitch plus the three joint angles; a sole flat on the ground has the
  ground's inclination.  The soles are weighted by their force sensors' load
  (the stance sole counts, the swinging one not), and the estimate is
  low-pass filtered over a few steps.
- :class:`DescendingController`: each control of the network file's
  ``[descending.controls]`` maps the estimated slope (deg) and the target
  speed (m/s) to a value (piecewise linear, :func:`numpy.interp`, held beyond
  its points; see :func:`control_value`) and writes it into the network's
  parameter arrays.

The file's table: :mod:`mlmp_brian.network_descending`.
"""
import bisect
import math

import numpy as np

from mlmp_brian.network_descending import cells_of

#: the pitch joints of each leg, hip to ankle (their axes are parallel on NAO)
LEG_PITCH = (("LHipPitch", "LKneePitch", "LAnklePitch"),
             ("RHipPitch", "RKneePitch", "RAnklePitch"))


def speed_term(control, speed, points=None):
    """The speed map's part of a control at ``speed`` (m/s): its value (a control with
    only a speed map), its factor (a control with both) or None (no speed map).
    ``points``: its :func:`speed_points` if already known."""
    points = points or speed_points(control)
    if points is None:
        return None
    # numpy.interp's value, in Python floats (during the speed's rise, at every tick)
    return interp(float(speed), *points)


def interp(x, xp, fp):
    """:func:`numpy.interp` of one float, in Python floats: the same value, bit for
    bit (NumPy's formula, ``slope * (x - xp[j]) + fp[j]``, and its ends), at a
    tenth of the cost of a NumPy call (the controller calls it at every tick).

    ``xp``: strictly increasing tuple of floats; ``fp``: the values there.
    """
    if x != x:                  # NaN
        return x
    j = bisect.bisect_right(xp, x) - 1
    if j < 0:
        return fp[0]
    if j >= len(xp) - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    value = slope * (x - xp[j]) + fp[j]
    if value != value:          # NumPy tries from the other end
        value = slope * (x - xp[j + 1]) + fp[j + 1]
        if value != value and fp[j] == fp[j + 1]:
            value = fp[j]
    return value


def slope_points(control):
    """A control's slope map as two tuples of floats (``at``, ``value``) for
    :func:`interp`, or None (no slope map)."""
    s = control["slope"]
    if s is None:
        return None
    return tuple(map(float, s["at"])), tuple(map(float, s["value"]))


def speed_points(control):
    """A control's speed map as two tuples of floats for :func:`interp`: ``at`` and its
    ``value`` (a control with only a speed map) or ``factor``; None without one."""
    v = control["speed"]
    if v is None:
        return None
    return (tuple(map(float, v["at"])),
            tuple(map(float, v["value" if control["slope"] is None else "factor"])))


def control_value(control, slope, speed, term=None, points=None):
    """One control's value at an estimated ``slope`` (deg) and target ``speed`` (m/s).

    The slope map's value, times the speed map's factor if it has both maps;
    a control with only a speed map takes the speed map's value.  ``term``: the
    control's :func:`speed_term` at ``speed`` if already known; ``points``: its
    :func:`slope_points` if already known."""
    if term is None:
        term = speed_term(control, speed)
    if control["slope"] is None:
        return term
    value = interp(float(slope), *(points or slope_points(control)))
    if term is not None:
        value *= term
    return value


class SlopeEstimator:
    """The ground slope (deg, positive uphill along the heading) from the robot's senses.

    Parameters
    ----------
    leg_index : sequence of 2 sequences of int
        Indices in ``Sensors.q`` of each leg's hip, knee and ankle pitch (left, right).
    time_constant : float
        Time constant (s) of the first-order low-pass filter of the estimate.
    min_load : float
        Total load (N) on the soles' force sensors below which a reading is skipped
        (the robot is in the air or falling).
    limit : float
        The estimate is clipped to ``[-limit, limit]`` deg.
    control_dt : float
        The control tick (s).
    """

    def __init__(self, leg_index, time_constant, min_load, limit, control_dt):
        self.legs = np.asarray(leg_index, dtype=int)
        self._legs = [[int(i) for i in leg] for leg in self.legs]
        self.gain = 1.0 - math.exp(-control_dt / time_constant)
        self.min_load, self.limit = min_load, limit
        self.state = np.zeros(1)          # deg; recorded at every tick
        self._started = False

    def reading(self, sensors):
        """The unfiltered slope (deg) of one reading, or None if the soles carry too little."""
        # in Python floats, summed in NumPy's order for these sizes (the same bits)
        left, right = sensors.fsr.tolist()
        load = (left[0] + left[1] + left[2] + left[3], right[0] + right[1] + right[2] + right[3])
        total = load[0] + load[1]
        if total < self.min_load:
            return None
        q, pitch = sensors.q.tolist(), float(sensors.torso_rpy[1])
        sole = [pitch + (q[i] + q[j] + q[k]) for i, j, k in self._legs]
        # a pitch about +y turns the sole's toes down: uphill is a negative pitch
        return -math.degrees((load[0] * sole[0] + load[1] * sole[1]) / total)

    def step(self, sensors):
        """Update with one reading; returns the estimate (deg).  The first usable
        reading starts the filter (the robot feels the ground it stands on)."""
        r = self.reading(sensors)
        if r is not None:
            r = min(self.limit, max(-self.limit, r))
            if self._started:
                self.state[0] += self.gain * (r - self.state[0])
            else:
                self.state[0], self._started = r, True
        return self.state[0]


class DescendingController:
    """Write the descending controls of ``[descending.controls]`` at every tick.

    Parameters
    ----------
    spec : NetworkSpec
        The network; ``spec.descending`` is its parsed ``[descending]`` table.
    groups : dict
        Population name -> Brian2 group (``CPG.groups``), whose parameter arrays
        are written in place.
    ramp : StartupRamp
        Told of every PF ``alpha_MLR`` the controller sets, so that during the
        start-up ramp the value is where the ramp aims.
    leg_index : sequence of 2 sequences of int
        As for :class:`SlopeEstimator`.
    control_dt : float
        The control tick (s).
    speed : float, optional
        The target speed (m/s); default the file's ``descending.speed``.
    """

    def __init__(self, spec, groups, ramp, leg_index, control_dt, speed=None):
        d = spec.descending
        self.speed = d["speed"] if speed is None else float(speed)
        # gait initiation at start_speed: held through the start-up ramp, then a linear
        # rise to the target over speed_rise seconds
        self.start_speed = self.speed if d["start_speed"] is None else d["start_speed"]
        self.hold = spec.startup["ramp"] if spec.startup else 0.0
        self.rise = d["speed_rise"]
        e = d["estimate"]
        self.estimator = SlopeEstimator(leg_index, e["time_constant"], e["min_load"],
                                        e["limit"], control_dt)
        self.ramp = ramp
        self.names = list(d["controls"])
        self.controls = [d["controls"][n] for n in self.names]
        self.values = np.zeros(len(self.names))      # recorded at every tick
        self._writes = self._targets(spec, groups, self.controls)
        self._terms, self._terms_speed = None, None     # speed_term of each, at that speed
        self._points = [slope_points(c) for c in self.controls]
        self._speed_points = [speed_points(c) for c in self.controls]

    @staticmethod
    def _targets(spec, groups, controls):
        """[(array, cell indices, control of each cell, is PF alpha_MLR)]: every array
        the controls write, each in one indexing per tick (no two controls share a
        cell: the file's checker refuses it, ``network_descending._check_overlap``)."""
        cells = {}                       # (pop, name) -> {cell: control index}
        for k, control in enumerate(controls):
            for pop, j, name in cells_of(spec, control, spec.path, "descending"):
                n = len(groups[pop].variables[name].get_value())
                for cell in (range(n) if j is None else (2 * j, 2 * j + 1)):
                    cells.setdefault((pop, name), {})[cell] = k
        return [(groups[pop].variables[name].get_value(), np.array(list(owner), dtype=int),
                 np.array(list(owner.values()), dtype=int), (pop, name) == ("PF", "alpha_MLR"))
                for (pop, name), owner in cells.items()]

    def speed_at(self, t):
        """The speed command (m/s) at time ``t`` (s)."""
        if t <= self.hold or self.speed == self.start_speed:
            return self.start_speed
        if t >= self.hold + self.rise:
            return self.speed
        return self.start_speed + (self.speed - self.start_speed) * (t - self.hold) / self.rise

    @property
    def slope(self):
        """The current slope estimate (deg)."""
        return float(self.estimator.state[0])

    def step(self, sensors):
        """Estimate the slope from ``sensors`` and write every control; returns the values.

        Called at the start of a tick, before the start-up ramp, which then scales
        the ramped ``alpha_MLR`` cells towards the values written here."""
        slope = self.estimator.step(sensors)
        speed = self.speed_at(sensors.time)
        if speed != self._terms_speed:        # the speed maps only change with the speed
            self._terms = [speed_term(c, speed, p)
                           for c, p in zip(self.controls, self._speed_points)]
            self._terms_speed = speed
        values = self.values
        for k, c in enumerate(self.controls):
            values[k] = control_value(c, slope, speed, self._terms[k], self._points[k])
        for arr, idx, owner, is_alpha in self._writes:
            v = values[owner]
            arr[idx] = v
            if is_alpha:
                self.ramp.aim(idx, v)
        return values



def check_schedule(spec, keys, source="--at"):
    """InputError if a scheduled key sets a cell the controller sets at every tick
    (the schedule's value would be overwritten one tick later)."""
    from mlmp_brian.network_descending import check_not_controlled
    check_not_controlled(spec, keys, source, "the schedule")


def descending_summary(loop, rec):
    """The controller's part of ``summary.json`` (None if it did not run).

    ``target_speed_mps``, ``mean_estimated_slope_deg`` (over the recorded ticks),
    and per control its key, what it reads and the mean, minimum and maximum
    value it set."""
    ctl = getattr(loop, "descending", None)
    if ctl is None or "descending_slope_deg" not in rec or not len(rec["t"]):
        return None
    values = np.asarray(rec["descending_controls"], dtype=float)
    return {"target_speed_mps": ctl.speed,
            "mean_estimated_slope_deg": float(np.mean(rec["descending_slope_deg"])),
            "controls": {n: {"keys": c["keys"], "mean": float(values[:, k].mean()),
                             "min": float(values[:, k].min()), "max": float(values[:, k].max())}
                         for k, (n, c) in enumerate(zip(ctl.names, ctl.controls))}}
