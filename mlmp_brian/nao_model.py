"""Generate the NAO H25 V5 model (URDF) from its published physical facts.

Every number that SoftBank publishes for the NAO H25 V5 (link offsets, link
masses, joint limits, efforts and velocities; see ``nao_h25_v5.md`` in the
shared reference) is written here once, in SI units, and turned into
``robot/nao_h25.urdf``.  What is *not* published -- the shapes and the centres
of mass of the links -- is chosen here: every link is one primitive (box,
cylinder or sphere) sized from the published dimensions, its centre of mass is
the centre of that primitive and its inertia is the primitive's inertia with
the published mass.  The sole is a flat box of about 160 x 80 mm whose centre
lies 20 mm ahead of the ankle (the toe reaches further forward than the heel,
as the FSR positions show).

Conventions (those of NAO): the robot faces +x, its left is +y, z is up.
Pitch joints turn about +y (a negative HipPitch swings the leg forward, a
positive KneePitch bends the knee, a negative AnklePitch lifts the toes), roll
joints about +x (a positive LHipRoll moves the left leg outwards), yaw joints
about +z.  The HipYawPitch axes lie in the y-z plane at 45 degrees, mirrored
between the legs, so equal left and right angles give a mirror-symmetric motion.

Regenerate the shipped file with ``python -m mlmp_brian.nao_model`` (a test
checks that the committed file equals a fresh generation).
"""
import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

#: published link offsets (m)
NECK_OFFSET_Z = 0.1265
SHOULDER_OFFSET_Y = 0.098
SHOULDER_OFFSET_Z = 0.100
UPPER_ARM_LENGTH = 0.105
ELBOW_OFFSET_Y = 0.015
LOWER_ARM_LENGTH = 0.05595
HAND_OFFSET_X = 0.05775
HAND_OFFSET_Z = 0.01231
HIP_OFFSET_Y = 0.050
HIP_OFFSET_Z = 0.085
THIGH_LENGTH = 0.100
TIBIA_LENGTH = 0.1029
FOOT_HEIGHT = 0.04511

#: sole box (m): length along x, width along y, thickness; centre ahead of the ankle
SOLE_LENGTH = 0.160
SOLE_WIDTH = 0.080
SOLE_THICKNESS = 0.015
SOLE_CENTER_X = 0.020
#: the sole is shifted a little outwards (the FSRs span -23.1...29.9 mm on the left foot)
SOLE_CENTER_Y = 0.0034

#: published link masses (kg); the right side has the same masses
LINK_MASSES = {
    "torso": 1.04956, "Neck": 0.07842, "Head": 0.60533,
    "Pelvis": 0.06981, "Hip": 0.14053, "Thigh": 0.38968, "Tibia": 0.30142,
    "AnklePitch": 0.13416, "Foot": 0.17184,
    "Shoulder": 0.09304, "Bicep": 0.15777, "Elbow": 0.06483, "ForeArm": 0.07761,
    "Hand": 0.18533,
}
#: published total (kg): torso, neck, head, two legs, two arms
PUBLISHED_TOTAL_MASS = 5.305

#: published joint data: lower (rad), upper (rad), effort (N m), velocity (rad/s)
#: for the head and the left side; the right side mirrors the roll joints
JOINT_LIMITS = {
    "HeadYaw": (-2.0857, 2.0857, 1.547, 8.268),
    "HeadPitch": (-0.6720, 0.5149, 1.532, 7.194),
    "LHipYawPitch": (-1.1453, 0.7407, 3.348, 4.162),
    "LHipRoll": (-0.3794, 0.7905, 3.348, 4.162),
    "LHipPitch": (-1.5359, 0.4840, 3.023, 6.402),
    "LKneePitch": (-0.0923, 2.1126, 3.023, 6.402),
    "LAnklePitch": (-1.1894, 0.9226, 3.023, 6.402),
    "LAnkleRoll": (-0.3978, 0.7690, 3.348, 4.162),
    "LShoulderPitch": (-2.0857, 2.0857, 1.329, 8.268),
    "LShoulderRoll": (-0.3142, 1.3265, 1.784, 7.194),
    "LElbowYaw": (-2.0857, 2.0857, 1.547, 8.268),
    "LElbowRoll": (-1.5446, -0.0349, 1.532, 7.194),
    "LWristYaw": (-1.8239, 1.8239, 0.4075, 24.62),
}
#: joints whose right-side limits are the left ones mirrored (lower, upper) -> (-upper, -lower)
_MIRRORED = ("HipRoll", "AnkleRoll", "ShoulderRoll", "ElbowRoll")
#: right-side limits (rad) that are published on their own: RAnklePitch's range is
#: -67.97...53.40 deg, not the left ankle's -68.15...52.86 deg
RIGHT_LIMITS = {"RAnklePitch": (-1.1863, 0.9320)}

