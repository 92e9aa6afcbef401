"""The closed loop's parts, each built and stepped on its own (plain arrays, no PyBullet)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mlmp_brian.errors import InputError
from mlmp_brian.loop.checks import MAX_MEMBRANE, body_problem, network_problem
from mlmp_brian.loop.motor_map import LayerOutput, MotorMap
from mlmp_brian.loop.phase_reset import MIN_SWING, PhaseReset
from mlmp_brian.loop.programs import QUIET_START, ProgramSwitch, Trigger, numpy_mean
from mlmp_brian.loop.pulses import Pulses
from mlmp_brian.loop.schedule import Schedule, ScheduleEntry, parse_schedule
from mlmp_brian.loop.sensor_map import SensorMap
from mlmp_brian.loop.startup import StartupRamp
from mlmp_brian.recording import Recorder

DT = 0.01
JOINTS = ["LHipPitch", "RHipPitch", "LKneePitch"]


def fake_spec(joints=JOINTS, nao=None, sensors=None, models=None):
    nao = nao or {}
    sensors = sensors or {}
    js = [SimpleNamespace(name=n, nao=nao.get(n, [n]), posture=0.0,
                          sensors={r: SimpleNamespace(name=r, signal=sig)
                                   for r, sig in sensors.get(n, {}).items()})
          for n in joints]
    return SimpleNamespace(joints=js, joint_names=list(joints), path="test.toml",
                           models=models or {})


def reading(**kw):
    """A fabricated Sensors reading with distinct values everywhere."""
    s = dict(time=0.0, q=np.array([0.1, 0.2, 0.3, 0.4]), dq=np.zeros(4),
             fsr=np.arange(1.0, 9.0).reshape(2, 4), contact=np.array([True, False]),
             torso_rpy=np.array([0.01, 0.02, 0.03]), gyro=np.array([0.4, 0.5, 0.6]),
             accel=np.array([1.5, -2.5, 9.8]), com=np.zeros(3), com_projection=np.zeros(2),
             base_position=np.zeros(3))
    s.update(kw)
    return SimpleNamespace(**s)


class FakeGroup:
    """A Brian2 group's ``variables[name].get_value()`` on plain arrays."""

    def __init__(self, **arrays):
        self.variables = {k: SimpleNamespace(get_value=(lambda a=a: a))
                          for k, a in arrays.items()}


# ---------------------------------------------------------------- sensor map
def test_sensor_map_writes_every_signal_from_a_fabricated_reading():
    spec = fake_spec(sensors={
        "LHipPitch": {"ES": "angle", "FS": "angle:LKneePitch", "TP": "torso_pitch",
                      "TR": "torso_roll"},
        "RHipPitch": {"AR": "force_rear:left", "AF": "force_front:right", "AA": "force:right",
                      "C": "contact:right"},
        "LKneePitch": {"GP": "torso_pitch_rate", "GR": "torso_roll_rate", "X": "accel_x",
                       "Y": "accel_y"}})
    sensors = [(k, s) for k, j in enumerate(spec.joints) for s in j.sensors.values()]
    phi = np.full(len(sensors), np.nan)
    smap = SensorMap(spec, sensors, {"LHipPitch": 2, "RHipPitch": 0, "LKneePitch": 3}, phi)
    out = smap.step(reading())
    assert out is phi
    fsr = np.arange(1.0, 9.0).reshape(2, 4)
    expected = [0.3, 0.4, 0.02, 0.01,
                fsr[0, 2] + fsr[0, 3], fsr[1, 0] + fsr[1, 1], fsr[1].sum(), 0.0,
                0.5, 0.4, 1.5, -2.5]
    assert phi.tolist() == expected


def test_sensor_map_rejects_an_unknown_signal_and_a_foot_less_force():
    for sig, needle in (("elbow_angle", "unknown signal"), ("force", "left' or ':right")):
        spec = fake_spec(sensors={"LHipPitch": {"ES": sig}})
        sensors = [(0, spec.joints[0].sensors["ES"])]
        with pytest.raises(InputError, match=needle) as err:
            SensorMap(spec, sensors, {"LHipPitch": 0}, np.zeros(1))
        assert err.value.key == "joints.LHipPitch.sensors.ES"


# ---------------------------------------------------------------- motor map
BODY = ["LHipPitch", "RHipPitch", "LKneePitch", "RKneePitch", "LHipYawPitch"]


