"""A second RG model from its own equation file runs in the unchanged circuit."""
import re

import numpy as np

from mlmp_brian import engine
from mlmp_brian.network import build, load_network
from mlmp_brian.resources import networks_dir
from mlmp_brian.simulate import antiphase_pulses, run_network


def matsuoka_network(tmp_path):
    text = (networks_dir() / "one_joint.toml").read_text()
    text = text.replace('RG = "rowat_selverston"', 'RG = "matsuoka"')
    # the Rowat-Selverston values of the file do not belong to the Matsuoka model
    text = re.sub(r"\[parameters\.RG\].*?(?=\n\[)", "", text, flags=re.S)
    path = tmp_path / "matsuoka_joint.toml"
    path.write_text(text)
    return path


def test_matsuoka_half_centre_drives_the_joint(tmp_path):
    engine.configure()
    spec = load_network(matsuoka_network(tmp_path))
    assert spec.models["RG"].name == "matsuoka"
    out = run_network(build(spec), 20.0, antiphase_pulses(1.0, 1.08, 1.0),
                      record=[("RG", "y"), ("JOINT", "angle")], record_dt=0.01)
    t, y, angle = out["t"], out["RG.y"], out["JOINT.angle"][:, 0]
    late = t > 10
    # a sustained rhythm of the joint, driven through the same PF, MN, SN layers
    assert np.ptp(angle[late]) > 0.01
    # the two cells alternate: firing rates anticorrelated
    assert np.corrcoef(y[late, 0], y[late, 1])[0, 1] < -0.5


def test_matsuoka_cell_alone_does_not_oscillate(tmp_path):
    """Without the mutual inhibition of Table 1 a Matsuoka cell settles (the paper's
    point: it needs a partner), unlike the Rowat-Selverston oscillator."""
    engine.configure()
    spec = load_network(matsuoka_network(tmp_path))
    cpg = build(spec)
    cpg.synapses[("RG", "RG")].w = 0.0
    out = run_network(cpg, 20.0, antiphase_pulses(1.0, 1.08, 1.0), record=[("RG", "y")],
                      record_dt=0.01)
    late = out["t"] > 10
    assert np.ptp(out["RG.y"][late], axis=0).max() < 1e-3
