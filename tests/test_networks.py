"""The shipped network files: each validates and builds; the walking circuit
(nao_walking.toml) locks its lateral sway about a quarter cycle from the hip pitch in
the closed loop (as the retired quarter circuit it descends from); the mirrored form
of the ankle PF (eq. 9 with alpha_MLR = -1, the retired uphill circuit's) is the same
function; the walking circuit's hip and knee tables average as Tables 1 and 2 while
its pitch-rate neurons are silent, until the recovery program switches them on (as the
retired push circuit's)."""
import json

import pytest

from mlmp_brian.analysis.phase import phase_lag_deg
from mlmp_brian.cli import main
from mlmp_brian.recording import load
from mlmp_brian.resources import networks_dir

SHIPPED = sorted(p.stem for p in networks_dir().glob("*.toml"))


def test_the_walking_networks_ship():
    assert {"one_joint", "nao_walking", "nao_walking_paper"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_network_checks_and_builds(name, capsys):
    assert main(["network", "check", name, "--build"]) == 0
    assert name in capsys.readouterr().out


@pytest.fixture(scope="module")
def walking_walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("walking") / "run"
    rc = main(["walk", "--network", "nao_walking", "--duration", "10", "--out", str(out)])
    return rc, out


def test_walking_network_locks_roll_a_quarter_cycle_from_hip_pitch(walking_walk):
    rc, out = walking_walk
    assert rc == 0
    rec = load(out / "recording.npz")
    names = list(rec["cpg_joint_names"])
    t = rec["t"]
    late = t > 5.5                                   # after the 5.49 s startup ramp
    V = rec["RG_V"][late]
    for side in "LR":
        hip = V[:, 2 * names.index(f"{side}HipPitch")]
        for other in ("HipRoll", "AnkleRoll"):
            lag = phase_lag_deg(t[late], hip, V[:, 2 * names.index(f"{side}{other}")])
            assert 45 < abs(lag) < 135, (side, other, lag)
        # left and right hip pitch stay in antiphase (Fig. 7)
    lr = phase_lag_deg(t[late], V[:, 2 * names.index("LHipPitch")],
                       V[:, 2 * names.index("RHipPitch")])
    assert abs(lr) > 150


def test_walking_network_steps_forward_in_10s(walking_walk):
    """Seeds 0-2 measured 13-17 steps and 0.64-0.68 m in these 10 s (`mlmp walk
    --duration 10 --seed S`, at 479fd1d; the first 5.5 s are the start-up ramp)."""
    rc, out = walking_walk
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and not s["fell"]
    assert s["steps"] >= 10
    assert s["distance_m"] > 0.3


# ------------------------------------------------------------- [body] and --sole-spin
def _net_with_body(tmp_path, section):
    text = (networks_dir() / "nao_walking_paper.toml").read_text() + "\n" + section
    path = tmp_path / "net.toml"
    path.write_text(text)
    return path


def test_body_table_and_option_reach_the_body_and_the_summary(tmp_path):
    net = _net_with_body(tmp_path, "[body]\nsole_spin = 0.004\n")
    for args, expected in (([], 0.004), (["--sole-spin", "0.002"], 0.002)):
        out = tmp_path / f"run{len(args)}"
        assert main(["walk", "--network", str(net), "--duration", "0.2", "--out", str(out),
                     *args]) == 0
        s = json.loads((out / "summary.json").read_text())
        assert s["sole_spin_m"] == pytest.approx(expected)
    # a network without [body]: 0; the walking network declares 4 cm
    for net, expected in (("nao_walking_paper", 0.0), ("nao_walking", 0.04)):
        out = tmp_path / net
        assert main(["walk", "--network", net, "--duration", "0.2", "--out", str(out)]) == 0
        assert json.loads((out / "summary.json").read_text())["sole_spin_m"] == expected


@pytest.mark.parametrize("section, needle", [
    ("[body]\nsole_spin = -0.01\n", "body.sole_spin"),
    ("[body]\nsole_spin = '1 cm'\n", "body.sole_spin"),
    ("[body]\nsole_friction = 1\n", "sole_friction"),
    ("[body]\nstart = 'crouch'\n", "body.start"),
])
def test_bad_body_table_exit_2(tmp_path, capsys, section, needle):
    net = _net_with_body(tmp_path, section)
    rc = main(["walk", "--network", str(net), "--duration", "0.1", "--out", str(tmp_path / "r")])
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err and "net.toml" in err


def test_body_start_network_places_the_robot_in_the_network_posture(tmp_path):
    """[body] start = "network": the first recorded joint angles are the network's
    postures (here a knee bent 0.2 rad more), not the body's default walking posture."""
    import numpy as np
    from mlmp_brian.network import load_network
    # nao_walking_paper with the left knee's posture 0.2 rad more (a file that extends it)
    text = ('[network]\nextends = "nao_walking_paper"\n'
            '[joints.KneePitch.left]\nposture = 0.9\n')
    assert load_network("nao_walking_paper").joint("LKneePitch").posture == 0.7
    knees = {}
    for start in ("default", "network"):
        path = tmp_path / f"{start}.toml"
        path.write_text(text + f'\n[body]\nstart = "{start}"\n')
        out = tmp_path / start
        assert main(["walk", "--network", str(path), "--duration", "0.03", "--out", str(out)]) == 0
        rec = np.load(out / "recording.npz")
        names = [str(n) for n in rec["body_joint_names"]]
        knees[start] = float(rec["q"][0, names.index("LKneePitch")])
    assert knees["network"] == pytest.approx(0.9, abs=0.02)
    assert knees["default"] < 0.8       # started at 0.7 and moving towards 0.9


def test_bad_sole_spin_option_exit_2(tmp_path, capsys):
    rc = main(["walk", "--duration", "0.1", "--sole-spin", "-1", "--out", str(tmp_path / "r")])
    assert rc == 2
    assert "--sole-spin" in capsys.readouterr().err


# ------------------------------------------------------------- the mirrored ankle PF
def test_mirrored_ankle_pf_walks_exactly_like_the_plain_one(tmp_path):
    """Eq. 9 with alpha_MLR = -1 and every weight onto the PF negated is the same
    function as alpha_MLR = +1 with the weights as drawn (the retired uphill circuit's
    ankle relied on it; networks/tables/ankle_pitch_uphill.toml): two seconds of the
    walking circuit, its descending controller off, give the same joint targets."""
    import re

    import numpy as np

    from mlmp_brian.network import load_network

    table = (networks_dir() / "tables" / "ankle_pitch_damped.toml").read_text()
    flipped = []
    for line in table.splitlines():
        if re.match(r"(RG-E|RG-F|GB|GF|FB|FF) =", line):
            line = re.sub(r"(PF-[EF]) = (-?[\d.]+)",
                          lambda m: f"{m.group(1)} = {-float(m.group(2))}", line)
        flipped.append(line)
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "mirrored.toml").write_text("\n".join(flipped) + "\n")
    # the walking circuit with both ankles' PF in the mirrored form
    (tmp_path / "mirrored.toml").write_text(
        '[network]\nextends = "nao_walking"\n[joints.AnklePitch]\n'
        'table = "mirrored"\nparameters.PF = { alpha_MLR = -1 }\n')
    mirrored = load_network(tmp_path / "mirrored.toml")
    assert [j.parameters["PF"].get("alpha_MLR") for j in mirrored.joints].count(-1) == 2
    targets = {}
    for name, network in (("plain", "nao_walking"),
                          ("mirrored", str(tmp_path / "mirrored.toml"))):
        out = tmp_path / name
        assert main(["walk", "--network", network, "--duration", "2", "--no-descending",
                     "--out", str(out)]) == 0
        targets[name] = load(out / "recording.npz")["target"]
    same = np.allclose(targets["plain"], targets["mirrored"], rtol=0, atol=1e-9)
    assert same, np.abs(targets["plain"] - targets["mirrored"]).max()


