"""The Python API as docs/python-api.md shows it: its code blocks run, in order, and
what they return is what the page says."""
import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "python-api.md"


def test_the_pages_code_runs(tmp_path, monkeypatch, capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    ns = {}
    for block in blocks:
        exec(compile(block, str(DOC), "exec"), ns)
    w, frame = ns["w"], ns["frame"]
    assert w.summary["simulated_s"] == pytest.approx(4.0) and w.summary["seed"] == 0
    assert (tmp_path / "gait.png").stat().st_size > 10_000
    assert frame.shape[0] == 400 and frame.index.name == "t"
    assert np.array_equal(frame["q:LHipPitch"].to_numpy(),
                          w.recording["q"][:, list(w.recording["body_joint_names"]).index(
                              "LHipPitch")])
    assert ns["w2"].summary["settings"] == {"LKneePitch.PF.alpha": "0.05",
                                            "RKneePitch.PF.alpha": "0.05"}
    assert ns["w2"].summary["distance_m"] != w.summary["distance_m"]
    assert "unknown joint 'KneePitch'" in capsys.readouterr().out
    assert ns["failure"] is None and ns["to_frame"](ns["rec"]).shape[0] == 200


def test_every_plot_is_a_figure_and_writes_nothing(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    import mlmp_brian
    from mlmp_brian.errors import InputError
    from mlmp_brian.walk_result import PLOTS
    monkeypatch.chdir(tmp_path)
    w = mlmp_brian.walk("long", duration=4.0, seed=0, progress=False)
    for name in PLOTS:
        assert isinstance(w.plot(name), Figure), name
    assert "poincare" in w.summary
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match="unknown plot"):
        w.plot("joy")
    with pytest.raises(InputError, match="walkspeed"):
        mlmp_brian.walk("flat", walkspeed=2)


def test_a_walk_with_out_writes_what_the_cli_writes(tmp_path):
    import json

    import mlmp_brian
    w = mlmp_brian.walk("flat", duration=1.0, seed=2, out=tmp_path / "w", progress=False)
    names = {p.name for p in (tmp_path / "w").iterdir()}
    assert {"summary.json", "recording.npz", "joints.png", "gait.png"} <= names
    on_disk = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert on_disk["distance_m"] == pytest.approx(w.summary["distance_m"])