def body_index(name):
    if name not in BODY:
        raise InputError(f"unknown joint {name!r}", key="joint")
    return BODY.index(name)


def test_motor_map_drives_the_right_nao_joints():
    spec = fake_spec(nao={"LKneePitch": ["RKneePitch", "LKneePitch"]})
    mm = MotorMap(spec, body_index)
    assert mm.target_names == ["LHipPitch", "RHipPitch", "RKneePitch", "LKneePitch"]
    targets = mm.step(np.array([0.1, -0.2, 0.7]))
    assert targets.tolist() == [0.1, -0.2, 0.7, 0.7]
    # angle sensors read the first NAO joint their CPG joint drives
    assert mm.angle_index == {"LHipPitch": 0, "RHipPitch": 1, "LKneePitch": 3}


@pytest.mark.parametrize("nao, needle", [
    ({"RHipPitch": ["LHipPitch"]}, "driven by two CPG joints"),
    ({"LKneePitch": ["LHipYawPitch"]}, "HipYawPitch is not driven"),
    ({"LKneePitch": ["LElbowRoll"]}, "unknown joint"),
])
def test_motor_map_rejects_bad_nao_names(nao, needle):
    with pytest.raises(InputError, match=needle):
        MotorMap(fake_spec(nao=nao), body_index)


def test_layer_output_reads_the_equation_files_angle():
    from brian2 import Equations
    from mlmp_brian.network import load_network
    joint = load_network("nao_walking").models["JOINT"]
    eqs = Equations(joint.full_equations())
    posture, i_mn = np.array([0.1, 0.2, -0.3]), np.array([0.01, -0.5, 0.25])
    g = FakeGroup(posture=posture, I_mn=i_mn)
    g.name = "JOINT"
    g.variables[joint.output] = SimpleNamespace(expr=eqs[joint.output].expr.code)
    angle = LayerOutput(g, joint.output)
    assert angle.expr == "posture + I_mn"            # eq. 15 as joint.eqs writes it
    assert np.array_equal(angle(), np.array([0.1, 0.2, -0.3]) + np.array([0.01, -0.5, 0.25]))
    i_mn[:] = 0.0                                    # in place, as the summed updater writes
    assert np.array_equal(angle(), [0.1, 0.2, -0.3])
    g.variables["angle"] = SimpleNamespace(expr="posture + exp(I_mn)")
    with pytest.raises(InputError, match="exp"):
        LayerOutput(g, "angle")


# ---------------------------------------------------------------- pulses
def test_a_pulse_adds_for_exactly_its_duration():
    p = Pulses(2)
    p.add(0.10, 0.13, [2.0, -2.0])
    p.add(0.12, 0.20, [1.0, 1.0])
    out = np.zeros(2)
    seen = {}
    for k in range(25):
        seen[k] = p.current(k * DT, out).copy()
    assert all(np.array_equal(seen[k], [0, 0]) for k in range(10))
    assert seen[10].tolist() == [2.0, -2.0] and seen[11].tolist() == [2.0, -2.0]
    assert seen[12].tolist() == [3.0, -1.0]           # they add up
    assert all(seen[k].tolist() == [1.0, 1.0] for k in range(13, 20))
    assert all(np.array_equal(seen[k], [0, 0]) for k in range(20, 25))
    assert len(p) == 0                                 # ended pulses are dropped


def test_pulses_render_gives_what_current_gives_on_the_same_grid():
    p, q = Pulses(3), Pulses(3)
    for sched in (p, q):
        sched.add(0.05, 0.08, [1.0, 0.0, -1.0])
        sched.add(0.07, 0.30, [0.5, 0.25, 0.0])
    grid = np.arange(40) * DT
    rendered = p.render(grid)
    stepped = np.array([q.current(t, np.zeros(3)).copy() for t in grid])
    assert np.array_equal(rendered, stepped)
    assert rendered[7].tolist() == [1.5, 0.25, -1.0]
    p.clear()
    assert not p.render(grid).any()
    with pytest.raises(ValueError):
        p.add(0.0, 1.0, [1.0])


