"""The closed loop (issue 4): mlmp walk end to end, failure path, bad input, analyses.

The default run has the fast tests (a few simulated seconds each); the
behavioural checks of the issue take minutes and are marked ``slow``
(``pytest -m slow``).
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from mlmp_brian.analysis.gait import alternating_steps, gait_summary, landings
from mlmp_brian.analysis.poincare import fixed_point, section_returns
from mlmp_brian.cli import main
from mlmp_brian.network import load_network
from mlmp_brian.recording import load
from mlmp_brian.scenarios import get_scenario

SUMMARY_TYPES = {
    "scenario": str, "status": str, "simulated_s": float, "fell": bool,
    "fall_time_s": (float, type(None)), "distance_m": float, "mean_speed_mps": float,
    "lateral_drift_m": float, "heading_change_deg": float, "steps": int,
    "step_length_m": (float, type(None)), "cadence_steps_per_s": float, "slope_deg": float,
    "push": (list, type(None)), "phase_resetting": bool, "reflex": bool, "seed": int,
    "wall_s": float, "real_time_factor": float, "versions": dict,
}


def _walk(tmp_path, *args, name="run"):
    out = tmp_path / name
    rc = main(["walk", "--out", str(out), *args])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() \
        else None
    return rc, out, summary


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    """Three seconds of the flat scenario through the command line."""
    tmp = tmp_path_factory.mktemp("walk")
    return _walk(tmp, "--duration", "3", "--seed", "1")


def test_short_walk_summary_fields_and_types(short_walk):
    rc, out, s = short_walk
    assert rc == 0
    for key, typ in SUMMARY_TYPES.items():
        assert key in s, key
        value = s[key]
        if typ is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        assert isinstance(value, typ), (key, value)
    assert s["scenario"] == "flat" and s["status"] == "ok"
    assert s["seed"] == 1 and s["phase_resetting"] is True
    assert s["simulated_s"] == pytest.approx(3.0, abs=0.02) or s["fell"]
    assert s["real_time_factor"] > 0
    assert {"brian2", "pybullet", "numpy"} <= set(s["versions"])


def test_short_walk_recording_is_complete_and_finite(short_walk):
    rc, out, s = short_walk
    rec = load(out / "recording.npz")
    n = len(rec["t"])
    assert n == pytest.approx(round(s["simulated_s"] / 0.01), abs=1)
    for key in ("q", "target", "RG_V", "RG_q", "PF", "MN", "SN_phi", "SN_rho", "JOINT_I_mn",
                "fsr", "contact", "torso_rpy", "com", "accel", "gyro"):
        assert len(rec[key]) == n, key
        assert np.all(np.isfinite(rec[key].astype(float))), key
    # the RG layer oscillates (walking rhythm), E and F of the hip in anti-phase
    names = list(rec["cpg_joint_names"])
    k = names.index("LHipPitch")
    e, f = rec["RG_V"][50:, 2 * k], rec["RG_V"][50:, 2 * k + 1]
    assert e.max() > 3 and e.min() < -3
    assert np.corrcoef(e, f)[0, 1] < -0.9
    for png in ("joints.png", "neurons.png", "torso.png", "gait.png"):
        assert (out / png).stat().st_size > 1000


def test_coupling_moves_raw_values_both_ways(short_walk):
    """SN.phi holds the body's joint angle; the NAO target is posture + JOINT.I_mn."""
    rc, out, s = short_walk
    rec = load(out / "recording.npz")
    sensors = list(rec["sensor_names"])
    body = list(rec["body_joint_names"])
    targets = list(rec["target_names"])
    cpg = list(rec["cpg_joint_names"])
    phi = rec["SN_phi"][:, sensors.index("LKneePitch:ES")]
    q = rec["q"][:, body.index("LKneePitch")]
    np.testing.assert_allclose(phi, q, atol=1e-6)
    # AS of the knee reads the hip pitch angle
    phi_as = rec["SN_phi"][:, sensors.index("LKneePitch:AS")]
    np.testing.assert_allclose(phi_as, rec["q"][:, body.index("LHipPitch")], atol=1e-6)
    # the target sent at a tick is the I_mn read at that tick plus the posture
    i_mn = rec["JOINT_I_mn"][:, cpg.index("LHipPitch")]
    tgt = rec["target"][:, targets.index("LHipPitch")]
    posture = load_network(get_scenario("flat").network).joint("LHipPitch").posture
    np.testing.assert_allclose(tgt, posture + i_mn, atol=1e-5)
    # the ankle's VF/VB read the gyrometer's pitch rate
    for role in ("VF", "VB"):
        np.testing.assert_allclose(rec["SN_phi"][:, sensors.index(f"LAnklePitch:{role}")],
                                   rec["gyro"][:, 1], atol=1e-5)
    assert "LHipYawPitch" not in targets and "RHipYawPitch" not in targets


