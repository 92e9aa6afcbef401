"""Motor programs and their triggers (paper Sect. 5.3).

A motor program (the ``[programs.recovery]`` table) is a new set of RG
patterns, PF shapes and sensory-neuron gains for some joints, switched in when
the accelerometer says the body is being pushed.  Three receptors may trigger
it (:class:`Trigger`): the reading averaged over a window (foot impacts give
spikes of tens of m/s^2 for one tick, a push a sustained force), a rise within
one tick (the onset of a push, a phasic receptor), and a reading above a level
on every tick of a short time (a sustained force; an impact lasts one tick).

The rise receptor may be gated by the descending controller's slope estimate
(``rise_max_slope``): on a slope a step's jolt rises as fast as a push's onset
(docs/lab-notes/2026-12-17-uphill.md), so there only the window mean and the
sustained level may switch, as the supraspinal level sets a reflex's gain by
the task.  It may also be gated by the accelerometer's own upward reading
(``rise_min_vertical``): a push presses the standing body sideways or forwards
while its weight stays on the feet (9.81 m/s^2 upwards, give or take the
step), whereas the one-tick forward jolts that fired on flat ground came as the
torso dropped in near free fall after a bounce (0.9 and 1.3 m/s^2 upwards;
docs/lab-notes/2026-12-22-trigger-and-speed.md).
And it may ask the rise to reach a level (``rise_min_level``): a push from
behind lifts the forward reading to a push's level within the tick, whereas the
step's own rebound from a backward dip (a heel strike jolted by sensor noise or
delay, or the end of a push from the front) rises as fast to near zero.

A program with a ``resume`` table hands the body back to the walking pattern
(:class:`Upright`): once the body has stood upright on both feet for ``hold`` s,
judged from what it senses (the IMU's tilt and rate, each sole's share of the
FSR load), the body stands up from the program's crouch into the walking posture
over ``blend`` s (a switch straight back to the gait stands it up so fast that it
falls forward), then starts walking again with a new start-up ramp; the
descending controller takes over again and the trigger may switch again after a
quiet second.
"""
import math

import numpy as np

from mlmp_brian.signals import SIGNALS

#: no switch in the first second: the robot settles on its feet (s)
QUIET_START = 1.0


def numpy_mean(values):
    """``float(numpy.mean(values))`` of a list of floats, computed in Python floats in
    NumPy's order (its pairwise summation: eight partial sums from 8 values on), so
    the same value to the last bit at a fraction of a NumPy call's cost (the trigger
    averages its window at every tick).  Lists longer than 128 (where NumPy's
    summation recurses) go to NumPy."""
    n = len(values)
    if n > 128:
        return float(np.mean(values))
    if n < 8:
        total = 0.0
        for x in values:
            total += x
    else:
        r = values[:8]
        end = n - n % 8
        for i in range(8, end, 8):
            for j in range(8):
                r[j] += values[i + j]
        total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for i in range(end, n):
            total += values[i]
    return (0.0 + total) / n            # NumPy adds the sum to its identity, 0.0


class Trigger:
    """The three receptors of a motor program on one accelerometer reading.

    Parameters
    ----------
    program : dict
        The parsed program: ``threshold`` (m/s^2, of the window mean),
        ``window`` (s), ``rise`` (m/s^2 within one tick, or None) and
        ``sustained`` (``{level m/s^2, duration s}`` or None).
    control_dt : float
        Control tick (s).

    Attributes
    ----------
    mean : float
        The reading averaged over the window (m/s^2), at the last step.
    """

    def __init__(self, program, control_dt):
        self.threshold = program["threshold"]
        self.rise = program["rise"]
        self.level = None
        self._sustain_ticks = None
        if program["sustained"] is not None:
            self.level = program["sustained"]["level"]
            self._sustain_ticks = max(1, int(round(program["sustained"]["duration"] / control_dt)))
        self._window = [0.0] * max(1, int(round(program["window"] / control_dt)))
        self.mean = 0.0
        self._prev = 0.0
        self._above = 0            # consecutive ticks above the sustained level
        self._ticks = 0

    def step(self, value, rise_on=True):
        """Take one tick's reading (m/s^2); returns whether any receptor fires
        (the rise receptor only if ``rise_on``)."""
        self._window[self._ticks % len(self._window)] = float(value)
        self.mean = numpy_mean(self._window)
        rose = (rise_on and self.rise is not None and self._ticks > 0
                and value - self._prev > self.rise)
        self._prev = value
        held = False
        if self._sustain_ticks is not None:
            self._above = self._above + 1 if value > self.level else 0
            held = self._above >= self._sustain_ticks
        self._ticks += 1
        return self.mean > self.threshold or rose or held