# ---------------------------------------------------------------- start-up ramp
def test_ramp_is_zero_at_start_and_full_after_the_ramp():
    alpha = np.array([4.0, 4.0, 2.0, 2.0])
    cells = np.array([True, True, False, False])
    ramp = StartupRamp({"ramp": 1.0, "cells": cells}, alpha, DT)
    ramp.step(0.0)
    assert alpha.tolist() == [0.0, 0.0, 2.0, 2.0]     # cells outside the ramp keep theirs
    ramp.step(0.5)
    assert alpha.tolist() == [2.0, 2.0, 2.0, 2.0]
    ramp.aim(slice(0, 2), 6.0)                         # a control set during the ramp
    ramp.step(1.0)
    assert alpha.tolist() == [6.0, 6.0, 2.0, 2.0]
    alpha[:2] = 1.0                                    # after the ramp it writes nothing
    ramp.step(1.0 + 2 * DT)
    assert alpha.tolist() == [1.0, 1.0, 2.0, 2.0]


def test_no_ramp_writes_nothing():
    alpha = np.array([4.0, 4.0])
    ramp = StartupRamp(None, alpha, DT)
    ramp.step(0.0)
    ramp.aim(slice(None), 1.0)
    assert alpha.tolist() == [4.0, 4.0]


# ---------------------------------------------------------------- schedule
@pytest.fixture(scope="module")
def models():
    from mlmp_brian.network import load_network
    return load_network("nao_walking").models


def schedule_setup(models, entries, startup=None):
    spec = fake_spec(models=models)
    pf = FakeGroup(alpha_MLR=np.full(6, 4.0), theta_MLR=np.zeros(6))
    groups = {"PF": pf, "RG": FakeGroup(sigma_s=np.zeros(6)), "MN": FakeGroup(),
              "SN": FakeGroup(), "JOINT": FakeGroup()}
    alpha = pf.variables["alpha_MLR"].get_value()
    ramp = StartupRamp(startup, alpha, DT)
    return Schedule(spec, groups, [], entries, ramp), ramp, pf


def test_schedule_applies_at_the_right_tick(models):
    entries = [parse_schedule("0.5:*HipPitch.PF.theta_MLR=0.15"),
               ScheduleEntry(0.2, "RG.sigma_s", 3.0)]
    sched, _, pf = schedule_setup(models, entries)
    theta = pf.variables["theta_MLR"].get_value()
    applied = [sched.step(k * DT) for k in range(60)]
    assert [k for k, n in enumerate(applied) if n] == [20, 50]
    assert theta.tolist() == [0.15] * 4 + [0.0, 0.0]  # both hips, not the knee


def test_schedule_during_the_ramp_sets_where_the_ramp_aims(models):
    startup = {"ramp": 1.0, "cells": np.ones(6, bool)}
    sched, ramp, pf = schedule_setup(models, [ScheduleEntry(0.3, "LHipPitch.PF.alpha_MLR", 8.0)],
                                     startup)
    for k in range(101):
        ramp.step(k * DT)
        sched.step(k * DT)
    assert pf.variables["alpha_MLR"].get_value().tolist() == [8.0, 8.0] + [4.0] * 4


@pytest.mark.parametrize("key, needle", [
    ("PF.nope", "unknown parameter"), ("Elbow.PF.alpha_MLR", "unknown joint"),
    ("alpha_MLR", "expected POP.param"), ("*Elbow.PF.theta_MLR", "no joint matches")])
def test_schedule_rejects_bad_keys_before_the_run(models, key, needle):
    with pytest.raises(InputError, match=needle):
        schedule_setup(models, [ScheduleEntry(1.0, key, 1.0)])


def test_parse_schedule_rejects_bad_text():
    assert parse_schedule("10:PF.alpha_MLR=2") == ScheduleEntry(10.0, "PF.alpha_MLR", 2.0)
    for text in ("10-PF.alpha_MLR=2", "-1:PF.alpha_MLR=2", "1:PF.alpha_MLR=nan"):
        with pytest.raises(InputError):
            parse_schedule(text)


# ---------------------------------------------------------------- phase resetting
RESET = {"amplitude": 2.0, "duration": 0.03, "start": 0.1, "min_interval": 0.25,
         "polarity": np.array([1.0, -1.0, 0.0]), "landing_mask": np.array([1.0, 0.0, 0.0]),
         "start_delay": np.array([0.0, 0.0, 0.2])}
SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])


def walk_feet(reset, contacts, com=(0.0, 0.0)):
    """Step a PhaseReset through contact pairs, one tick each; returns it and its pulses."""
    pr = PhaseReset(reset, lambda foot: SQUARE)
    pulses = Pulses(6)
    for k, c in enumerate(contacts):
        pr.step(reading(contact=np.array(c), com_projection=np.array(com)), k * DT, pulses)
    return pr, pulses