def test_walk_library_call_returns_the_summary_the_command_writes(tmp_path, capsys):
    """run_walk in this process gives the summary.json of ``mlmp walk`` with the same
    options (wall-clock fields aside), and writes it itself."""
    from mlmp_brian.experiments.walk import WalkOptions, run_walk
    options = WalkOptions(scenario="flat", duration=1.5, seed=2,
                          settings=[("*AnklePitch.PF.alpha", "1.2")])
    summary = run_walk(options, tmp_path / "lib")
    rc, out, written = _walk(tmp_path, "--duration", "1.5", "--seed", "2",
                             "--set", "*AnklePitch.PF.alpha=1.2", name="cli")
    assert rc == 0
    lib = json.loads((tmp_path / "lib" / "summary.json").read_text())
    assert lib == json.loads(json.dumps(summary))
    clock = ("wall_s", "real_time_factor")
    assert {k: v for k, v in lib.items() if k not in clock} == \
        {k: v for k, v in written.items() if k not in clock}
    assert summary["settings"] == {"LAnklePitch.PF.alpha": "1.2",
                                   "RAnklePitch.PF.alpha": "1.2"}
    assert summary["simulated_s"] == pytest.approx(1.5, abs=0.02)
    assert "extra_compile_args" in summary["compiler"]   # the flags the code was built with
    import platform
    assert summary["compiler"]["cpu"]["machine"] == platform.machine()   # and on what
    assert sorted(p.name for p in (tmp_path / "lib").iterdir()) == \
        sorted(p.name for p in out.iterdir())


def test_gyrometer_signals_feed_sensory_neurons(tmp_path, capsys):
    """A sensory neuron may read the torso's roll rate; an unknown signal exits 2."""
    net = tmp_path / "roll_rate.toml"
    net.write_text('[network]\nname = "roll_rate"\nextends = "nao_walking"\n'
                   '[joints.AnklePitch.right.sensors]\n'
                   'VF = { signal = "torso_roll_rate", alpha = 1.0, theta = 0.0 }\n')
    rc, out, s = _walk(tmp_path, "--network", str(net), "--duration", "1")
    assert rc == 0
    rec = load(out / "recording.npz")
    sensors = list(rec["sensor_names"])
    np.testing.assert_allclose(rec["SN_phi"][:, sensors.index("RAnklePitch:VF")],
                               rec["gyro"][:, 0], atol=1e-5)
    np.testing.assert_allclose(rec["SN_phi"][:, sensors.index("LAnklePitch:VF")],
                               rec["gyro"][:, 1], atol=1e-5)
    assert np.abs(rec["gyro"][:, 0]).max() > 0.01          # the torso does roll
    net.write_text(net.read_text().replace("torso_roll_rate", "torso_yaw_rate"))
    rc, _, _ = _walk(tmp_path, "--network", str(net), "--duration", "1", name="bad")
    assert rc == 2
    err = capsys.readouterr().err
    assert "torso_yaw_rate" in err and "joints.RAnklePitch.sensors.VF" in err


