"""The network-file format: every shipped circuit, loaded with the mirror rule, derived
ranges and named couplings, is the merged circuit it was at e5e3ad9 (before the files
were written once per pair): Fig. 7 as drawn (nao_walking_paper) exactly, the walking
circuit (nao_walking) the push circuit of then except the keys issue 20 changed; the
rules themselves; bad input names file and key."""
import json
from pathlib import Path

import numpy as np
import pytest

from mlmp_brian.errors import InputError
from mlmp_brian.network_file import load_network
from mlmp_brian.resources import networks_dir

REFERENCE = json.loads((Path(__file__).parent / "data" / "merged_circuits_e5e3ad9.json")
                       .read_text())
SHIPPED = sorted(p.stem for p in networks_dir().glob("*.toml"))
#: each shipped circuit and the e5e3ad9 circuit it is: Fig. 7 as drawn was called
#: nao_walking then; the walking circuit began as the push circuit written out
REFERENCE_OF = {"nao_walking_paper": "nao_walking", "nao_walking": "nao_walking_push",
                "one_joint": "one_joint"}
#: the walking circuits issue 20 retired (docs/lab-notes/2026-12-17-retired-circuits/)
RETIRED = ["nao_walking_long_steps", "nao_walking_push", "nao_walking_quarter",
           "nao_walking_stride", "nao_walking_uphill"]
#: the keys of the merged form (as ``form`` writes it; a joint's as
#: ``joints.NAME.KEY...``) where nao_walking may differ from the e5e3ad9 push circuit,
#: and why.  Issue 20 changes the circuit: a key its values change goes here.  Not
#: listed, because the merged forms agree: the file ``extends`` nao_walking_paper (the
#: push circuit extended nao_walking_long_steps, which disabled the recovery program,
#: and re-enabled it; nao_walking leaves ``enabled`` to its default, true, which
#: test_the_walking_circuit_is_the_push_circuit_written_out checks).
CHANGED_FOR_ISSUE_20 = {
    "name": "the network's name (nao_walking_push then)",
    "description": "a new description (the e5e3ad9 form has none)",
    "descending": "the [descending] table: the descending controller (new)",
    "startup.cells": "the ankle pitch out of the start-up ramp ([startup] joints, 479fd1d)",
    "programs.recovery.rise_max_slope": "the recovery trigger's rise receptor off on slopes "
                                        "(it fired on the steps' jolts there; "
                                        "docs/lab-notes/2026-12-17-uphill.md)",
    "programs.recovery.rise_min_vertical": "the rise receptor off while the torso drops "
                                           "in near free fall (false triggers on flat "
                                           "ground; docs/lab-notes/"
                                           "2026-12-22-trigger-and-speed.md)",
    "programs.recovery.rise_min_level": "a rise counts only up to a push's level (false "
                                        "triggers under sensor noise and latency; the same "
                                        "lab note)",
    "programs.recovery.sustained": "the sustained receptor over 3 ticks, not 2 (the same)",
}
#: the same for nao_walking_paper against the e5e3ad9 nao_walking (renamed, no other change)
CHANGED_FOR_THE_RENAME = {
    "name": "nao_walking then",
    "description": "a new description (the e5e3ad9 form has none)",
}


def plain(x):
    """JSON-like values: quantities as repr, arrays and tuples as lists."""
    from brian2 import Quantity
    if isinstance(x, Quantity):
        return repr(x)
    if isinstance(x, np.ndarray):
        return [plain(v) for v in x.tolist()]
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def canonical(spec):
    """A loaded network as the reference stores it (tests/data, made at e5e3ad9)."""
    out = {"name": spec.name, "dt": str(spec.dt), "method": spec.method,
           "models": {p: str(m.path.name) for p, m in spec.models.items()},
           "parameters": plain(spec.parameters), "joints": [],
           "couplings": sorted(plain(c) for c in spec.couplings),
           "reset": plain(spec.reset), "startup": plain(spec.startup),
           "body": plain(spec.body), "programs": plain(spec.programs)}
    for j in spec.joints:
        out["joints"].append({
            "name": j.name, "weights": plain(j.weights), "M": j.M, "sign": j.sign,
            "range": list(j.range), "posture": j.posture,
            "sensors": {r: [s.signal, s.alpha, s.theta, s.value] for r, s in j.sensors.items()},
            "parameters": plain(j.parameters), "nao": j.nao, "side": j.side, "label": j.label})
    return json.loads(json.dumps(out))


