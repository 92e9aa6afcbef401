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
the task.
"""
import numpy as np

from mlmp_brian.signals import SIGNALS

#: no switch in the first second: the robot settles on its feet (s)
QUIET_START = 1.0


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
        self._window = np.zeros(max(1, int(round(program["window"] / control_dt))))
        self.mean = 0.0
        self._prev = 0.0
        self._above = 0            # consecutive ticks above the sustained level
        self._ticks = 0

    def step(self, value, rise_on=True):
        """Take one tick's reading (m/s^2); returns whether any receptor fires
        (the rise receptor only if ``rise_on``)."""
        self._window[self._ticks % len(self._window)] = value
        self.mean = float(self._window.mean())
        rose = (rise_on and self.rise is not None and self._ticks > 0
                and value - self._prev > self.rise)
        self._prev = value
        held = False
        if self._sustain_ticks is not None:
            self._above = self._above + 1 if value > self.level else 0
            held = self._above >= self._sustain_ticks
        self._ticks += 1
        return self.mean > self.threshold or rose or held


class ProgramSwitch:
    """Watch a motor program's trigger and switch the network to it once.

    Parameters
    ----------
    spec : NetworkSpec
    groups : dict
        Population name -> Brian2 group (``CPG.groups``); the switch writes RG
        ``sigma_f``/``sigma_s``, PF shape parameters and SN parameters in place.
    sensors : list of (int, SensorSpec)
        The SN neurons in order (``CPG.sensors``).
    program : dict or None
        The parsed program; None: nothing to switch to.
    ramp : StartupRamp
        Told of a PF ``alpha_MLR`` the program sets (the ramp aims there).
    pulses : Pulses
        Where the program's pulse goes (it replaces the pulses under way).
    control_dt : float
        Control tick (s).
    enabled : bool
        Whether the trigger may switch (``LoopConfig.reflex``).

    Attributes
    ----------
    switched_at : float or None
        Time of the switch (s).
    mirrored : bool or None
        Whether the switch swapped left and right (``mirror_by_load``).
    """

    def __init__(self, spec, groups, sensors, program, ramp, pulses, control_dt, enabled=True):
        self.spec, self.groups, self.program = spec, groups, program
        self.ramp, self.pulses, self.enabled = ramp, pulses, enabled
        self._sn_index = {(jj, s.name): n for n, (jj, s) in enumerate(sensors)}
        self.trigger = Trigger(program, control_dt) if program is not None else None
        self.switched_at = None
        self.mirrored = None

    def step(self, sensors, t, slope=None):
        """Feed the trigger the tick's reading; switch if it fires (after the quiet
        start, once).  ``slope``: the descending controller's slope estimate (deg),
        None without one; steeper than the program's ``rise_max_slope``, the rise
        receptor is off.  Returns whether it switched."""
        if self.program is None:
            return False
        value = SIGNALS[self.program["trigger"]].read(sensors, None)
        gate = self.program.get("rise_max_slope")
        fired = self.trigger.step(value, rise_on=gate is None or slope is None
                                  or abs(slope) <= gate)
        if self.enabled and self.switched_at is None and t > QUIET_START and fired:
            self.switch(self.program, sensors, t)
            return True
        return False

    def switch(self, program, sensors, t):
        """Switch to ``program`` at time ``t`` (s): its RG patterns and pulses, and
        the PF shapes and sensory-neuron parameters its joints give.

        A program with ``mirror_by_load`` is written for the left leg as the less
        loaded one (the leg that can step); when the right sole carries less than
        the left in ``sensors``, left and right swap."""
        self.mirrored = (program["mirrored_joints"] is not None
                         and sensors.fsr[1].sum() < sensors.fsr[0].sum())
        joints = program["mirrored_joints" if self.mirrored else "joints"]
        g = self.groups
        sf = g["RG"].variables["sigma_f"].get_value()
        ss = g["RG"].variables["sigma_s"].get_value()
        pulse = np.zeros(2 * len(self.spec.joints))
        for jname, (pattern, direction, shape, gains) in joints.items():
            k = self.spec.joint_names.index(jname)
            cells = slice(2 * k, 2 * k + 2)
            for name, value in shape.items():       # the program's PF shape (descending)
                g["PF"].variables[name].get_value()[cells] = value
                if name == "alpha_MLR":
                    self.ramp.aim(cells, value)
            for role, params in gains.items():      # the program's gating of reflexes
                n = self._sn_index[(k, role)]
                for name, value in params.items():
                    g["SN"].variables[name].get_value()[n] = value
            pat = program["patterns"][pattern]
            sf[cells] = pat["sigma_f"]
            ss[cells] = pat["sigma_s"]
            amp = program["pulse"] * pat["factor"] * direction
            pulse[cells] = (amp, -amp)
        self.pulses.clear()
        self.pulses.add(t, t + program["pulse_duration"], pulse)
        self.switched_at = t
