"""The PyBullet world of a :class:`~mlmp_brian.body.NaoBody`: ground, robot, placement.

Everything here runs in the body's own client (``kw`` is
``{"physicsClientId": id}``): :func:`build_ground` makes the flat or sloped
plane, :func:`build_terrain` a ground of segments (one static box each),
:class:`Robot` loads the NAO model, looks up its joints and feet and
puts it on the ground in a posture.  The body calls these once, when it is
made; afterwards it only steps, reads and commands.
"""
import math
from types import SimpleNamespace

import numpy as np
import pybullet as p

from mlmp_brian import nao_model
from mlmp_brian.errors import InputError
from mlmp_brian.validate import number

#: standard gravity (m/s^2)
GRAVITY = 9.81
#: solver iterations per physics step, the default (fixed per run, for determinism and
#: stiff contacts; fewer are cheaper, see docs/performance.md)
SOLVER_ITERATIONS = 50
#: the walking posture (rad), both legs; the arms hang beside the body
WALKING_POSTURE = {
    "LHipPitch": -0.4, "RHipPitch": -0.4,
    "LKneePitch": 0.7, "RKneePitch": 0.7,
    "LAnklePitch": -0.35, "RAnklePitch": -0.35,
    "LShoulderPitch": 1.45, "RShoulderPitch": 1.45,
    "LShoulderRoll": 0.15, "RShoulderRoll": -0.15,
    "LElbowYaw": -1.2, "RElbowYaw": 1.2,
    "LElbowRoll": -0.5, "RElbowRoll": 0.5,
}
#: the foot links, left then right (foot index 0 and 1 everywhere)
FEET = ("LFoot", "RFoot")
#: the leg joints without their side (the ones the initial posture jitter moves)
LEG_JOINTS = ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")
#: a terrain's boxes (m): how far the ground goes on behind the start and past the
#: end, half their width across the walking direction and half their thickness
TERRAIN_MARGIN = 20.0
TERRAIN_HALF_WIDTH = 5.0
TERRAIN_HALF_THICKNESS = 0.1



def _sole_corners(foot):
    """The sole rectangle's corners (4, 3) in the foot's frame (m), counter-clockwise."""
    side = 1.0 if foot == 0 else -1.0
    hl, hw = nao_model.SOLE_LENGTH / 2, nao_model.SOLE_WIDTH / 2
    cx, cy = nao_model.SOLE_CENTER_X, side * nao_model.SOLE_CENTER_Y
    corners = np.array([[cx - hl, cy - hw], [cx + hl, cy - hw], [cx + hl, cy + hw],
                        [cx - hl, cy + hw]])
    return np.column_stack([corners, np.full(4, -nao_model.FOOT_HEIGHT)])


#: each foot's sole corners in its own frame (left, right): read at every tick
_SOLE_CORNERS = (_sole_corners(0), _sole_corners(1))