class Upright:
    """Whether the body stands again after a motor program (its ``resume`` table).

    Judged over the last ``hold`` s from what the body senses: the torso's roll and
    pitch (IMU) stayed within ``tilt`` on every tick, the gyrometer's norm averaged
    under ``rate`` (the legs may still step in place), and each sole carried on
    average at least ``load`` of the FSR total (the body is on both feet, not on one);
    nothing counts before ``after`` s since the switch.

    Parameters
    ----------
    resume : dict
        ``after`` (s), ``tilt`` (deg), ``rate`` (deg/s), ``load`` (share) and ``hold`` (s).
    control_dt : float
        Control tick (s).
    """

    def __init__(self, resume, control_dt):
        self.resume = resume
        self.tilt = math.radians(resume["tilt"])
        self.rate = math.radians(resume["rate"])
        n = max(1, int(round(resume["hold"] / control_dt)))
        self._tilted = np.zeros(n, bool)
        self._rate = np.zeros(n)
        self._share = np.zeros((n, 2))
        self._ticks = 0

    def step(self, sensors, since_switch):
        """One tick's senses, ``since_switch`` s after the switch; returns whether the
        body has stood over the last ``hold`` s."""
        if since_switch < self.resume["after"]:
            self._ticks = 0
            return False
        k = self._ticks % len(self._rate)
        rpy, gyro, feet = sensors.torso_rpy, sensors.gyro, sensors.fsr.sum(axis=1)
        total = float(feet[0] + feet[1])
        self._tilted[k] = abs(float(rpy[0])) > self.tilt or abs(float(rpy[1])) > self.tilt
        self._rate[k] = float(np.sqrt(gyro @ gyro))
        self._share[k] = feet / total if total > 0.0 else 0.0
        self._ticks += 1
        return (self._ticks >= len(self._rate) and not self._tilted.any()
                and float(self._rate.mean()) <= self.rate
                and float(self._share.mean(axis=0).min()) >= self.resume["load"])


class _Watched:
    """One program's receptors: its :class:`Trigger`, its rise gates and its
    :class:`Upright` (None without ``resume``)."""

    def __init__(self, program, control_dt):
        self.program = program
        self.signal = SIGNALS[program["trigger"]]
        self.trigger = Trigger(program, control_dt)
        self.rise_gates = tuple(program.get(k) for k in ("rise_max_slope", "rise_min_vertical",
                                                         "rise_min_level"))
        resume = program.get("resume")
        self.upright = Upright(resume, control_dt) if resume is not None else None

    def fires(self, sensors, slope):
        """Feed the trigger this tick's reading; whether any of its receptors fires."""
        value = self.signal.read(sensors, None)
        return self.trigger.step(value, rise_on=self._rise_on(sensors, slope, value))

    def _rise_on(self, sensors, slope, value):
        """Whether the rise receptor may fire now: the slope estimate within
        ``rise_max_slope``, the upward reading at least ``rise_min_vertical`` and the
        trigger's reading ``value`` at least ``rise_min_level``."""
        steep, low, level = self.rise_gates
        if steep is not None and slope is not None and abs(slope) > steep:
            return False
        if level is not None and value < level:
            return False
        return low is None or SIGNALS["accel_z"].read(sensors, None) >= low


