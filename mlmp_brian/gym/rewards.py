"""Rewards of the environment: what a decision interval earned.

A reward is a function ``reward(before, after, dt) -> float`` of the body's
:class:`~mlmp_brian.sensors.Sensors` at the start and at the end of the
interval and its length ``dt`` (s).  The environment adds its
``fall_penalty`` (subtracted once, on the step that ends in a fall).
"""
import numpy as np

from mlmp_brian.errors import InputError


def forward_speed(before, after, dt):
    """Speed (m/s) of the centre of mass along the start heading (+x) over the interval."""
    return float(after.com[0] - before.com[0]) / dt


def forward_speed_upright(before, after, dt):
    """:func:`forward_speed` times the cosine of the torso's tilt (roll and pitch):
    walking while leaning far earns less."""
    roll, pitch = after.torso_rpy[0], after.torso_rpy[1]
    return forward_speed(before, after, dt) * float(np.cos(roll) * np.cos(pitch))


#: the rewards a name selects (``NaoWalkEnv(reward=NAME)``)
REWARDS = {"forward_speed": forward_speed, "forward_speed_upright": forward_speed_upright}


def reward_function(reward):
    """A reward name of :data:`REWARDS` or a callable -> the callable (else InputError)."""
    if callable(reward):
        return reward
    if reward not in REWARDS:
        raise InputError(f"unknown reward {reward!r}; expected one of {', '.join(REWARDS)} "
                         "or a callable(before, after, dt)", "reward")
    return REWARDS[reward]