def test_phase_reset_fires_once_per_landing():
    swing = int(round(MIN_SWING / DT)) + 1
    contacts = [(True, True)] * 5 + [(False, True)] * swing + [(True, True)] * 30
    pr, pulses = walk_feet(RESET, contacts)
    assert len(pr.times) == 1
    assert pr.times[0][0] == pytest.approx((5 + swing) * DT) and pr.times[0][1] == 0
    # the landing pattern: only the masked joint, E and F of opposite sign, left foot +
    assert pulses.render([(5 + swing) * DT])[0].tolist() == [2.0, -2.0, 0, 0, 0, 0]


def test_phase_reset_ignores_chatter_and_a_com_outside_the_foot():
    chatter = [(True, True)] * 5 + [(False, True)] * 2 + [(True, True)] * 30
    assert walk_feet(RESET, chatter)[0].times == []
    landing = [(True, True)] * 5 + [(True, False)] * 10 + [(True, True)] * 30
    assert walk_feet(RESET, landing, com=(0.5, 0.0))[0].times == []
    right = walk_feet(RESET, landing)
    assert [f for _, f in right[0].times] == [1]
    assert right[1].render([15 * DT])[0].tolist() == [-2.0, 2.0, 0, 0, 0, 0]


def test_phase_reset_waits_min_interval_between_resets_of_a_foot():
    step = [(False, True)] * 10 + [(True, True)] * 5       # a landing every 0.15 s
    pr, _ = walk_feet(RESET, step * 6)
    times = [t for t, _ in pr.times]
    assert len(times) >= 2 and min(np.diff(times)) >= RESET["min_interval"] - 1e-9


def test_start_pulses_phase_joint_groups_by_their_delay():
    pr = PhaseReset(RESET, lambda foot: SQUARE)
    pulses = Pulses(6)
    pr.start_pulses(pulses)
    at = pulses.render([0.1, 0.3, 0.5])
    assert at[0].tolist() == [2.0, -2.0, -2.0, 2.0, 0, 0]
    assert at[1].tolist() == [0.0] * 6                  # joint 2's delay with polarity 0
    assert not at[2].any()


# ---------------------------------------------------------------- programs and triggers
PROGRAM = {"name": "recovery", "threshold": 4.0, "window": 0.03, "rise": None, "sustained": None,
           "trigger": "accel_x", "pulse": 2.0, "pulse_duration": 0.05,
           "patterns": {"stiff": {"sigma_f": 1.0, "sigma_s": 9.0, "factor": 0.5}},
           "joints": {"LHipPitch": ("stiff", -1, {"alpha_MLR": 7.0}, {"ES": {"theta": 2.5}})},
           "mirrored_joints": None}


def fire_ticks(program, values):
    trig = Trigger(program, DT)
    return [k for k, v in enumerate(values) if trig.step(v)]


def test_window_mean_trigger_ignores_a_one_tick_impact():
    assert fire_ticks(PROGRAM, [0, 0, 30, 0, 0, 0, 0]) == [2, 3, 4]   # mean 10 > 4
    assert fire_ticks(PROGRAM, [0, 0, 10, 0, 0, 0, 0]) == []          # mean 3.3
    assert fire_ticks(PROGRAM, [0, 5, 5, 5, 5]) == [3, 4]


def test_rise_trigger_fires_on_a_jump_within_one_tick():
    prog = dict(PROGRAM, threshold=1e9, rise=3.0)
    assert fire_ticks(prog, [0.0, 1.0, 2.0, 5.5, 5.5, 9.0]) == [3, 5]
    assert fire_ticks(prog, [8.0, 8.0]) == []          # no rise on the first tick