def form(spec):
    """``canonical`` with what the e5e3ad9 form did not have: the description and the
    descending controller (where the file has one)."""
    out = canonical(spec)
    out["description"] = spec.description
    if spec.descending is not None:
        out["descending"] = json.loads(json.dumps(plain(spec.descending)))
    return out


def reference(name):
    """The reference circuit; its joints' ``extra`` (keys given in the file) as the
    attributes they default to now, and its programs' ``rise_max_slope`` at its default."""
    ref = json.loads(json.dumps(REFERENCE[name]))
    for program in ref["programs"].values():     # a key the format gained after e5e3ad9
        program.setdefault("rise_max_slope", None)
        program.setdefault("rise_min_vertical", None)
        program.setdefault("rise_min_level", None)
        program.setdefault("resume", None)
    for j in ref["joints"]:
        extra = j.pop("extra")
        j.update(nao=extra.get("nao", [j["name"]]), side=extra.get("side"),
                 label=extra.get("label", j["name"]))
    return ref


def without(merged, keys):
    """``merged`` (a ``form`` or a ``reference``) with its joints by name and the dotted
    ``keys`` taken out wherever present."""
    out = json.loads(json.dumps(merged))
    out["joints"] = {j["name"]: j for j in out["joints"]}
    for key in keys:
        *path, last = key.split(".")
        node = out
        for part in path:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        if isinstance(node, dict):
            node.pop(last, None)
    return out


def assert_same_except(got, ref, keys):
    """The two merged forms equal but for ``keys``: every other key, joint by joint, and
    the joints' order; floats equal, not close."""
    assert [j["name"] for j in got["joints"]] == [j["name"] for j in ref["joints"]]
    got, ref = without(got, keys), without(ref, keys)
    assert set(got) == set(ref)
    for key in ref:
        if key != "joints":
            assert got[key] == ref[key], key
    for name in ref["joints"]:
        assert got["joints"][name] == ref["joints"][name], name


def test_the_shipped_circuits_are_the_paper_the_walking_circuit_and_one_joint():
    assert sorted(REFERENCE_OF) == SHIPPED
    assert sorted(set(REFERENCE) - {"nao_walking", "one_joint"}) == RETIRED
    kept = Path(__file__).parent.parent / "docs" / "lab-notes" / "2026-12-17-retired-circuits"
    if kept.exists():                        # docs/ is not in every installation
        assert sorted(p.stem for p in (kept / "networks").glob("*.toml")) == RETIRED


def test_one_joint_is_the_merged_circuit_of_e5e3ad9():
    got, ref = canonical(load_network("one_joint")), reference("one_joint")
    assert_same_except(got, ref, ())


def test_the_paper_circuit_is_the_e5e3ad9_nao_walking_renamed():
    got = form(load_network("nao_walking_paper"))
    assert "descending" not in got
    assert got["name"] == "nao_walking_paper" and REFERENCE["nao_walking"]["name"] == "nao_walking"
    assert_same_except(got, reference("nao_walking"), CHANGED_FOR_THE_RENAME)


def test_the_walking_circuit_is_the_push_circuit_written_out():
    spec = load_network("nao_walking")
    got, ref = form(spec), reference("nao_walking_push")
    assert_same_except(got, ref, CHANGED_FOR_ISSUE_20)
    assert got["programs"]["recovery"]["enabled"] is True
    assert ref["programs"]["recovery"]["enabled"] is True
    assert "descending" in got
    text = (networks_dir() / "nao_walking.toml").read_text()
    assert 'extends = "nao_walking_paper"' in text


