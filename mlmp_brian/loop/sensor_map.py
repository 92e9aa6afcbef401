"""The sensor map: one body reading -> every sensory neuron's input ``phi``.

Each sensory neuron of the network file names a signal of the one vocabulary
(:data:`mlmp_brian.signals.SIGNALS`); the map resolves it once, at build time,
to that signal's reader and its argument (a foot, or a joint's index in
``Sensors.q``), and at every tick writes ``phi[n] = read(sensors, arg)``.
"""
from mlmp_brian.errors import InputError
from mlmp_brian.signals import parse_signal


class SensorMap:
    """Write the SN layer's ``phi`` from a :class:`~mlmp_brian.sensors.Sensors` reading.

    Parameters
    ----------
    spec : NetworkSpec
        The network (joint names and the file, for error messages).
    sensors : list of (int, SensorSpec)
        The SN neurons in order: (CPG joint index, sensor), as ``CPG.sensors``.
    angle_index : dict
        CPG joint name -> index in ``Sensors.q`` of the NAO joint its angle
        sensors read (the first NAO joint it drives, see
        :class:`~mlmp_brian.loop.motor_map.MotorMap`).
    phi : ndarray, shape (n_sensors,)
        Where the values go (the SN group's ``phi`` array, written in place);
        units those of each signal (rad, N, rad/s, m/s^2 or 1).
    """

    def __init__(self, spec, sensors, angle_index, phi):
        self.phi = phi
        self._plan = []
        for jj, sensor in sensors:
            joint = spec.joints[jj].name
            key = f"joints.{joint}.sensors.{sensor.name}"
            signal, arg = parse_signal(sensor.signal, spec.joint_names, spec.path, key)
            if signal.name == "angle":
                name = arg or joint
                if name not in angle_index:
                    raise InputError(f"joint {name} drives no NAO joint, so its angle cannot "
                                     "be read", spec.path, key)
                arg = angle_index[name]
            self._plan.append((signal.read, arg))

    def step(self, sensors):
        """Write every neuron's ``phi`` from ``sensors``; returns the ``phi`` array."""
        phi = self.phi
        for n, (read, arg) in enumerate(self._plan):
            phi[n] = read(sensors, arg)
        return phi