def rotation(quaternion):
    """The rotation matrix (3, 3) of a PyBullet quaternion (x, y, z, w)."""
    return np.array(p.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


def check_slope(slope_deg, friction, allow_slip):
    """Raise :class:`InputError` if the robot cannot stand on this slope.

    Parameters
    ----------
    slope_deg : float
        Ground slope (deg).
    friction : float
        Sole-ground friction coefficient.
    allow_slip : bool
        Accept a slope steeper than ``atan(friction)`` (the soles slide).
    """
    theta = math.radians(slope_deg)
    if abs(slope_deg) >= 60.0:
        raise InputError(f"slope of {slope_deg} deg: the model cannot stand on slopes of "
                         "60 deg or more (its torso would count as fallen)", key="slope_deg")
    limit = math.degrees(math.atan(friction))
    if abs(slope_deg) > limit and not allow_slip:
        raise InputError(
            f"slope of {slope_deg} deg is steeper than the model can stand on with "
            f"friction {friction}: the soles slide once tan(slope) > friction, i.e. "
            f"beyond atan({friction}) = {limit:.1f} deg (raise the friction, or pass "
            "allow_slip=True to simulate the slide)", key="slope_deg")
    for side in "LR":   # the two ankles' published ranges differ
        lower, upper = nao_model.joint_limits(side + "AnklePitch")[:2]
        ankle = WALKING_POSTURE[side + "AnklePitch"] - theta
        if not lower <= ankle <= upper:
            raise InputError(
                f"slope of {slope_deg} deg: keeping the soles flat in the walking posture "
                f"needs {side}AnklePitch {ankle:.3f} rad, outside its limits [{lower}, {upper}]",
                key="slope_deg")


def check_terrain(terrain, friction, allow_slip, source="terrain"):
    """:func:`check_slope` for every segment of ``terrain``; an error names ``source``
    and the segment."""
    for n, (_, slope) in enumerate(terrain.segments):
        try:
            check_slope(slope, friction, allow_slip)
        except InputError as exc:
            raise InputError(f"segment {n + 1}: {exc.message}", key=source) from None


def initial_posture(posture, slope_deg):
    """The posture to start in: ``posture``, or the walking one with flat soles on the slope."""
    if posture is None:
        theta = math.radians(slope_deg)
        posture = dict(WALKING_POSTURE)
        for side in "LR":
            posture[side + "AnklePitch"] = WALKING_POSTURE[side + "AnklePitch"] - theta
    elif not isinstance(posture, dict):
        raise InputError("posture must be a dict joint name -> angle (rad)", key="posture")
    return posture


def jitter_posture(posture, jitter, seed):
    """``posture`` with each leg joint's angle moved by uniform(-jitter, jitter) (rad).

    The draws come from ``np.random.default_rng(seed)``, one per leg joint in
    model order; RHipYawPitch is skipped (it follows the left one: one motor).
    Joints the posture does not name start from 0.  Returns a new dict.
    """
    out = dict(posture)
    if jitter == 0:
        return out
    rng = np.random.default_rng(seed)
    for name in nao_model.joint_names():
        if name[1:] in LEG_JOINTS and name != "RHipYawPitch":
            out[name] = out.get(name, 0.0) + float(rng.uniform(-jitter, jitter))
    return out


def check_solver_iterations(value, key="solver_iterations"):
    """``value`` as the solver's iteration count, an integer >= 1 (None: the default
    :data:`SOLVER_ITERATIONS`); InputError naming ``key`` otherwise."""
    if value is None:
        return SOLVER_ITERATIONS
    if isinstance(value, np.integer):      # a NumPy integer from an array of settings
        value = int(value)
    return number(value, None, key, integer=True, minimum=1)


def _engine(kw, physics_dt, solver_iterations):
    """Gravity and the solver settings, the same for every ground."""
    p.setGravity(0, 0, -GRAVITY, **kw)
    p.setPhysicsEngineParameter(fixedTimeStep=physics_dt, numSolverIterations=solver_iterations,
                                deterministicOverlappingPairs=1, **kw)


def _ground_friction(kw, ground, friction):
    # Bullet combines spinning friction as s_a * mu_b + s_b * mu_a: with the
    # ground's at 0, a sole's contact gets sole_spin * friction (see NaoBody)
    p.changeDynamics(ground, -1, lateralFriction=friction, spinningFriction=0.0,
                     rollingFriction=0.0, restitution=0.0, **kw)


def _segment_boxes(terrain):
    """Centre (m), half extents (m) and quaternion of one box per terrain segment.

    Each box's top face is its segment's surface.  The first box reaches
    :data:`TERRAIN_MARGIN` behind x = 0, the last that far past the end.  Where
    the ground bends upwards (a valley) both boxes go on by the wedge between
    their end faces (hidden under the next surface); at a crest they stop at
    the corner, where their top faces meet, so nothing sticks out.
    """
    segs = terrain.segments
    n = len(segs)
    ext = np.zeros((n, 2))            # extension (m) behind the start, past the end
    ext[0, 0] = ext[-1, 1] = TERRAIN_MARGIN
    for k in range(n - 1):
        bend = math.radians(segs[k + 1][1] - segs[k][1])
        if bend > 0:
            wedge = 2 * TERRAIN_HALF_THICKNESS * math.tan(bend) + 1e-3
            ext[k, 1] = max(ext[k, 1], wedge)
            ext[k + 1, 0] = max(ext[k + 1, 0], wedge)
    boxes = []
    for k, (length, slope) in enumerate(segs):
        theta = math.radians(slope)
        d = np.array([math.cos(theta), 0.0, math.sin(theta)])
        normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
        a = np.array([terrain.vertices[k, 0], 0.0, terrain.vertices[k, 1]])
        top = a + d * (length + ext[k, 1] - ext[k, 0]) / 2
        half = ((length + ext[k].sum()) / 2, TERRAIN_HALF_WIDTH, TERRAIN_HALF_THICKNESS)
        boxes.append((top - normal * TERRAIN_HALF_THICKNESS, half,
                      p.getQuaternionFromEuler((0.0, -theta, 0.0))))
    return boxes


def build_terrain(kw, terrain, friction, physics_dt, solver_iterations=SOLVER_ITERATIONS,
                  seed=0):
    """Set gravity and the solver, and make a ground of static boxes, one per segment.

    As :func:`build_ground`, with ``terrain`` (a :class:`~mlmp_brian.terrain.Terrain`)
    instead of a slope.  The ground is one static body whose compound shape holds
    every box (and the stones of a rough terrain's bumps, from ``seed``), so
    contacts with "the ground" are contacts with this body; the returned normal
    is the first segment's (where the robot starts).
    """
    _engine(kw, physics_dt, solver_iterations)
    boxes = _segment_boxes(terrain)
    colours = [(0.55, 0.6, 0.55, 1) if k % 2 == 0 else (0.5, 0.55, 0.6, 1)
               for k in range(len(boxes))]
    for centre, half, theta in zip(*terrain.bump_boxes(seed)):
        boxes.append((centre, tuple(half), p.getQuaternionFromEuler((0.0, -theta, 0.0))))
        colours.append((0.45, 0.42, 0.38, 1))
    shape = p.createCollisionShapeArray(
        [p.GEOM_BOX] * len(boxes), halfExtents=[b[1] for b in boxes],
        collisionFramePositions=[list(b[0]) for b in boxes],
        collisionFrameOrientations=[b[2] for b in boxes], **kw)
    ground = p.createMultiBody(0, shape, -1, basePosition=(0, 0, 0), **kw)
    _visual_bodies(kw, boxes, colours)
    _ground_friction(kw, ground, friction)
    return ground, terrain.normal_at(0.0)


def _visual_bodies(kw, boxes, colours, per_body=16):
    """The ground's look: visual-only bodies of at most ``per_body`` boxes each (PyBullet
    builds no larger visual shape arrays)."""
    for k in range(0, len(boxes), per_body):
        part = boxes[k:k + per_body]
        visual = p.createVisualShapeArray(
            [p.GEOM_BOX] * len(part), halfExtents=[b[1] for b in part],
            rgbaColors=colours[k:k + per_body], visualFramePositions=[list(b[0]) for b in part],
            visualFrameOrientations=[b[2] for b in part], **kw)
        p.createMultiBody(0, -1, visual, basePosition=(0, 0, 0), **kw)


def build_ground(kw, slope_deg, friction, physics_dt, solver_iterations=SOLVER_ITERATIONS):
    """Set gravity and the solver, and make the ground plane.

    Parameters
    ----------
    kw : dict
        ``{"physicsClientId": id}`` of the body's client.
    slope_deg : float
        Slope (deg), rising along +x for positive values.
    friction : float
        Coulomb friction coefficient of the ground.
    physics_dt : float
        Physics step (s).
    solver_iterations : int
        Constraint solver iterations per physics step.

    Returns
    -------
    ground_id : int
    ground_normal : ndarray, shape (3,)
        The plane's upward unit normal.
    """
    _engine(kw, physics_dt, solver_iterations)
    theta = math.radians(slope_deg)
    # a positive slope rises along +x: the plane is turned by -theta about y
    orientation = p.getQuaternionFromEuler((0.0, -theta, 0.0))
    normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
    shape = p.createCollisionShape(p.GEOM_PLANE, **kw)
    visual = p.createVisualShape(p.GEOM_BOX, halfExtents=(10, 10, 0.001),
                                 rgbaColor=(0.55, 0.6, 0.55, 1), **kw)
    ground = p.createMultiBody(0, shape, visual, basePosition=(0, 0, 0),
                               baseOrientation=orientation, **kw)
    _ground_friction(kw, ground, friction)
    return ground, normal


def spawn_ball(kw, mass_kg, radius_m, start, velocity):
    """Make a red ball of ``mass_kg`` and ``radius_m`` at ``start`` (m) moving at
    ``velocity`` (m/s); return its body id."""
    shape = p.createCollisionShape(p.GEOM_SPHERE, radius=radius_m, **kw)
    visual = p.createVisualShape(p.GEOM_SPHERE, radius=radius_m, rgbaColor=(0.9, 0.2, 0.1, 1),
                                 **kw)
    ball = p.createMultiBody(mass_kg, shape, visual, basePosition=start.tolist(), **kw)
    p.resetBaseVelocity(ball, velocity.tolist(), (0, 0, 0), **kw)
    return ball


def _revolute_joints(kw, robot_id, path):
    """(name, joint id, lower, upper, effort, velocity) of each revolute joint, and
    the joint id of every link by name; InputError if NAO's joints or feet are missing."""
    joints, links = [], {}
    for i in range(p.getNumJoints(robot_id, **kw)):
        info = p.getJointInfo(robot_id, i, **kw)
        links[info[12].decode()] = i
        if info[2] == p.JOINT_REVOLUTE:
            joints.append((info[1].decode(), i, info[8], info[9], info[10], info[11]))
    missing = [n for n in nao_model.joint_names() if n not in {x[0] for x in joints}]
    missing += [f for f in FEET if f not in links]
    if missing:
        raise InputError(f"robot model lacks the NAO joints/links {missing}", source=path)
    return joints, links


class Robot:
    """The NAO model loaded in one client: its joints, feet, masses and placement.

    Parameters
    ----------
    kw : dict
        ``{"physicsClientId": id}`` of the body's client.
    path : Path
        The URDF file.
    sole_spin : float
        Torsional friction of the sole contacts (m), see :class:`NaoBody`.

    Attributes
    ----------
    id : int
        PyBullet body id.
    joints : SimpleNamespace
        ``names`` (tuple), ``ids``, and the limits ``lower``, ``upper`` (rad),
        ``effort`` (N m), ``velocity`` (rad/s) of the revolute joints, in model order.
    foot_links : list of int
        The link (joint) ids of ``LFoot`` and ``RFoot``.
    all_links : list of int
        Every link id (the base, -1, excluded).
    masses : ndarray
        Mass (kg) of the base, then of each link of ``all_links``.
    """

    def __init__(self, kw, path, sole_spin):
        self._kw = kw
        try:
            self.id = p.loadURDF(str(path), flags=p.URDF_USE_INERTIA_FROM_FILE, **kw)
        except p.error as exc:
            raise InputError(f"cannot load this robot model ({exc}); expected a valid URDF",
                             source=path) from None
        joints, links = _revolute_joints(kw, self.id, path)
        self.joints = SimpleNamespace(
            names=tuple(x[0] for x in joints), ids=[x[1] for x in joints],
            lower=np.array([x[2] for x in joints]), upper=np.array([x[3] for x in joints]),
            effort=np.array([x[4] for x in joints]), velocity=np.array([x[5] for x in joints]))
        self.foot_links = [links[f] for f in FEET]
        self.all_links = list(range(p.getNumJoints(self.id, **kw)))
        self.masses = np.array([p.getDynamicsInfo(self.id, i, **kw)[0]
                                for i in [-1] + self.all_links])
        self._base_inertial = np.array(p.getDynamicsInfo(self.id, -1, **kw)[3])
        for i in [-1] + self.all_links:
            p.changeDynamics(self.id, i, lateralFriction=1.0, spinningFriction=0.0,
                             rollingFriction=0.0, restitution=0.0, **kw)
        for link in self.foot_links:
            # without friction anchors the four corner contacts of a standing sole
            # creep (about 8 mrad/s of yaw); anchors keep the stick phase sticking
            p.changeDynamics(self.id, link, frictionAnchor=1, spinningFriction=sole_spin, **kw)

    def scale_masses(self, factors):
        """Multiply the mass and the inertia of the base and of each link by its factor
        (``factors`` in the order of :attr:`masses`)."""
        kw = self._kw
        for i, f in zip([-1] + self.all_links, factors):
            mass, _, inertia = p.getDynamicsInfo(self.id, i, **kw)[:3]
            if mass > 0:
                p.changeDynamics(self.id, i, mass=mass * f,
                                 localInertiaDiagonal=[v * f for v in inertia], **kw)
        self.masses = self.masses * np.asarray(factors)

    def link_masses(self):
        """Mass (kg) of every link of the model, by link name."""
        kw = self._kw
        out = {p.getBodyInfo(self.id, **kw)[0].decode(): float(self.masses[0])}
        for i in self.all_links:
            out[p.getJointInfo(self.id, i, **kw)[12].decode()] = float(self.masses[i + 1])
        return out

    def foot_pose(self, foot):
        """Position (m) and rotation matrix of foot ``foot``'s link frame (0 left, 1 right)."""
        state = p.getLinkState(self.id, self.foot_links[foot], computeForwardKinematics=1,
                               **self._kw)
        return np.array(state[4]), rotation(state[5])

    def sole_outline(self, foot, pose=None):
        """The corners (4, 3) of foot ``foot``'s sole rectangle in the world (m), now
        (``pose``: the foot's :meth:`foot_pose` if already read this step).

        Counter-clockwise seen from above while the sole faces the ground.
        """
        pos, rot = self.foot_pose(foot) if pose is None else pose
        return pos + _SOLE_CORNERS[foot] @ rot.T

    def torso_frame(self, com, orientation):
        """The torso frame's origin (m) and rotation, from its CoM and orientation."""
        rot = rotation(orientation)
        return np.asarray(com) - rot @ self._base_inertial, rot

    def reset_torso(self, position, orientation):
        """Put the torso *frame* (not its centre of mass) at ``position``."""
        com = np.asarray(position) + rotation(orientation) @ self._base_inertial
        p.resetBasePositionAndOrientation(self.id, com.tolist(), orientation, **self._kw)

    def com_from(self, base_com, links):
        """Whole-body CoM (m) from the base CoM and ``getLinkStates`` of ``all_links``."""
        positions = np.vstack([base_com] + [s[0] for s in links])
        return self.masses @ positions / self.masses.sum()

    def place(self, q0, slope_deg, ground_normal):
        """Set the joints to ``q0`` (rad) and rest both soles' centres on the ground.

        The torso leans so that the left sole is parallel to the ground; the
        point between the soles' centres goes over the origin and the lower
        sole touches the plane.
        """
        kw = self._kw
        index = {n: k for k, n in enumerate(self.joints.names)}
        pitch_sum = sum(q0[index["L" + j]] for j in ("HipPitch", "KneePitch", "AnklePitch"))
        lean = -math.radians(slope_deg) - pitch_sum
        orientation = p.getQuaternionFromEuler((0.0, lean, 0.0))
        for k, jid in enumerate(self.joints.ids):
            p.resetJointState(self.id, jid, q0[k], 0.0, **kw)
        self.reset_torso((0.0, 0.0, 0.0), orientation)
        soles = []
        for foot, side in enumerate((1.0, -1.0)):
            pos, rot = self.foot_pose(foot)
            local = np.array([nao_model.SOLE_CENTER_X, side * nao_model.SOLE_CENTER_Y,
                              -nao_model.FOOT_HEIGHT])
            soles.append(pos + rot @ local)
        mid = 0.5 * (soles[0] + soles[1])
        n = ground_normal
        drop = min(float(n @ s) for s in soles) - float(n @ mid)
        # mid projected on the plane goes to the origin, then the lower sole touches it
        shift = -(mid - (n @ mid) * n) - (n @ mid + drop) * n
        self.reset_torso(tuple(shift), orientation)
