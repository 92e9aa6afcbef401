"""The simulated NAO H25: one PyBullet DIRECT client, ground, robot, sensors, pushes.

:class:`NaoBody` owns its own PyBullet physics client (``p.connect(p.DIRECT)``;
every call passes that client's id), so several bodies can live in one process
without sharing state, and nothing opens a window.  A controller drives it one
control tick at a time::

    with NaoBody() as body:
        for _ in range(1000):
            s = body.sensors()                # joint angles, FSRs, IMU, CoM ...
            body.set_targets({"LHipPitch": -0.45})
            body.step()                       # 10 ms = 10 physics steps of 1 ms

Time
----
The control tick (``control_dt``, 10 ms by default like NAO's 100 Hz joint loop)
is a whole number of physics steps.  The physics step is 1 ms by default.
Why not 2 ms: walking means foot strikes and ball impacts, and the lightest
links (elbow 65 g, forearm 78 g, moments of inertia of a few 1e-5 kg m^2) sit
behind position servos with a 10 ms time constant; at 1 ms a servo's response
spans ten solver steps and an impact is resolved over more contact solves,
at the cost of speed.  Measured while standing (flat ground, 10 N push for
0.1 s, then 2 s): 1 ms and 2 ms are equally steady (FSR fluctuations below
1 mN, FSR sum within 0.2 % of the weight at 1 ms), and 2 ms runs about 1.7
times faster, so ``physics_dt=0.002`` is a supported choice for long batches.
Each sole has friction anchors: without them the four corner contacts of a
standing sole creep (about 8 mrad/s of yaw at 1 ms).

Motors
------
Each joint is PyBullet's position servo: per physics step it asks for the joint
velocity ``(q_target - q) / tau`` with ``tau`` = :data:`SERVO_TIME_CONSTANT`
(the position error of one 10 ms tick is removed within that tick, like NAO's
100 Hz position loop), capped at the joint's published maximum velocity (which
equals the leg motors' no-load speed of 8000 rpm divided by their gear ratio),
and reached with a torque of at most the joint's published effort.  In
PyBullet's terms ``positionGain = physics_dt / tau``, ``velocityGain = 1``,
``force = effort``, ``maxVelocity = velocity``.  The two HipYawPitch joints are
one motor on NAO: the right one always gets the left one's target.

Determinism
-----------
The same sequence of constructor arguments and commands gives bit-identical
trajectories: each body has a fresh client, a fixed step, a fixed solver
iteration count and deterministic overlapping pairs, and nothing random.
"""
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from mlmp_brian import nao_model
from mlmp_brian.errors import InputError
from mlmp_brian.geometry import convex_hull

#: standard gravity (m/s^2)
GRAVITY = 9.81
#: servo time constant (s): the velocity demand is position error / tau
SERVO_TIME_CONSTANT = 0.010
#: solver iterations per physics step (fixed, for determinism and stiff contacts)
SOLVER_ITERATIONS = 50
#: the robot has fallen if its torso origin is lower than this above the ground (m)
FALL_HEIGHT = 0.15
#: ... or if its torso is tilted more than this from the vertical (deg)
FALL_TILT_DEG = 60.0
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
_FEET = ("LFoot", "RFoot")


class TargetClipped(UserWarning):
    """A joint target or posture value lay outside the joint's limits and was clipped."""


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


def _fsr_distribution(positions):
    """Matrix (4, 3) mapping (total force, moment about y-axis, about x-axis) to 4 sensors.

    The sole is a rigid plate resting on four sensors: the least-norm share
    that reproduces the total force and its centre of pressure.
    """
    a = np.vstack([np.ones(4), np.asarray(positions, dtype=float).T])  # (3, 4)
    return a.T @ np.linalg.inv(a @ a.T)


def _rotation(quaternion):
    return np.array(p.getMatrixFromQuaternion(quaternion)).reshape(3, 3)


@dataclass
class _Push:
    start_step: int
    end_step: int
    force_n: float
    direction_deg: float
    point: object
    world_force: object = None


