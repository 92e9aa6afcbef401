"""The one vocabulary of body signals a sensory neuron (or a motor program's trigger) reads.

A sensory neuron's ``signal`` in a network file is ``angle`` (its own joint's
angle), ``angle:JOINT`` (another CPG joint's angle), or one of the body signals
below; the per-foot ones take ``:left`` or ``:right``.  Each signal names its
unit and how it is read from a :class:`~mlmp_brian.sensors.Sensors` reading;
the network-file checker, the closed loop's sensor map and the motor programs'
triggers all use this table and nothing else.
"""
from dataclasses import dataclass
from typing import Callable

from mlmp_brian.errors import InputError

#: the foot argument of a per-foot signal -> index in ``Sensors.fsr`` / ``Sensors.contact``
FEET = {"left": 0, "right": 1}


@dataclass(frozen=True)
class Signal:
    """One body signal: its name, unit, meaning and reader.

    ``read(sensors, arg)`` returns the value at one tick; ``arg`` is the foot
    index for a per-foot signal, the joint's index in ``Sensors.q`` for
    ``angle``, else None.
    """

    name: str
    unit: str
    description: str
    read: Callable
    per_foot: bool = False


def _fsr(cols):
    first, rest = cols[0], cols[1:]

    def read(s, foot):
        # summed in Python floats in NumPy's order for a row this short (the same bits)
        row = s.fsr[foot].tolist()
        total = row[first]
        for c in rest:
            total += row[c]
        return total
    return read


SIGNALS = {sig.name: sig for sig in (
    Signal("angle", "rad", "a joint angle (the sensor's own joint, or angle:JOINT)",
           lambda s, i: float(s.q[i])),
    Signal("force_rear", "N", "the two rear FSRs of a foot", _fsr([2, 3]), per_foot=True),
    Signal("force_front", "N", "the two front FSRs of a foot", _fsr([0, 1]), per_foot=True),
    Signal("force", "N", "the four FSRs of a foot", _fsr([0, 1, 2, 3]), per_foot=True),
    Signal("contact", "1", "1 if the foot touches the ground",
           lambda s, foot: float(s.contact[foot]), per_foot=True),
    Signal("torso_pitch", "rad", "torso inclination in the sagittal plane (positive forward)",
           lambda s, _: float(s.torso_rpy[1])),
    Signal("torso_roll", "rad", "torso inclination in the frontal plane (positive to the right)",
           lambda s, _: float(s.torso_rpy[0])),
    Signal("torso_pitch_rate", "rad/s", "the gyrometer's pitch rate (positive pitching forward)",
           lambda s, _: float(s.gyro[1])),
    Signal("torso_roll_rate", "rad/s", "the gyrometer's roll rate (positive rolling to the right)",
           lambda s, _: float(s.gyro[0])),
    Signal("accel_x", "m/s^2", "forward specific force in the torso frame",
           lambda s, _: float(s.accel[0])),
    Signal("accel_back", "m/s^2", "backward specific force in the torso frame (minus "
           "accel_x: a push from the front reads positive)", lambda s, _: -float(s.accel[0])),
    Signal("accel_y", "m/s^2", "leftward specific force in the torso frame",
           lambda s, _: float(s.accel[1])),
    Signal("accel_z", "m/s^2", "upward specific force in the torso frame (about 9.81 "
           "standing, about 0 in free fall)", lambda s, _: float(s.accel[2])),
)}

#: the signals a motor program's trigger may read (the accelerometer)
TRIGGER_SIGNALS = ("accel_x", "accel_back", "accel_y")


def parse_signal(text, joint_names, src, key):
    """Check a sensor's ``signal`` text; returns ``(Signal, arg)``.

    ``arg`` is the joint name for ``angle`` (its own joint when not given: None),
    the foot index for a per-foot signal, else None.
    """
    if not isinstance(text, str):
        raise InputError(f"expected a signal name, got {text!r}; known: {', '.join(SIGNALS)}",
                         src, key)
    base, colon, arg = text.partition(":")
    sig = SIGNALS.get(base)
    if sig is None:
        raise InputError(f"unknown signal {base!r}; known: {', '.join(SIGNALS)} "
                         "(angle:JOINT, per-foot signals with :left or :right)", src, key)
    if sig.name == "angle":
        if colon and arg not in joint_names:
            raise InputError(f"unknown joint {arg!r}; joints: {', '.join(joint_names)}",
                             src, key)
        return sig, (arg if colon else None)
    if sig.per_foot:
        if arg not in FEET:
            raise InputError(f"signal {base} needs ':left' or ':right'", src, key)
        return sig, FEET[arg]
    if colon:
        raise InputError(f"signal {base} takes no ':{arg}'", src, key)
    return sig, None


def describe():
    """``name (unit): description`` lines, for ``--help`` and the docs."""
    return [f"{s.name}{':left|:right' if s.per_foot else ''} ({s.unit}): {s.description}"
            for s in SIGNALS.values()]
