"""The shipped network files: each validates and builds; the quarter-phase walking
circuit (nao_walking_quarter.toml) locks its lateral sway about a quarter cycle from
the hip pitch in the closed loop, and (slow) walks further than nao_walking.toml; the
experimental nao_walking_stride.toml and nao_walking_long_steps.toml (slow) take longer
steps than the quarter circuit; the mirrored form of the ankle PF that
nao_walking_uphill.toml uses is the same function; the push circuit
(nao_walking_push.toml) averages as the flat one while its rate neurons are silent."""
import json

import pytest

from mlmp_brian.analysis.phase import phase_lag_deg
from mlmp_brian.cli import main
from mlmp_brian.recording import load
from mlmp_brian.resources import networks_dir

SHIPPED = sorted(p.stem for p in networks_dir().glob("*.toml"))


def test_the_walking_networks_ship():
    assert {"one_joint", "nao_walking", "nao_walking_quarter"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_network_checks_and_builds(name, capsys):
    assert main(["network", "check", name, "--build"]) == 0
    assert name in capsys.readouterr().out


@pytest.fixture(scope="module")
def quarter_walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("quarter") / "run"
    rc = main(["walk", "--network", "nao_walking_quarter", "--duration", "8",
               "--out", str(out)])
    return rc, out


def test_quarter_network_locks_roll_a_quarter_cycle_from_hip_pitch(quarter_walk):
    rc, out = quarter_walk
    assert rc == 0
    rec = load(out / "recording.npz")
    names = list(rec["cpg_joint_names"])
    t = rec["t"]
    late = t > 4.0                                   # after the startup ramp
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


def test_quarter_network_steps_forward_in_8s(quarter_walk):
    rc, out = quarter_walk
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok" and not s["fell"]
    assert s["steps"] >= 20                          # about 4 steps per second
    assert s["distance_m"] > 0.1


@pytest.mark.slow
def test_quarter_network_walks_further_than_the_default_in_60s(tmp_path):
    dist = {}
    for net in ("nao_walking", "nao_walking_quarter"):
        out = tmp_path / net
        assert main(["walk", "--network", net, "--duration", "60", "--out", str(out)]) == 0
        s = json.loads((out / "summary.json").read_text())
        assert not s["fell"], net
        dist[net] = s["distance_m"]
    assert dist["nao_walking_quarter"] > 2 * dist["nao_walking"]


def _walks_without_falling(tmp_path, networks, duration, seed=0):
    """The summaries of a flat walk with each network; each must stay up."""
    out = []
    for net in networks:
        folder = tmp_path / net
        assert main(["walk", "--network", net, "--duration", str(duration),
                     "--seed", str(seed), "--out", str(folder)]) == 0
        out.append(json.loads((folder / "summary.json").read_text()))
        assert not out[-1]["fell"], net
    return out


@pytest.mark.slow
def test_stride_network_takes_longer_steps_than_the_quarter(tmp_path):
    """nao_walking_stride (experimental): over 20 s its steps are more than twice as
    long as nao_walking_quarter's, and it is faster."""
    q, w = _walks_without_falling(tmp_path, ("nao_walking_quarter", "nao_walking_stride"), 20)
    assert w["step_length_m"] > 2 * q["step_length_m"]
    assert w["mean_speed_mps"] > q["mean_speed_mps"]


@pytest.mark.slow
def test_long_steps_network_takes_longer_steps_faster_than_the_quarter(tmp_path):
    """nao_walking_long_steps (the flat circuit: the quarter circuit at the joint-program
    `paper` gait's cycle, ankles damped by the pitch rate): over 30 s (seed 1) it stays
    up, its steps are more than twice as long as nao_walking_quarter's and it is
    faster."""
    q, w = _walks_without_falling(tmp_path, ("nao_walking_quarter", "nao_walking_long_steps"),
                                  30, seed=1)
    assert w["step_length_m"] > 2 * q["step_length_m"]
    assert w["mean_speed_mps"] > q["mean_speed_mps"]
    assert w["cadence_steps_per_s"] < 0.6 * q["cadence_steps_per_s"]   # the slower cell


# ------------------------------------------------------------- [body] and --sole-spin
def _net_with_body(tmp_path, section):
    text = (networks_dir() / "nao_walking.toml").read_text() + "\n" + section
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
    # a network without [body]: 0; the default walking network declares 2 cm
    for net, expected in (("nao_walking", 0.0), ("nao_walking_quarter", 0.02)):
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
    # nao_walking with the left knee's posture 0.2 rad more (a file that extends it)
    text = ('[network]\nextends = "nao_walking"\n'
            '[joints.KneePitch.left]\nposture = 0.9\n')
    assert load_network("nao_walking").joint("LKneePitch").posture == 0.7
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
    function as alpha_MLR = +1 with the weights as drawn (nao_walking_uphill's ankle
    relies on it): two seconds of the quarter circuit give the same joint targets."""
    import re

    import numpy as np

    from mlmp_brian.network import load_network

    table = (networks_dir() / "tables" / "ankle_pitch_walk.toml").read_text()
    flipped = []
    for line in table.splitlines():
        if re.match(r"(RG-E|RG-F|GB|GF|FB|FF) =", line):
            line = re.sub(r"(PF-[EF]) = (-?[\d.]+)",
                          lambda m: f"{m.group(1)} = {-float(m.group(2))}", line)
        flipped.append(line)
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "mirrored.toml").write_text("\n".join(flipped) + "\n")
    # the quarter circuit with both ankles' PF in the mirrored form
    (tmp_path / "mirrored.toml").write_text(
        '[network]\nextends = "nao_walking_quarter"\n[joints.AnklePitch]\n'
        'table = "mirrored"\nparameters.PF = { alpha_MLR = -1 }\n')
    mirrored = load_network(tmp_path / "mirrored.toml")
    assert [j.parameters["PF"].get("alpha_MLR") for j in mirrored.joints].count(-1) == 2
    targets = {}
    for name, network in (("plain", "nao_walking_quarter"),
                          ("mirrored", str(tmp_path / "mirrored.toml"))):
        out = tmp_path / name
        assert main(["walk", "--network", network, "--duration", "2", "--out", str(out)]) == 0
        targets[name] = load(out / "recording.npz")["target"]
    same = np.allclose(targets["plain"], targets["mirrored"], rtol=0, atol=1e-9)
    assert same, np.abs(targets["plain"] - targets["mirrored"]).max()


# ------------------------------------------------------------- [network] extends
def test_extends_lays_the_file_over_its_base(tmp_path):
    from mlmp_brian.network import load_network
    (tmp_path / "child.toml").write_text(
        '[network]\nname = "child"\nextends = "nao_walking_quarter"\n'
        '[joints.AnklePitch.left]\nposture = -0.3\n'
        '[joints.AnklePitch.left.sensors]\nGB = { theta = 9.0 }\n')
    base = load_network("nao_walking_quarter")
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


# ------------------------------------------------------------- the push circuit
def test_push_circuit_tables_average_like_the_flat_ones():
    """nao_walking_push adds pitch-rate neurons (VF/VB) onto the hip and knee
    motoneurons of the flat circuit; its tables scale the other weights for eq. 12's
    average over n+1 sources, so with VF/VB silent each MN sees the flat circuit's input."""
    from mlmp_brian.network import build, load_network

    flat, push = load_network("nao_walking_long_steps"), load_network("nao_walking_push")
    cf, cp = build(flat), build(push)
    n_flat, n_push = cf.groups["MN"].n_in[:], cp.groups["MN"].n_in[:]
    for k, (jf, jp) in enumerate(zip(flat.joints, push.joints)):
        assert jf.name == jp.name
        extra = set(jp.weights) - set(jf.weights)
        if jf.name[1:] in ("HipPitch", "KneePitch"):
            assert extra == {"VF", "VB"}
        else:
            assert extra == set() and jp.weights == jf.weights
        for cell in (0, 1):
            mn = "MN-E" if cell == 0 else "MN-F"
            for src, targets in jf.weights.items():
                if mn in targets:
                    assert jp.weights[src][mn] / n_push[2 * k + cell] == \
                        pytest.approx(targets[mn] / n_flat[2 * k + cell], rel=1e-12)


def test_push_circuit_rate_neurons_are_silent_until_the_program_switches(tmp_path):
    import numpy as np

    out = tmp_path / "run"
    assert main(["walk", "--network", "nao_walking_push", "--duration", "1.6", "--push",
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