class NaoBody:
    """A NAO H25 V5 standing on flat or sloped ground in its own PyBullet DIRECT client.

    Parameters
    ----------
    slope_deg : float
        Ground slope (deg), rising along +x for positive values, falling for
        negative ones.  The robot faces +x with its soles flat on the slope.
    friction : float
        Coulomb friction coefficient between soles and ground (dimensionless).
    control_dt : float
        Control tick (s); must be a whole multiple of ``physics_dt``.
    physics_dt : float
        Physics step (s).  1 ms by default (see the module docstring).
    urdf : str or Path, optional
        Robot model; default the shipped ``robot/nao_h25.urdf``.  It must have
        every NAO joint and the links ``LFoot`` and ``RFoot``.
    posture : dict, optional
        Initial and held joint angles (rad) by joint name; joints not given are
        0.  Default :data:`WALKING_POSTURE` (on a slope its ankle pitch is
        changed by the slope so that the torso keeps the same lean as on flat
        ground).  The robot is placed so that its soles rest on the ground.
    allow_slip : bool
        A slope steeper than ``atan(friction)`` would make a block slide, so the
        robot cannot stand on it; that raises :class:`InputError` unless this is
        true (to study sliding on purpose).
    sole_spin : float
        Torsional friction of each sole contact point (m): Bullet's spinning
        friction, a torque about the ground normal of at most ``friction *
        sole_spin`` times the point's normal force (``sole_spin`` is the
        effective radius of the contact patch a point stands for).  0 (the
        default) leaves the yaw of a sole held only by the lateral friction of
        its contact points, which stops resisting as the foot rolls onto an edge
        or a corner; a few millimetres to centimetres stands for the rubber
        patches of NAO's soles.

    Raises
    ------
    InputError
        On a bad time step, friction, slope, URDF path or posture.
    """

    def __init__(self, slope_deg=0.0, friction=1.0, control_dt=0.01, physics_dt=0.001,
                 urdf=None, posture=None, allow_slip=False, sole_spin=0.0):
        self._client = None
        self.sole_spin = self._check_number(sole_spin, "sole_spin")
        if self.sole_spin < 0:
            raise InputError(f"sole_spin must be >= 0 m, got {sole_spin}", key="sole_spin")
        self.slope_deg = self._check_number(slope_deg, "slope_deg")
        self.friction = self._check_number(friction, "friction")
        self.control_dt = self._check_number(control_dt, "control_dt")
        self.physics_dt = self._check_number(physics_dt, "physics_dt")
        if self.friction <= 0:
            raise InputError(f"friction must be > 0, got {friction}", key="friction")
        if self.physics_dt <= 0 or self.control_dt <= 0:
            raise InputError("control_dt and physics_dt must be > 0 s", key="control_dt")
        n = round(self.control_dt / self.physics_dt)
        if n < 1 or abs(n * self.physics_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise InputError(f"control_dt = {control_dt} s is not a whole multiple of "
                             f"physics_dt = {physics_dt} s", key="control_dt")
        self.steps_per_tick = int(n)
        self._check_slope(allow_slip)

        path = Path(urdf) if urdf is not None else nao_model.default_urdf_path()
        if not path.is_file():
            raise InputError("robot model not found (expected a URDF file)", source=path)
        self.urdf = path

        self._client = p.connect(p.DIRECT)
        self._kw = {"physicsClientId": self._client}
        try:
            self._build_world()
            self._load_robot(path)
            self._place(posture)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _check_number(value, key):
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise InputError(f"expected a number, got {value!r}", key=key) from None
        if not math.isfinite(out):
            raise InputError(f"expected a finite number, got {value!r}", key=key)
        return out

    def _check_slope(self, allow_slip):
        theta = math.radians(self.slope_deg)
        if abs(self.slope_deg) >= 60.0:
            raise InputError(f"slope of {self.slope_deg} deg: the model cannot stand on slopes of "
                             "60 deg or more (its torso would count as fallen)", key="slope_deg")
        limit = math.degrees(math.atan(self.friction))
        if abs(self.slope_deg) > limit and not allow_slip:
            raise InputError(
                f"slope of {self.slope_deg} deg is steeper than the model can stand on with "
                f"friction {self.friction}: the soles slide once tan(slope) > friction, i.e. "
                f"beyond atan({self.friction}) = {limit:.1f} deg (raise the friction, or pass "
                "allow_slip=True to simulate the slide)", key="slope_deg")
        lower, upper = nao_model.joint_limits("LAnklePitch")[:2]
        ankle = WALKING_POSTURE["LAnklePitch"] - theta
        if not lower <= ankle <= upper:
            raise InputError(
                f"slope of {self.slope_deg} deg: keeping the soles flat in the walking posture "
                f"needs AnklePitch {ankle:.3f} rad, outside its limits [{lower}, {upper}]",
                key="slope_deg")

    def _build_world(self):
        kw = self._kw
        p.setGravity(0, 0, -GRAVITY, **kw)
        p.setPhysicsEngineParameter(fixedTimeStep=self.physics_dt,
                                    numSolverIterations=SOLVER_ITERATIONS,
                                    deterministicOverlappingPairs=1, **kw)
        theta = math.radians(self.slope_deg)
        # a positive slope rises along +x: the plane is turned by -theta about y
        self._ground_orientation = p.getQuaternionFromEuler((0.0, -theta, 0.0))
        self.ground_normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
        shape = p.createCollisionShape(p.GEOM_PLANE, **kw)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=(10, 10, 0.001),
                                     rgbaColor=(0.55, 0.6, 0.55, 1), **kw)
        self.ground_id = p.createMultiBody(0, shape, visual, basePosition=(0, 0, 0),
                                           baseOrientation=self._ground_orientation, **kw)
        # Bullet combines spinning friction as s_a * mu_b + s_b * mu_a: with the
        # ground's at 0, a sole's contact gets sole_spin * friction (see sole_spin)
        p.changeDynamics(self.ground_id, -1, lateralFriction=self.friction,
                         spinningFriction=0.0, rollingFriction=0.0, restitution=0.0, **kw)

    def _load_robot(self, path):
        kw = self._kw
        try:
            self.robot_id = p.loadURDF(str(path), flags=p.URDF_USE_INERTIA_FROM_FILE, **kw)
        except p.error as exc:
            raise InputError(f"cannot load this robot model ({exc}); expected a valid URDF",
                             source=path) from None
        names, links = [], {}
        for i in range(p.getNumJoints(self.robot_id, **kw)):
            info = p.getJointInfo(self.robot_id, i, **kw)
            links[info[12].decode()] = i
            if info[2] == p.JOINT_REVOLUTE:
                names.append((info[1].decode(), i, info[8], info[9], info[10], info[11]))
        expected = nao_model.joint_names()
        missing = [n for n in expected if n not in {x[0] for x in names}]
        missing += [f for f in _FEET if f not in links]
        if missing:
            raise InputError(f"robot model lacks the NAO joints/links {missing}", source=path)
        self.joint_names = tuple(x[0] for x in names)
        self._joint_ids = [x[1] for x in names]
        self._index = {n: k for k, n in enumerate(self.joint_names)}
        self.lower = np.array([x[2] for x in names])
        self.upper = np.array([x[3] for x in names])
        self.effort = np.array([x[4] for x in names])
        self.max_velocity = np.array([x[5] for x in names])
        self._foot_links = [links[f] for f in _FEET]
        self._all_links = list(range(p.getNumJoints(self.robot_id, **kw)))
        self._masses = np.array([p.getDynamicsInfo(self.robot_id, i, **kw)[0]
                                 for i in [-1] + self._all_links])
        self._base_inertial = np.array(p.getDynamicsInfo(self.robot_id, -1, **kw)[3])
        for i in [-1] + self._all_links:
            p.changeDynamics(self.robot_id, i, lateralFriction=1.0, spinningFriction=0.0,
                             rollingFriction=0.0, restitution=0.0, **kw)
        for link in [links[f] for f in _FEET]:
            # without friction anchors the four corner contacts of a standing sole
            # creep (about 8 mrad/s of yaw); anchors keep the stick phase sticking
            p.changeDynamics(self.robot_id, link, frictionAnchor=1,
                             spinningFriction=self.sole_spin, **kw)
        self._fsr_maps = [_fsr_distribution(nao_model.FSR_POSITIONS[s]) for s in "LR"]
        self._hyp = (self._index["LHipYawPitch"], self._index["RHipYawPitch"])
        self._position_gain = self.physics_dt / SERVO_TIME_CONSTANT
        self._reported = set()
        self._pushes = []
        self._balls = []
        self.ball_ids = []
        self._step_count = 0
        self._accel_world = np.zeros(3)

    def _place(self, posture):
        kw = self._kw
        theta = math.radians(self.slope_deg)
        if posture is None:
            posture = dict(WALKING_POSTURE)
            for side in "LR":
                posture[side + "AnklePitch"] = WALKING_POSTURE[side + "AnklePitch"] - theta
        elif not isinstance(posture, dict):
            raise InputError("posture must be a dict joint name -> angle (rad)", key="posture")
        targets = np.zeros(len(self.joint_names))
        self._targets = targets
        self.set_targets(posture)
        q0 = self._targets
        # lean the torso so that the (left) sole is parallel to the ground
        pitch_sum = sum(q0[self._index["L" + j]] for j in ("HipPitch", "KneePitch", "AnklePitch"))
        lean = -theta - pitch_sum
        orientation = p.getQuaternionFromEuler((0.0, lean, 0.0))
        for k, jid in enumerate(self._joint_ids):
            p.resetJointState(self.robot_id, jid, q0[k], 0.0, **kw)
        self._reset_torso((0.0, 0.0, 0.0), orientation)
        # move the robot so that the soles' centres rest on the ground at the origin
        soles = []
        for foot, side in enumerate((1.0, -1.0)):
            pos, rot = self._foot_pose(foot)
            local = np.array([nao_model.SOLE_CENTER_X, side * nao_model.SOLE_CENTER_Y,
                              -nao_model.FOOT_HEIGHT])
            soles.append(pos + rot @ local)
        mid = 0.5 * (soles[0] + soles[1])
        drop = min(float(self.ground_normal @ s) for s in soles) - float(self.ground_normal @ mid)
        # mid projected on the plane goes to the origin, then the lower sole touches it
        shift = -(mid - (self.ground_normal @ mid) * self.ground_normal) \
            - (self.ground_normal @ mid + drop) * self.ground_normal
        self._reset_torso(tuple(shift), orientation)
        self._v_prev = np.zeros(3)
        self._apply_motors(range(len(self.joint_names)))

    def _reset_torso(self, position, orientation):
        """Put the torso *frame* (not its centre of mass) at ``position``."""
        com = np.asarray(position) + _rotation(orientation) @ self._base_inertial
        p.resetBasePositionAndOrientation(self.robot_id, com.tolist(), orientation, **self._kw)

    # ---------------------------------------------------------------- commands
    def index(self, name):
        """Position of joint ``name`` in :attr:`joint_names` (InputError if unknown)."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            raise InputError(f"unknown joint {name!r}; NAO joints are "
                             f"{', '.join(self.joint_names)}", key="joint") from None

    def set_targets(self, targets):
        """Set joint position targets (rad).

        Parameters
        ----------
        targets : dict or (sequence of str, array_like)
            Target angles by joint name, either as a dict or as a pair
            ``(names, values)``.  Joints not named keep their targets.  Values
            outside a joint's limits are clipped; each joint's first clipping
            gives a :class:`TargetClipped` warning.  The right HipYawPitch
            follows the left one (one motor on NAO); if only the right one is
            given, the left one follows it.
        """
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
        idx = np.array([self.index(n) for n in names], dtype=int)
        clipped = np.clip(values, self.lower[idx], self.upper[idx])
        for k in np.flatnonzero(clipped != values):
            name = names[k]
            if name not in self._reported:
                self._reported.add(name)
                warnings.warn(f"target {values[k]:.4f} rad of {name} is outside its limits "
                              f"[{self.lower[idx[k]]}, {self.upper[idx[k]]}]; clipped "
                              "(reported once per joint)", TargetClipped, stacklevel=2)
        changed = set(idx.tolist())
        self._targets[idx] = clipped
        left, right = self._hyp
        if left in changed or right in changed:
            source = left if left in changed else right
            if left in changed and right in changed and "HipYawPitch" not in self._reported \
                    and self._targets[left] != clipped[list(idx).index(right)]:
                self._reported.add("HipYawPitch")
                warnings.warn("LHipYawPitch and RHipYawPitch are one motor: the right one "
                              "follows the left one", TargetClipped, stacklevel=2)
            self._targets[left] = self._targets[right] = self._targets[source]
            changed |= {left, right}
        if hasattr(self, "_v_prev"):  # after placement: send to the motors now
            self._apply_motors(sorted(changed))

    def _apply_motors(self, indices):
        kw = self._kw
        for k in indices:
            p.setJointMotorControl2(self.robot_id, self._joint_ids[k], p.POSITION_CONTROL,
                                    targetPosition=float(self._targets[k]), targetVelocity=0.0,
                                    positionGain=self._position_gain, velocityGain=1.0,
                                    force=float(self.effort[k]),
                                    maxVelocity=float(self.max_velocity[k]), **kw)

    @property
    def targets(self):
        """Current joint position targets (rad), in :attr:`joint_names` order (a copy)."""
        return self._targets.copy()

    def add_push(self, force_n, duration_s, start_s, direction_deg=0.0, point=None):
        """Push the torso with a constant force, re-applied on every physics step.

        Parameters
        ----------
        force_n : float
            Force magnitude (N).
        duration_s : float
            How long it lasts (s).
        start_s : float
            Simulated time it starts (s); not in the past.
        direction_deg : float
            Horizontal direction relative to the robot's heading when the push
            starts (deg): 0 pushes from behind (force along the heading), 180
            from the front, 90 towards the robot's left.
        point : sequence of 3 float, optional
            Point of application in the torso frame (m); default the torso's
            centre of mass.
        """
        force_n = self._check_number(force_n, "force_n")
        duration_s = self._check_number(duration_s, "duration_s")
        start_s = self._check_number(start_s, "start_s")
        direction_deg = self._check_number(direction_deg, "direction_deg")
        if force_n < 0 or duration_s <= 0:
            raise InputError("a push needs force >= 0 N and duration > 0 s", key="push")
        start = round(start_s / self.physics_dt)
        if start < self._step_count:
            raise InputError(f"push start {start_s} s is before the current time "
                             f"{self.time:.3f} s", key="push")
        if point is not None:
            point = np.asarray(point, dtype=float).reshape(3)
        n = max(1, round(duration_s / self.physics_dt))
        self._pushes.append(_Push(start, start + n, force_n, direction_deg, point))

    def throw_ball(self, mass_kg, speed_mps, at_s, direction_deg=0.0, height=None,
                   radius_m=0.05, distance_m=0.4):
        """Throw a ball at the torso, as in Fig. 12 of Nassour et al. (2014).

        At ``at_s`` a sphere appears ``distance_m`` from the torso and flies on a
        ballistic arc that reaches the aimed point ``distance_m / speed_mps``
        later, at the height it started from.

        Parameters
        ----------
        mass_kg : float
            Ball mass (kg).
        speed_mps : float
            Horizontal speed of the ball (m/s).
        at_s : float
            Simulated time the ball is released (s).
        direction_deg : float
            Direction of flight relative to the robot's heading (deg), as for
            :meth:`add_push`: 0 flies along the heading (thrown from behind).
        height : float, optional
            Height above the ground of the aimed point (m); default the torso's
            centre of mass.
        radius_m, distance_m : float
            Ball radius and release distance from the aimed point (m).
        """
        values = [self._check_number(v, k) for v, k in ((mass_kg, "mass_kg"),
                  (speed_mps, "speed_mps"), (at_s, "at_s"), (direction_deg, "direction_deg"),
                  (radius_m, "radius_m"), (distance_m, "distance_m"))]
        if min(values[0], values[1], values[4], values[5]) <= 0:
            raise InputError("a ball needs mass, speed, radius and distance > 0", key="ball")
        if height is not None:
            height = self._check_number(height, "height")
        step = round(values[2] / self.physics_dt)
        if step < self._step_count:
            raise InputError(f"ball time {at_s} s is before the current time {self.time:.3f} s",
                             key="ball")
        self._balls.append((step, values[0], values[1], values[3], height, values[4], values[5]))

    # ------------------------------------------------------------------- time
    @property
    def time(self):
        """Simulated time (s)."""
        return self._step_count * self.physics_dt

    def step(self):
        """Advance one control tick (``steps_per_tick`` physics steps)."""
        kw = self._kw
        for _ in range(self.steps_per_tick):
            if self._balls:
                self._release_balls()
            if self._pushes:
                self._apply_pushes()
            p.stepSimulation(**kw)
            self._step_count += 1
        v = np.array(p.getBaseVelocity(self.robot_id, **kw)[0])
        self._accel_world = (v - self._v_prev) / self.control_dt
        self._v_prev = v

    def _heading(self):
        orientation = p.getBasePositionAndOrientation(self.robot_id, **self._kw)[1]
        return p.getEulerFromQuaternion(orientation)[2]

    def _apply_pushes(self):
        kw = self._kw
        active = []
        for push in self._pushes:
            if self._step_count >= push.end_step:
                continue
            active.append(push)
            if self._step_count < push.start_step:
                continue
            if push.world_force is None:  # the pusher keeps its direction once it started
                a = self._heading() + math.radians(push.direction_deg)
                push.world_force = [push.force_n * math.cos(a), push.force_n * math.sin(a), 0.0]
            com, orientation = p.getBasePositionAndOrientation(self.robot_id, **kw)
            if push.point is None:
                where = com
            else:
                where = self._torso_frame(com, orientation)[0] + \
                    _rotation(orientation) @ push.point
            p.applyExternalForce(self.robot_id, -1, push.world_force, list(where),
                                 p.WORLD_FRAME, **kw)
        self._pushes = active

    def _release_balls(self):
        kw = self._kw
        due = [b for b in self._balls if b[0] <= self._step_count]
        self._balls = [b for b in self._balls if b[0] > self._step_count]
        for _, mass, speed, direction, height, radius, distance in due:
            com = np.array(p.getBasePositionAndOrientation(self.robot_id, **kw)[0])
            target = com.copy()
            if height is not None:
                target[2] = self._ground_height(target[0]) + height
            a = self._heading() + math.radians(direction)
            d = np.array([math.cos(a), math.sin(a), 0.0])
            flight = distance / speed
            start = target - distance * d
            velocity = speed * d + np.array([0.0, 0.0, 0.5 * GRAVITY * flight])
            shape = p.createCollisionShape(p.GEOM_SPHERE, radius=radius, **kw)
            visual = p.createVisualShape(p.GEOM_SPHERE, radius=radius,
                                         rgbaColor=(0.9, 0.2, 0.1, 1), **kw)
            ball = p.createMultiBody(mass, shape, visual, basePosition=start.tolist(), **kw)
            p.resetBaseVelocity(ball, velocity.tolist(), (0, 0, 0), **kw)
            self.ball_ids.append(ball)

    # ---------------------------------------------------------------- sensors
    def _foot_pose(self, foot):
        """Position (m) and rotation matrix of foot ``foot``'s link frame (0 left, 1 right)."""
        state = p.getLinkState(self.robot_id, self._foot_links[foot],
                               computeForwardKinematics=1, **self._kw)
        return np.array(state[4]), _rotation(state[5])

    def foot_polygon(self, foot):
        """The outline of one sole projected on the ground, now.

        The sole's rectangle (``nao_model.SOLE_LENGTH`` by ``SOLE_WIDTH``, centred
        at ``SOLE_CENTER_X``, ``SOLE_CENTER_Y``) in the plane of the sole, put in
        the world with the foot's current pose and projected along z.  Unlike
        :attr:`Sensors.support_polygon` (the hull of the contact points) it does
        not depend on which corners touch: phase resetting asks whether the CoM
        is over the landing foot.

        Parameters
        ----------
        foot : int
            0 for the left foot, 1 for the right one.

        Returns
        -------
        ndarray, shape (4, 2)
            The corners x and y (m), counter-clockwise seen from above while the
            sole faces the ground.
        """
        if foot not in (0, 1):
            raise InputError(f"foot must be 0 (left) or 1 (right), got {foot!r}", key="foot")
        pos, rot = self._foot_pose(foot)
        side = 1.0 if foot == 0 else -1.0
        hl, hw = nao_model.SOLE_LENGTH / 2, nao_model.SOLE_WIDTH / 2
        cx, cy = nao_model.SOLE_CENTER_X, side * nao_model.SOLE_CENTER_Y
        corners = np.array([[cx - hl, cy - hw], [cx + hl, cy - hw], [cx + hl, cy + hw],
                            [cx - hl, cy + hw]])
        local = np.column_stack([corners, np.full(4, -nao_model.FOOT_HEIGHT)])
        return (pos + local @ rot.T)[:, :2]

    def _torso_frame(self, com, orientation):
        rot = _rotation(orientation)
        return np.asarray(com) - rot @ self._base_inertial, rot

    def _ground_height(self, x):
        return x * math.tan(math.radians(self.slope_deg))

    def sensors(self):
        """Read every sensor at the current time.

        Returns
        -------
        Sensors
        """
        kw, robot = self._kw, self.robot_id
        states = p.getJointStates(robot, self._joint_ids, **kw)
        q = np.array([s[0] for s in states])
        dq = np.array([s[1] for s in states])
        base_com, orientation = p.getBasePositionAndOrientation(robot, **kw)
        torso, rot = self._torso_frame(base_com, orientation)
        omega = np.array(p.getBaseVelocity(robot, **kw)[1])
        links = p.getLinkStates(robot, self._all_links, computeForwardKinematics=1, **kw)
        com = self._com_from(base_com, links)
        fsr = np.zeros((2, 4))
        contact = np.zeros(2, dtype=bool)
        ground_points = []
        for k, link in enumerate(self._foot_links):
            state = links[link]
            foot_pos, foot_rot = np.array(state[4]), _rotation(state[5])
            points = p.getContactPoints(robot, self.ground_id, link, -1, **kw)
            total = np.zeros(3)
            for c in points:
                force = c[9]
                if force <= 0.0:
                    continue
                local = foot_rot.T @ (np.array(c[5]) - foot_pos)
                total += force * np.array([1.0, local[0], local[1]])
                ground_points.append(c[6][:2])
            if total[0] > 0.0:
                contact[k] = True
                share = self._fsr_maps[k] @ total
                share = np.maximum(share, 0.0)
                fsr[k] = share * (total[0] / share.sum())
        gravity = np.array([0.0, 0.0, -GRAVITY])
        return Sensors(
            time=self.time, q=q, dq=dq, fsr=fsr, contact=contact,
            torso_rpy=np.array(p.getEulerFromQuaternion(orientation)),
            gyro=rot.T @ omega,
            accel=rot.T @ (self._accel_world - gravity),
            com=com, com_projection=com[:2].copy(),
            support_polygon=convex_hull(ground_points) if ground_points else np.zeros((0, 2)),
            base_position=torso, base_orientation=np.array(orientation))

    def _com_from(self, base_com, links):
        positions = np.vstack([base_com] + [s[0] for s in links])
        return self._masses @ positions / self._masses.sum()

    def com(self):
        """Whole-body centre of mass (m), world frame, robot only (no balls)."""
        kw = self._kw
        base_com = p.getBasePositionAndOrientation(self.robot_id, **kw)[0]
        links = p.getLinkStates(self.robot_id, self._all_links, computeForwardKinematics=1, **kw)
        return self._com_from(base_com, links)

    def total_mass(self):
        """Mass of the robot (kg), from the loaded model."""
        return float(self._masses.sum())

    def link_masses(self):
        """Mass (kg) of every link of the loaded model, by link name."""
        kw = self._kw
        out = {p.getBodyInfo(self.robot_id, **kw)[0].decode(): float(self._masses[0])}
        for i in self._all_links:
            out[p.getJointInfo(self.robot_id, i, **kw)[12].decode()] = float(self._masses[i + 1])
        return out

    def torso_height(self):
        """Height (m) of the torso frame origin above the ground, along the ground normal."""
        com, orientation = p.getBasePositionAndOrientation(self.robot_id, **self._kw)
        torso, _ = self._torso_frame(com, orientation)
        return float(self.ground_normal @ torso)

    def torso_tilt_deg(self):
        """Angle (deg) between the torso's z axis and the vertical."""
        orientation = p.getBasePositionAndOrientation(self.robot_id, **self._kw)[1]
        return math.degrees(math.acos(max(-1.0, min(1.0, _rotation(orientation)[2, 2]))))

    def fell(self):
        """True if the torso is lower than :data:`FALL_HEIGHT` or tilted over :data:`FALL_TILT_DEG`."""
        return self.torso_height() < FALL_HEIGHT or self.torso_tilt_deg() > FALL_TILT_DEG

    # ------------------------------------------------------------- lifecycle
    @property
    def client(self):
        """The PyBullet client id of this body (None once closed)."""
        return self._client

    def close(self):
        """Disconnect the physics client (safe to call twice)."""
        if self._client is not None:
            try:
                p.disconnect(physicsClientId=self._client)
            except p.error:
                pass
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may be gone
            pass