def test_the_slope_estimate_gates_the_rise_receptor_only():
    """Steeper than ``rise_max_slope`` (either way) a jump does not switch, a sustained
    push still does; without a slope estimate (no controller) the rise counts."""
    gated = dict(PROGRAM, threshold=1e9, rise=3.0, rise_max_slope=4.0,
                 sustained={"level": 2.0, "duration": 0.03})
    jump = [reading(accel=np.array([a, 0.0, 9.8])) for a in (0.0, 5.0, 0.0, 0.0)]
    held = [reading(accel=np.array([a, 0.0, 9.8])) for a in (0.0, 5.0, 5.0, 5.0)]

    def switched(readings, slope):
        sw = switch_setup(gated)[0]
        return [k for k, s in enumerate(readings) if sw.step(s, QUIET_START + DT * (k + 1),
                                                              slope)]
    assert switched(jump, 3.9) == [1] and switched(jump, -4.0) == [1]
    assert switched(jump, None) == [1]
    assert switched(jump, 11.0) == [] and switched(jump, -8.0) == []
    assert switched(held, 11.0) == [3]          # the sustained level is not gated
    trig = Trigger(gated, DT)
    assert [trig.step(v, rise_on=False) for v in (0.0, 5.0, 0.0)] == [False] * 3


def test_the_upward_reading_gates_the_rise_receptor_only():
    """Under ``rise_min_vertical`` upwards (the torso dropping after a bounce) a jump does
    not switch, a sustained push still does; with the body's weight on it the rise counts."""
    gated = dict(PROGRAM, threshold=1e9, rise=3.0, rise_min_vertical=3.0,
                 sustained={"level": 2.0, "duration": 0.03})

    def readings(forward, up):
        return [reading(accel=np.array([a, 0.0, z])) for a, z in zip(forward, up)]

    def switched(rs):
        sw = switch_setup(gated)[0]
        return [k for k, s in enumerate(rs) if sw.step(s, QUIET_START + DT * (k + 1), 0.0)]
    assert switched(readings((0.0, 5.0, 0.0, 0.0), (9.8, 9.8, 9.8, 9.8))) == [1]
    assert switched(readings((0.0, 5.0, 0.0, 0.0), (9.8, 3.0, 9.8, 9.8))) == [1]   # boundary
    assert switched(readings((0.0, 5.0, 0.0, 0.0), (9.8, 0.9, 9.8, 9.8))) == []
    assert switched(readings((0.0, 5.0, 5.0, 5.0), (9.8, 0.9, 0.9, 0.9))) == [3]   # sustained
    ungated = switch_setup(dict(gated, rise_min_vertical=None))[0]
    assert ungated.step(readings((5.0,), (0.9,))[0], QUIET_START + DT, 0.0) is False  # 1st tick
    assert ungated.step(readings((10.0,), (0.9,))[0], QUIET_START + 2 * DT, 0.0) is True


def test_a_rise_counts_only_up_to_the_level_it_needs():
    """Under ``rise_min_level`` a rise from a backward dip to near zero (a jolted heel
    strike, the end of a push from the front) does not switch; one to a push's level
    does, at the level too; the sustained receptor is not gated."""
    gated = dict(PROGRAM, threshold=1e9, rise=7.5, rise_min_level=3.0,
                 sustained={"level": 6.0, "duration": 0.03})

    def switched(forward, program=gated):
        sw = switch_setup(program)[0]
        return [k for k, a in enumerate(forward)
                if sw.step(reading(accel=np.array([a, 0.0, 9.8])), QUIET_START + DT * (k + 1),
                           0.0)]
    assert switched((-6.0, 1.9, 0.0)) == []              # rose 7.9 to 1.9
    assert switched((-9.3, 1.5, 0.0)) == []
    assert switched((-4.0, 4.6, 0.0)) == [1]             # rose 8.6 to a push's 4.6
    assert switched((-5.0, 3.0, 0.0)) == [1]             # the level itself
    assert switched((-6.0, 1.9, 0.0), dict(gated, rise_min_level=None)) == [1]
    assert switched((0.0, 7.0, 7.0, 7.0)) == [3]         # sustained, 3 ticks


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from([0.0, -0.0, 9.81]),
                min_size=1, max_size=140))
@example([-0.0] * 9)
def test_the_trigger_window_mean_is_numpys_bit_for_bit(values):
    """The window's mean in Python floats (every tick) equals NumPy's to the last bit,
    below, at and past each of NumPy's block sizes (8 values, 128 values)."""
    got, expected = numpy_mean(list(values)), float(np.mean(np.array(values)))
    assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)


def test_sustained_trigger_needs_every_tick_above_its_level():
    prog = dict(PROGRAM, threshold=1e9, sustained={"level": 2.0, "duration": 0.03})
    assert fire_ticks(prog, [3, 3, 0, 3, 3, 3, 3]) == [5, 6]


