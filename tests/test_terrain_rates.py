"""Issue 20's claims as rates over seeds: one circuit on flat ground, slopes, the course
and at target speeds (slow: ``pytest -m slow tests/test_terrain_rates.py``).

Every claim is a count over seeds 10-14, which the circuit's searches never walked
(its tune file walks seeds 0-1, the speed map's sweep seeds 0-2); the issue's "9 of
10" becomes "4 of 5" here, its "20 of 20" "5 of 5".  The measured rates over 10 and 20
seeds, from the sweeps of record, are in docs/circuits/nao_walking.md.
"""
import json

import pytest

from mlmp_brian.cli import main

SEEDS = (10, 11, 12, 13, 14)
pytestmark = pytest.mark.slow


def _walks(tmp_path, *args, name="run"):
    out = []
    for k in SEEDS:
        d = tmp_path / f"{name}-{k}"
        assert main(["walk", "--out", str(d), "--seed", str(k), *args]) == 0, (name, k)
        out.append(json.loads((d / "summary.json").read_text()))
    return out


def _up(runs):
    return [s for s in runs if not s["fell"]]


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    return _walks(tmp_path_factory.mktemp("flat"), "--duration", "60", name="flat")


def test_flat_60s_no_fall(flat):
    assert len(_up(flat)) == 5, [s["fall_time_s"] for s in flat]


def test_flat_60s_speed_steps_and_drift(flat):
    """0.09-0.13 m/s, steps of 6 cm or more, lateral drift under 10 % of the distance."""
    up = _up(flat)
    assert sum(0.09 <= s["mean_speed_mps"] <= 0.13 for s in up) >= 4, \
        [s["mean_speed_mps"] for s in up]
    assert sum(s["step_length_m"] >= 0.06 for s in up) >= 4, [s["step_length_m"] for s in up]
    assert sum(abs(s["lateral_drift_m"]) < 0.1 * s["distance_m"] for s in up) >= 4


@pytest.mark.parametrize("scenario", ["uphill", "downhill"])
def test_slopes_60s(tmp_path, scenario):
    """Up 11 deg and down 8 deg: no fall and >= 0.05 m/s along the slope."""
    runs = _walks(tmp_path, "--scenario", scenario, name=scenario)
    assert sum(not s["fell"] and s["mean_speed_mps"] >= 0.05 for s in runs) >= 4, \
        [(s["fall_time_s"], round(s["mean_speed_mps"], 3)) for s in runs]
    assert all(abs(s["descending"]["mean_estimated_slope_deg"] - s["slope_deg"]) < 3.0
               for s in _up(runs))


def test_the_course(tmp_path):
    """The course's end within 150 s without a fall."""
    runs = _walks(tmp_path, "--scenario", "course", name="course")
    assert sum(bool(s["reached_end"]) and not s["fell"] for s in runs) >= 4, \
        [(s["reached_end_at"], s["fall_time_s"]) for s in runs]


@pytest.mark.parametrize("target", [0.05, 0.08, 0.11])
def test_target_speed_within_15_percent(tmp_path, target):
    runs = _walks(tmp_path, "--duration", "60", "--speed", str(target), name=f"v{target}")
    assert sum(not s["fell"] and abs(s["mean_speed_mps"] - target) <= 0.15 * target
               for s in runs) >= 4, [(s["fall_time_s"], s["mean_speed_mps"]) for s in runs]


def test_long_250s_poincare(tmp_path):
    """250 s on flat ground on three seeds: at least two without a fall, each with a
    stable return map of the torso's inclination (slope in (-1, 1))."""
    runs = []
    for k in SEEDS[:3]:
        d = tmp_path / f"long-{k}"
        assert main(["walk", "--scenario", "long", "--seed", str(k), "--out", str(d)]) == 0
        runs.append(json.loads((d / "summary.json").read_text()))
    up = _up(runs)
    assert len(up) >= 2, [s["fall_time_s"] for s in runs]
    assert all(-1.0 < s["poincare"]["map_slope"] < 1.0 for s in up)
