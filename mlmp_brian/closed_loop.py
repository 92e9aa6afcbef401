"""The closed loop: the MLMP-CPG (Brian2) drives the NAO body (PyBullet).

The loop is assembled from small parts (:mod:`mlmp_brian.loop`), and one Brian2
``network_operation`` on the control clock, :meth:`ClosedLoop.tick`, runs them
in the paper's data flow at every control tick:

1. descending controls: the descending controller (from the last tick's
   sensors: the slope estimate and the target speed; it holds once a motor
   program has switched), the start-up ramp and
   the schedule write PF ``alpha_MLR``/``theta_MLR`` (and any parameter the
   controller or ``--at`` names);
2. motor map: the JOINT layer's ``angle = posture + I_mn`` (eq. 15) ->
   NAO joint targets;
3. body: one control tick of physics;
4. checks: NaN in the network or the body, an exploding body, a diverging RG;
5. sensor map: the body's sensors -> every SN neuron's ``phi``;
6. phase resetting (Sect. 4.3) and motor programs (Sect. 5.3) add pulses;
7. pulses: the RG cells' injected current ``i_drive`` for this tick;
8. record the tick, then fall detection.

Timing (what is read when)
--------------------------
The whole run is one ``Network.run()``.  The RG layer integrates on its own
1 ms RK4 clock; the static layers (PF, MN, SN, JOINT: subexpressions and the
summed variables of their synapses) are evaluated on the control clock
(``control_dt``, 10 ms).  Brian2 runs, in every time step ``t_n = n
control_dt``, first the slot ``start`` and then ``groups``: the tick is
``when="start"``, so it runs *before* the network's updates of the same step.
In ``groups`` the summed updaters run in the order
:func:`order_summed_updaters` gives (order -5: into RG; -4: out of
RG and SN, so ``I_rg``/``I_sn`` of PF and MN; -3: PF -> MN; -2: MN -> JOINT,
``I_mn``), then the RG state updater (order 0) integrates from ``t_n``.

Tick ``n`` (Brian2 time ``t_n``, body time ``t_n`` on entry):

- writes the descending controls for ``t_n`` (ramp, schedule: PF parameters
  that step ``t_n``'s PF evaluation uses);
- reads ``JOINT.I_mn`` summed in step ``t_(n-1)``, i.e. from the RG state at
  ``t_(n-1)`` and the ``SN.phi`` written by tick ``n-1``, and sends these
  targets to the body, which then steps from ``t_n`` to ``t_n + control_dt``;
- writes ``SN.phi`` from the sensors read at ``t_n + control_dt``, and the
  pulses' ``i_drive`` for the RG integration from ``t_n`` to ``t_(n+1)``;
- the summed updaters of the same step ``t_n`` then carry the new ``phi``
  through SN -> PF/MN -> JOINT, and tick ``n+1`` sends the result.

So a sensor reading reaches a joint target one tick later (10 ms; the body
acts on it over the tick after that).  A current ``i_drive`` written by tick
``n`` drives the RG integration from ``t_n`` on, is in ``RG.V`` at ``t_(n+1)``
and in the targets of tick ``n+2``.  (Measured: a step in ``phi`` written by
tick 3 first changes the ``I_mn`` that tick 4 reads; a step in ``i_drive``
written by tick 3 first changes ``V`` at tick 4 and ``I_mn`` at tick 5.)
Row ``n`` of the recording holds the sensors at ``t_n + control_dt``, the
targets and ``I_mn`` of tick ``n``, ``V``/``q`` at ``t_n``, the ``phi`` and
``i_drive`` tick ``n`` wrote, and PF, MN, rho at the end of step ``t_n`` (from
that step's summed inputs, so with that ``phi``).
See ``docs/concepts-tick.md``.
"""
import gc
from dataclasses import dataclass, field

import numpy as np