#: leg motor data (RE-Max 24): no-load speed (rpm) and gear ratios per joint
LEG_MOTOR_NO_LOAD_RPM = 8000.0
LEG_GEAR_RATIOS = {"HipYawPitch": 201.3, "HipRoll": 201.3, "AnkleRoll": 201.3,
                   "HipPitch": 130.85, "KneePitch": 130.85, "AnklePitch": 130.85}

#: FSR positions (m) in the foot (ankle) frame, on the sole plane z = -FOOT_HEIGHT,
#: order FrontLeft, FrontRight, RearLeft, RearRight
FSR_NAMES = ("FrontLeft", "FrontRight", "RearLeft", "RearRight")
FSR_POSITIONS = {
    "L": ((0.07025, 0.0299), (0.07025, -0.0231), (-0.03025, 0.0299), (-0.02965, -0.0191)),
    "R": ((0.07025, 0.0231), (0.07025, -0.0299), (-0.03025, 0.0191), (-0.02965, -0.0299)),
}

_SQRT_HALF = math.sqrt(0.5)


def joint_limits(name):
    """Published limits of one joint.

    Parameters
    ----------
    name : str
        NAO joint name, e.g. ``"RHipRoll"``.

    Returns
    -------
    tuple of float
        ``(lower, upper, effort, velocity)`` in rad, rad, N m and rad/s.
    """
    if name in JOINT_LIMITS:
        return JOINT_LIMITS[name]
    if name[0] != "R" or "L" + name[1:] not in JOINT_LIMITS:
        raise KeyError(name)
    lower, upper, effort, velocity = JOINT_LIMITS["L" + name[1:]]
    if name[1:] in _MIRRORED:
        lower, upper = -upper, -lower
    lower, upper = RIGHT_LIMITS.get(name, (lower, upper))
    return lower, upper, effort, velocity


def leg_motor_velocity(name):
    """Joint speed (rad/s) of a leg joint from its motor's no-load speed and gear ratio."""
    ratio = LEG_GEAR_RATIOS[name[1:]]
    return LEG_MOTOR_NO_LOAD_RPM * 2.0 * math.pi / 60.0 / ratio


@dataclass(frozen=True)
class Shape:
    """One primitive: ``kind`` is box (size = x, y, z), cylinder (radius, length) or sphere."""

    kind: str
    size: tuple
    xyz: tuple = (0.0, 0.0, 0.0)
    axis: str = "z"  # axis of a cylinder in the link frame

    def inertia(self, mass):
        """Diagonal inertia (kg m^2) about the shape centre, in link axes."""
        if self.kind == "box":
            x, y, z = self.size
            return (mass * (y * y + z * z) / 12.0, mass * (x * x + z * z) / 12.0,
                    mass * (x * x + y * y) / 12.0)
        if self.kind == "sphere":
            (r,) = self.size
            i = 0.4 * mass * r * r
            return i, i, i
        r, h = self.size
        along = 0.5 * mass * r * r
        across = mass * (3.0 * r * r + h * h) / 12.0
        return tuple(along if a == self.axis else across for a in "xyz")


@dataclass(frozen=True)
class Joint:
    name: str
    parent: str
    child: str
    xyz: tuple
    axis: tuple


