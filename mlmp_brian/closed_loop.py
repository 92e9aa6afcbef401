"""The closed loop: the MLMP-CPG (Brian2) drives the NAO body (PyBullet).

One Brian2 ``network_operation`` on the control clock couples the two, moving
raw arrays both ways at every tick:

1. read ``JOINT.I_mn`` (eq. 15, ``sign M (MN_E - MN_F)``), add the posture and
   send the angles to the NAO joints the network file maps them to (the two
   HipYawPitch joints are not driven and stay at the posture's 0);
2. step the body one control tick;
3. write every sensory neuron's input ``SN.phi`` from the body's sensors (joint
   angles, foot force sensors, torso inclination);
4. phase resetting (paper Sect. 4.3) and motor-program switching (Sect. 5.3) by
   writing the RG cells' injected current ``i_drive`` and their ``sigma``;
5. record the tick and check for NaN or an exploding body.

The whole run is one ``Network.run()``: the RG layer integrates on its own 1 ms
RK4 clock, the static layers (PF, MN, SN, JOINT) and the coupling on the control
clock.
"""
import fnmatch
import math
from dataclasses import dataclass, field

import numpy as np

from mlmp_brian.errors import InputError, SimulationFailed

#: body signals a sensory neuron may read (besides joint angles), with units
BODY_SIGNALS = {
    "force_rear": "N, the two rear FSRs of a foot (':left' or ':right')",
    "force_front": "N, the two front FSRs of a foot",
    "force": "N, the four FSRs of a foot",
    "contact": "1 if the foot touches the ground",
    "torso_pitch": "rad, torso inclination in the sagittal plane (positive forward)",
    "torso_roll": "rad, torso inclination in the frontal plane (positive to the right)",
    "torso_pitch_rate": "rad/s, the gyrometer's pitch rate (positive pitching forward)",
    "torso_roll_rate": "rad/s, the gyrometer's roll rate (positive rolling to the right)",
    "accel_x": "m/s^2, forward specific force in the torso frame",
    "accel_y": "m/s^2, leftward specific force in the torso frame",
}
#: the body counts as exploded beyond these values
MAX_SPEED = 50.0        # m/s of the torso
MAX_DISTANCE = 100.0    # m from the start
#: an RG membrane potential beyond this has diverged (the walking cells stay within +-10)
MAX_MEMBRANE = 1e4
#: a landing needs the foot off the ground for at least this long before (s)
MIN_SWING = 0.05


@dataclass
class ScheduleEntry:
    """At ``time`` (s), set ``key`` (``POP.param`` or ``JOINT.POP.param``, JOINT may
    be a glob such as ``*AnklePitch``) to ``value``."""

    time: float
    key: str
    value: float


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
    pushes: list = field(default_factory=list)      # (N, duration, start, direction)
    schedule: list = field(default_factory=list)    # ScheduleEntry
    seed: int = 0
    stop_after_fall: float = 1.0        # keep simulating this long after a fall
    video_every: int = 0                # capture a frame every N ticks (0: no video)
    inject_nan_at: float = None         # testing: put a NaN into the RG layer at this time


def parse_schedule(text):
    """``TIME:KEY=VALUE`` -> :class:`ScheduleEntry`."""
    try:
        t, rest = text.split(":", 1)
        key, value = rest.split("=", 1)
        entry = ScheduleEntry(float(t), key.strip(), float(value))
    except ValueError:
        raise InputError(f"expected TIME:KEY=VALUE (e.g. 10:*AnklePitch.PF.theta_MLR=0.15), "
                         f"got {text!r}", key="--at") from None
    if not (math.isfinite(entry.time) and entry.time >= 0 and math.isfinite(entry.value)):
        raise InputError(f"schedule time must be >= 0 and values finite, got {text!r}",
                         key="--at")
    return entry


def expand_key(spec, key, source="--set"):
    """Expand a key whose joint part is a glob into one key per matching joint."""
    parts = key.split(".")
    if len(parts) == 3 or (len(parts) == 2 and parts[1] in ("M", "posture")):
        if any(ch in parts[0] for ch in "*?["):
            names = fnmatch.filter(spec.joint_names, parts[0])
            if not names:
                raise InputError(f"no joint matches {parts[0]!r}; joints: "
                                 f"{', '.join(spec.joint_names)}", source, key)
            return [".".join([n] + parts[1:]) for n in names]
    return [key]


def _check_keys(table, allowed, where, src):
    bad = sorted(set(table) - set(allowed))
    if bad:
        raise InputError(f"unknown key {bad[0]!r}; expected one of {', '.join(sorted(allowed))}",
                         src, f"{where}.{bad[0]}")


