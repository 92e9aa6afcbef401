"""The descending controller (issue 20): slope estimate, maps, the [descending] table.

Short checks for the default run; the walking rates over seeds are in
``test_terrain_rates.py`` (slow).
"""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mlmp_brian.cli import main
from mlmp_brian.errors import InputError
from mlmp_brian.loop.descending import SlopeEstimator, control_value, interp
from mlmp_brian.network import load_network
from mlmp_brian.scenarios import SCENARIOS
from mlmp_brian.sensors import Sensors

N_JOINTS = 6      # a toy joint vector: L hip, knee, ankle, R hip, knee, ankle
LEGS = [[0, 1, 2], [3, 4, 5]]


def _reading(t, slope_deg, load=(30.0, 20.0), torso_pitch=0.05):
    """A reading of a robot whose soles lie flat on a slope (knees bent as walking)."""
    q = np.zeros(N_JOINTS)
    for leg in LEGS:
        hip, knee = -0.4, 0.7
        q[leg] = [hip, knee, -math.radians(slope_deg) - torso_pitch - hip - knee]
    fsr = np.outer(load, np.full(4, 0.25))
    z3 = np.zeros(3)
    return Sensors(t, q, np.zeros(N_JOINTS), fsr, np.array([True, True]),
                   np.array([0.0, torso_pitch, 0.0]), z3, z3, z3, np.zeros(2),
                   np.zeros((0, 2)), z3, np.array([0, 0, 0, 1.0]))


def _estimator(spec=None):
    e = (spec or load_network("nao_walking")).descending["estimate"]
    return SlopeEstimator(LEGS, e["time_constant"], e["min_load"], e["limit"], 0.01)


@pytest.mark.parametrize("slope", [-8.0, 0.0, 11.0])
def test_a_flat_sole_reads_the_slope(slope):
    assert _estimator().reading(_reading(0.0, slope)) == pytest.approx(slope, abs=1e-9)


def test_the_estimate_follows_a_slope_change_within_a_second():
    """The shipped filter: from 0 to 11 deg, within 1 s less than 15 % of the step left."""
    est = _estimator()
    for k in range(100):
        est.step(_reading(k * 0.01, 0.0))
    assert est.step(_reading(1.0, 0.0)) == pytest.approx(0.0, abs=1e-9)
    values = [est.step(_reading(1.0 + k * 0.01, 11.0)) for k in range(1, 101)]
    assert values[9] < 11.0 * 0.5             # filtered: not a jump
    assert abs(values[-1] - 11.0) < 0.15 * 11.0


def test_a_sole_in_the_air_does_not_count():
    """The load weights the soles: the swinging foot's angles are not the ground's."""
    est = _estimator()
    on = _reading(0.0, 11.0, load=(50.0, 0.0))
    on.q[LEGS[1]] += 0.3       # the unloaded right leg swings
    assert est.reading(on) == pytest.approx(11.0, abs=1e-9)
    assert est.reading(_reading(0.0, 11.0, load=(1.0, 1.0))) is None   # no load: no reading


def _pf_balance(spec, slope):
    """E minus F output of the ankle PF at zero input, with the controls the maps set."""
    j = spec.joint("LAnklePitch")
    alpha = float(j.parameters["PF"]["alpha"])
    values = {"alpha_MLR": float(j.parameters["PF"].get("alpha_MLR", 1.0)),
              "theta_MLR": float(j.parameters["PF"].get("theta_MLR", 0.0))}
    for c in spec.descending["controls"].values():
        pop_param = c["keys"][0].split(".")[-2:]
        if pop_param[0] == "PF" and "AnklePitch" in c["keys"][0]:
            values[pop_param[1]] = control_value(c, slope, spec.descending["speed"])
    out = [1.0 / (1.0 + math.exp(alpha * values["alpha_MLR"] * (-side * values["theta_MLR"])))
           for side in (1, -1)]
    return out[0] - out[1]


def test_the_ankle_controls_move_the_right_way():
    """Uphill flexion dominates the ankle, downhill extension (paper Sect. 5.2.2)."""
    spec = load_network("nao_walking")
    assert _pf_balance(spec, 11.0) < _pf_balance(spec, 0.0) < _pf_balance(spec, -8.0)


def test_the_one_circuit_is_every_scenarios_default():
    assert {sc.network for sc in SCENARIOS.values()} == {"nao_walking"}
    assert load_network("nao_walking").descending["enabled"]
    assert load_network("nao_walking_paper").descending is None      # Fig. 7 as drawn


def test_set_reaches_the_maps():
    spec = load_network("nao_walking", overrides={
        "descending.controls.ankle_theta.slope.value.2": "0.4", "descending.speed": "0.1"})
    assert spec.descending["controls"]["ankle_theta"]["slope"]["value"][2] == 0.4
    assert spec.descending["speed"] == 0.1
    for key, value in (("descending.controls.ankle_theta.slope.value.9", "1"),
                       ("descending.controls.nope.slope.value.0", "1"),
                       ("descending.controls.ankle_theta.slope.at.0", "99"),
                       ("descending.controls.ankle_theta.speed.factor.0", "1"),
                       ("descending.controls.ankle_theta.value.0", "1"),
                       ("descending.speed", "-1"), ("descending.gain", "1")):
        with pytest.raises(InputError):
            load_network("nao_walking", overrides={key: value})