from mlmp_brian.errors import InputError, SimulationFailed
from mlmp_brian.loop.checks import body_problem, network_problem
from mlmp_brian.loop.imperfect_io import ActuationDelay, SensorNoise
from mlmp_brian.loop.motor_map import LayerOutput, MotorMap, start_posture
from mlmp_brian.loop.phase_reset import PhaseReset
from mlmp_brian.loop.programs import ProgramSwitch
from mlmp_brian.loop.pulses import Pulses
from mlmp_brian.perturbations import BALL_DISTANCE_M, BALL_RADIUS_M
from mlmp_brian.recording import SAMPLED
from mlmp_brian.loop.schedule import Schedule, ScheduleEntry, parse_schedule  # noqa: F401 (API)
from mlmp_brian.loop.sensor_map import SensorMap
from mlmp_brian.loop.startup import StartupRamp
from mlmp_brian.terrain import Terrain


@dataclass
class LoopConfig:
    """What a closed-loop run does (all times in seconds, forces in newtons)."""

    duration: float = 20.0
    slope_deg: float = 0.0
    friction: float = 1.0
    sole_spin: float = None             # sole torsional friction (m); None: the network's
    control_dt: float = 0.01
    physics_dt: float = 0.001
    phase_resetting: bool = True
    reflex: bool = True                 # the accelerometer-triggered recovery program
    descending: bool = True             # the network's descending controller, if it has one
    speed: float = None                 # its target speed (m/s); None: the network's
    pushes: list = field(default_factory=list)      # (N, duration, start, direction)
    balls: list = field(default_factory=list)       # (kg, m/s, release s, direction deg)
    schedule: list = field(default_factory=list)    # ScheduleEntry
    seed: int = 0
    stop_after_fall: float = 1.0        # keep simulating this long after a fall
    video_every: int = 0                # capture a frame every N ticks (0: no video)
    inject_nan_at: float = None         # testing: put a NaN into the RG layer at this time
    terrain: list = None                # (length m, slope deg) segments; None: the plane
    rough: float = 0.0                  # m: the terrain's seeded bumps (mlmp_brian.terrain)
    posture_jitter: float = 0.005       # rad, uniform per leg joint, from the seed
    solver_iterations: int = None       # physics solver iterations per step; None: the body's
    mass_scale: float = 0.0             # %: each link's mass times uniform(1 -+ PCT/100), seeded
    sensor_noise: float = 0.0           # times the nominal sensor noise (mlmp_brian.imperfections)
    latency: int = 0                    # control ticks between a command and the servos


def order_summed_updaters(cpg):
    """Let each static layer see the current step's input (RG -> PF -> MN -> JOINT).

    Summed updaters run in Brian2's ``groups`` slot before the state updaters
    (order 0); this orders them along the data flow (see the module docstring)."""
    rank = {"RG": -4, "SN": -4, "PF": -3, "MN": -2}
    for (sp, tp), syn in cpg.synapses.items():
        for up in syn.summed_updaters.values():
            up.order = -5 if tp == "RG" else rank.get(sp, -1)


def _enabled_programs(spec):
    """The network's enabled motor programs, in the file's order (an extending file
    may turn one off)."""
    return [p for p in spec.programs.values() if p["enabled"]]