def _number(table, key, where, src, default=None):
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"expected a number, got {value!r}", src, f"{where}.{key}")
    return float(value)


def _flag(table, key, where, src, default):
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise InputError(f"expected true or false, got {value!r}", src, f"{where}.{key}")
    return value


def read_reset(spec):
    """The ``[reset]`` table of a network file: pulse amplitude, duration, polarities."""
    raw = spec.raw.get("reset", {})
    src = spec.path
    if not isinstance(raw, dict):
        raise InputError("expected a table", src, "reset")
    _check_keys(raw, {"amplitude", "duration", "start", "min_interval", "landing_left",
                      "start_delay", "at_landing"}, "reset", src)
    pol = raw.get("landing_left", {})
    if not isinstance(pol, dict):
        raise InputError("expected a table JOINT = +1|-1", src, "reset.landing_left")
    polarity = np.zeros(len(spec.joints))
    for name, v in pol.items():
        if name not in spec.joint_names:
            raise InputError(f"unknown joint {name!r}", src, f"reset.landing_left.{name}")
        if v not in (-1, 0, 1):
            raise InputError("expected -1, 0 or +1", src, f"reset.landing_left.{name}")
        polarity[spec.joint_names.index(name)] = v
    # start_delay: JOINT = seconds after `start` of that joint's initial pulse (groups of
    # joints phased by pulses at different times, e.g. the lateral sway a quarter cycle
    # after the sagittal joints); at_landing: the joints a landing resets (default: every
    # joint with a polarity)
    delays = raw.get("start_delay", {})
    if not isinstance(delays, dict):
        raise InputError("expected a table JOINT = seconds", src, "reset.start_delay")
    delay = np.zeros(len(spec.joints))
    for name in delays:
        if name not in spec.joint_names:
            raise InputError(f"unknown joint {name!r}", src, f"reset.start_delay.{name}")
        d = _number(delays, name, "reset.start_delay", src)
        if d < 0:
            raise InputError(f"expected a delay >= 0 s, got {d}", src, f"reset.start_delay.{name}")
        delay[spec.joint_names.index(name)] = d
    landing = (polarity != 0).astype(float)
    at_landing = raw.get("at_landing")
    if at_landing is not None:
        if not isinstance(at_landing, list) or not all(isinstance(n, str) for n in at_landing):
            raise InputError("expected a list of joint names", src, "reset.at_landing")
        landing[:] = 0.0
        for name in at_landing:
            if name not in spec.joint_names:
                raise InputError(f"unknown joint {name!r}", src, "reset.at_landing")
            landing[spec.joint_names.index(name)] = 1.0
    return {"amplitude": _number(raw, "amplitude", "reset", src, 2.0),
            "start_delay": delay, "landing_mask": landing,
            "duration": _number(raw, "duration", "reset", src, 0.03),
            "start": _number(raw, "start", "reset", src, 0.1),
            "min_interval": _number(raw, "min_interval", "reset", src, 0.25),
            "polarity": polarity}


def read_body(spec):
    """The ``[body]`` table: contact settings of the body a network was tuned with.

    ``sole_spin`` (m, default 0): torsional (spinning) friction of each sole
    contact point, see :class:`mlmp_brian.body.NaoBody`.  ``start`` (default
    ``"default"``): the robot starts in the body's walking posture
    (:data:`mlmp_brian.body.WALKING_POSTURE`); ``"network"`` starts it in the
    network's joint postures instead (the other NAO joints keep the walking
    posture's), so that a circuit with another posture does not jump at t = 0."""
    raw = spec.raw.get("body", {})
    src = spec.path
    if not isinstance(raw, dict):
        raise InputError("expected a table", src, "body")
    _check_keys(raw, {"sole_spin", "start"}, "body", src)
    spin = _number(raw, "sole_spin", "body", src, 0.0)
    if spin < 0:
        raise InputError(f"expected a torsional friction >= 0 m, got {spin}", src,
                         "body.sole_spin")
    start = raw.get("start", "default")
    if start not in ("default", "network"):
        raise InputError(f"expected \"default\" or \"network\", got {start!r}", src,
                         "body.start")
    return {"sole_spin": spin, "start": start}


def nao_joints(joint):
    """The NAO joint names a CPG joint drives (its ``nao`` key; default its own name)."""
    nao = joint.extra.get("nao", [joint.name])
    return [nao] if isinstance(nao, str) else list(nao)