# ------------------------------------------------------------- [network] extends
def test_extends_lays_the_file_over_its_base(tmp_path):
    from mlmp_brian.network import load_network
    (tmp_path / "child.toml").write_text(
        '[network]\nname = "child"\nextends = "nao_walking"\n'
        '[joints.AnklePitch.left]\nposture = -0.3\n'
        '[joints.AnklePitch.left.sensors]\nGB = { theta = 9.0 }\n')
    base = load_network("nao_walking")
    child = load_network(tmp_path / "child.toml")
    assert child.name == "child" and "extends" not in child.raw["network"]
    gb = child.raw["joints"]["LAnklePitch"]["sensors"]["GB"]
    assert gb["theta"] == 9.0 and gb["signal"] == "force_rear:left"     # merged key by key
    assert child.raw["joints"]["LAnklePitch"]["posture"] == -0.3
    assert child.raw["joints"]["RAnklePitch"] == base.raw["joints"]["RAnklePitch"]
    assert child.raw["coupling"] == base.raw["coupling"]
    assert child.raw["programs"] == base.raw["programs"]


@pytest.mark.parametrize("extends, needle", [("no_such_network", "not found"),
                                             ("child.toml", "extends itself"),
                                             ("1", "expected the name")])
def test_bad_extends_exit_2(tmp_path, capsys, extends, needle):
    value = extends if extends == "1" else f'"{extends}"'
    (tmp_path / "child.toml").write_text(f'[network]\nname = "child"\nextends = {value}\n')
    rc = main(["network", "check", str(tmp_path / "child.toml")])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and "network.extends" in err


