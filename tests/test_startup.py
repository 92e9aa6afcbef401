"""Gait initiation in the network file: joints phased by pulses at different times
([reset.start_delay]), the joints a landing resets ([reset] at_landing) and the
rising descending drive ([startup] ramp)."""
import json
import re

import numpy as np
import pytest

from mlmp_brian.cli import main
from mlmp_brian.recording import load
from mlmp_brian.resources import networks_dir

BASE = (networks_dir() / "nao_walking_paper.toml").read_text()   # Fig. 7 as drawn


def network(tmp_path, text, name="net.toml"):
    # tables are looked up next to the file first, then in the package
    path = tmp_path / name
    path.write_text(text)
    return path


def strip(text, section):
    """The network text without one top-level table (and its sub-tables)."""
    return re.sub(rf"^\[{re.escape(section)}(\.[^\]]*)?\][^\[]*(?=^\[)", "", text, flags=re.M)


def walk(tmp_path, net, *args):
    out = tmp_path / "run"
    rc = main(["walk", "--network", str(net), "--out", str(out), "--no-reflex", *args])
    return rc, out


def test_start_delay_phases_joints_by_later_pulses(tmp_path):
    text = BASE.replace("[reset.landing_left]",
                        "[reset.start_delay]\nLHipRoll = 0.3\nRHipRoll = 0.3\n\n"
                        "[reset.landing_left]")
    rc, out = walk(tmp_path, network(tmp_path, text), "--duration", "0.6",
                   "--no-phase-resetting")
    assert rc == 0
    rec = load(out / "recording.npz")
    names = list(rec["cpg_joint_names"])
    t, drive = rec["t"], rec["RG_i_drive"]
    hip, roll = 2 * names.index("LHipPitch"), 2 * names.index("LHipRoll")
    on_hip = t[np.abs(drive[:, hip]) > 0]
    on_roll = t[np.abs(drive[:, roll]) > 0]
    assert on_hip.min() == pytest.approx(0.0, abs=0.011) and on_hip.max() < 0.06
    assert on_roll.min() == pytest.approx(0.3, abs=0.011) and on_roll.max() < 0.36
    # E and F of a joint get opposite currents
    assert np.all(drive[:, roll] == -drive[:, roll + 1])


def test_startup_ramp_raises_alpha_mlr(tmp_path):
    text = strip(BASE, "startup") + '\n[startup]\nramp = 1.0\njoints = ["*HipPitch"]\n'
    rc, out = walk(tmp_path, network(tmp_path, text), "--duration", "1.5")
    assert rc == 0
    rec = load(out / "recording.npz")
    names = list(rec["cpg_joint_names"])
    t, a = rec["t"], rec["PF_alpha_MLR"]
    hip, knee = 2 * names.index("RHipPitch"), 2 * names.index("RKneePitch")
    half = np.argmin(np.abs(t - 0.5))
    assert a[0, hip] == pytest.approx(0.0, abs=0.011)
    assert a[half, hip] == pytest.approx(0.5, abs=0.02)
    assert np.all(a[t > 1.05, hip] == pytest.approx(1.0))
    assert np.all(a[:, knee] == pytest.approx(1.0))      # not a ramped joint


@pytest.mark.parametrize("section, needle", [
    ('[startup]\nramp = -1\n', "startup.ramp"),
    ('[startup]\nramp = 1\njoints = ["*Elbow*"]\n', "startup.joints"),
    ('[startup]\nrise = 1\n', "rise"),
])
def test_bad_startup_table_exit_2(tmp_path, capsys, section, needle):
    text = strip(BASE, "startup") + "\n" + section
    rc, _ = walk(tmp_path, network(tmp_path, text), "--duration", "0.1")
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err and "net.toml" in err


@pytest.mark.parametrize("extra, needle", [
    ("[reset.start_delay]\nLHipRoll = -0.1\n", "reset.start_delay.LHipRoll"),
    ("[reset.start_delay]\nLElbow = 0.1\n", "reset.start_delay.LElbow"),
])
def test_bad_start_delay_exit_2(tmp_path, capsys, extra, needle):
    text = BASE.replace("[reset.landing_left]", extra + "\n[reset.landing_left]")
    rc, _ = walk(tmp_path, network(tmp_path, text), "--duration", "0.1")
    assert rc == 2
    assert needle in capsys.readouterr().err


def test_at_landing_limits_the_reset_to_some_joints(tmp_path):
    """With at_landing = the sagittal joints, landings never inject into the roll joints."""
    text = BASE.replace("min_interval = 0.25 ",
                        'at_landing = ["LHipPitch", "RHipPitch"]\nmin_interval = 0.25 ')
    assert "at_landing" in text
    rc, out = walk(tmp_path, network(tmp_path, text), "--duration", "6")
    assert rc == 0
    rec = load(out / "recording.npz")
    summary = json.loads((out / "summary.json").read_text())
    names = list(rec["cpg_joint_names"])
    t, drive = rec["t"], rec["RG_i_drive"]
    late = t > 0.2                                   # after the initial pulses
    hip, roll = 2 * names.index("LHipPitch"), 2 * names.index("LHipRoll")
    assert np.any(drive[late, hip] != 0), summary    # there were landings
    assert np.all(drive[late, roll] == 0)


