"""RG-RG couplings of the network file: the fast port (s = tanh(V/A_f)) locks two
oscillators in phase or antiphase; a coupling declared ``via = "slow"`` reads the
slow current (s_slow = tanh(q/A_f)), which lags V by about a quarter cycle, and locks
them a quarter cycle apart (the lateral sway against the hip pitch in walking)."""
import numpy as np
import pytest

from mlmp_brian import engine
from mlmp_brian.analysis.phase import phase_lag_deg
from mlmp_brian.errors import InputError
from mlmp_brian.network import build, load_network
from mlmp_brian.resources import networks_dir
from mlmp_brian.simulate import antiphase_pulses, run_network

JOINT = """
[joints.{name}]
table = "table1"
M = 5
sign = 1
range = [-2.0, 2.0]
posture = 0.0
[joints.{name}.sensors]
ES = {{ signal = "angle", kind = "extension" }}
FS = {{ signal = "angle", kind = "flexion" }}
"""


def two_joints(tmp_path, via, weight=-2):
    text = (networks_dir() / "one_joint.toml").read_text()
    head = text[:text.index("[joints.joint]")]
    head = head.replace('sigma_s = 4.6\nsigma_f = 1.5', 'sigma_s = 17.5\nsigma_f = 17.5')
    text = head + JOINT.format(name="a") + JOINT.format(name="b")
    text += ("[[coupling]]\nsource = \"a:RG-E\"\ntarget = \"b:RG-E\"\n"
             f"weight = {weight}\n" + (f"via = \"{via}\"\n" if via else ""))
    path = tmp_path / f"two_{via}.toml"
    path.write_text(text)
    return path


def lag(tmp_path, via):
    spec = load_network(two_joints(tmp_path, via))
    out = run_network(build(spec), 20.0, antiphase_pulses(0.1, 0.15, 2.0),
                      record=[("RG", "V")], record_dt=0.005)
    late = out["t"] > 10
    V = out["RG.V"][late]
    return phase_lag_deg(out["t"][late], V[:, 0], V[:, 2])


@pytest.mark.parametrize("via", [None, "fast"])
def test_fast_coupling_locks_in_antiphase(tmp_path, via):
    engine.configure()
    assert abs(abs(lag(tmp_path, via)) - 180) < 30


def test_slow_coupling_locks_a_quarter_cycle_apart(tmp_path):
    engine.configure()
    assert 45 < abs(lag(tmp_path, "slow")) < 135


def test_unknown_via_is_an_error(tmp_path):
    path = two_joints(tmp_path, "sideways")
    with pytest.raises(InputError) as err:
        load_network(path)
    assert "coupling[0].via" in str(err.value) and str(path) in str(err.value)


def test_slow_via_needs_a_slow_port(tmp_path):
    path = two_joints(tmp_path, "slow")
    eqs = (networks_dir() / "equations" / "rowat_selverston.eqs").read_text()
    eqs = "\n".join(line for line in eqs.splitlines() if not line.startswith("slow_coupling"))
    (tmp_path / "rs_no_slow.eqs").write_text(eqs)
    path.write_text(path.read_text().replace('RG = "rowat_selverston"',
                                             f'RG = "{tmp_path / "rs_no_slow.eqs"}"'))
    with pytest.raises(InputError) as err:
        load_network(path)
    assert "slow_coupling" in str(err.value)