def _arm(side, s):
    """The links and joints of one arm (``side`` "L" or "R", ``s`` +1 left, -1 right)."""
    links = {
        side + "Shoulder": (LINK_MASSES["Shoulder"], Shape("sphere", (0.025,))),
        side + "Bicep": (LINK_MASSES["Bicep"], Shape(
            "cylinder", (0.025, 0.090), (UPPER_ARM_LENGTH / 2, s * ELBOW_OFFSET_Y / 2, 0.0), "x")),
        side + "Elbow": (LINK_MASSES["Elbow"], Shape("sphere", (0.020,))),
        side + "ForeArm": (LINK_MASSES["ForeArm"], Shape(
            "cylinder", (0.020, LOWER_ARM_LENGTH), (LOWER_ARM_LENGTH / 2, 0.0, 0.0), "x")),
        side + "Hand": (LINK_MASSES["Hand"], Shape(
            "box", (0.070, 0.040, 0.035), (HAND_OFFSET_X * 0.6, 0.0, -HAND_OFFSET_Z / 2))),
    }
    joints = [
        Joint(side + "ShoulderPitch", "torso", side + "Shoulder",
              (0.0, s * SHOULDER_OFFSET_Y, SHOULDER_OFFSET_Z), (0, 1, 0)),
        Joint(side + "ShoulderRoll", side + "Shoulder", side + "Bicep", (0.0, 0.0, 0.0), (0, 0, 1)),
        Joint(side + "ElbowYaw", side + "Bicep", side + "Elbow",
              (UPPER_ARM_LENGTH, s * ELBOW_OFFSET_Y, 0.0), (1, 0, 0)),
        Joint(side + "ElbowRoll", side + "Elbow", side + "ForeArm", (0.0, 0.0, 0.0), (0, 0, 1)),
        Joint(side + "WristYaw", side + "ForeArm", side + "Hand",
              (LOWER_ARM_LENGTH, 0.0, 0.0), (1, 0, 0)),
    ]
    return links, joints


def _leg(side, s):
    """The links and joints of one leg (``side`` "L" or "R", ``s`` +1 left, -1 right)."""
    links = {
        side + "Pelvis": (LINK_MASSES["Pelvis"], Shape("sphere", (0.020,))),
        side + "Hip": (LINK_MASSES["Hip"], Shape("box", (0.050, 0.040, 0.040))),
        side + "Thigh": (LINK_MASSES["Thigh"], Shape(
            "cylinder", (0.035, THIGH_LENGTH), (0.0, 0.0, -THIGH_LENGTH / 2))),
        side + "Tibia": (LINK_MASSES["Tibia"], Shape(
            "cylinder", (0.030, TIBIA_LENGTH), (0.0, 0.0, -TIBIA_LENGTH / 2))),
        side + "AnklePitch": (LINK_MASSES["AnklePitch"], Shape("box", (0.040, 0.040, 0.040))),
        side + "Foot": (LINK_MASSES["Foot"], Shape(
            "box", (SOLE_LENGTH, SOLE_WIDTH, SOLE_THICKNESS),
            (SOLE_CENTER_X, s * SOLE_CENTER_Y, -FOOT_HEIGHT + SOLE_THICKNESS / 2))),
    }
    joints = [
        # mirrored 45-degree axes: equal L/R angles give a mirror-symmetric motion
        Joint(side + "HipYawPitch", "torso", side + "Pelvis",
              (0.0, s * HIP_OFFSET_Y, -HIP_OFFSET_Z), (0, _SQRT_HALF, -s * _SQRT_HALF)),
        Joint(side + "HipRoll", side + "Pelvis", side + "Hip", (0.0, 0.0, 0.0), (1, 0, 0)),
        Joint(side + "HipPitch", side + "Hip", side + "Thigh", (0.0, 0.0, 0.0), (0, 1, 0)),
        Joint(side + "KneePitch", side + "Thigh", side + "Tibia",
              (0.0, 0.0, -THIGH_LENGTH), (0, 1, 0)),
        Joint(side + "AnklePitch", side + "Tibia", side + "AnklePitch",
              (0.0, 0.0, -TIBIA_LENGTH), (0, 1, 0)),
        Joint(side + "AnkleRoll", side + "AnklePitch", side + "Foot", (0.0, 0.0, 0.0), (1, 0, 0)),
    ]
    return links, joints


def _links_and_joints():
    """The kinematic tree: (links {name: (mass, Shape)}, joints in model order)."""
    links = {
        "torso": (LINK_MASSES["torso"], Shape("box", (0.100, 0.140, 0.180), (-0.005, 0.0, 0.040))),
        "Neck": (LINK_MASSES["Neck"], Shape("cylinder", (0.020, 0.030), (0.0, 0.0, -0.005))),
        "Head": (LINK_MASSES["Head"], Shape("sphere", (0.060,), (0.0, 0.0, 0.055))),
    }
    joints = [
        Joint("HeadYaw", "torso", "Neck", (0.0, 0.0, NECK_OFFSET_Z), (0, 0, 1)),
        Joint("HeadPitch", "Neck", "Head", (0.0, 0.0, 0.0), (0, 1, 0)),
    ]
    # links in the order of the URDF: head, both arms, then both legs
    for limb in (_arm, _leg):
        for side, s in (("L", 1.0), ("R", -1.0)):
            more_links, more_joints = limb(side, s)
            links.update(more_links)
            joints += more_joints
    # model order: head, left arm, right arm, left leg, right leg
    order = ["HeadYaw", "HeadPitch"]
    order += [s + j for s in "LR" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw",
                                             "ElbowRoll", "WristYaw")]
    order += [s + j for s in "LR" for j in ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch",
                                             "AnklePitch", "AnkleRoll")]
    by_name = {j.name: j for j in joints}
    return links, [by_name[n] for n in order]