class ProgramSwitch:
    """Watch the motor programs' triggers, switch the network to the first that fires,
    and (with its ``resume``) back to walking once the body stands again.

    Every program's receptors read the accelerometer on every tick; while none runs,
    the first program in the file's order whose trigger fires switches (a push from
    behind and one from the front each have their own program and trigger).  While a
    program runs or hands back, no other switches.

    Parameters
    ----------
    spec : NetworkSpec
    groups : dict
        Population name -> Brian2 group (``CPG.groups``); the switch writes RG
        ``sigma_f``/``sigma_s``, PF shape parameters and SN parameters in place.
    sensors : list of (int, SensorSpec)
        The SN neurons in order (``CPG.sensors``).
    programs : list of dict
        The parsed programs, in the file's order; empty: nothing to switch to.
    ramp : StartupRamp
        Told of a PF ``alpha_MLR`` the program sets (the ramp aims there).
    pulses : Pulses
        Where the program's pulse goes (it replaces the pulses under way).
    control_dt : float
        Control tick (s).
    enabled : bool
        Whether the triggers may switch (``LoopConfig.reflex``).

    Attributes
    ----------
    switched_at : float or None
        Time of the first switch (s).
    resumed_at : float or None
        Time the body was judged upright after the first switch and the walking
        values began to come back (s).
    switches : list of [float, float or None, str]
        Every switch's time, the time walking resumed after it (None: not yet) and
        the program's name.
    active : bool
        Whether a program runs or hands back now (the descending controller holds
        meanwhile).
    mirrored : bool or None
        Whether the first switch swapped left and right (``mirror_by_load``).
    program : dict or None
        The program running or handing back now, else the last one that ran.
    """

    def __init__(self, spec, groups, sensors, programs, ramp, pulses, control_dt, enabled=True):
        self.spec, self.groups = spec, groups
        self.ramp, self.pulses, self.enabled = ramp, pulses, enabled
        self._sn_index = {(jj, s.name): n for n, (jj, s) in enumerate(sensors)}
        self._dt = control_dt
        self._watched = [_Watched(p, control_dt) for p in programs]
        self._running = None        # the _Watched of the program running (or last run)
        self.switched_at = None
        self.resumed_at = None
        self.switches = []
        self.active = False
        self.mirrored = None
        self._saved = None          # what the running program overwrote
        self._saved_ramp = None     # where the start-up ramp aimed before it
        self._blend = None          # (start s, [(array, index, program's, walking, gain)])
        self._quiet_until = QUIET_START

    def step(self, sensors, t, slope=None):
        """Feed every trigger the tick's reading; switch to the first that fires
        (after the quiet start; again only after a hand-back).  ``slope``: the
        descending controller's slope estimate (deg), None without one; steeper than
        a program's ``rise_max_slope``, the upward reading under its
        ``rise_min_vertical`` or its trigger's reading under its ``rise_min_level``,
        that program's rise receptor is off.
        Returns whether it switched."""
        if not self._watched:
            return False
        fired = [w for w in self._watched if w.fires(sensors, slope)]   # every trigger steps
        if self.active:
            upright = self._running.upright
            if self._blend is not None:
                self._hand_back(t)
            elif upright is not None and upright.step(sensors, t - self.switches[-1][0]):
                self.walk_again(t)
            return False
        if (self.enabled and t > self._quiet_until and fired
                and (self._running is None or self._running.upright is not None)):
            self.switch(fired[0].program, sensors, t)
            return True
        return False

    @property
    def program(self):
        """The program running or handing back now, else the last one that ran (None
        before any switch)."""
        return None if self._running is None else self._running.program

    def walk_again(self, t):
        """Begin handing back to walking at ``t`` (s).

        Over the ``resume.blend`` s that follow, every value the program wrote moves
        on a straight line to its walking value, except that the PF ``alpha_MLR`` of
        every cell of the start-up ramp goes to 0 (the joints to their posture: the
        body stands up from the program's crouch without stepping) and the reflex
        gains stay until the end.  Then the start-up ramp begins again (``resume.ramp`` s,
        default the ``[startup]`` one's), the descending controller takes over, and the
        trigger may switch again a quiet second later."""
        steps = []
        alpha = self.groups["PF"].variables["alpha_MLR"].get_value()
        ramped = (np.zeros(len(alpha), bool) if self.ramp.startup is None
                  else self.ramp.startup["cells"].copy())
        for array, index, walking, gain in self._saved:
            if array is alpha:
                walking = np.where(ramped[index], 0.0, walking)
            steps.append((array, index, np.copy(array[index]), walking, gain))
        for array, index, _, _ in self._saved:       # the ramp's other cells: to 0 as well
            if array is alpha:
                ramped[index] = False
        others = np.flatnonzero(ramped)
        steps.append((alpha, others, alpha[others].copy(), np.zeros(len(others)), False))
        if self._saved_ramp is not None:
            self.ramp.restore(self._saved_ramp)
        self.pulses.clear()
        self._blend = (t, steps)
        self._saved = None
        self.switches[-1][1] = t
        if self.resumed_at is None:
            self.resumed_at = t
        self._hand_back(t)

    def _hand_back(self, t):
        """One tick of the hand-back: the values a fraction of the way to walking."""
        start, steps = self._blend
        resume = self.program["resume"]
        g = 1.0 if resume["blend"] == 0 else min(1.0, (t - start) / resume["blend"])
        for array, index, program, walking, gain in steps:
            if g >= 1.0:
                array[index] = walking
            elif not gain:
                array[index] = program + g * (walking - program)
        if g >= 1.0:
            self._blend = None
            self.active = False
            self.ramp.restart(t, resume["ramp"])
            self._quiet_until = t + QUIET_START

    def switch(self, program, sensors, t):
        """Switch to ``program`` at time ``t`` (s): its RG patterns and pulses, and
        the PF shapes and sensory-neuron parameters its joints give.

        A program with ``mirror_by_load`` is written for the left leg as the less
        loaded one (the leg that can step); when the right sole carries less than
        the left in ``sensors``, left and right swap."""
        mirrored = (program["mirrored_joints"] is not None
                    and sensors.fsr[1].sum() < sensors.fsr[0].sum())
        if self.switched_at is None:
            self.mirrored = mirrored
        joints = program["mirrored_joints" if mirrored else "joints"]
        g = self.groups
        sf = g["RG"].variables["sigma_f"].get_value()
        ss = g["RG"].variables["sigma_s"].get_value()
        saved = []                  # (array, index, old values, whether a reflex gain)

        def write(array, index, value, gain=False):
            saved.append((array, index, np.copy(array[index]), gain))
            array[index] = value

        self._saved_ramp = self.ramp.snapshot()
        pulse = np.zeros(2 * len(self.spec.joints))
        for jname, (pattern, direction, shape, gains) in joints.items():
            k = self.spec.joint_names.index(jname)
            cells = slice(2 * k, 2 * k + 2)
            for name, value in shape.items():       # the program's PF shape (descending)
                write(g["PF"].variables[name].get_value(), cells, value)
                if name == "alpha_MLR":
                    self.ramp.aim(cells, value)
            for role, params in gains.items():      # the program's gating of reflexes
                n = self._sn_index[(k, role)]
                for name, value in params.items():
                    write(g["SN"].variables[name].get_value(), n, value, gain=True)
            pat = program["patterns"][pattern]
            write(sf, cells, pat["sigma_f"])
            write(ss, cells, pat["sigma_s"])
            amp = program["pulse"] * pat["factor"] * direction
            pulse[cells] = (amp, -amp)
        self.pulses.clear()
        self.pulses.add(t, t + program["pulse_duration"], pulse)
        self._saved = saved
        self.active = True
        self._running = next((w for w in self._watched if w.program is program), None) \
            or _Watched(program, self._dt)
        self.switches.append([t, None, program["name"]])
        if self.switched_at is None:
            self.switched_at = t