def start_posture(spec, slope_deg=0.0):
    """The robot's initial joint angles for ``[body] start = "network"``: the walking
    posture with every driven NAO joint at its CPG joint's posture; on a slope the
    ankle pitch is turned by the slope, as :class:`~mlmp_brian.body.NaoBody` does."""
    import math

    from mlmp_brian.body import WALKING_POSTURE
    posture = dict(WALKING_POSTURE)
    for j in spec.joints:
        for n in nao_joints(j):
            posture[n] = j.posture
    for side in "LR":
        posture[side + "AnklePitch"] = posture.get(side + "AnklePitch", 0.0) - \
            math.radians(slope_deg)
    return posture


def read_startup(spec):
    """The ``[startup]`` table: gait initiation by a rising descending drive.

    ``ramp`` (s): the PF slope control alpha_MLR of the joints matching ``joints``
    (globs, default every joint) rises linearly from 0 to its value over the first
    ``ramp`` seconds, so the rhythm's amplitude grows from the posture instead of
    starting at full swing.  Returns ``None`` without the table or with ramp 0."""
    raw = spec.raw.get("startup")
    if raw is None:
        return None
    src = spec.path
    if not isinstance(raw, dict):
        raise InputError("expected a table", src, "startup")
    _check_keys(raw, {"ramp", "joints"}, "startup", src)
    ramp = _number(raw, "ramp", "startup", src, 0.0)
    if ramp < 0:
        raise InputError(f"expected a ramp >= 0 s, got {ramp}", src, "startup.ramp")
    pats = raw.get("joints", ["*"])
    if not isinstance(pats, list) or not all(isinstance(x, str) for x in pats):
        raise InputError("expected a list of joint names or globs", src, "startup.joints")
    mask = np.zeros(len(spec.joints), dtype=bool)
    for pat in pats:
        hit = fnmatch.filter(spec.joint_names, pat)
        if not hit:
            raise InputError(f"no joint matches {pat!r}; joints: {', '.join(spec.joint_names)}",
                             src, "startup.joints")
        for name in hit:
            mask[spec.joint_names.index(name)] = True
    if ramp == 0:
        return None
    return {"ramp": ramp, "cells": np.repeat(mask, 2)}