def test_a_changed_key_is_the_only_one_left_out(tmp_path):
    """The comparison leaves out exactly the listed keys: one joint's value changed in
    a child of nao_walking fails it unless that key is listed."""
    child = write(tmp_path, '[network]\nextends = "nao_walking"\n'
                            '[joints.AnklePitch.left.parameters]\nPF = { alpha = 1.0 }\n')
    got, ref = form(load_network(child)), reference("nao_walking_push")
    with pytest.raises(AssertionError, match="LAnklePitch"):
        assert_same_except(got, ref, CHANGED_FOR_ISSUE_20)
    assert_same_except(got, ref, {**CHANGED_FOR_ISSUE_20,
                                  "joints.LAnklePitch.parameters.PF.alpha": "here"})


@pytest.mark.parametrize("name", SHIPPED)
def test_couplings_onto_one_cell_keep_their_order(name):
    """The RG input of a cell sums its couplings in file order: where a cell gets two
    (the knee's fast then slow input; the rolls' slow then fast), they come as before."""
    onto = {}
    for sj, sr, tj, tr, w, via in load_network(name).couplings:
        onto.setdefault((tj, tr), []).append(via)
    two = {k: v for k, v in onto.items() if len(v) > 1}
    if name in ("nao_walking_paper", "one_joint"):
        assert two == {}
        return
    knee = ["fast", "slow"]
    roll = ["slow", "fast"]
    expected = {(f"{s}KneePitch", "RG-E"): knee for s in "LR"}
    expected.update({(f"{s}{j}", "RG-E"): roll for s in "LR" for j in ("HipRoll",
                                                                      "AnkleRoll")})
    assert two == expected


def test_only_the_walking_circuit_says_every_scenario_runs_it():
    from mlmp_brian.scenarios import SCENARIOS, Scenario
    claims = [n for n in SHIPPED if "every scenario" in
              (networks_dir() / f"{n}.toml").read_text()]
    default = Scenario.__dataclass_fields__["network"].default
    assert claims == [default] == ["nao_walking"]
    assert {s.network for s in SCENARIOS.values()} == {default}


# ------------------------------------------------------------- the rules, on small files
HEAD = """[network]
name = "t"
[populations]
RG = "rowat_selverston"
PF = "pattern_formation"
MN = "motoneuron"
SN = "sensory"
JOINT = "joint"
"""

PAIR = """[joints.HipPitch]
mirror = true
table = "table1"
posture = -0.4
sensors.ES = { signal = "angle", kind = "extension" }
sensors.FS = { signal = "angle", kind = "flexion" }
[joints.KneePitch]
mirror = true
table = "table2"
sign = -1
posture = 0.7
nao = ["LKneePitch"]
right = { posture = 0.6 }
sensors.ES = { signal = "angle", kind = "extension" }
sensors.FS = { signal = "angle", kind = "flexion" }
sensors.AS = { signal = "angle:LHipPitch", alpha = -20.0, theta = -0.6 }
sensors.GB = { signal = "force_rear:left", alpha = 1.5, theta = 3.0 }
[coupling]
hip_to_knee = { source = "LHipPitch:RG-E", target = "LKneePitch:RG-E", weight = 1, mirror = true }
hips = { source = "LHipPitch:RG-E", target = "RHipPitch:RG-F", weight = 2 }
"""


