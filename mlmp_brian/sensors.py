"""What the body reports at one control tick, and how its foot force sensors read.

:class:`Sensors` is the record :meth:`NaoBody.sensors <mlmp_brian.body.NaoBody.sensors>`
returns; :func:`fsr_distribution`, :func:`sole_load` and :func:`fsr_reading`
are NAO's four force-sensitive resistors per sole, computed from the contact
points the physics engine reports (plain arrays here: this module does not
touch the engine).
"""
from dataclasses import dataclass

import numpy as np


@dataclass
class Sensors:
    """What the body reports at one control tick (SI units, world frame unless said).

    Attributes
    ----------
    time : float
        Simulated time (s).
    q, dq : ndarray
        Joint angles (rad) and velocities (rad/s), in ``NaoBody.joint_names`` order.
    fsr : ndarray, shape (2, 4)
        Foot force sensors (N), left foot then right foot, each FrontLeft,
        FrontRight, RearLeft, RearRight.
    contact : ndarray of bool, shape (2,)
        Whether the left / right sole touches the ground.
    torso_rpy : ndarray, shape (3,)
        Torso roll, pitch, yaw (rad).
    gyro : ndarray, shape (3,)
        Torso angular velocity in the torso frame (rad/s).
    accel : ndarray, shape (3,)
        Specific force in the torso frame (m/s^2): linear acceleration of the
        torso minus gravity, averaged over the last control tick, so an upright
        robot at rest reads about (0, 0, +9.81) like a real accelerometer.
    com : ndarray, shape (3,)
        Whole-body centre of mass (m).
    com_projection : ndarray, shape (2,)
        Vertical projection of the CoM on the ground plane, x and y (m).
    support_polygon : ndarray, shape (k, 2)
        Convex hull (counter-clockwise) of the ground contact points of the
        soles in contact, x and y (m); empty when no foot touches.
    base_position : ndarray, shape (3,)
        Torso frame origin (m).
    base_orientation : ndarray, shape (4,)
        Torso orientation quaternion (x, y, z, w).
    """

    time: float
    q: np.ndarray
    dq: np.ndarray
    fsr: np.ndarray
    contact: np.ndarray
    torso_rpy: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    com: np.ndarray
    com_projection: np.ndarray
    support_polygon: np.ndarray
    base_position: np.ndarray
    base_orientation: np.ndarray


def fsr_distribution(positions):
    """Matrix (4, 3) mapping (total force, moment about y-axis, about x-axis) to 4 sensors.

    The sole is a rigid plate resting on four sensors: the least-norm share
    that reproduces the total force and its centre of pressure.

    Parameters
    ----------
    positions : array_like, shape (4, 2)
        The sensors' x and y in the foot frame (m).

    Returns
    -------
    ndarray, shape (4, 3)
        Applied to ``(F, F x_p, F y_p)`` (N, N m, N m; ``x_p, y_p`` the centre
        of pressure in the foot frame), the four sensors' forces (N).
    """
    a = np.vstack([np.ones(4), np.asarray(positions, dtype=float).T])  # (3, 4)
    return a.T @ np.linalg.inv(a @ a.T)


def sole_load(contacts, foot_pos, foot_rot):
    """The load one sole carries, from the engine's contact points on it.

    Parameters
    ----------
    contacts : sequence of tuple
        PyBullet contact points of the foot link with the ground
        (``getContactPoints``: item 5 the point on the foot, item 6 the point on
        the ground, item 9 the normal force).
    foot_pos : ndarray, shape (3,)
        The foot link frame's origin (m, world frame).
    foot_rot : ndarray, shape (3, 3)
        The foot link frame's rotation matrix (world from foot).

    Returns
    -------
    total : ndarray, shape (3,)
        ``(F, F x_p, F y_p)``: the summed normal force (N) and its moments
        (N m) about the foot frame's origin, for :func:`fsr_reading`.
    ground_points : list
        x and y (m) of each contact point that pushes, on the ground.
    """
    total = np.zeros(3)
    ground_points = []
    for c in contacts:
        force = c[9]
        if force <= 0.0:
            continue
        local = foot_rot.T @ (np.array(c[5]) - foot_pos)
        total += force * np.array([1.0, local[0], local[1]])
        ground_points.append(c[6][:2])
    return total, ground_points


def fsr_reading(fsr_map, total):
    """The four sensors of a loaded sole (N), never pulling, summing to the load.

    Parameters
    ----------
    fsr_map : ndarray, shape (4, 3)
        The sole's :func:`fsr_distribution`.
    total : ndarray, shape (3,)
        The load from :func:`sole_load`, with ``total[0] > 0``.
    """
    # a centre of pressure outside the sensors' square asks one sensor to pull:
    # it reads 0 and the others are scaled so that they still carry the load
    share = np.maximum(fsr_map @ total, 0.0)
    return share * (total[0] / share.sum())
