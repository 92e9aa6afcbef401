"""NAO's joint motors as PyBullet position servos: targets, limits, the shared hip motor.

Each joint is PyBullet's position servo: per physics step it asks for the joint
velocity ``(q_target - q) / tau`` with ``tau`` = :data:`SERVO_TIME_CONSTANT`
(the position error of one 10 ms tick is removed within that tick, like NAO's
100 Hz position loop), capped at the joint's published maximum velocity (which
equals the leg motors' no-load speed of 8000 rpm divided by their gear ratio),
and reached with a torque of at most the joint's published effort.  In
PyBullet's terms ``positionGain = physics_dt / tau``, ``velocityGain = 1``,
``force = effort``, ``maxVelocity = velocity``.  The two HipYawPitch joints are
one motor on NAO: the right one always gets the left one's target.
"""
import warnings

import numpy as np
import pybullet as p

from mlmp_brian.errors import InputError

#: servo time constant (s): the velocity demand is position error / tau
SERVO_TIME_CONSTANT = 0.010


class TargetClipped(UserWarning):
    """A joint target or posture value lay outside the joint's limits and was clipped."""


def _names_and_values(targets):
    """``targets`` (a dict or a pair (names, values)) as a list of names and finite values."""
    if isinstance(targets, dict):
        names, values = list(targets.keys()), list(targets.values())
    else:
        try:
            names, values = targets
        except (TypeError, ValueError):
            raise InputError("targets must be a dict or a pair (names, values)",
                             key="targets") from None
        names = list(names)
    values = np.asarray(values, dtype=float).reshape(-1)
    if len(names) != len(values):
        raise InputError(f"{len(names)} joint names but {len(values)} values", key="targets")
    if not np.all(np.isfinite(values)):
        raise InputError("joint targets must be finite numbers", key="targets")
    return names, values


class Servos:
    """The position servos of a :class:`~mlmp_brian.world.Robot`'s revolute joints.

    Parameters
    ----------
    kw : dict
        ``{"physicsClientId": id}`` of the body's client.
    robot : Robot
        The loaded model (its ``id`` and ``joints``).
    physics_dt : float
        Physics step (s).

    Attributes
    ----------
    targets : ndarray
        The joint targets (rad), in the robot's joint order (all 0 at first).
    live : bool
        Whether :meth:`set_targets` sends to the motors at once; false while
        the body is being placed.
    """

    def __init__(self, kw, robot, physics_dt):
        self._kw = kw
        self._robot_id = robot.id
        self._joints = robot.joints
        self._index = {n: k for k, n in enumerate(robot.joints.names)}
        self._hyp = (self._index["LHipYawPitch"], self._index["RHipYawPitch"])
        self._position_gain = physics_dt / SERVO_TIME_CONSTANT
        self._reported = set()
        self.targets = np.zeros(len(robot.joints.names))
        self.live = False

    def index(self, name):
        """Position of joint ``name`` in the joint order (InputError if unknown)."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            raise InputError(f"unknown joint {name!r}; NAO joints are "
                             f"{', '.join(self._joints.names)}", key="joint") from None

    def set_targets(self, targets, stacklevel=2):
        """Set joint targets (rad), as :meth:`NaoBody.set_targets` documents.

        ``stacklevel`` is the warnings' (2: the caller of this method).
        """
        names, values = _names_and_values(targets)
        lower, upper = self._joints.lower, self._joints.upper
        idx = np.array([self.index(n) for n in names], dtype=int)
        clipped = np.clip(values, lower[idx], upper[idx])
        for k in np.flatnonzero(clipped != values):
            name = names[k]
            if name not in self._reported:
                self._reported.add(name)
                warnings.warn(f"target {values[k]:.4f} rad of {name} is outside its limits "
                              f"[{lower[idx[k]]}, {upper[idx[k]]}]; clipped "
                              "(reported once per joint)", TargetClipped, stacklevel=stacklevel)
        changed = set(idx.tolist())
        self.targets[idx] = clipped
        left, right = self._hyp
        if left in changed or right in changed:
            source = left if left in changed else right
            if left in changed and right in changed and "HipYawPitch" not in self._reported \
                    and self.targets[left] != clipped[list(idx).index(right)]:
                self._reported.add("HipYawPitch")
                warnings.warn("LHipYawPitch and RHipYawPitch are one motor: the right one "
                              "follows the left one", TargetClipped, stacklevel=stacklevel)
            self.targets[left] = self.targets[right] = self.targets[source]
            changed |= {left, right}
        if self.live:
            self.apply(sorted(changed))

    def apply(self, indices):
        """Send the targets of the joints at ``indices`` to their motors."""
        kw, joints = self._kw, self._joints
        for k in indices:
            p.setJointMotorControl2(self._robot_id, joints.ids[k], p.POSITION_CONTROL,
                                    targetPosition=float(self.targets[k]), targetVelocity=0.0,
                                    positionGain=self._position_gain, velocityGain=1.0,
                                    force=float(joints.effort[k]),
                                    maxVelocity=float(joints.velocity[k]), **kw)