def test_nan_in_network_fails_and_keeps_recording(tmp_path):
    # a membrane time constant of 1e-7 s integrated with 1 ms RK4 explodes at once
    rc, out, s = _walk(tmp_path, "--duration", "2", "--set", "LHipPitch.RG.tau_m=1e-7")
    assert rc == 1
    assert s["status"] == "failed"
    assert "non-finite" in s["reason"]
    rec = load(out / "recording.npz")
    assert 0 < len(rec["t"]) < 200


@pytest.mark.parametrize("args", [
    ["--scenario", "moonwalk"],
    ["--push", "34:0.1"],
    ["--push", "a:b:c"],
    ["--set", "LHipPitch.RG.nope=1"],
    ["--set", "Nose.RG.tau_m=0.1"],
    ["--set", "RG.sigma_s"],
    ["--network", "/nonexistent/net.toml"],
    ["--duration", "-1"],
    ["--at", "soon:RG.sigma_s=1"],
])
def test_bad_options_exit_2(tmp_path, args, capsys):
    rc = main(["walk", "--out", str(tmp_path / "bad"), *args])
    assert rc == 2
    assert "error" in capsys.readouterr().err


def test_bad_option_value_type_exit_2(tmp_path, capsys):
    assert main(["walk", "--duration", "long", "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--duration" in err[0] and "invalid float value" in err[0]
    assert not (tmp_path / "w").exists()


def test_schedule_changes_descending_control_mid_run(tmp_path):
    """--at switches the hip pitch RG to a plateau at 1 s: its rhythm stops (the
    descending controller off: it sets the rhythm's sigma_s itself)."""
    rc, out, s = _walk(tmp_path, "--duration", "2.5", "--no-reflex", "--no-descending",
                       "--at", "1.0:*HipPitch.RG.sigma_s=0.1",
                       "--at", "1.0:*HipPitch.RG.sigma_f=5")
    assert rc == 0
    rec = load(out / "recording.npz")
    k = list(rec["cpg_joint_names"]).index("LHipPitch")
    t = rec["t"]
    assert np.all(rec["RG_sigma_s"][t < 0.99, 2 * k] == pytest.approx(17.5))
    assert np.all(rec["RG_sigma_s"][t > 1.01, 2 * k] == pytest.approx(0.1))
    late = rec["RG_V"][t > 1.8, 2 * k]
    early = rec["RG_V"][(t > 0.2) & (t < 1.0), 2 * k]
    assert np.ptp(late) < 0.2 * np.ptp(early)


def test_schedule_during_the_startup_ramp_is_where_the_ramp_aims(tmp_path):
    """An alpha_MLR set by --at during the start-up ramp (5.5 s in the default
    circuit) is kept: the ramp grows towards it instead of overwriting it (the
    descending controller off: it sets the hip's alpha_MLR itself)."""
    rc, out, s = _walk(tmp_path, "--duration", "1.5", "--no-reflex", "--no-descending",
                       "--at", "0.5:LHipPitch.PF.alpha_MLR=0.3")
    assert rc == 0
    rec = load(out / "recording.npz")
    names = list(rec["cpg_joint_names"])
    left, right = names.index("LHipPitch"), names.index("RHipPitch")
    t, a = rec["t"], rec["PF_alpha_MLR"]
    late = t > 0.6
    assert np.all(a[late, 2 * right] > 0.1)           # still ramping towards 1
    assert a[late, 2 * left] == pytest.approx(0.3 * a[late, 2 * right], rel=1e-3)
    assert a[late, 2 * left + 1] == pytest.approx(0.3 * a[late, 2 * right + 1], rel=1e-3)


# ------------------------------------------------------------- two programs
#: the walking circuit with a second program, for pushes from the front (not shipped:
#: docs/lab-notes/2026-12-25-front-push.md)
WITH_FRONT = (Path(__file__).resolve().parents[1] / "docs" / "lab-notes" / "2026-12-25-front-push"
              / "networks" / "nao_walking_front.toml")


@pytest.mark.parametrize("direction, program", [(0, "recovery"), (180, "recovery_front")])
def test_each_push_switches_the_program_whose_trigger_reads_its_direction(tmp_path, direction,
                                                                        program):
    """Two programs in one circuit: 34 N for 0.1 s at 1.5 s from behind switches
    `recovery` (its trigger reads accel_x), from the front `recovery_front` (accel_back),
    and only that one, while the push lasts or just after.  Measured (seeds 0-4): from
    behind at 1.51-1.56 s, from the front at 1.53-1.58 s; the pushes read 7-10 m/s^2
    against the triggers' 6-7.5.  Which program switches is the claim; the time only
    bounds it to this push."""
    rc, _, s = _walk(tmp_path, "--network", str(WITH_FRONT), "--duration", "1.7",
                     "--push", f"34:0.1:1.5:{direction}")
    assert rc == 0
    assert s["program"] == program and 1.5 < s["program_switched_at_s"] <= 1.65 + 1e-9
    assert [sw[2] for sw in s["program_switches"]] == [program]


# ------------------------------------------------------------- analyses
def test_landings_ignore_chatter():
    t = np.arange(0, 2, 0.01)
    contact = np.ones((len(t), 2), bool)
    contact[(t > 0.2) & (t < 0.5), 0] = False     # a real swing
    contact[(t > 0.9) & (t < 0.92), 0] = False    # 20 ms chatter
    contact[(t > 1.0) & (t < 1.3), 1] = False
    out = landings(t, contact)
    assert [f for _, f in out] == [0, 1]
    assert out[0][0] == pytest.approx(0.5, abs=0.011)


def test_steps_alternate_feet():
    t = np.arange(0, 3, 0.01)
    contact = np.ones((len(t), 2), bool)
    contact[(t > 0.2) & (t < 0.5), 0] = False     # left swing
    contact[(t > 0.7) & (t < 0.9), 0] = False     # left again: a hop, no new step
    contact[(t > 1.0) & (t < 1.3), 1] = False     # right swing
    contact[(t > 1.5) & (t < 1.8), 0] = False     # left swing
    out = landings(t, contact)
    assert [f for _, f in out] == [0, 0, 1, 0]
    assert [f for _, f in alternating_steps(out)] == [0, 1, 0]
    g = gait_summary(t, np.zeros((len(t), 3)), np.zeros((len(t), 3)), contact)
    assert g["steps"] == 3


def test_gait_summary_on_a_slope_measures_along_it():
    t = np.arange(0, 10, 0.01)
    a = math.radians(11)
    s = 0.1 * t
    com = np.stack([s * math.cos(a), 0.01 * t, s * math.sin(a) + 0.25], axis=1)
    rpy = np.zeros((len(t), 3))
    contact = np.ones((len(t), 2), bool)
    g = gait_summary(t, com, rpy, contact, slope_deg=11.0)
    assert g["distance_m"] == pytest.approx(0.999, abs=0.002)
    assert g["mean_speed_mps"] == pytest.approx(0.1, abs=0.001)
    assert g["lateral_drift_m"] == pytest.approx(0.0999, abs=0.001)


def test_poincare_finds_the_fixed_point_of_a_known_map():
    # a decaying oscillation whose maxima follow r_{n+1} = 0.5 r_n + 0.023 (r* = 0.046)
    r = [0.2]
    for _ in range(40):
        r.append(0.5 * r[-1] + 0.023)
    dt = 0.01
    t, theta = [], []
    for n, peak in enumerate(r):
        tt = np.arange(0, 0.6, dt)
        t.append(n * 0.6 + tt)
        theta.append(peak * np.sin(np.pi * tt / 0.6) ** 2)
    t, theta = np.concatenate(t), np.concatenate(theta)
    times, returns = section_returns(t, theta, window_s=0.0)
    assert len(returns) == len(r)
    fp = fixed_point(returns, skip_fraction=0.0)
    assert fp["map_slope"] == pytest.approx(0.5, abs=0.02)
    assert fp["r_star"] == pytest.approx(0.046, abs=0.002)


# ------------------------------------------------------------- slow: the claims, as rates
# A closed-loop walk differs in the last bits between CPUs, so every behavioural claim
# is a rate over seeds (and push phases), with a margin under what was measured here
# (the measured counts: README "Scenarios", docs/circuits/*.md, the dated lab notes).
SEEDS = (0, 1, 2, 3, 4)


def _walks(tmp_path, *args, seeds=SEEDS, name="run"):
    """The summaries of the same walk on each seed (every run must exit 0)."""
    out = []
    for k in seeds:
        rc, _, s = _walk(tmp_path, *args, "--seed", str(k), name=f"{name}-{k}")
        assert rc == 0, (k, s)
        out.append(s)
    return out


@pytest.fixture(scope="module")
def flat60(tmp_path_factory):
    return _walks(tmp_path_factory.mktemp("flat60"), "--scenario", "flat", "--duration", "60")


@pytest.mark.slow
def test_flat_60s_steps_without_falling(flat60):
    """Measured: no fall in 20 of 20 minute walks (seeds 0-19, lab note)."""
    up = [s for s in flat60 if not s["fell"]]
    assert len(up) >= 4, [s["fall_time_s"] for s in flat60]
    assert all(s["steps"] > 60 for s in up)             # alternating landings, not standing
    assert all(s["program_switched_at_s"] is None for s in flat60)   # no push reflex


@pytest.mark.slow
def test_flat_60s_walks_forward_and_straight(flat60):
    up = [s for s in flat60 if not s["fell"]]
    assert sum(s["distance_m"] > 2.0 for s in up) >= 4      # about 0.09 m/s
    assert sum(s["lateral_drift_m"] < 0.15 * s["distance_m"] for s in up) >= 4
    assert all(abs(s["heading_change_deg"]) < 45 for s in up)


@pytest.mark.slow
def test_flat_60s_speed_and_step_length(flat60):
    up = [s for s in flat60 if not s["fell"]]
    assert sum(0.07 <= s["mean_speed_mps"] <= 0.13 for s in up) >= 4
    assert sum(0.05 <= s["step_length_m"] <= 0.09 for s in up) >= 4


@pytest.mark.slow
def test_flat_circuit_falls_without_its_pitch_rate_damping(tmp_path):
    """The same circuit with the VF/VB weights at 0: measured 0 of 10 stay up (seeds
    0-9 all fell within 26 s), where the shipped one walks the minute (measured on the
    retired flat circuit nao_walking_long_steps, whose walk nao_walking's was at 81b72fd)."""
    from mlmp_brian.resources import networks_dir
    table = (networks_dir() / "tables" / "ankle_pitch_damped.toml").read_text()
    undamped = table.replace("VF = { MN-E = 0.1 }", "VF = { MN-E = 0.0 }") \
                    .replace("VB = { MN-F = 0.1 }", "VB = { MN-F = 0.0 }")
    assert undamped != table
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "undamped.toml").write_text(undamped)
    net = tmp_path / "undamped.toml"
    net.write_text('[network]\nname = "undamped"\nextends = "nao_walking"\n'
                   '[joints.AnklePitch]\ntable = "undamped"\n')   # both sides
    runs = _walks(tmp_path, "--network", str(net), "--duration", "30")
    assert sum(s["fell"] for s in runs) >= 4


def test_uphill_stands_on_the_slope_only_with_the_descending_controller(tmp_path):
    """Three seconds up 11 deg: with the descending controller (the slope it senses sets
    the ankle's controls) the walking circuit stays up and is not sliding down; without
    it (--no-descending: the file's flat-ground controls) the robot falls backwards.
    Measured on seeds 0-3: with, 4 of 4 up, -0.004 to +0.014 m; without, 4 of 4 fell
    backwards at 0.77-1.05 s, about 0.3 m down the slope."""
    up = down = 0
    for seed in ("0", "1", "2"):
        rc, _, on = _walk(tmp_path, "--scenario", "uphill", "--duration", "3",
                          "--seed", seed, name=f"with-{seed}")
        rc2, _, off = _walk(tmp_path, "--scenario", "uphill", "--duration", "3",
                            "--seed", seed, "--no-descending", name=f"without-{seed}")
        assert rc == 0 and rc2 == 0
        up += not on["fell"] and on["distance_m"] > -0.02
        down += off["fell"] and off["fall_time_s"] < 2.0 and off["distance_m"] < 0
    assert up >= 2 and down >= 2, (up, down)


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("push")
    return (_walks(tmp, "--scenario", "push", name="reflex"),
            _walks(tmp, "--scenario", "push", "--no-reflex", name="noreflex"), tmp)


@pytest.mark.slow
def test_push_triggers_the_recovery_program(pushed):
    """The issue's push: 34 N for 0.1 s at 9 s from behind.  Measured (seeds 0-4): the
    program switches at 9.01-9.02 s on 5 of 5."""
    with_reflex, _, tmp = pushed
    assert sum(s["program_switched_at_s"] is not None
               and 9.0 < s["program_switched_at_s"] <= 9.1 + 1e-9 for s in with_reflex) >= 4
    assert (tmp / "reflex-0" / "fig12.png").exists()


@pytest.mark.slow
def test_push_with_reflex_stands_5s_later(pushed):
    """Measured (seeds 0-4): standing 5 s after the push on 4 of 5."""
    with_reflex, _, _ = pushed
    assert sum(bool(s["upright_5s_after_push"]) for s in with_reflex) >= 3


@pytest.mark.slow
def test_push_without_reflex_falls(pushed):
    """Measured (seeds 0-4): 5 of 5 fall, at 9.40-9.46 s."""
    _, without, _ = pushed
    assert all(s["program_switched_at_s"] is None for s in without)
    assert sum(s["fell"] and s["fall_time_s"] < 10.0 for s in without) >= 4


@pytest.mark.slow
def test_walking_circuit_stands_after_the_push_at_most_phases_of_the_step(tmp_path):
    """Not only the scenario's phase: pushes at 13 times over half a gait cycle
    (8.9-9.5 s) on seeds 0-2; measured 10 + 9 + 8 = 27 of 39 at e5e3ad9 on the retired
    push circuit, which nao_walking was at 81b72fd
    (docs/lab-notes/2026-12-17-retired-circuits/circuits/nao_walking_push.md; the
    redesign changed no walk)."""
    standing = 0
    for k in range(13):
        t = round(8.9 + 0.05 * k, 2)
        runs = _walks(tmp_path, "--scenario", "push", "--push", f"34:0.1:{t}",
                      "--duration", f"{t + 5.2:.2f}", seeds=(0, 1, 2), name=f"t{k}")
        standing += sum(bool(s["upright_5s_after_push"]) for s in runs)
    assert standing >= 24, standing


def test_phase_lag_of_known_sines():
    from mlmp_brian.analysis.phase import phase_lag_deg
    t = np.arange(0, 10, 0.005)
    x = np.sin(2 * np.pi * 1.5 * t)
    assert phase_lag_deg(t, x, np.sin(2 * np.pi * 1.5 * t - np.pi / 2)) == pytest.approx(90, abs=1)
    assert phase_lag_deg(t, x, -x) == pytest.approx(180, abs=1) or \
        phase_lag_deg(t, x, -x) == pytest.approx(-180, abs=1)
    assert phase_lag_deg(t, x, 2 * x + 3) == pytest.approx(0, abs=1)
