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
Each joint is a position servo with a 10 ms time constant, capped at the
joint's published velocity and effort (:mod:`mlmp_brian.servos`).

Parts
-----
:mod:`mlmp_brian.world` builds the ground and the robot, :mod:`mlmp_brian.servos`
drives the joints, :mod:`mlmp_brian.sensors` and :mod:`mlmp_brian.geometry`
turn contacts into sensor readings and polygons, :mod:`mlmp_brian.perturbations`
schedules the pushes and balls.  These and :mod:`mlmp_brian.camera` are the only
modules that import PyBullet.

Determinism
-----------
The same sequence of constructor arguments and commands gives bit-identical
trajectories: each body has a fresh client, a fixed step, a fixed solver
iteration count (``solver_iterations``, 50 by default) and deterministic overlapping pairs, and nothing random.
"""
import math
from pathlib import Path

import numpy as np
import pybullet as p

from mlmp_brian import nao_model
from mlmp_brian.errors import InputError
from mlmp_brian.geometry import convex_hull
from mlmp_brian.body_disturbances import DisturbedBody
from mlmp_brian.perturbations import Perturbations
from mlmp_brian.sensors import Sensors, fsr_distribution, fsr_reading, sole_load
from mlmp_brian.servos import SERVO_TIME_CONSTANT, Servos, TargetClipped
from mlmp_brian.terrain import as_terrain
from mlmp_brian.validate import parse_number
from mlmp_brian.world import (GRAVITY, SOLVER_ITERATIONS, WALKING_POSTURE, Robot, build_ground,
                              build_terrain, check_slope, check_solver_iterations, check_terrain,
                              initial_posture, jitter_posture, rotation)

# the names other modules import from here
__all__ = ["NaoBody", "Sensors", "TargetClipped", "WALKING_POSTURE", "GRAVITY", "FALL_HEIGHT",
           "FALL_TILT_DEG", "SERVO_TIME_CONSTANT", "SOLVER_ITERATIONS"]

#: the robot has fallen if its torso origin is lower than this above the ground (m)
FALL_HEIGHT = 0.15
#: ... or if its torso is tilted more than this from the vertical (deg)
FALL_TILT_DEG = 60.0


class NaoBody(DisturbedBody):
    """A NAO H25 V5 on flat, sloped or segmented ground in its own PyBullet DIRECT client.

    Parameters
    ----------
    slope_deg : float, optional
        Ground slope (deg), rising along +x for positive values, falling for
        negative ones.  The robot faces +x with its soles flat on the slope.
        Default 0, or on a ``terrain`` its first segment's slope (the only value
        accepted there).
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
    terrain : Terrain or str or list of (float, float), optional
        A ground of segments ``(length m, slope deg)`` (:mod:`mlmp_brian.terrain`)
        made of static boxes instead of the infinite plane; the robot starts at
        x = 0, the start of the first segment.  Every segment's slope must pass
        the same check as ``slope_deg``.
    posture_jitter : float
        Each leg joint's initial angle moves by uniform(-posture_jitter,
        posture_jitter) (rad) drawn from ``np.random.default_rng(seed)``; 0 (the
        default) starts exactly in the posture.
    seed : int
        Seed of the posture jitter.
    mass_scale : float
        Each link's mass and inertia times a factor uniform within ±``mass_scale`` %
        from ``seed`` (:func:`mlmp_brian.imperfections.mass_factors`); 0: the model's.
    solver_iterations : int, optional
        Constraint solver iterations per physics step (an integer >= 1); default
        :data:`~mlmp_brian.world.SOLVER_ITERATIONS` (50).  Fewer are cheaper and
        change the trajectories (docs/performance.md).

    Raises
    ------
    InputError
        On a bad time step, friction, slope, URDF path or posture.
    """

    def __init__(self, slope_deg=None, friction=1.0, control_dt=0.01, physics_dt=0.001,
                 urdf=None, posture=None, allow_slip=False, sole_spin=0.0, terrain=None,
                 posture_jitter=0.0, seed=0, solver_iterations=None, mass_scale=0.0):
        self._client = None
        self.solver_iterations = check_solver_iterations(solver_iterations)
        self.terrain = as_terrain(terrain)
        self.posture_jitter = parse_number(posture_jitter, None, "posture_jitter")
        if self.posture_jitter < 0:
            raise InputError(f"posture_jitter must be >= 0 rad, got {posture_jitter}",
                             key="posture_jitter")
        self.seed = int(seed)
        slope_deg = self._start_slope(slope_deg)
        self.sole_spin = parse_number(sole_spin, None, "sole_spin")
        if self.sole_spin < 0:
            raise InputError(f"sole_spin must be >= 0 m, got {sole_spin}", key="sole_spin")
        self.slope_deg = parse_number(slope_deg, None, "slope_deg")
        self.friction = parse_number(friction, None, "friction")
        self.control_dt = parse_number(control_dt, None, "control_dt")
        self.physics_dt = parse_number(physics_dt, None, "physics_dt")
        if self.friction <= 0:
            raise InputError(f"friction must be > 0, got {friction}", key="friction")
        if self.physics_dt <= 0 or self.control_dt <= 0:
            raise InputError("control_dt and physics_dt must be > 0 s", key="control_dt")
        n = round(self.control_dt / self.physics_dt)
        if n < 1 or abs(n * self.physics_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise InputError(f"control_dt = {control_dt} s is not a whole multiple of "
                             f"physics_dt = {physics_dt} s", key="control_dt")
        self.steps_per_tick = int(n)
        if self.terrain is None:
            check_slope(self.slope_deg, self.friction, allow_slip)
        else:
            check_terrain(self.terrain, self.friction, allow_slip)

        path = Path(urdf) if urdf is not None else nao_model.default_urdf_path()
        if not path.is_file():
            raise InputError("robot model not found (expected a URDF file)", source=path)
        self.urdf = path

        self._client = p.connect(p.DIRECT)
        self._kw = {"physicsClientId": self._client}
        try:
            if self.terrain is None:
                self.ground_id, self.ground_normal = build_ground(
                    self._kw, self.slope_deg, self.friction, self.physics_dt,
                    self.solver_iterations)
            else:
                self.ground_id, self.ground_normal = build_terrain(
                    self._kw, self.terrain, self.friction, self.physics_dt,
                    self.solver_iterations, seed=self.seed)
            self._load_robot(path)
            self._scale_masses(mass_scale)
            self._place(posture)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ set-up
    def _start_slope(self, slope_deg):
        """The slope the robot starts on: ``slope_deg``, or the terrain's first one."""
        if self.terrain is None:
            return 0.0 if slope_deg is None else slope_deg
        first = self.terrain.segments[0][1]
        if slope_deg is not None and parse_number(slope_deg, None, "slope_deg") != first:
            raise InputError(f"slope_deg = {slope_deg} on a terrain whose first segment's "
                             f"slope is {first} deg: give the terrain alone", key="slope_deg")
        return first

    def _load_robot(self, path):
        self._robot = robot = Robot(self._kw, path, self.sole_spin)
        self.robot_id = robot.id
        self.joint_names = robot.joints.names
        self._joint_ids = robot.joints.ids
        self.lower, self.upper = robot.joints.lower, robot.joints.upper
        self.effort, self.max_velocity = robot.joints.effort, robot.joints.velocity
        self._foot_links = robot.foot_links
        self._all_links = robot.all_links
        self._fsr_maps = [fsr_distribution(nao_model.FSR_POSITIONS[s]) for s in "LR"]
        self._servos = Servos(self._kw, robot, self.physics_dt)
        self._disturbances = Perturbations(self.physics_dt)
        self.ball_ids = []
        self._watched_balls = []         # (body id, BallImpulse) until the contact is over
        self._ball_impulses = []
        self._step_count = 0
        self._accel_world = np.zeros(3)

    def _scale_masses(self, percent):
        from mlmp_brian.imperfections import check_imperfection, mass_factors
        self.mass_scale = check_imperfection("mass_scale", percent, where="mass_scale")
        if self.mass_scale:
            self._robot.scale_masses(mass_factors(len(self._robot.masses), self.mass_scale,
                                                  self.seed))

    def _place(self, posture):
        start = initial_posture(posture, self.slope_deg)
        self.set_targets(jitter_posture(start, self.posture_jitter, self.seed))
        self._robot.place(self._servos.targets, self.slope_deg, self.ground_normal)
        self._v_prev = np.zeros(3)
        self._servos.live = True
        self._servos.apply(range(len(self.joint_names)))

    # ---------------------------------------------------------------- commands
    def index(self, name):
        """Position of joint ``name`` in :attr:`joint_names` (InputError if unknown)."""
        return self._servos.index(name)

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
        self._servos.set_targets(targets, stacklevel=3)

    @property
    def targets(self):
        """Current joint position targets (rad), in :attr:`joint_names` order (a copy)."""
        return self._servos.targets.copy()

    # ------------------------------------------------------------------- time
    @property
    def time(self):
        """Simulated time (s)."""
        return self._step_count * self.physics_dt

    def step(self):
        """Advance one control tick (``steps_per_tick`` physics steps)."""
        kw, disturbances = self._kw, self._disturbances
        for _ in range(self.steps_per_tick):
            if disturbances.balls:
                self._release_balls()
            if disturbances.pushes:
                self._apply_pushes()
            p.stepSimulation(**kw)
            self._step_count += 1
            if self._watched_balls:
                self._watch_balls()
        v = np.array(p.getBaseVelocity(self.robot_id, **kw)[0])
        self._accel_world = (v - self._v_prev) / self.control_dt
        self._v_prev = v

    # ---------------------------------------------------------------- sensors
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
        read = getattr(self, "_feet_read", None)
        pose = read[1][foot] if read is not None and read[0] == self._step_count else None
        return self._robot.sole_outline(foot, pose)[:, :2]

    def _ground_height(self, x):
        if self.terrain is not None:
            return self.terrain.height_at(x)
        return x * math.tan(math.radians(self.slope_deg))

    def ground_slope_deg(self, x):
        """The true slope (deg) of the ground under ``x`` (m): simulator ground truth,
        for plots and evaluation only (never a sensor of the controller)."""
        if self.terrain is not None:
            return self.terrain.slope_at(x)
        return self.slope_deg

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
        torso, rot = self._robot.torso_frame(base_com, orientation)
        omega = np.array(p.getBaseVelocity(robot, **kw)[1])
        links = p.getLinkStates(robot, self._all_links, computeForwardKinematics=1, **kw)
        com = self._robot.com_from(base_com, links)
        fsr = np.zeros((2, 4))
        contact = np.zeros(2, dtype=bool)
        ground_points = []
        feet = []
        for k, link in enumerate(self._foot_links):
            state = links[link]
            feet.append((np.array(state[4]), rotation(state[5])))
            total, points = sole_load(p.getContactPoints(robot, self.ground_id, link, -1, **kw),
                                      *feet[-1])
            ground_points += points
            if total[0] > 0.0:
                contact[k] = True
                fsr[k] = fsr_reading(self._fsr_maps[k], total)
        gravity = np.array([0.0, 0.0, -GRAVITY])
        self._feet_read = (self._step_count, feet)     # foot_polygon's poses until a step
        return Sensors(
            time=self.time, q=q, dq=dq, fsr=fsr, contact=contact,
            torso_rpy=np.array(p.getEulerFromQuaternion(orientation)),
            gyro=rot.T @ omega,
            accel=rot.T @ (self._accel_world - gravity),
            com=com, com_projection=com[:2].copy(),
            support_polygon=convex_hull(ground_points) if ground_points else np.zeros((0, 2)),
            base_position=torso, base_orientation=np.array(orientation))

    def com(self):
        """Whole-body centre of mass (m), world frame, robot only (no balls)."""
        kw = self._kw
        base_com = p.getBasePositionAndOrientation(self.robot_id, **kw)[0]
        links = p.getLinkStates(self.robot_id, self._all_links, computeForwardKinematics=1, **kw)
        return self._robot.com_from(base_com, links)

    def total_mass(self):
        """Mass of the robot (kg), from the loaded model."""
        return float(self._robot.masses.sum())

    def link_masses(self):
        """Mass (kg) of every link of the loaded model, by link name."""
        return self._robot.link_masses()

    def torso_height(self, sensors=None):
        """Height (m) of the torso frame origin above the ground, along the ground normal
        (on a terrain: of the segment under the torso); ``sensors``: a reading taken
        now, whose torso pose saves asking the simulator again."""
        if sensors is None:
            com, orientation = p.getBasePositionAndOrientation(self.robot_id, **self._kw)
            torso, _ = self._robot.torso_frame(com, orientation)
        else:
            torso = sensors.base_position
        if self.terrain is not None:
            x = float(torso[0])
            below = np.array([x, 0.0, self.terrain.height_at(x)])
            return float(self.terrain.normal_at(x) @ (torso - below))
        return float(self.ground_normal @ torso)

    def torso_tilt_deg(self, sensors=None):
        """Angle (deg) between the torso's z axis and the vertical (``sensors``: as above)."""
        orientation = (p.getBasePositionAndOrientation(self.robot_id, **self._kw)[1]
                       if sensors is None else sensors.base_orientation)
        # the rotation's z-z entry (row-major [8]), without building the matrix
        zz = p.getMatrixFromQuaternion(orientation)[8]
        return math.degrees(math.acos(max(-1.0, min(1.0, zz))))

    def fell(self, sensors=None):
        """True if the torso is lower than :data:`FALL_HEIGHT` or tilted over
        :data:`FALL_TILT_DEG` (``sensors``: a reading taken now, see :meth:`torso_height`)."""
        return (self.torso_height(sensors) < FALL_HEIGHT
                or self.torso_tilt_deg(sensors) > FALL_TILT_DEG)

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
