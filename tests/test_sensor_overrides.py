"""`--set JOINT.SN.ROLE.alpha` / `.theta`: a walking sensory neuron's slope and threshold
(eq. 13), so sweeps and `mlmp tune` can change and search the reflex gains."""
import numpy as np
import pytest

from mlmp_brian.errors import InputError
from mlmp_brian.network import build
from mlmp_brian.network_file import expand_key, load_network
from mlmp_brian.tune.keys import base_value, set_keys


def test_a_sensor_value_reaches_its_neuron_and_no_other():
    spec = load_network("nao_walking", overrides={"LAnklePitch.SN.VF.alpha": 0.25,
                                                  "LHipPitch.SN.VB.theta": -50.0})
    cpg = build(spec, open_loop=False, static_dt=None, name="sn_override")
    alpha = np.asarray(cpg.groups["SN"].alpha)
    theta = np.asarray(cpg.groups["SN"].theta)
    changed = {(spec.joints[j].name, s.name): n for n, (j, s) in enumerate(cpg.sensors)}
    assert alpha[changed["LAnklePitch", "VF"]] == pytest.approx(0.25)
    assert alpha[changed["RAnklePitch", "VF"]] == pytest.approx(1.0)     # the file's
    assert theta[changed["LHipPitch", "VB"]] == pytest.approx(-50.0)
    assert theta[changed["RHipPitch", "VB"]] == pytest.approx(-100.0)


def test_a_glob_or_a_pair_names_both_sides_and_the_base_value_is_the_file_s():
    spec = load_network("nao_walking")
    keys = ["LAnklePitch.SN.VF.alpha", "RAnklePitch.SN.VF.alpha"]
    assert expand_key(spec, "*AnklePitch.SN.VF.alpha") == keys
    assert set_keys(spec, "AnklePitch.SN.VF.alpha") == keys
    assert base_value(spec, "LKneePitch.SN.AS.alpha") == pytest.approx(-56.0986)
    assert base_value(spec, "RHipPitch.SN.VF.theta") == pytest.approx(100.0)


@pytest.mark.parametrize("key, value, needle", [
    ("LAnklePitch.SN.XX.alpha", 1.0, "no sensory neuron 'XX'"),
    ("LAnklePitch.SN.VF.gain", 1.0, "expected alpha or theta"),
    ("LAnklePitch.SN.VF.alpha", "fast", "expected a number"),
    ("Nope.SN.VF.alpha", 1.0, "unknown joint 'Nope'"),
    ("Nope.posture", 0.1, "unknown joint 'Nope'"),
    ("Nope.PF.alpha", 0.1, "unknown joint 'Nope'"),
])
def test_bad_sensor_keys_name_the_key(key, value, needle):
    with pytest.raises(InputError) as err:
        load_network("nao_walking", overrides={key: value})
    assert needle in str(err.value) and key in str(err.value)
