"""`--set` reaches a motor program's values (programs.NAME.joints.JOINT.PF.p / .SN.ROLE.p),
so `mlmp walk --set`, sweeps and `mlmp tune` can change and search them."""
import pytest

from mlmp_brian.errors import InputError
from mlmp_brian.network_file import expand_key, load_network

PUSH = "nao_walking"          # the walking circuit, with the recovery program of Sect. 5.3


def test_a_program_value_is_set_on_its_joint_and_on_the_mirrored_view():
    key = "programs.recovery.joints.LHipPitch.PF.alpha_MLR"
    spec = load_network(PUSH, overrides={key: 50.0})
    program = spec.programs["recovery"]
    assert program["joints"]["LHipPitch"][2]["alpha_MLR"] == 50.0
    # mirror_by_load: the same setting is the right hip's when the right leg steps
    assert program["mirrored_joints"]["RHipPitch"][2]["alpha_MLR"] == 50.0
    assert load_network(PUSH).programs["recovery"]["joints"]["LHipPitch"][2]["alpha_MLR"] \
        == pytest.approx(117.23)


def test_a_program_gating_value_is_set_by_role():
    spec = load_network(PUSH, overrides={"programs.recovery.joints.LKneePitch.SN.AS.theta": -2.5})
    gains = spec.programs["recovery"]["joints"]["LKneePitch"][3]
    assert gains["AS"] == {"theta": -2.5}
    assert gains["VF"]["alpha"] == pytest.approx(-6.836)      # the others untouched


def test_a_glob_in_a_program_key_names_the_joints_the_program_sets():
    spec = load_network(PUSH)
    assert expand_key(spec, "programs.recovery.joints.*AnklePitch.SN.VF.alpha") == [
        "programs.recovery.joints.LAnklePitch.SN.VF.alpha",
        "programs.recovery.joints.RAnklePitch.SN.VF.alpha"]


@pytest.mark.parametrize("key, needle", [
    ("programs.nope.joints.LHipPitch.PF.alpha_MLR", "no motor program 'nope'"),
    ("programs.recovery.joints.LHipPitch.PF.gain", "unknown PF parameter 'gain'"),
    ("programs.recovery.joints.LHipPitch.SN.AS.theta", "no sensory neuron 'AS'"),
    ("programs.recovery.joints.LHipPitch.SN.VF.gain", "unknown SN parameter 'gain'"),
    ("programs.recovery.joints.LHipPitch.MN.alpha", "expected programs.NAME.joints"),
    ("programs.recovery.joints.Nope.PF.alpha_MLR", "sets no joint 'Nope'"),
])
def test_bad_program_keys_name_the_key(key, needle):
    with pytest.raises(InputError) as err:
        load_network(PUSH, overrides={key: 1.0})
    assert needle in str(err.value) and key in str(err.value)


def test_a_network_without_programs_says_so():
    with pytest.raises(InputError, match="no motor program 'recovery'; it has none"):
        load_network("one_joint", overrides={"programs.recovery.joints.joint.PF.alpha_MLR": 1.0})


def test_a_resume_value_is_set_and_checked_like_the_file_s():
    """``programs.NAME.resume.KEY``: a program without a resume gets one with the other
    keys at their defaults; unknown keys and bad values are errors naming the key."""
    from mlmp_brian.errors import InputError
    from mlmp_brian.network import apply_overrides, load_network
    from mlmp_brian.tune.keys import base_value
    spec = load_network("nao_walking")
    assert spec.programs["recovery"]["resume"] is None
    assert base_value(spec, "programs.recovery.resume.tilt") == 8.0
    apply_overrides(spec, {"programs.recovery.resume.tilt": "6.5"})
    assert spec.programs["recovery"]["resume"]["tilt"] == 6.5
    assert spec.programs["recovery"]["resume"]["hold"] == 1.0
    apply_overrides(spec, {"programs.recovery.resume.blend": "3"})
    assert spec.programs["recovery"]["resume"]["tilt"] == 6.5
    assert base_value(spec, "programs.recovery.resume.blend") == 3.0
    for key, value, words in (("programs.recovery.resume.wait", "1", "unknown resume key"),
                              ("programs.recovery.resume.load", "0.9", "<= 0.5"),
                              ("programs.recovery.resume.tilt", "-1", "> 0 deg"),
                              ("programs.none.resume.tilt", "1", "no motor program")):
        with pytest.raises(InputError) as err:
            apply_overrides(spec, {key: value})
        assert words in err.value.message and err.value.key.startswith("programs."), key