def pushed_walk(tmp_path, text):
    """1.6 s of the network ``text`` pushed with 34 N at 1.1 s: (switch time, recording)."""
    out = tmp_path / "run"
    rc = main(["walk", "--network", str(network(tmp_path, text)), "--out", str(out),
               "--duration", "1.6", "--push", "34:0.1:1.1"])
    assert rc == 0
    switched = json.loads((out / "summary.json").read_text())["program_switched_at_s"]
    return switched, load(out / "recording.npz")


def test_motor_program_sets_the_pf_shape_of_its_joints(tmp_path):
    """A recovery program's joint may carry PF parameters (here the slope control
    alpha_MLR): they take effect at the switch, on that joint only."""
    old = 'LHipPitch = { pattern = "quiescent", direction = 1 }'
    assert old in BASE
    text = BASE.replace(old, 'LHipPitch = { pattern = "quiescent", direction = 1, '
                             'PF = { alpha_MLR = 6.0 } }')
    switched, rec = pushed_walk(tmp_path, text)
    assert switched is not None and 1.1 <= switched <= 1.3
    names = list(rec["cpg_joint_names"])
    t, a = rec["t"], rec["PF_alpha_MLR"]
    hip, other = 2 * names.index("LHipPitch"), 2 * names.index("RHipPitch")
    before, after = t < switched - 0.02, t > switched + 0.02
    assert np.all(a[before, hip] == pytest.approx(1.0))
    assert np.all(a[after, hip] == pytest.approx(6.0))
    assert np.all(a[after, hip + 1] == pytest.approx(6.0))
    assert np.all(a[:, other] == pytest.approx(1.0))