class ClosedLoop:
    """A built closed loop: CPG, body, the loop's parts and the recorder.

    Parameters
    ----------
    spec : NetworkSpec
        The validated network (with ``--set`` overrides applied).
    config : LoopConfig
    recorder : Recorder, optional
        Where every tick goes; default a new :class:`~mlmp_brian.recording.Recorder`.
    camera : Camera, optional
        Captures a frame every ``config.video_every`` ticks.
    """

    def __init__(self, spec, config, recorder=None, camera=None):
        from mlmp_brian import engine
        from mlmp_brian.body import NaoBody
        from mlmp_brian.network import build

        engine.configure()
        from brian2 import second
        self.spec, self.config = spec, config
        cdt = config.control_dt
        if abs(round(cdt / float(spec.dt / second)) * float(spec.dt / second) - cdt) > 1e-9:
            raise InputError(f"control tick {cdt} s is not a multiple of the RG step "
                             f"{spec.dt}", key="control_dt")
        body = dict(spec.body)
        if config.sole_spin is not None:
            body["sole_spin"] = config.sole_spin
        self.body = NaoBody(slope_deg=config.slope_deg, friction=config.friction,
                            control_dt=cdt, physics_dt=config.physics_dt,
                            sole_spin=body["sole_spin"],
                            terrain=None if config.terrain is None
                            else Terrain(config.terrain, rough=config.rough),
                            posture_jitter=config.posture_jitter, seed=config.seed,
                            solver_iterations=config.solver_iterations,
                            mass_scale=config.mass_scale,
                            posture=start_posture(spec, config.slope_deg)
                            if body["start"] == "network" else None)
        try:
            for push in config.pushes:
                self.body.add_push(*push)
            for mass, speed, at, direction in config.balls:
                self.body.throw_ball(mass, speed, at, direction, radius_m=BALL_RADIUS_M,
                                     distance_m=BALL_DISTANCE_M)
            # the NAO joints first: a bad name is an error before any Brian2 object exists
            self.motor = MotorMap(spec, self.body.index)
            self._check_schedule()       # before any Brian2 object exists, as a bad name
            self.cpg = build(spec, open_loop=False, static_dt=cdt * second, name="loop",
                             samples=SAMPLED.values())
            self._parts(spec.reset, spec.startup, _enabled_programs(spec))
            self._prepare(recorder)
        except BaseException:
            self.body.close()
            raise
        self.camera = camera

    # ------------------------------------------------------------ set-up
    def _parts(self, reset, startup, programs):
        """Build the loop's parts on the network's arrays (written in place)."""
        cfg, cpg, g = self.config, self.cpg, self.cpg.groups
        var = {pop: grp.variables for pop, grp in g.items()}
        self.i_mn = var["JOINT"]["I_mn"].get_value()
        self.phi = var["SN"]["phi"].get_value()
        self.i_drive = var["RG"]["i_drive"].get_value()
        self.V = var["RG"]["V"].get_value()
        self.rg_q = var["RG"]["q"].get_value()
        self.joint_angle = LayerOutput(g["JOINT"], self.spec.models["JOINT"].output)
        self.target_names = self.motor.target_names
        self.sensor_map = SensorMap(self.spec, cpg.sensors, self.motor.angle_index, self.phi)
        self.pulses = Pulses(len(self.i_drive))
        self.phase_reset = PhaseReset(reset, self.body.foot_polygon)
        self.ramp = StartupRamp(startup, var["PF"]["alpha_MLR"].get_value(), cfg.control_dt)
        self.schedule = Schedule(self.spec, g, cpg.sensors, cfg.schedule, self.ramp)
        self.descending = self._descending(g)
        self.programs = ProgramSwitch(self.spec, g, cpg.sensors, programs, self.ramp,
                                      self.pulses, cfg.control_dt, enabled=cfg.reflex)
        self.noise = SensorNoise(cfg.sensor_noise, cfg.seed)
        self.delay = ActuationDelay(cfg.latency)

    def _check_schedule(self):
        """InputError if ``--at`` schedules a control the descending controller sets."""
        d = self.spec.descending
        if self.config.descending and d and d["enabled"]:
            from mlmp_brian.loop.descending import check_schedule
            from mlmp_brian.network_file import expand_key
            check_schedule(self.spec, [k for e in self.config.schedule
                                       for k in expand_key(self.spec, e.key, "--at")])

    def _descending(self, groups):
        """The descending controller, or None (the network has none, or it is off)."""
        d = self.spec.descending
        if not (self.config.descending and d and d["enabled"]):
            return None
        from mlmp_brian.loop.descending import LEG_PITCH, DescendingController
        legs = [[self.body.index(n) for n in leg] for leg in LEG_PITCH]
        return DescendingController(self.spec, groups, self.ramp, legs, self.config.control_dt,
                                    speed=self.config.speed)

    def _prepare(self, recorder):
        # the seed's roles: the RG layer's random initial state, and (in NaoBody, from
        # a generator of its own) the jitter of the initial posture
        rng = np.random.default_rng(self.config.seed)
        self.V[:] = rng.normal(0.0, 1e-3, size=self.V.shape)
        self.phase_reset.start_pulses(self.pulses)     # the authors' anti-phase pulses
        self.recorded = {"RG_V": self.V, "RG_q": self.rg_q, "RG_i_drive": self.i_drive}
        var = {pop: grp.variables for pop, grp in self.cpg.groups.items()}
        for pop, name in (("RG", "sigma_f"), ("RG", "sigma_s"), ("PF", "alpha_MLR"),
                          ("PF", "theta_MLR")):
            self.recorded[f"{pop}_{name}"] = var[pop][name].get_value()
        self.recorded.update({"JOINT_I_mn": self.i_mn, "SN_phi": self.phi})
        if self.descending is not None:
            self.recorded.update({"descending_slope_deg": self.descending.estimator.state,
                                  "descending_controls": self.descending.values})
        self.recorder = recorder or self._recorder()
        self.recorder.sample_from(self.cpg.groups)
        self.tick_count = 0
        self.failure = None
        self.fell_at = None
        self.first = self.body.sensors()
        self.last = self.first
        self._progress = None
        order_summed_updaters(self.cpg)

    def _recorder(self):
        from mlmp_brian.recording import Recorder
        spec, cpg = self.spec, self.cpg
        meta = {"body_joint_names": np.array(self.body.joint_names),
                "target_names": np.array(self.target_names),
                "cpg_joint_names": np.array(spec.joint_names),
                "sensor_names": np.array([f"{spec.joints[jj].name}:{s.name}"
                                          for jj, s in cpg.sensors]),
                "control_dt": np.array(self.config.control_dt)}
        if self.descending is not None:
            meta["descending_control_names"] = np.array(self.descending.names)
            meta["descending_control_keys"] = np.array([",".join(c["keys"])
                                                        for c in self.descending.controls])
        return Recorder(self.config.duration, self.config.control_dt,
                        len(self.body.joint_names), len(self.target_names), self.recorded, meta)

    # ------------------------------------------------------------ control
    @property
    def reset_times(self):
        """(time s, foot) of every phase reset so far."""
        return self.phase_reset.times

    @property
    def program_switched_at(self):
        """Time (s) of the motor-program switch, or None."""
        return self.programs.switched_at

    @property
    def program_resumed_at(self):
        """Time (s) walking resumed after the first switch, or None."""
        return self.programs.resumed_at

    @property
    def program_switches(self):
        """Every switch as ``[time s, time walking resumed s or None, program]``."""
        return [list(sw) for sw in self.programs.switches]

    @property
    def program_name(self):
        """The name of the program of the first switch, or None."""
        return self.programs.switches[0][2] if self.programs.switches else None

    @property
    def program_mirrored(self):
        """Whether the switch swapped the program's left and right (None: no switch)."""
        return self.programs.mirrored

    def set_parameter(self, key, value):
        """Change a descending control (or any dimensionless parameter) now.

        During the start-up ramp a PF ``alpha_MLR`` set here is where the ramp aims
        (the ramp would otherwise overwrite it on the next tick)."""
        self.schedule.set_parameter(key, value)

    def switch_program(self, program, sensors=None):
        """Switch to a motor program (paper Sect. 5.3) now; ``sensors`` (default the
        last tick's) decide a ``mirror_by_load`` program's side."""
        self.programs.switch(program, self.last if sensors is None else sensors,
                             self.body.time)

    # ------------------------------------------------------------ the tick
    def tick(self):
        """One control tick (called by Brian2 from the network operation)."""
        body, cfg = self.body, self.config
        t = body.time
        # descending controls; while a motor program runs it owns the PF shapes it
        # set, so the controller holds (it would undo them within a tick)
        if self.descending is not None and not self.programs.active:
            self.descending.step(self.last)
        self.ramp.step(t)
        self.schedule.step(t)
        if cfg.inject_nan_at is not None and t >= cfg.inject_nan_at:
            self.V[0] = np.nan
        angles = self.joint_angle()            # eq. 15, the JOINT layer's output
        if self._failed(network_problem(angles, self.V), t):
            return
        targets = self.delay.step(self.motor.step(angles))     # what the servos get now
        body.set_targets((self.target_names, targets))
        body.step()
        s = body.sensors()
        t = s.time
        if self._failed(body_problem(s, self.last, self.first, cfg.control_dt), t):
            return
        seen = self.noise.apply(s)              # what the controller senses
        self.sensor_map.step(seen)
        if cfg.phase_resetting:
            self.phase_reset.step(seen, t, self.pulses)
        self.programs.step(seen, t, None if self.descending is None else self.descending.slope)
        self.pulses.current(t, self.i_drive)
        self.recorder.record(s, targets, self.recorded, body.ground_slope_deg(s.com[0]))
        self._after_tick(s, seen)

    def _after_tick(self, s, seen):
        """Video, progress and fall detection at the end of a tick (``s`` the body's
        exact state, ``seen`` what the controller sensed, read by the next tick)."""
        body, cfg, t = self.body, self.config, s.time
        if self.camera is not None and cfg.video_every and self.tick_count % cfg.video_every == 0:
            self.camera.capture()
        self.tick_count += 1
        self.last = seen
        if self._progress is not None and self.tick_count % 20 == 0:
            self._progress.update(20)
        if self.fell_at is None and body.fell(s):
            self.fell_at = t
        if self.fell_at is not None and t - self.fell_at >= cfg.stop_after_fall:
            self.net.stop()

    def _failed(self, reason, t):
        """Stop the run if a check gave a reason; returns whether it did."""
        if reason is None:
            return False
        self.failure = SimulationFailed(reason, t)
        self.net.stop()
        return True

    # ------------------------------------------------------------ run
    def run(self, progress=None, before_tick=None):
        """Run the whole duration in one ``Network.run``.

        Parameters
        ----------
        progress : object with ``update(n)``, optional
            Told every 20 ticks.
        before_tick : callable, optional
            Called before every tick; a false return skips the tick (after it
            stopped the network).  :class:`~mlmp_brian.loop.stepper.SteppedRun`
            pauses the run here.

        Returns
        -------
        SimulationFailed or None
            The failure if the run stopped on invalid state (the recording is kept).
        """
        from brian2 import network_operation, second

        from mlmp_brian.periodic_network import PeriodicNetwork

        cdt = self.config.control_dt

        # on the static layers' clock (the control tick's): one clock less to schedule
        @network_operation(clock=self.cpg.static_clock, when="start", name="body_coupling")
        def coupling():
            self.recorder.take_samples()      # the tick before's PF, MN, rho
            if before_tick is None or before_tick():
                self.tick()

        self.net = PeriodicNetwork(*self.cpg.objects, coupling)
        self._progress = progress
        n_ticks = int(round(self.config.duration / cdt))
        # the heap built so far (Brian2, PyBullet, NumPy, the plots' modules) is left out
        # of garbage collection during the run: Brian2's gc.collect() at the start of
        # Network.run and Python's own full collections would otherwise walk it (about
        # 0.1 s a pass, benchmarks/bench_closed_loop.py); nothing numeric depends on it
        gc.freeze()
        try:
            self.net.run(n_ticks * cdt * second, namespace={})
        except Exception as exc:   # anything raised mid-run: keep what was recorded
            original = getattr(exc, "__cause__", None) or exc
            if isinstance(original, InputError):
                raise original from None
            if self.failure is None:
                self.failure = SimulationFailed(
                    f"{type(original).__name__}: {str(original).strip().splitlines()[0]}"
                    if str(original).strip() else type(original).__name__, self.body.time)
        finally:
            gc.unfreeze()
            self.recorder.finish()
        return self.failure

    def close(self):
        self.body.close()