def switch_setup(*programs, enabled=True):
    spec = fake_spec(sensors={"LHipPitch": {"ES": "angle"}})
    groups = {"RG": FakeGroup(sigma_f=np.full(6, 1.5), sigma_s=np.full(6, 4.6)),
              "PF": FakeGroup(alpha_MLR=np.full(6, 4.0)), "SN": FakeGroup(theta=np.zeros(1))}
    pulses = Pulses(6)
    pulses.add(0.0, 100.0, np.ones(6))                 # a reset under way
    alpha = groups["PF"].variables["alpha_MLR"].get_value()
    ramp = StartupRamp({"ramp": 5.0, "cells": np.ones(6, bool)}, alpha, DT)
    sw = ProgramSwitch(spec, groups, [(0, spec.joints[0].sensors["ES"])], list(programs), ramp,
                       pulses, DT, enabled=enabled)
    return sw, groups, pulses, ramp


def test_program_switch_writes_the_program_once_after_the_quiet_start():
    sw, groups, pulses, ramp = switch_setup(PROGRAM)
    pushed = reading(accel=np.array([20.0, 0.0, 9.8]))
    assert not sw.step(pushed, QUIET_START)            # not in the quiet start
    assert sw.step(pushed, QUIET_START + DT) and sw.switched_at == QUIET_START + DT
    assert not sw.step(pushed, QUIET_START + 2 * DT)   # once
    v = {p: {k: x.get_value() for k, x in g.variables.items()} for p, g in groups.items()}
    assert v["RG"]["sigma_s"].tolist() == [9.0, 9.0] + [4.6] * 4
    assert v["RG"]["sigma_f"].tolist() == [1.0, 1.0] + [1.5] * 4
    assert v["PF"]["alpha_MLR"].tolist() == [7.0, 7.0] + [4.0] * 4
    assert ramp.full.tolist() == [7.0, 7.0] + [4.0] * 4
    assert v["SN"]["theta"].tolist() == [2.5]
    # the program's pulse replaces the reset under way: amplitude 2 * 0.5, direction -1
    assert pulses.render([1.02, 1.1])[0].tolist() == [-1.0, 1.0, 0, 0, 0, 0]
    assert not pulses.render([1.1]).any()
    assert sw.mirrored is False


def test_each_program_has_its_own_trigger_and_the_first_to_fire_switches_alone():
    front = dict(PROGRAM, name="front", trigger="accel_back",
                 joints={"LHipPitch": ("stiff", 1, {"alpha_MLR": 3.0}, {})})

    def switch(*programs):
        sw, groups, _, _ = switch_setup(*programs)
        return sw, groups["PF"].variables["alpha_MLR"].get_value()
    t = QUIET_START + DT
    from_front = reading(accel=np.array([-20.0, 0.0, 9.8]))
    sw, alpha = switch(PROGRAM, front)
    assert sw.step(from_front, t) and sw.program["name"] == "front"
    assert alpha.tolist() == [3.0, 3.0] + [4.0] * 4
    # the other program's trigger fires now, but one program runs: no second switch
    assert not sw.step(reading(accel=np.array([20.0, 0.0, 9.8])), t + DT)
    assert sw.switches == [[t, None, "front"]] and alpha[0] == 3.0
    sw, alpha = switch(PROGRAM, front)
    assert sw.step(reading(accel=np.array([20.0, 0.0, 9.8])), t)
    assert sw.switches == [[t, None, "recovery"]] and alpha[0] == 7.0
    # without the front program a push from the front switches nothing
    sw, _ = switch(PROGRAM)
    assert not any(sw.step(from_front, t + k * DT) for k in range(20))


def test_program_switch_mirrors_by_load_and_obeys_the_reflex_flag():
    mirrored = dict(PROGRAM, mirrored_joints={"RHipPitch": PROGRAM["joints"]["LHipPitch"][:3]
                                              + ({},)})
    sw, groups, _, _ = switch_setup(mirrored)
    left_loaded = reading(fsr=np.array([[5.0] * 4, [1.0] * 4]))
    sw.switch(mirrored, left_loaded, 2.0)
    assert bool(sw.mirrored) is True
    assert groups["RG"].variables["sigma_s"].get_value().tolist() == [4.6] * 2 + [9.0] * 2 \
        + [4.6] * 2
    off, _, _, _ = switch_setup(PROGRAM, enabled=False)
    assert not off.step(reading(accel=np.array([20.0, 0.0, 9.8])), 2.0)
    assert off.switched_at is None