def link_masses():
    """Mass (kg) of every link of the model, by link name."""
    links, _ = _links_and_joints()
    return {name: mass for name, (mass, _) in links.items()}


def joint_names():
    """All joint names in model order (head, left arm, right arm, left leg, right leg)."""
    return tuple(j.name for j in _links_and_joints()[1])


def _f(value):
    """A float as short, exact-enough text; ``-0`` becomes ``0``."""
    text = f"{value:.9g}"
    return "0" if text in ("-0", "0") else text


def _vec(values):
    return " ".join(_f(v) for v in values)


def _geometry(shape):
    if shape.kind == "box":
        return f'<box size="{_vec(shape.size)}"/>'
    if shape.kind == "sphere":
        return f'<sphere radius="{_f(shape.size[0])}"/>'
    return f'<cylinder radius="{_f(shape.size[0])}" length="{_f(shape.size[1])}"/>'


def _rpy(shape):
    if shape.kind != "cylinder" or shape.axis == "z":
        return "0 0 0"
    return "0 1.57079633 0" if shape.axis == "x" else "1.57079633 0 0"


def urdf_text():
    """The NAO H25 V5 URDF as text (deterministic: same text on every call)."""
    links, joints = _links_and_joints()
    out = ['<?xml version="1.0"?>',
           "<!-- NAO H25 V5 generated by mlmp_brian.nao_model from the published masses,",
           "     offsets and joint data; shapes and centres of mass are primitives chosen",
           "     by the generator.  Do not edit: run python -m mlmp_brian.nao_model. -->",
           '<robot name="nao_h25_v5">']
    for name, (mass, shape) in links.items():
        ixx, iyy, izz = shape.inertia(mass)
        xyz, rpy, geom = _vec(shape.xyz), _rpy(shape), _geometry(shape)
        out += [
            f'  <link name="{name}">',
            "    <inertial>",
            f'      <origin xyz="{xyz}" rpy="0 0 0"/>',
            f'      <mass value="{_f(mass)}"/>',
            f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>',
            "    </inertial>",
            "    <visual>",
            f'      <origin xyz="{xyz}" rpy="{rpy}"/>',
            f"      <geometry>{geom}</geometry>",
            "    </visual>",
            "    <collision>",
            f'      <origin xyz="{xyz}" rpy="{rpy}"/>',
            f"      <geometry>{geom}</geometry>",
            "    </collision>",
            "  </link>",
        ]
    for j in joints:
        lower, upper, effort, velocity = joint_limits(j.name)
        out += [
            f'  <joint name="{j.name}" type="revolute">',
            f'    <parent link="{j.parent}"/>',
            f'    <child link="{j.child}"/>',
            f'    <origin xyz="{_vec(j.xyz)}" rpy="0 0 0"/>',
            f'    <axis xyz="{_vec(j.axis)}"/>',
            f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" '
            f'velocity="{_f(velocity)}"/>',
            "  </joint>",
        ]
    out.append("</robot>")
    return "\n".join(out) + "\n"


def default_urdf_path():
    """Path of the shipped model, ``robot/nao_h25.urdf``."""
    from mlmp_brian.resources import robot_dir
    return robot_dir() / "nao_h25.urdf"


def write_urdf(path=None):
    """Write the generated URDF to ``path`` (default: the shipped file); return the path."""
    path = Path(path) if path is not None else default_urdf_path()
    path.write_text(urdf_text(), encoding="utf-8")
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m mlmp_brian.nao_model",
                                     description="Regenerate the NAO H25 V5 URDF.")
    parser.add_argument("--out", default=None, help="output file (default: robot/nao_h25.urdf)")
    args = parser.parse_args(argv)
    print(write_urdf(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
