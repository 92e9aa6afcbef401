"""The environment's observation: the body's sensors and the CPG's state, one vector.

The layout (:func:`observation_names` gives one name per index; docs/gym.md
lists them for the walking circuit):

======================  =====  ==========================================================
names                   count  what (units)
======================  =====  ==========================================================
``torso_roll/pitch/yaw``  3    the inertial unit's torso angles (rad)
``gyro_x/y/z``            3    torso angular velocity, torso frame (rad/s)
``accel_x/y/z``           3    specific force, torso frame (m/s^2; upright at rest +9.81 z)
``fsr:L|R:POS``           8    foot force sensors (N), FrontLeft, FrontRight, RearLeft,
                               RearRight per foot
``contact:L|R``           2    sole touches the ground (0 or 1)
``q:JOINT``               J    angle of each CPG joint (rad), the network's joint order
``dq:JOINT``              J    its velocity (rad/s)
``rg_V:JOINT:E|F``        2J   RG membrane potential of each half-centre (eq. 1)
``rg_q:JOINT:E|F``        2J   RG slow variable (eq. 2)
======================  =====  ==========================================================

All values are what the robot senses or the network holds; nothing is the
simulator's ground truth.
"""
import numpy as np

FSR_POSITIONS = ("FrontLeft", "FrontRight", "RearLeft", "RearRight")


def observation_names(joint_names):
    """One name per observation index, for a network with these CPG joints."""
    names = [f"torso_{a}" for a in ("roll", "pitch", "yaw")]
    names += [f"gyro_{a}" for a in "xyz"] + [f"accel_{a}" for a in "xyz"]
    names += [f"fsr:{foot}:{pos}" for foot in "LR" for pos in FSR_POSITIONS]
    names += ["contact:L", "contact:R"]
    names += [f"q:{j}" for j in joint_names] + [f"dq:{j}" for j in joint_names]
    names += [f"rg_{v}:{j}:{h}" for v in ("V", "q") for j in joint_names for h in "EF"]
    return names


class Observer:
    """Build the observation vector of a closed loop.

    Parameters
    ----------
    loop : ClosedLoop
        The built loop: its body (joint indices) and its RG arrays (read in place).
    """

    def __init__(self, loop):
        spec = loop.spec
        self.names = observation_names(spec.joint_names)
        self.joint_index = np.array([loop.body.index(j.nao[0]) for j in spec.joints])
        self.V, self.q = loop.V, loop.rg_q
        self.size = len(self.names)

    def __call__(self, s):
        """The observation (float32) from one tick's :class:`~mlmp_brian.sensors.Sensors`."""
        k = self.joint_index
        return np.concatenate([s.torso_rpy, s.gyro, s.accel, s.fsr.ravel(),
                               s.contact.astype(float), s.q[k], s.dq[k],
                               self.V, self.q]).astype(np.float32)