def test_motor_program_with_an_unknown_pf_parameter_is_an_error(tmp_path, capsys):
    old = 'LHipPitch = { pattern = "quiescent", direction = 1 }'
    text = BASE.replace(old, 'LHipPitch = { pattern = "quiescent", direction = 1, '
                             'PF = { slope = 6.0 } }')
    rc = main(["walk", "--network", str(network(tmp_path, text)), "--out",
               str(tmp_path / "run"), "--duration", "0.2"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "programs.recovery.joints.LHipPitch.PF.slope" in err and "alpha_MLR" in err


def test_motor_program_gates_a_reflex_of_its_joint(tmp_path):
    """A program's joint may set its sensory neurons' parameters (`SN`): here the
    left knee's AS receptor (hip at its anterior extreme) gets a threshold the hip
    never reaches, so its output drops to 0 at the switch; the right knee's does not."""
    old = 'LKneePitch = { pattern = "plateau", direction = -1 }'
    assert old in BASE
    text = BASE.replace(old, 'LKneePitch = { pattern = "plateau", direction = -1, '
                             'SN = { AS = { theta = -5.0 } } }')
    switched, rec = pushed_walk(tmp_path, text)
    assert switched is not None
    sensors = list(rec["sensor_names"])
    left, right = sensors.index("LKneePitch:AS"), sensors.index("RKneePitch:AS")
    t, rho = rec["t"], rec["SN_rho"]
    before, after = t < switched - 0.02, t > switched + 0.02
    assert np.max(rho[before, left]) > 0.01          # it was reading the hip
    assert np.all(rho[after, left] < 1e-6)
    assert np.max(rho[after, right]) > 0.01


@pytest.mark.parametrize("entry,key,listed", [
    ("SN = { XX = { theta = 1.0 } }", "programs.recovery.joints.LKneePitch.SN.XX", "AS"),
    ("SN = { AS = { gain = 1.0 } }", "programs.recovery.joints.LKneePitch.SN.AS.gain", "theta"),
    ("SN = { AS = 1.0 }", "programs.recovery.joints.LKneePitch.SN.AS", "theta")])
def test_motor_program_with_a_bad_sn_entry_is_an_error(tmp_path, capsys, entry, key, listed):
    old = 'LKneePitch = { pattern = "plateau", direction = -1 }'
    text = BASE.replace(old, f'LKneePitch = {{ pattern = "plateau", direction = -1, {entry} }}')
    rc = main(["walk", "--network", str(network(tmp_path, text)), "--out",
               str(tmp_path / "run"), "--duration", "0.2"])
    assert rc == 2
    err = capsys.readouterr().err
    assert key in err and listed in err


PROGRAM_HEAD = 'window = 0.1            # averaging window (s); foot impacts are one-tick spikes\n'


def test_rise_trigger_switches_within_a_tick_of_the_push(tmp_path):
    """`rise`: the program also switches when the reading rises that much within one
    tick, which a push's onset does before the windowed mean crosses `threshold`."""
    assert PROGRAM_HEAD in BASE
    switched = {}
    for name, extra in (("mean", ""), ("rise", "rise = 5.0\n")):
        out = tmp_path / name
        net = network(tmp_path, BASE.replace(PROGRAM_HEAD, PROGRAM_HEAD + extra), name + ".toml")
        assert main(["walk", "--network", str(net), "--out", str(out), "--duration", "1.4",
                     "--push", "34:0.1:1.1"]) == 0
        switched[name] = json.loads((out / "summary.json").read_text())["program_switched_at_s"]
    assert switched["mean"] is not None and switched["mean"] >= 1.13
    assert switched["rise"] is not None and 1.1 < switched["rise"] <= 1.11 + 1e-9


def test_sustained_trigger_switches_on_two_ticks_above_its_level(tmp_path):
    """`sustained`: the program also switches when the reading stays above a level on
    every tick of a short time (a push; a foot impact lasts one tick), here sooner
    than the 0.1 s mean crosses its threshold."""
    switched = {}
    for name, extra in (("mean", ""), ("held", "sustained = { level = 5.0, duration = 0.02 }\n")):
        out = tmp_path / name
        net = network(tmp_path, BASE.replace(PROGRAM_HEAD, PROGRAM_HEAD + extra), name + ".toml")
        assert main(["walk", "--network", str(net), "--out", str(out), "--duration", "1.4",
                     "--push", "34:0.1:1.1"]) == 0
        switched[name] = json.loads((out / "summary.json").read_text())["program_switched_at_s"]
    rec = load(tmp_path / "held" / "recording.npz")
    t, a = rec["t"], rec["accel"][:, 0]
    # the first tick at which this tick's and the previous tick's readings exceed 5
    above = (a[1:] > 5.0) & (a[:-1] > 5.0) & (t[1:] > 1.0)
    assert above.any()
    assert switched["held"] == pytest.approx(t[1:][above][0], abs=1e-6)
    assert 1.1 < switched["held"] < switched["mean"]


def test_mirror_by_load_gives_the_left_part_to_the_less_loaded_leg(tmp_path):
    """`mirror_by_load`: a program is written with the left leg as the less loaded one;
    if the right sole carries less at the switch, left and right trade places."""
    old = 'LHipPitch = { pattern = "quiescent", direction = 1 }'
    text = BASE.replace(PROGRAM_HEAD, PROGRAM_HEAD + "mirror_by_load = true\n").replace(
        old, 'LHipPitch = { pattern = "quiescent", direction = 1, PF = { alpha_MLR = 6.0 } }')
    seen = set()
    for push in ("1.1", "1.3", "1.5"):
        out = tmp_path / push
        assert main(["walk", "--network", str(network(tmp_path, text, f"m{push}.toml")),
                     "--out", str(out), "--duration", str(float(push) + 0.2),
                     "--push", f"34:0.1:{push}"]) == 0
        s = json.loads((out / "summary.json").read_text())
        rec = load(out / "recording.npz")
        names = list(rec["cpg_joint_names"])
        t, a, fsr = rec["t"], rec["PF_alpha_MLR"], rec["fsr"]
        k = int(np.argmin(np.abs(t - s["program_switched_at_s"])))
        left_lighter = fsr[k, 0].sum() <= fsr[k, 1].sum()
        assert s["program_mirrored"] is (not left_lighter)
        light, heavy = ("L", "R") if left_lighter else ("R", "L")
        assert a[-1, 2 * names.index(light + "HipPitch")] == pytest.approx(6.0)
        assert a[-1, 2 * names.index(heavy + "HipPitch")] == pytest.approx(1.0)
        seen.add(s["program_mirrored"])
    assert seen == {True, False}, "pushes at three times met only one loaded side"


@pytest.mark.parametrize("extra,key", [("rise = -1.0\n", "programs.recovery.rise"),
                                       ("sustained = 5.5\n", "programs.recovery.sustained"),
                                       ("sustained = { level = 5.5 }\n",
                                        "programs.recovery.sustained.duration"),
                                       ("sustained = { level = 5.5, duration = 0 }\n",
                                        "programs.recovery.sustained.duration"),
                                       ("sustained = { level = 5.5, duration = 0.02, n = 1 }\n",
                                        "programs.recovery.sustained.n"),
                                       ('mirror_by_load = "yes"\n',
                                        "programs.recovery.mirror_by_load"),
                                       ("enabled = 0\n", "programs.recovery.enabled")])
def test_bad_trigger_keys_are_errors(tmp_path, capsys, extra, key):
    text = BASE.replace(PROGRAM_HEAD, PROGRAM_HEAD + extra)
    rc = main(["walk", "--network", str(network(tmp_path, text)), "--out",
               str(tmp_path / "run"), "--duration", "0.2"])
    assert rc == 2
    assert key in capsys.readouterr().err


def test_a_disabled_program_never_switches(tmp_path):
    """`enabled = false` (e.g. in a file that extends one with a program): the push
    that switches the program above switches nothing."""
    text = BASE.replace(PROGRAM_HEAD, PROGRAM_HEAD + "enabled = false\n")
    out = tmp_path / "run"
    assert main(["walk", "--network", str(network(tmp_path, text)), "--out", str(out),
                 "--duration", "1.4", "--push", "34:0.1:1.1"]) == 0
    assert json.loads((out / "summary.json").read_text())["program_switched_at_s"] is None