RESUME = {"after": 0.5, "tilt": 8.0, "rate": 20.0, "load": 0.25, "hold": 0.03, "blend": 0.1,
          "ramp": 1.0}


def test_a_resume_program_hands_back_to_walking_once_the_body_stands():
    """With ``resume`` the program's values move back to the walking ones over ``blend``
    s once the body has stood for ``hold`` s (the ramp's ``alpha_MLR`` to 0, the reflex
    gains at the end), the start-up ramp begins again, and the trigger may switch again
    after a quiet second; a tilted, turning or one-footed body does not count."""
    sw, groups, pulses, ramp = switch_setup(dict(PROGRAM, resume=RESUME))
    before = {p: {k: x.get_value().copy() for k, x in g.variables.items()}
              for p, g in groups.items()}
    full = ramp.full.copy()
    pushed = reading(accel=np.array([20.0, 0.0, 9.8]))
    standing = reading(fsr=np.full((2, 4), 5.0), torso_rpy=np.array([0.02, -0.03, 1.0]),
                       gyro=np.array([0.1, 0.1, 0.1]), accel=np.array([0.0, 0.0, 9.8]))
    t0 = QUIET_START + DT
    assert sw.step(pushed, t0) and sw.active
    t = t0
    for bad in (reading(fsr=np.full((2, 4), 5.0), torso_rpy=np.array([0.2, 0.0, 0.0]),
                        gyro=np.zeros(3), accel=np.array([0.0, 0.0, 9.8])),
                reading(fsr=np.full((2, 4), 5.0), torso_rpy=np.zeros(3),
                        gyro=np.array([0.5, 0.0, 0.0]), accel=np.array([0.0, 0.0, 9.8])),
                reading(fsr=np.array([[5.0] * 4, [0.5] * 4]), torso_rpy=np.zeros(3),
                        gyro=np.zeros(3), accel=np.array([0.0, 0.0, 9.8]))):
        for _ in range(10):                    # tilted, turning, one-footed: never
            t += DT
            assert not sw.step(bad, t)
    assert sw.active and sw.resumed_at is None
    sw2, _, _, _ = switch_setup(dict(PROGRAM, resume=RESUME))
    assert sw2.step(pushed, t0)
    for k in range(1, 4):                     # standing, but before `after`
        sw2.step(standing, t0 + k * DT)
    assert sw2.resumed_at is None
    while sw.resumed_at is None:               # standing for `hold` after `after`
        t += DT
        sw.step(standing, t)
        assert t < t0 + RESUME["after"] + 1.0
    assert sw.resumed_at == t and sw.switches == [[t0, t, "recovery"]] and sw.active
    assert not pulses.render([t + DT]).any()                # the program's pulse is gone
    sigma_s = groups["RG"].variables["sigma_s"].get_value()
    alpha = groups["PF"].variables["alpha_MLR"].get_value()
    theta = groups["SN"].variables["theta"].get_value()
    assert sigma_s[:2].tolist() == [9.0, 9.0]               # the hand-back starts
    sw.step(standing, t + RESUME["blend"] / 2)              # half way
    assert np.allclose(sigma_s[:2], (9.0 + 4.6) / 2)
    assert np.allclose(alpha, [3.5, 3.5, 2.0, 2.0, 2.0, 2.0])   # the ramp's cells to 0
    assert theta.tolist() == [2.5] and sw.active            # the reflex gain: at the end
    sw.step(standing, t + RESUME["blend"])                  # there: walking again
    assert not sw.active and not alpha.any()                # the ramp begins again
    for pop, values in before.items():
        for name, v in values.items():
            if (pop, name) != ("PF", "alpha_MLR"):
                assert groups[pop].variables[name].get_value().tolist() == v.tolist(), name
    assert ramp.full.tolist() == full.tolist()
    ramp.step(t + RESUME["blend"] + RESUME["ramp"] / 2)
    assert np.allclose(alpha, full / 2)
    t = t + RESUME["blend"]
    assert not sw.step(pushed, t + QUIET_START)             # a quiet second
    assert sw.step(pushed, t + QUIET_START + DT) and sw.switches[-1] == [t + QUIET_START + DT,
                                                                          None, "recovery"]
    assert sw.switched_at == t0