def write(tmp_path, text, name="net.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_mirrored_table_declares_the_left_joint_and_its_mirror_image(tmp_path):
    spec = load_network(write(tmp_path, HEAD + PAIR))
    assert spec.joint_names == ["LHipPitch", "RHipPitch", "LKneePitch", "RKneePitch"]
    lk, rk = spec.joint("LKneePitch"), spec.joint("RKneePitch")
    assert (lk.side, rk.side, lk.label, rk.label) == ("left", "right", "LK-P", "RK-P")
    assert (lk.nao, rk.nao) == (["LKneePitch"], ["RKneePitch"])
    assert spec.joint("RHipPitch").nao == ["RHipPitch"]        # the default: its own name
    assert rk.sensors["AS"].signal == "angle:RHipPitch"
    assert rk.sensors["GB"].signal == "force_rear:right"
    assert lk.sensors["GB"].signal == "force_rear:left"
    assert (lk.sign, rk.sign, lk.posture, rk.posture) == (-1.0, -1.0, 0.7, 0.6)
    assert spec.raw["joints"]["RKneePitch"]["posture"] == 0.6   # raw: the expanded tables


def test_range_is_the_posture_plus_minus_one_rad_unless_given(tmp_path):
    spec = load_network(write(tmp_path, HEAD + PAIR))
    assert spec.joint("LHipPitch").range == (-1.4, 0.6)          # exactly the decimals
    assert spec.joint("RKneePitch").range == (-0.4, 1.6)         # from the right's posture
    given = PAIR.replace("posture = -0.4\n", "posture = -0.4\nrange = [-2.0, 1.0]\n")
    es = load_network(write(tmp_path, HEAD + given)).joint("RHipPitch").sensors["ES"]
    assert es.theta == -0.5                                      # the middle of the range


def test_named_couplings_mirror_merge_and_remove_by_name(tmp_path):
    base = load_network(write(tmp_path, HEAD + PAIR, "base.toml"))
    assert base.couplings == [("LHipPitch", "RG-E", "LKneePitch", "RG-E", 1.0, "fast"),
                              ("RHipPitch", "RG-E", "RKneePitch", "RG-E", 1.0, "fast"),
                              ("LHipPitch", "RG-E", "RHipPitch", "RG-F", 2.0, "fast")]
    child = write(tmp_path, '[network]\nextends = "base.toml"\n'
                            '[coupling.hip_to_knee]\nweight = 0.5\nvia = "slow"\n'
                            '[coupling.hips]\nremove = true\n'
                            '[coupling.new]\nsource = "RHipPitch:RG-F"\n'
                            'target = "LHipPitch:RG-E"\nweight = 3\n', "child.toml")
    assert load_network(child).couplings == [
        ("LHipPitch", "RG-E", "LKneePitch", "RG-E", 0.5, "slow"),
        ("RHipPitch", "RG-E", "RKneePitch", "RG-E", 0.5, "slow"),
        ("RHipPitch", "RG-F", "LHipPitch", "RG-E", 3.0, "fast")]


def test_a_child_overrides_one_side_and_may_remove_a_program(tmp_path):
    write(tmp_path, HEAD + PAIR + "[programs.p]\nthreshold = 5.0\n", "base.toml")
    assert set(load_network(tmp_path / "base.toml").programs) == {"p"}
    child = write(tmp_path, '[network]\nextends = "base.toml"\n'
                            '[joints.HipPitch.right]\nposture = -0.2\n'
                            '[joints.KneePitch.left.sensors]\nAS = { theta = -0.5 }\n'
                            '[programs.p]\nremove = true\n', "child.toml")
    spec = load_network(child)
    assert spec.joint("RHipPitch").posture == -0.2 and spec.joint("LHipPitch").posture == -0.4
    assert spec.joint("LKneePitch").sensors["AS"].theta == -0.5
    assert spec.joint("RKneePitch").sensors["AS"].theta == -0.6
    assert spec.programs == {} and "p" not in spec.raw["programs"]


@pytest.mark.parametrize("extra, key, words", [
    # an unknown key in a mirrored joint, at the key as written
    ("[joints.HipPitch.left]\nstiffness = 1\n", "joints.HipPitch.left.stiffness", "unknown"),
    ("[joints.KneePitch]\nstiffness = 1\n", "joints.KneePitch.stiffness", "unknown"),
    # a side that does not exist
    ("[joints.HipPitch.middle]\nposture = 0\n", "joints.HipPitch.middle", "unknown"),
    ("[joints.joint]\ntable = 'table1'\nright = { posture = 1 }\n", "joints.joint.right",
     "one joint"),
    # a side of a pair declared again by its own name
    ("[joints.RHipPitch]\ntable = 'table1'\n", "joints.RHipPitch", "[joints.HipPitch.right]"),
    ("[joints.LKnee]\nmirror = true\ntable = 'table1'\n", "joints.LKnee", "without its side"),
    # an unknown coupling to remove, a coupling without weight
    ("[coupling.hip_to_kne]\nremove = true\n", "coupling.hip_to_kne.remove", "hip_to_knee"),
    ("[coupling.x]\nsource = 'LHipPitch:RG-E'\ntarget = 'LKneePitch:RG-E'\n",
     "coupling.x.weight", "missing"),
    # unknown signals are errors at load time
    ("[joints.HipPitch.sensors]\nXX = { signal = 'torso_yaw', alpha = 1, theta = 0 }\n",
     "joints.LHipPitch.sensors.XX.signal", "torso_yaw"),
    ("[joints.HipPitch.sensors]\nXX = { signal = 'force', alpha = 1, theta = 0 }\n",
     "joints.LHipPitch.sensors.XX.signal", ":left"),
    ("[joints.HipPitch.sensors]\nXX = { signal = 'angle:LElbow', kind = 'extension' }\n",
     "joints.LHipPitch.sensors.XX.signal", "LElbow"),
    ("[programs.p]\nremove = true\n", "programs.p.remove", "no programs entry"),
    # the slope gate of a rise receptor the program does not have, a negative gate
    ("[programs.p]\nrise_max_slope = 4.0\n", "programs.p.rise_max_slope", "needs rise"),
    ("[programs.p]\nrise = 7.5\nrise_max_slope = -4.0\n", "programs.p.rise_max_slope", ""),
    ("[programs.p]\nrise_min_vertical = 3.0\n", "programs.p.rise_min_vertical", "needs rise"),
    ("[programs.p]\nrise = 7.5\nrise_min_vertical = 0\n", "programs.p.rise_min_vertical", ""),
    ("[programs.p]\nrise_min_level = 3.0\n", "programs.p.rise_min_level", "needs rise"),
    ("[programs.p]\nrise = 7.5\nrise_min_level = -1\n", "programs.p.rise_min_level", ""),
    # the return to walking: unknown keys, bad values, a load share no two feet can carry
    ("[programs.p]\nresume = { wait = 1.0 }\n", "programs.p.resume.wait", "unknown"),
    ("[programs.p]\nresume = 2.0\n", "programs.p.resume", "expected"),
    ("[programs.p]\nresume = { tilt = -3.0 }\n", "programs.p.resume.tilt", "> 0 deg"),
    ("[programs.p]\nresume = { hold = 'long' }\n", "programs.p.resume.hold", "number"),
    ("[programs.p]\nresume = { load = 0.7 }\n", "programs.p.resume.load", "<= 0.5"),
])
def test_bad_input_is_one_error_naming_file_and_key(tmp_path, extra, key, words):
    write(tmp_path, HEAD + PAIR, "base.toml")
    child = write(tmp_path, '[network]\nextends = "base.toml"\n' + extra, "child.toml")
    with pytest.raises(InputError) as err:
        load_network(child)
    assert err.value.source == str(child) and err.value.key == key, str(err.value)
    assert words is None or words in err.value.message


def test_a_program_resume_table_reads_with_its_defaults(tmp_path):
    write(tmp_path, HEAD + PAIR + "[programs.p]\nresume = { tilt = 6.0, blend = 2.5 }\n",
          "base.toml")
    assert load_network(tmp_path / "base.toml").programs["p"]["resume"] == {
        "after": 1.0, "tilt": 6.0, "rate": 90.0, "load": 0.2, "hold": 1.0, "blend": 2.5,
        "ramp": None}
    write(tmp_path, HEAD + PAIR + "[programs.p]\nthreshold = 5.0\n", "none.toml")
    assert load_network(tmp_path / "none.toml").programs["p"]["resume"] is None


def test_the_old_coupling_list_still_replaces_the_base_couplings(tmp_path):
    write(tmp_path, HEAD + PAIR, "base.toml")
    child = write(tmp_path, '[network]\nextends = "base.toml"\n[[coupling]]\n'
                            'source = "RHipPitch:RG-E"\ntarget = "LHipPitch:RG-F"\nweight = 1\n',
                  "child.toml")
    assert load_network(child).couplings == [("RHipPitch", "RG-E", "LHipPitch", "RG-F", 1.0,
                                              "fast")]


def test_network_check_resolved_prints_the_expanded_circuit(capsys):
    from mlmp_brian.cli import main
    assert main(["network", "check", "nao_walking", "--resolved"]) == 0
    data = json.loads(capsys.readouterr().out)
    spec = load_network("nao_walking")
    assert list(data["joints"]) == spec.joint_names
    assert [tuple(data["joints"][j.name]["range"]) for j in spec.joints] == \
        [j.range for j in spec.joints]
    assert len(data["coupling"]) == len(spec.couplings) == 20
    assert "extends" not in data["network"]


def test_the_examples_of_the_format_reference_load(tmp_path):
    """docs/network-file.md: every block that starts with ``# file: NAME`` is a file the
    loader accepts (later ones extend earlier ones), and says what the page says."""
    import re
    doc = Path(__file__).parent.parent / "docs" / "network-file.md"
    if not doc.exists():
        pytest.skip("docs/ not in this installation")
    blocks = re.findall(r"```toml\n# file: (\S+)\n(.*?)```", doc.read_text(), re.S)
    assert [name for name, _ in blocks] == ["legs.toml", "roll.toml", "child.toml",
                                            "program.toml", "descending.toml"]
    specs = {}
    for name, text in blocks:
        specs[name] = load_network(write(tmp_path, text, name))
    legs = specs["legs.toml"]
    assert legs.joint_names == ["LHipPitch", "RHipPitch", "LKneePitch", "RKneePitch"]
    assert legs.joint("LHipPitch").range == (-1.4, 0.6)
    assert legs.joint("RKneePitch").sensors["AS"].signal == "angle:RHipPitch"
    assert ("RHipPitch", "RG-E", "LHipPitch", "RG-F", 1.0, "fast") in legs.couplings
    assert len(legs.couplings) == 4
    roll = specs["roll.toml"]
    assert (roll.joint("RHipRoll").sign, roll.joint("RHipRoll").posture) == (1.0, -0.035)
    assert roll.joint("LKneePitch").sensors["AS"].theta == -0.5
    assert roll.joint("RKneePitch").sensors["AS"].theta == -0.6
    child = specs["child.toml"]
    assert child.couplings == [
        ("LHipPitch", "RG-E", "LKneePitch", "RG-E", 0.6, "slow"),
        ("RHipPitch", "RG-E", "RKneePitch", "RG-E", 0.6, "slow"),
        ("LHipPitch", "RG-E", "LHipRoll", "RG-E", -1.0, "fast"),
        ("RHipPitch", "RG-E", "RHipRoll", "RG-E", -1.0, "fast")]
    program = specs["program.toml"].programs["recovery"]
    assert program["enabled"] and program["rise"] == 7.5
    assert program["joints"]["RKneePitch"][3] == {"AS": {"theta": -5.0}}
    descending = specs["descending.toml"].descending
    assert descending["enabled"] and descending["speed"] == 0.08
    assert descending["estimate"] == {"time_constant": 0.5, "min_load": 20.0, "limit": 20.0}
    knee, hip = descending["controls"]["knee_theta"], descending["controls"]["hip_swing"]
    assert list(knee["slope"]["value"]) == [0.1, 0.0, -0.2] and knee["speed"] is None
    assert list(hip["speed"]["factor"]) == [0.7, 1.2]            # times the slope map's value
    assert specs["program.toml"].descending is None