def read_program(spec, name):
    """A motor program of the ``[programs]`` table (Sect. 5.3)."""
    src = spec.path
    programs = spec.raw.get("programs", {})
    if name not in programs:
        raise InputError(f"the network has no motor program {name!r} ([programs.{name}])", src,
                         "programs")
    raw = programs[name]
    where = f"programs.{name}"
    _check_keys(raw, {"enabled", "trigger", "threshold", "window", "rise", "sustained",
                      "mirror_by_load", "pulse", "pulse_duration", "patterns", "joints"},
                where, src)
    enabled = _flag(raw, "enabled", where, src, True)
    mirror = _flag(raw, "mirror_by_load", where, src, False)
    trigger = raw.get("trigger", "accel_x")
    if trigger not in ("accel_x", "accel_y"):
        raise InputError("expected 'accel_x' or 'accel_y'", src, f"{where}.trigger")
    patterns = {}
    for pname, pd in raw.get("patterns", {}).items():
        _check_keys(pd, {"sigma_f", "sigma_s", "factor"}, f"{where}.patterns.{pname}", src)
        patterns[pname] = {k: _number(pd, k, f"{where}.patterns.{pname}", src, 1.0)
                           for k in ("sigma_f", "sigma_s", "factor")}
    joints = {}
    for jname, jd in raw.get("joints", {}).items():
        w = f"{where}.joints.{jname}"
        if jname not in spec.joint_names:
            raise InputError(f"unknown joint {jname!r}", src, w)
        _check_keys(jd, {"pattern", "direction", "PF", "SN"}, w, src)
        if jd.get("pattern") not in patterns:
            raise InputError(f"unknown pattern {jd.get('pattern')!r}; declared: "
                             f"{', '.join(patterns)}", src, f"{w}.pattern")
        if jd.get("direction") not in (-1, 1):
            raise InputError("expected -1 or +1", src, f"{w}.direction")
        pf = jd.get("PF", {})
        if not isinstance(pf, dict):
            raise InputError("expected a table of PF parameters, e.g. { alpha_MLR = 4 }", src,
                             f"{w}.PF")
        known = set(spec.models["PF"].parameters) - {"n_in"}    # n_in is set by the builder
        _check_keys(pf, known, f"{w}.PF", src)
        shape = {k: _number(pf, k, f"{w}.PF", src) for k in pf}
        # the program's gating of this joint's reflexes: sensory-neuron parameters by role
        sn = jd.get("SN", {})
        if not isinstance(sn, dict):
            raise InputError("expected a table of sensory neurons by role, e.g. "
                             "{ AS = { theta = 2.0 } }", src, f"{w}.SN")
        roles = spec.joints[spec.joint_names.index(jname)].sensors
        sn_known = set(spec.models["SN"].parameters)
        gains = {}
        for role, params in sn.items():
            if role not in roles:
                raise InputError(f"joint {jname} has no sensory neuron {role!r}; it has "
                                 f"{', '.join(roles) or 'none'}", src, f"{w}.SN.{role}")
            if not isinstance(params, dict):
                raise InputError(f"expected a table of SN parameters, e.g. "
                                 f"{{ {', '.join(f'{k} = 1.0' for k in sorted(sn_known))} }}",
                                 src, f"{w}.SN.{role}")
            _check_keys(params, sn_known, f"{w}.SN.{role}", src)
            gains[role] = {k: _number(params, k, f"{w}.SN.{role}", src) for k in params}
        joints[jname] = (jd["pattern"], int(jd["direction"]), shape, gains)
    rise = None
    if "rise" in raw:
        rise = _number(raw, "rise", where, src)
        if not rise > 0:
            raise InputError(f"expected a rise > 0 m/s^2, got {rise}", src, f"{where}.rise")
    sustained = None
    if "sustained" in raw:     # the reading above `level` on every tick for `duration` s
        sd = raw["sustained"]
        if not isinstance(sd, dict):
            raise InputError("expected { level = m/s^2, duration = s }", src,
                             f"{where}.sustained")
        _check_keys(sd, {"level", "duration"}, f"{where}.sustained", src)
        for k in ("level", "duration"):
            if k not in sd:
                raise InputError(f"missing {k!r}: expected {{ level = m/s^2, duration = s }}",
                                 src, f"{where}.sustained.{k}")
        sustained = {k: _number(sd, k, f"{where}.sustained", src) for k in ("level", "duration")}
        if not sustained["duration"] > 0:
            raise InputError(f"expected a duration > 0 s, got {sustained['duration']}", src,
                             f"{where}.sustained.duration")
    mirrored = None
    if mirror:      # each entry on the other side's joint (LHipPitch <-> RHipPitch)
        swap = {"L": "R", "R": "L"}
        other = {n: swap[n[0]] + n[1:] for n in spec.joint_names
                 if n[:1] in swap and swap[n[0]] + n[1:] in spec.joint_names}
        mirrored = {other.get(n, n): v for n, v in joints.items()}
    return {"name": name, "enabled": enabled, "trigger": trigger,
            "threshold": _number(raw, "threshold", where, src, 4.0),
            "rise": rise, "sustained": sustained, "mirrored_joints": mirrored,
            "window": _number(raw, "window", where, src, 0.1),
            "pulse": _number(raw, "pulse", where, src, 2.0),
            "pulse_duration": _number(raw, "pulse_duration", where, src, 0.05),
            "patterns": patterns, "joints": joints}