def test_after_the_hand_back_the_ramp_aims_where_it_aimed_before_the_program():
    program = dict(PROGRAM, resume=dict(RESUME, blend=0.0))
    sw, groups, _, ramp = switch_setup(program)
    alpha = groups["PF"].variables["alpha_MLR"].get_value()
    sw.switch(program, reading(), 1.0)
    assert ramp.full[:2].tolist() == [7.0, 7.0]             # the program's aim
    standing = reading(fsr=np.full((2, 4), 5.0), torso_rpy=np.zeros(3), gyro=np.zeros(3),
                       accel=np.array([0.0, 0.0, 9.8]))
    t = 1.0
    while sw.active:
        t += DT
        sw.step(standing, t)
    ramp.step(t + RESUME["ramp"])
    assert alpha.tolist() == [4.0] * 6 and ramp.full.tolist() == [4.0] * 6


def test_without_resume_the_program_stays():
    sw, _, _, _ = switch_setup(PROGRAM)
    sw.restart = lambda t: pytest.fail("no resume")
    assert sw.step(reading(accel=np.array([20.0, 0.0, 9.8])), QUIET_START + DT)
    standing = reading(fsr=np.full((2, 4), 5.0), torso_rpy=np.zeros(3), gyro=np.zeros(3),
                       accel=np.array([0.0, 0.0, 9.8]))
    for k in range(300):
        sw.step(standing, QUIET_START + DT * (k + 2))
    assert sw.active and sw.resumed_at is None and len(sw.switches) == 1


# ---------------------------------------------------------------- checks
def test_network_checks_find_nan_and_a_diverging_membrane():
    assert network_problem(np.zeros(3), np.zeros(4)) is None
    assert "non-finite" in network_problem(np.array([0.0, np.nan]), np.zeros(4))
    assert "non-finite" in network_problem(np.zeros(3), np.array([np.inf, 0.0]))
    assert "|RG V|" in network_problem(np.zeros(3), np.array([2 * MAX_MEMBRANE, 0.0]))


def test_body_checks_find_nan_and_an_exploding_body():
    first = reading(com=np.zeros(3), base_position=np.zeros(3))
    assert body_problem(reading(), first, first, DT) is None
    assert "non-finite" in body_problem(reading(q=np.array([np.nan])), first, first, DT)
    fast = reading(base_position=np.array([1.0, 0.0, 0.0]))      # 100 m/s
    assert "exploded" in body_problem(fast, first, first, DT)
    far = reading(com=np.array([150.0, 0.0, 0.0]), base_position=np.zeros(3))
    assert "exploded" in body_problem(far, first, first, DT)


# ---------------------------------------------------------------- recording
def test_recorder_stores_the_explicit_arrays_of_each_tick():
    V = np.zeros(6)
    rec = Recorder(0.02, DT, 4, 3, {"RG_V": V}, {"control_dt": np.array(DT)})
    for k in range(rec.capacity + 2):                 # ticks beyond capacity are dropped
        V[:] = k
        rec.record(reading(time=k * DT), np.array([k, k, k]), {"RG_V": V})
    out = rec.arrays()
    assert len(out["t"]) == rec.capacity == 4
    assert out["RG_V"][:, 0].tolist() == [0, 1, 2, 3] and out["target"][3].tolist() == [3] * 3
    assert out["fsr"].shape == (4, 2, 4) and out["contact"].dtype == np.bool_
    assert out["contact"][0].tolist() == [True, False] and float(out["control_dt"]) == DT


def test_sensor_map_reads_a_shared_signal_once_and_keeps_the_neuron_order():
    """Neurons reading the same signal share one read; phi still follows the neurons."""
    spec = fake_spec(sensors={
        "LHipPitch": {"A": "torso_pitch", "B": "angle", "C": "torso_pitch"},
        "RHipPitch": {"D": "angle:LHipPitch", "E": "force_rear:left", "F": "angle"}})
    sensors = [(k, s) for k, j in enumerate(spec.joints) for s in j.sensors.values()]
    phi = np.full(len(sensors), np.nan)
    smap = SensorMap(spec, sensors, {"LHipPitch": 2, "RHipPitch": 0}, phi)
    assert len(smap._others) == 2          # torso_pitch and force_rear:left, once each
    s = reading()
    smap.step(s)
    pitch = s.torso_rpy[1]
    assert phi.tolist() == [pitch, s.q[2], pitch, s.q[2], s.fsr[0, 2] + s.fsr[0, 3], s.q[0]]
