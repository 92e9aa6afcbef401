"""The motor map: the JOINT layer's angles -> NAO joint position targets.

Eq. 15 (``angle = posture + sign M (MN_E - MN_F)``) is written once, in the
network: the MN -> JOINT weights ``+-sign M`` sum into ``JOINT.I_mn`` and
``networks/equations/joint.eqs`` adds the posture (``angle = posture + I_mn``).
The loop reads that result through :class:`LayerOutput` (which evaluates the
equation file's own expression on the group's arrays) and the motor map only
routes each CPG joint's angle to the NAO joints it drives (its ``nao`` key).
"""
import math

import numpy as np

from mlmp_brian.errors import InputError


class LayerOutput:
    """The current value of one variable of a Brian2 group, read from its arrays.

    A subexpression (``angle = posture + I_mn``) is evaluated from its own text
    in the equation file, so the loop never writes the equation a second time.

    Parameters
    ----------
    group : brian2.NeuronGroup
    name : str
        The variable, typically the model's output port.
    """

    def __init__(self, group, name):
        from brian2.utils.stringtools import get_identifiers
        var = group.variables[name]
        self.expr = getattr(var, "expr", None)
        if self.expr is None:            # a state variable: its array is the value
            self._array = var.get_value()
            return
        names = get_identifiers(self.expr)
        missing = sorted(n for n in names if n not in group.variables)
        if missing:
            raise InputError(f"{group.name}.{name} = {self.expr}: the loop reads only "
                             f"variables of the group, not {', '.join(missing)}")
        self._namespace = {n: group.variables[n].get_value() for n in names}
        self._code = compile(self.expr, f"<{group.name}.{name}>", "eval")

    def __call__(self):
        """The variable's values now (a new array for a subexpression)."""
        if self.expr is None:
            return self._array
        return eval(self._code, {"__builtins__": {}}, self._namespace)


class MotorMap:
    """Route the CPG joints' angle targets to the NAO joints.

    Parameters
    ----------
    spec : NetworkSpec
        The joints and the NAO joints each drives (``JointSpec.nao``).
    body_index : callable
        NAO joint name -> index in the body's joint list; raises InputError for
        an unknown name (``NaoBody.index``).

    Attributes
    ----------
    target_names : list of str
        The driven NAO joints, in CPG joint order.
    target_src : ndarray of int
        For each driven NAO joint, the CPG joint whose angle it takes.
    angle_index : dict
        CPG joint name -> body index of the first NAO joint it drives (where its
        angle sensors read the joint angle).
    """

    def __init__(self, spec, body_index):
        names, src = [], []
        for k, joint in enumerate(spec.joints):
            for n in joint.nao:
                body_index(n)      # InputError for an unknown NAO joint
                where = f"joints.{joint.name}.nao"
                if n in names:
                    raise InputError(f"NAO joint {n} is driven by two CPG joints", spec.path,
                                     where)
                if "HipYawPitch" in n:
                    raise InputError("HipYawPitch is not driven (one motor for both legs; the "
                                     "paper does not use it)", spec.path, where)
                names.append(n)
                src.append(k)
        self.target_names = names
        self.target_src = np.array(src, dtype=int)
        self.angle_index = {}
        for n, k in zip(names, src):
            self.angle_index.setdefault(spec.joints[k].name, body_index(n))

    def step(self, angles):
        """NAO joint targets (rad, in :attr:`target_names` order) from the CPG
        joints' angles (rad, one per CPG joint)."""
        return angles[self.target_src]


def start_posture(spec, slope_deg=0.0):
    """The robot's initial joint angles (rad) for ``[body] start = "network"``.

    The walking posture with every driven NAO joint at its CPG joint's posture;
    on a slope of ``slope_deg`` degrees the ankle pitch is turned by the slope,
    as :class:`~mlmp_brian.body.NaoBody` does."""
    from mlmp_brian.body import WALKING_POSTURE
    posture = dict(WALKING_POSTURE)
    for joint in spec.joints:
        for n in joint.nao:
            posture[n] = joint.posture
    for side in "LR":
        posture[side + "AnklePitch"] = posture.get(side + "AnklePitch", 0.0) - \
            math.radians(slope_deg)
    return posture