def _point_in_polygon(pt, poly):
    """Whether 2-D ``pt`` lies in the counter-clockwise convex polygon ``poly``."""
    if len(poly) < 3:
        return False
    a = poly
    b = np.roll(poly, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (pt[1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (pt[0] - a[:, 0])
    return bool(np.all(cross >= -1e-9))


def body_signal(spec, jj, s):
    """(signal, foot index or None) that sensor ``s`` of joint ``jj`` reads from the body."""
    base, _, arg = s.signal.partition(":")
    key = f"joints.{spec.joints[jj].name}.sensors.{s.name}"
    if base not in BODY_SIGNALS:
        raise InputError(f"unknown body signal {base!r}; known: "
                         f"{', '.join(BODY_SIGNALS)}", spec.path, key)
    foot = None
    if base.startswith("force") or base == "contact":
        if arg not in ("left", "right"):
            raise InputError(f"signal {base} needs ':left' or ':right'", spec.path, key)
        foot = 0 if arg == "left" else 1
    return (base, foot)


class ClosedLoop:
    """A built closed loop: CPG, body, coupling operation and recorder.

    Parameters
    ----------
    spec : NetworkSpec
        The validated network (with ``--set`` overrides applied).
    config : LoopConfig
    recorder : Recorder, optional
        Where every tick goes; default a new :class:`~mlmp_brian.recording.Recorder`.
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
        body = read_body(spec)
        if config.sole_spin is not None:
            body["sole_spin"] = config.sole_spin
        self.body = NaoBody(slope_deg=config.slope_deg, friction=config.friction,
                            control_dt=cdt, physics_dt=config.physics_dt,
                            sole_spin=body["sole_spin"],
                            posture=start_posture(spec, config.slope_deg)
                            if body["start"] == "network" else None)
        try:
            for push in config.pushes:
                self.body.add_push(*push)
            # the file's tables first: a bad key is an error before any Brian2 object exists
            self.reset = read_reset(spec)
            self.startup = read_startup(spec)
            self.program = (read_program(spec, "recovery")
                            if "recovery" in spec.raw.get("programs", {}) else None)
            if self.program is not None and not self.program["enabled"]:
                self.program = None      # a file extending another one may turn it off
            self._body_signals = {(k, sensor.name): body_signal(spec, k, sensor)
                                  for k, j in enumerate(spec.joints)
                                  for sensor in j.sensors.values()
                                  if not sensor.signal.startswith("angle")}
            self.cpg = build(spec, open_loop=False, static_dt=cdt * second, name="loop")
            self._prepare(recorder)
        except BaseException:
            self.body.close()
            raise
        self.camera = camera

    # ------------------------------------------------------------ set-up
    def _prepare(self, recorder):
        spec, cpg, body = self.spec, self.cpg, self.body
        J = len(spec.joints)
        self.n_joints = J
        g = cpg.groups
        raw = {pop: grp.variables for pop, grp in g.items()}
        self.i_mn = raw["JOINT"]["I_mn"].get_value()
        self.posture = raw["JOINT"]["posture"].get_value()
        self.phi = raw["SN"]["phi"].get_value()
        self.i_drive = raw["RG"]["i_drive"].get_value()
        self.V = raw["RG"]["V"].get_value()
        self.rg_q = raw["RG"]["q"].get_value()
        # CPG joint k -> NAO joints
        names, src = [], []
        for k, j in enumerate(spec.joints):
            for n in nao_joints(j):
                body.index(n)      # InputError for an unknown NAO joint
                if n in names:
                    raise InputError(f"NAO joint {n} is driven by two CPG joints", spec.path,
                                     f"joints.{j.name}.nao")
                if "HipYawPitch" in n:
                    raise InputError("HipYawPitch is not driven (one motor for both legs; the "
                                     "paper does not use it)", spec.path, f"joints.{j.name}.nao")
                names.append(n)
                src.append(k)
        self.target_names = names
        self.target_src = np.array(src, dtype=int)
        first_nao = {}
        for n, k in zip(names, src):
            first_nao.setdefault(spec.joints[k].name, n)
        # an angle sensor reads the first NAO joint its CPG joint drives
        self.q_index = {j: body.index(n) for j, n in first_nao.items()}
        self._sensor_plan = [self._sensor_reader(jj, s) for jj, s in cpg.sensors]
        self._sn_index = {(jj, s.name): n for n, (jj, s) in enumerate(cpg.sensors)}
        # the body's per-foot contact points (phase resetting needs the landing foot's polygon)
        import pybullet as p
        self._p = p
        self._foot_link = []
        for foot in ("LFoot", "RFoot"):
            for i in range(p.getNumJoints(body.robot_id, physicsClientId=body.client)):
                info = p.getJointInfo(body.robot_id, i, physicsClientId=body.client)
                if info[12].decode() == foot:
                    self._foot_link.append(i)
        # phase resetting and initial pulses
        pol = self.reset["polarity"]
        self.reset_pattern = np.repeat(pol, 2) * np.tile([1.0, -1.0], J)
        self.landing_pattern = self.reset_pattern * np.repeat(self.reset["landing_mask"], 2)
        self._pulses = []          # (from s, until s, current into each RG cell)
        self._last_reset = [-1e9, -1e9]
        self._airborne_since = [None, None]
        self._armed = [False, False]
        self.reset_times = []
        # gait initiation: alpha_MLR of the PF layer ramps up from 0
        if self.startup is not None:
            self._alpha_mlr = self.cpg.groups["PF"].variables["alpha_MLR"].get_value()
            self._alpha_mlr_full = self._alpha_mlr.copy()
        self.program_switched_at = None
        self.program_mirrored = None
        window = 1
        if self.program is not None:
            window = max(1, int(round(self.program["window"] / self.config.control_dt)))
        self._accel_window = np.zeros(window)
        self.accel_mean = 0.0
        self._accel_prev = 0.0
        self._above = 0            # consecutive ticks above the program's sustained level
        self._sustain_ticks = None
        if self.program is not None and self.program["sustained"] is not None:
            self._sustain_ticks = max(1, int(round(self.program["sustained"]["duration"]
                                                   / self.config.control_dt)))
        # schedule
        self.schedule = sorted(self.config.schedule, key=lambda e: e.time)
        for e in self.schedule:
            for k in expand_key(spec, e.key, "--at"):
                self._param_target(k)      # validate now, not mid-run
        self._sched_pos = 0
        # random initial state (the seed's only role)
        rng = np.random.default_rng(self.config.seed)
        self.V[:] = rng.normal(0.0, 1e-3, size=self.V.shape)
        # start with the authors' anti-phase pulses
        delay = np.repeat(self.reset["start_delay"], 2)
        for d in np.unique(delay):
            self._start_pulse(self.reset["start"] + d,
                              self.reset_pattern * self.reset["amplitude"] * (delay == d),
                              self.reset["duration"])
        from mlmp_brian.recording import Recorder
        self.recorder = recorder or Recorder(self, self.config.duration)
        self.tick_count = 0
        self.failure = None
        self.fell_at = None
        self.first = body.sensors()
        self.last = self.first
        self._contact_prev = self.first.contact.copy()
        self._progress = None
        self._order_summed_updaters()

    def _order_summed_updaters(self):
        """Let each static layer see the current tick's input (RG -> PF -> MN -> JOINT)."""
        # summed updaters run in the 'groups' slot before the state updaters (order 0)
        rank = {"RG": -4, "SN": -4, "PF": -3, "MN": -2}
        for (sp, tp), syn in self.cpg.synapses.items():
            for up in syn.summed_updaters.values():
                up.order = -5 if tp == "RG" else rank.get(sp, -1)

    def _sensor_reader(self, jj, s):
        sig = s.signal
        if sig.startswith("angle"):
            name = sig.split(":")[1] if ":" in sig else self.spec.joints[jj].name
            return ("q", self.q_index[name])
        return self._body_signals[(jj, s.name)]      # one replica: jj is the joint

    def _param_target(self, key):
        """(group variable array, indices) that a schedule key writes."""
        parts = key.split(".")
        if len(parts) == 2:
            pop, name, idx = parts[0], parts[1], None
        elif len(parts) == 3:
            jname, pop, name = parts
            if jname not in self.spec.joint_names:
                raise InputError(f"unknown joint {jname!r}", "--at", key)
            k = self.spec.joint_names.index(jname)
            if pop in ("RG", "PF", "MN"):
                idx = np.array([2 * k, 2 * k + 1])
            elif pop == "JOINT":
                idx = np.array([k])
            else:
                idx = np.array([n for n, (jj, _) in enumerate(self.cpg.sensors) if jj == k])
        else:
            raise InputError("expected POP.param or JOINT.POP.param", "--at", key)
        if pop not in self.cpg.groups or name not in self.spec.models[pop].parameters:
            raise InputError(f"unknown parameter {name!r} of {pop!r}", "--at", key)
        default = self.spec.models[pop].parameters[name]
        from mlmp_brian.models import same_dimensions
        if not same_dimensions(default, 1.0):
            raise InputError(f"{key}: only dimensionless parameters can be scheduled", "--at",
                             key)
        return self.cpg.groups[pop].variables[name].get_value(), idx

    # ------------------------------------------------------------ the tick
    def _start_pulse(self, start, values, duration, replace=False):
        """Inject ``values`` into the RG cells from ``start`` for ``duration`` s.

        Pulses add up; ``replace`` drops the pulses still pending (a motor-program
        switch overrides whatever reset was under way)."""
        if replace:
            self._pulses = []
        self._pulses.append((start, start + duration, np.asarray(values, dtype=float)))

    def set_parameter(self, key, value):
        """Change a descending control (or any dimensionless parameter) now.

        During the start-up ramp a PF ``alpha_MLR`` set here is where the ramp aims
        (the ramp would otherwise overwrite it on the next tick)."""
        for k in expand_key(self.spec, key, "--at"):
            arr, idx = self._param_target(k)
            sel = slice(None) if idx is None else idx
            arr[sel] = value
            if self.startup is not None and k.split(".")[-2:] == ["PF", "alpha_MLR"]:
                self._alpha_mlr_full[sel] = value

    def switch_program(self, program, sensors=None):
        """Switch to a motor program (paper Sect. 5.3) now: its RG patterns and pulses,
        and the PF shapes and sensory-neuron parameters its joints give.

        A program with ``mirror_by_load`` is written for the left leg as the less
        loaded one (the leg that can step); when the right sole carries less than
        the left (``sensors``, default the last tick's), left and right swap."""
        J = self.n_joints
        s = self.last if sensors is None else sensors
        self.program_mirrored = (program["mirrored_joints"] is not None
                                 and s.fsr[1].sum() < s.fsr[0].sum())
        joints = program["mirrored_joints" if self.program_mirrored else "joints"]
        sf = self.cpg.groups["RG"].variables["sigma_f"].get_value()
        ss = self.cpg.groups["RG"].variables["sigma_s"].get_value()
        pulse = np.zeros(2 * J)
        for jname, (pattern, direction, shape, gains) in joints.items():
            k = self.spec.joint_names.index(jname)
            for name, value in shape.items():       # the program's PF shape (descending)
                self.cpg.groups["PF"].variables[name].get_value()[2 * k:2 * k + 2] = value
                if name == "alpha_MLR" and self.startup is not None:   # the ramp aims there
                    self._alpha_mlr_full[2 * k:2 * k + 2] = value
            for role, params in gains.items():      # the program's gating of reflexes
                n = self._sn_index[(k, role)]
                for name, value in params.items():
                    self.cpg.groups["SN"].variables[name].get_value()[n] = value
            pat = program["patterns"][pattern]
            sf[2 * k:2 * k + 2] = pat["sigma_f"]
            ss[2 * k:2 * k + 2] = pat["sigma_s"]
            amp = program["pulse"] * pat["factor"] * direction
            pulse[2 * k:2 * k + 2] = (amp, -amp)
        t = self.body.time
        self._start_pulse(t, pulse, program["pulse_duration"], replace=True)
        self.program_switched_at = t

    def _write_sensors(self, s):
        phi = self.phi
        q = s.q
        fsr = s.fsr
        for n, (kind, arg) in enumerate(self._sensor_plan):
            if kind == "q":
                phi[n] = q[arg]
            elif kind == "force_rear":
                phi[n] = fsr[arg, 2] + fsr[arg, 3]
            elif kind == "force_front":
                phi[n] = fsr[arg, 0] + fsr[arg, 1]
            elif kind == "force":
                phi[n] = fsr[arg].sum()
            elif kind == "contact":
                phi[n] = float(s.contact[arg])
            elif kind == "torso_pitch":
                phi[n] = s.torso_rpy[1]
            elif kind == "torso_roll":
                phi[n] = s.torso_rpy[0]
            elif kind == "torso_pitch_rate":
                phi[n] = s.gyro[1]
            elif kind == "torso_roll_rate":
                phi[n] = s.gyro[0]
            elif kind == "accel_x":
                phi[n] = s.accel[0]
            elif kind == "accel_y":
                phi[n] = s.accel[1]

    def _foot_polygon(self, foot):
        """The landing foot's support polygon: its sole outline projected on the ground."""
        from mlmp_brian import nao_model
        body, p = self.body, self._p
        state = p.getLinkState(body.robot_id, self._foot_link[foot], computeForwardKinematics=1,
                               physicsClientId=body.client)
        pos = np.array(state[4])
        rot = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        side = 1.0 if foot == 0 else -1.0
        hl, hw = nao_model.SOLE_LENGTH / 2, nao_model.SOLE_WIDTH / 2
        cx, cy = nao_model.SOLE_CENTER_X, side * nao_model.SOLE_CENTER_Y
        corners = np.array([[cx - hl, cy - hw], [cx + hl, cy - hw], [cx + hl, cy + hw],
                            [cx - hl, cy + hw]])
        local = np.column_stack([corners, np.full(4, -nao_model.FOOT_HEIGHT)])
        return (pos + local @ rot.T)[:, :2]     # counter-clockwise seen from above

    def _phase_reset(self, s, t):
        for foot in (0, 1):
            c = bool(s.contact[foot])
            if not c:
                if self._airborne_since[foot] is None:
                    self._airborne_since[foot] = t
                continue
            if self._airborne_since[foot] is not None:
                if t - self._airborne_since[foot] >= MIN_SWING:
                    self._armed[foot] = True
                self._airborne_since[foot] = None
            if self._armed[foot] and t - self._last_reset[foot] >= self.reset["min_interval"]:
                if _point_in_polygon(s.com_projection, self._foot_polygon(foot)):
                    sign = 1.0 if foot == 0 else -1.0
                    self._start_pulse(t, sign * self.reset["amplitude"] * self.landing_pattern,
                                      self.reset["duration"])
                    self._armed[foot] = False
                    self._last_reset[foot] = t
                    self.reset_times.append((t, foot))

    def tick(self):
        """One control tick (called by Brian2 from the network operation)."""
        body, cfg = self.body, self.config
        t = body.time
        if self.startup is not None and t <= self.startup["ramp"] + cfg.control_dt:
            cells = self.startup["cells"]
            g = min(1.0, t / self.startup["ramp"])
            self._alpha_mlr[cells] = g * self._alpha_mlr_full[cells]
        # descending control schedule
        while self._sched_pos < len(self.schedule) and self.schedule[self._sched_pos].time <= t + 1e-9:
            e = self.schedule[self._sched_pos]
            self.set_parameter(e.key, e.value)
            self._sched_pos += 1
        if cfg.inject_nan_at is not None and t >= cfg.inject_nan_at:
            self.V[0] = np.nan
        # eq. 15 around the posture -> NAO joint targets
        angles = self.posture + self.i_mn
        if not (np.all(np.isfinite(angles)) and np.all(np.isfinite(self.V))):
            self._fail("non-finite values in the network (RG V or joint command)", t)
            return
        if np.max(np.abs(self.V)) > MAX_MEMBRANE:
            self._fail(f"non-finite growth in the network: |RG V| > {MAX_MEMBRANE:g}", t)
            return
        targets = angles[self.target_src]
        body.set_targets((self.target_names, targets))
        body.step()
        s = body.sensors()
        t = s.time
        if not (np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.com))):
            self._fail("non-finite values in the body state", t)
            return
        speed = np.linalg.norm(s.base_position - self.last.base_position) / cfg.control_dt
        if np.linalg.norm(s.com[:2] - self.first.com[:2]) > MAX_DISTANCE or speed > MAX_SPEED:
            self._fail("the body exploded (torso speed or distance out of bounds)", t)
            return
        self._write_sensors(s)
        if cfg.phase_resetting:
            self._phase_reset(s, t)
        if self.program is not None:
            # the accelerometer averaged over the program's window: foot impacts
            # give spikes of tens of m/s^2 for one tick, a push a sustained force
            value = s.accel[0] if self.program["trigger"] == "accel_x" else s.accel[1]
            self._accel_window[self.tick_count % len(self._accel_window)] = value
            self.accel_mean = float(self._accel_window.mean())
            # a phasic receptor too: a rise of the reading within one tick (the
            # onset of a push), if the program asks for one
            rise = self.program["rise"]
            rose = rise is not None and self.tick_count > 0 and value - self._accel_prev > rise
            self._accel_prev = value
            # a sustained force: above a level on every tick of a short time (an
            # impact is one tick)
            held = False
            if self._sustain_ticks is not None:
                self._above = self._above + 1 if value > self.program["sustained"]["level"] \
                    else 0
                held = self._above >= self._sustain_ticks
            if cfg.reflex and self.program_switched_at is None and t > 1.0 and \
                    (self.accel_mean > self.program["threshold"] or rose or held):
                self.switch_program(self.program, s)
        # injected current: pulses on the control clock
        self.i_drive[:] = 0.0
        if self._pulses:
            self._pulses = [x for x in self._pulses if t < x[1] - 1e-9]
            for start, _until, values in self._pulses:
                if start - 1e-9 <= t:
                    self.i_drive[:] += values
        self.recorder.record(self, s, targets)
        if self.camera is not None and cfg.video_every and self.tick_count % cfg.video_every == 0:
            self.camera.capture()
        self.tick_count += 1
        self.last = s
        if self._progress is not None and self.tick_count % 20 == 0:
            self._progress.update(20)
        if self.fell_at is None and body.fell():
            self.fell_at = t
        if self.fell_at is not None and t - self.fell_at >= cfg.stop_after_fall:
            self.net.stop()

    def _fail(self, reason, t):
        self.failure = SimulationFailed(reason, t)
        self.net.stop()

    # ------------------------------------------------------------ run
    def run(self, progress=None):
        """Run the whole duration in one ``Network.run``.

        Returns
        -------
        SimulationFailed or None
            The failure if the run stopped on invalid state (the recording is kept).
        """
        from brian2 import Network, network_operation, second

        cdt = self.config.control_dt

        @network_operation(dt=cdt * second, when="start", name="body_coupling")
        def coupling():
            self.tick()

        self.net = Network(*self.cpg.objects, coupling, *self.recorder.monitors(self))
        self._progress = progress
        n_ticks = int(round(self.config.duration / cdt))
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
            self.recorder.finish(self)
        return self.failure

    def close(self):
        self.body.close()