def _net(tmp_path, table):
    text = (load_network("nao_walking").path.read_text().split("\n[descending]\n")[0]
            + "\n[descending]\nspeed = 0.08\n" + table)
    p = tmp_path / "net.toml"
    p.write_text(text)
    return p


C = "[descending.controls.a]\nkey = '{}'\n"
ANKLE = C.format("*AnklePitch.PF.theta_MLR")


@pytest.mark.parametrize("table, where", [
    ("gain = 2\n", "descending.gain"),
    (ANKLE + "slope = { at = [0, 0], value = [0, 1] }\n", "descending.controls.a.slope.at"),
    (ANKLE + "slope = { at = [0, 1], value = [0] }\n", "descending.controls.a.slope.value"),
    (ANKLE + "slope = { at = [0], value = [true] }\n", "descending.controls.a.slope.value"),
    (ANKLE + "slope = { at = [0], value = [0], gain = 1 }\n", "descending.controls.a.slope.gain"),
    (ANKLE + "slope = { at = [0], value = [0] }\nspeed = { at = [0], value = [0] }\n",
     "descending.controls.a.speed"),
    (ANKLE, "descending.controls.a"),
    (ANKLE + "by = 'slope'\nslope = { at = [0], value = [0] }\n", "descending.controls.a.by"),
    (C.format("Nose.PF.theta_MLR") + "slope = { at = [0], value = [0] }\n",
     "descending.controls.a.key"),
    (C.format("RG.tau_m") + "slope = { at = [0], value = [0] }\n", "descending.controls.a.key"),
    ("[descending.controls.a]\nkey = []\nslope = { at = [0], value = [0] }\n",
     "descending.controls.a.key"),
    (ANKLE + "slope = { at = [0], value = [0] }\n[descending.controls.b]\n"
     "key = 'LAnklePitch.PF.theta_MLR'\nspeed = { at = [0], value = [0] }\n",
     "descending.controls.b.key"),
    ("[descending.slope_estimate]\ntime_constant = 0\n",
     "descending.slope_estimate.time_constant"),
])
def test_a_bad_descending_table_is_one_line(tmp_path, capsys, table, where):
    p = _net(tmp_path, table)
    assert main(["network", "check", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(p) in err[0] and where in err[0], err


@pytest.mark.parametrize("args, needle", [
    (["--network", "nao_walking_paper", "--speed", "0.1"], "--speed"),
    (["--no-descending", "--speed", "0.1"], "--speed"),
    (["--speed", "0"], "--speed"),
    (["--at", "1:LAnklePitch.PF.theta_MLR=0.2"], "--no-descending"),
    (["--set", "*KneePitch.PF.theta_MLR=0.4"], "--no-descending"),      # overwritten
    (["--set", "PF.alpha_MLR=1.1"], "--no-descending"),
])
def test_bad_walk_options_are_one_line(tmp_path, capsys, args, needle):
    assert main(["walk", "--duration", "0.5", "--out", str(tmp_path / "w"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


@pytest.fixture(scope="module")
def slope_walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("desc") / "w"
    assert main(["walk", "--slope", "11", "--duration", "1.5", "--out", str(out)]) in (0, 1)
    return out, json.loads((out / "summary.json").read_text())


def test_a_walk_records_the_controller(slope_walk):
    out, summary = slope_walk
    spec = load_network("nao_walking")
    assert summary["network"]["name"] == "nao_walking"
    assert len(summary["network"]["sha256"]) == 64
    d = summary["descending"]
    assert set(d["controls"]) == set(spec.descending["controls"])
    assert d["target_speed_mps"] == spec.descending["speed"]
    rec = np.load(out / "recording.npz")
    slope = rec["descending_slope_deg"][:, 0]
    t = rec["t"]
    early = slope[(t > 0.05) & (t < 0.3)]         # standing on the slope, before any fall
    assert np.all(np.abs(early - 11.0) < 2.0), early
    assert rec["descending_controls"].shape == (len(t), len(spec.descending["controls"]))
    assert (out / "descending.png").stat().st_size > 0


def test_without_the_controller_nothing_is_set(tmp_path):
    out = tmp_path / "w"
    main(["walk", "--slope", "11", "--duration", "0.3", "--no-descending", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["descending"] is None
    assert "descending_slope_deg" not in np.load(out / "recording.npz").files


def test_a_control_may_set_a_list_of_keys(tmp_path):
    from mlmp_brian.network_descending import cells_of
    p = _net(tmp_path, "[descending.controls.rhythm]\n"
                       "key = ['*HipPitch.RG.sigma_s', '*KneePitch.RG.sigma_s']\n"
                       "speed = { at = [0.05, 0.11], value = [16.0, 20.0] }\n")
    spec = load_network(p)
    c = spec.descending["controls"]["rhythm"]
    joints = sorted(spec.joint_names[j] for _, j, _ in cells_of(spec, c, p, "k"))
    assert joints == ["LHipPitch", "LKneePitch", "RHipPitch", "RKneePitch"]
    assert control_value(c, 0.0, 0.08) == pytest.approx(18.0)


def test_the_controller_holds_once_a_motor_program_switched(tmp_path):
    """The recovery program sets the hips' PF shape at the switch; the controller, which
    also sets the hips' alpha_MLR, must not undo it on the next tick."""
    out = tmp_path / "w"
    # after the 5.5 s start-up ramp, which scales the program's alpha_MLR too
    assert main(["walk", "--duration", "6.6", "--push", "60:0.2:6.0", "--out", str(out)]) in (0, 1)
    summary = json.loads((out / "summary.json").read_text())
    t_switch = summary["program_switched_at_s"]
    assert t_switch is not None and 6.0 <= t_switch < 6.3
    rec = np.load(out / "recording.npz")
    names = list(rec["cpg_joint_names"])
    t = rec["t"]
    after = (t > t_switch + 0.05) & (t < t_switch + 0.5)
    assert after.sum() > 10
    program = load_network("nao_walking").programs["recovery"]["joints"]
    wanted = sorted(program[j][2]["alpha_MLR"] for j in ("LHipPitch", "RHipPitch"))
    for k in np.flatnonzero(after):
        got = sorted(float(rec["PF_alpha_MLR"][k, 2 * names.index(j)])
                     for j in ("LHipPitch", "RHipPitch"))
        assert got == pytest.approx(wanted, rel=1e-5), (t[k], got)


@given(st.lists(st.floats(-60, 60, allow_nan=False), min_size=2, max_size=6, unique=True),
       st.lists(st.floats(-5, 5, allow_nan=False), min_size=6, max_size=6),
       st.floats(-80, 80) | st.sampled_from([np.nan]))
@settings(max_examples=300, deadline=None)
def test_interp_is_numpys_interp_bit_for_bit(at, values, x):
    """The controller's scalar interpolation gives numpy.interp's value exactly (on
    the points, between them, beyond both ends, and for NaN)."""
    xp = tuple(sorted(at))
    fp = tuple(values[:len(xp)])
    for v in (x, *xp, *((a + b) / 2 for a, b in zip(xp, xp[1:]))):
        expected = float(np.interp(v, xp, fp))
        got = interp(v, xp, fp)
        assert got == expected or (math.isnan(got) and math.isnan(expected)), (v, got, expected)


_loads = st.floats(0.0, 40.0, allow_nan=False) | st.just(0.0)
_angles = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(fsr=st.lists(_loads, min_size=8, max_size=8), q=st.lists(_angles, min_size=24, max_size=24),
       pitch=_angles)
def test_the_slope_reading_and_the_fsr_signals_are_numpys_bit_for_bit(fsr, q, pitch):
    """The estimator and the FSR signals sum in Python floats (cheaper at every tick);
    they give NumPy's values to the last bit."""
    from mlmp_brian.signals import SIGNALS
    legs = ((1, 2, 3), (7, 8, 9))
    s = Sensors(time=0.0, q=np.array(q), dq=np.zeros(24), fsr=np.array(fsr).reshape(2, 4),
                contact=np.ones(2, bool), torso_rpy=np.array([0.0, pitch, 0.0]),
                gyro=np.zeros(3), accel=np.zeros(3), com=np.zeros(3),
                com_projection=np.zeros(2), support_polygon=np.zeros((0, 2)),
                base_position=np.zeros(3), base_orientation=np.array([0, 0, 0, 1.0]))
    load = s.fsr.sum(axis=1)
    total = load.sum()
    expected = None if total < 20.0 else -math.degrees(
        float(load @ (s.torso_rpy[1] + s.q[np.array(legs)].sum(axis=1))) / total)
    got = SlopeEstimator(legs, 0.5, 20.0, 20.0, 0.01).reading(s)
    assert (got is None and expected is None) or got == expected
    for name, cols in (("force", [0, 1, 2, 3]), ("force_front", [0, 1]), ("force_rear", [2, 3])):
        for foot in (0, 1):
            assert SIGNALS[name].read(s, foot) == float(s.fsr[foot, cols].sum())


def test_a_controlled_key_is_set_with_the_controller_off():
    """``--no-descending --set`` of a key the controller would own: the file's value
    replaced (the scenario's schedule only drives it)."""
    from mlmp_brian.experiments.walk import WalkOptions, prepare
    _sc, spec, _config, settings = prepare(WalkOptions(
        scenario="flat", descending=False, settings=[("*KneePitch.PF.theta_MLR", "0.4")]))
    assert set(settings) == {"LKneePitch.PF.theta_MLR", "RKneePitch.PF.theta_MLR"}
    assert float(spec.joint("RKneePitch").parameters["PF"]["theta_MLR"]) == 0.4