# ------------------------------------------------------------- the recovery program's rate neurons
def test_walking_circuit_tables_average_like_tables_1_and_2(tmp_path):
    """nao_walking adds pitch-rate neurons (VF/VB) onto the hip and knee motoneurons (as
    the retired push circuit did); its tables scale the other weights for eq. 12's
    average over n+1 sources, so with VF/VB silent each MN sees what it sees with the
    paper's Tables 1 and 2 (the same circuit with those tables: a child file)."""
    from mlmp_brian.network import build, load_network

    (tmp_path / "flat.toml").write_text('[network]\nextends = "nao_walking"\n'
                                        '[joints.HipPitch]\ntable = "table1"\n'
                                        '[joints.KneePitch]\ntable = "table2"\n')
    flat, push = load_network(tmp_path / "flat.toml"), load_network("nao_walking")
    cf, cp = build(flat), build(push)
    n_flat, n_push = cf.groups["MN"].n_in[:], cp.groups["MN"].n_in[:]
    for k, (jf, jp) in enumerate(zip(flat.joints, push.joints)):
        assert jf.name == jp.name
        extra = set(jp.weights) - set(jf.weights)
        if jf.name[1:] in ("HipPitch", "KneePitch"):
            assert extra == {"VF", "VB"}
            assert n_push[2 * k] == n_flat[2 * k] + 1          # one more source per MN
        else:
            assert extra == set() and jp.weights == jf.weights
        for cell in (0, 1):
            mn = "MN-E" if cell == 0 else "MN-F"
            for src, targets in jf.weights.items():
                if mn in targets:
                    assert jp.weights[src][mn] / n_push[2 * k + cell] == \
                        pytest.approx(targets[mn] / n_flat[2 * k + cell], rel=1e-12)


def test_walking_circuit_rate_neurons_are_silent_until_the_program_switches(tmp_path):
    import numpy as np

    out = tmp_path / "run"
    assert main(["walk", "--network", "nao_walking", "--duration", "1.6", "--push",
                 "34:0.1:1.2", "--out", str(out)]) == 0
    switched = json.loads((out / "summary.json").read_text())["program_switched_at_s"]
    # while the push acts (1.2-1.3 s); how soon after its onset depends on the last bits
    # of the walk (1.21-1.22 s on one CPU, 1.28 s on another, the same code): the
    # trigger's own latency is test_startup's test_rise_trigger_switches_within_a_tick
    assert switched is not None and 1.2 < switched <= 1.3 + 1e-9
    rec = load(out / "recording.npz")
    t, rho, sensors = rec["t"], rec["SN_rho"], list(rec["sensor_names"])
    before, after = t < switched - 1e-6, t > switched + 1e-6
    for joint in ("LHipPitch", "RHipPitch", "LKneePitch", "RKneePitch"):
        for role in ("VF", "VB"):
            n = sensors.index(f"{joint}:{role}")
            assert np.all(rho[before, n] < 1e-12)
            assert np.max(rho[after, n]) > 0.01       # reading the pitch rate


def test_extends_by_name_finds_the_file_next_to_it_first(tmp_path):
    """``extends = "NAME"`` looks for NAME.toml beside the file before the shipped networks
    (the retired circuits extend each other by name in their lab-note folder)."""
    from pathlib import Path

    from mlmp_brian.network import load_network
    from mlmp_brian.resources import networks_dir
    text = (networks_dir() / "one_joint.toml").read_text()
    (tmp_path / "nao_walking.toml").write_text(text)       # shadows a shipped name
    (tmp_path / "child.toml").write_text('[network]\nname = "child"\nextends = "nao_walking"\n')
    assert load_network(str(tmp_path / "child.toml")).joint_names == \
        load_network("one_joint").joint_names
    retired = (Path(__file__).resolve().parents[1] / "docs" / "lab-notes"
               / "2026-12-17-retired-circuits" / "networks" / "nao_walking_push.toml")
    assert load_network(str(retired)).name == "nao_walking_push"
