"""Each figure's claim checked in numbers (quick sizes), and every script runs."""
import json

import numpy as np
import pytest

from mlmp_brian.errors import InputError
from mlmp_brian.figures import REGISTRY, load


def test_fig5_energy_orders_the_four_behaviours():
    f5 = load("fig5")
    data = f5.compute(n=12, duration=12.0)
    counts = data["summary"]["counts"]
    assert all(counts[c] > 0 for c in f5.CLASSES), counts
    e = [data["summary"]["mean_energy"][c] for c in f5.CLASSES]
    assert e[0] < e[1] < e[2] < e[3], dict(zip(f5.CLASSES, e))
    cls, ss, sf = data["classes"], data["sigma_s"], data["sigma_f"]
    # far from the boundaries the classes follow the linear analysis
    assert cls[(ss < 0.5) & (sf > 3)].tolist() == [0] * int(np.sum((ss < 0.5) & (sf > 3)))
    assert np.all(cls[(ss > 4) & (sf > 2) & (sf < 4)] == 3)
    assert np.all(cls[sf < 0.3] == 1)


def test_fig6_theta_mlr_lengthens_extensor_or_flexor_activity():
    data = load("fig6").compute(duration=12.0, t_from=4.0, record_dt=0.005)
    res = {(r["theta_MLR"], r["feedback"]): r for r in data["results"]}
    for fb in (True, False):
        ref, ext, flx = res[(0.0, fb)], res[(0.5, fb)], res[(-0.5, fb)]
        assert ext["duty_E"] > ref["duty_E"] + 0.01 and ext["duty_F"] < ref["duty_F"] - 0.01
        assert flx["duty_F"] > ref["duty_F"] + 0.01 and flx["duty_E"] < ref["duty_E"] - 0.01
        assert ext["mean_angle"] > ref["mean_angle"] > flx["mean_angle"]
        # the PF layer shapes the pattern, not the rhythm
        assert ext["rg_period_s"] == pytest.approx(ref["rg_period_s"], rel=0.01)


def test_rhythm_deletion_keeps_the_rg_phase():
    data = load("rhythm_deletion").compute(duration=18.0, window=(6.0, 10.0))
    s = data["summary"]
    assert s["mn_ptp_window"] < 0.05 * s["mn_ptp_window_undisturbed"]   # MN silent
    assert s["rg_ptp_window"] > 5.0                                     # RG still oscillates
    assert abs(s["rg_phase_shift_periods"]) < 0.03
    assert abs(s["mn_phase_shift_periods"]) < 0.03                      # motor rhythm back


def test_fig3_six_patterns():
    m = load("fig3").compute(duration=10.0, record_dt=0.005)["measures"]
    assert m["O"]["late_peak_to_peak"] > 5 and m["O"]["period_s"] > 0
    assert m["A"]["extrema_after_pulse"] > 4 and m["A"]["late_peak_to_peak"] < 0.05
    assert m["Q"]["extrema_after_pulse"] <= 2 and abs(m["Q"]["final_V"]) < 0.01
    assert m["P"]["final_V"] > 2 and m["P"]["late_peak_to_peak"] < 0.05
    assert m["D"]["step_mean_V"] > 1 and m["H"]["step_mean_V"] < -1


def test_fig4_centre_and_slope():
    s = load("fig4").compute(n_inputs=401)["summary"]
    # extensor cell: half activation at theta - theta_MLR; slope alpha alpha_MLR / 4
    assert np.allclose(s["half_activation_input"], [-v for v in s["theta_MLR"]], atol=0.06)
    assert np.allclose(s["max_slope"], [s["alpha"] * a / 4 for a in s["alpha_MLR"]], rtol=0.02)


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_figure_script_writes_its_files(name, tmp_path):
    files = load(name).main(tmp_path, quick=True)
    for key in ("png", "json", "data"):
        assert files[key].is_file() and files[key].stat().st_size > 0
    assert files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    meta = json.loads(files["json"].read_text())
    assert meta["figure"] and meta["provenance"]["versions"]["brian2"]


def test_unknown_figure_is_an_input_error():
    with pytest.raises(InputError):
        load("fig99")
    from mlmp_brian.cli import main
    assert main(["figure", "fig99", "--out", "unused"]) == 2


def test_the_survival_envelope_stops_at_the_first_fall_of_a_phase():
    """The largest impulse survived at a phase counts only the impulses up to the first
    one that fell (a larger one surviving by luck does not raise it); at every phase it
    is the smallest over the phases."""
    import pandas as pd
    mod = load("survival")
    assert mod.envelope([3.0, 1.0, 2.0, 4.0], [False, True, True, True]) == 2.0
    assert mod.envelope([1.0, 2.0], [False, True]) == 0.0
    assert mod.envelope([1.0, 2.0], [True, True]) == 2.0
    t = pd.DataFrame({"push.direction": [0] * 4 + [90] * 2, "reflex": [True] * 6,
                      "push.time": [9.0, 9.0, 9.2, 9.2, 9.0, 9.2],
                      "impulse_ns": [1.0, 2.0, 1.0, 2.0, 1.0, 1.0],
                      "upright": [True, True, True, False, False, True],
                      "walking_again": [0.0] * 6, "push_phase": [0.1, 0.1, 0.3, 0.3, 0.1, 0.3],
                      "total_mass_kg": [5.0] * 6})
    s = mod.summarize({"table": t, "sweep": "x", "runs": 6, "done": 6, "failed": 0})
    behind, left = s["rows"]
    assert behind["from"] == "behind" and behind["per_push_time_ns"] == [2.0, 1.0]
    assert behind["at_every_phase_ns"] == 1.0 and behind["at_every_phase_ns_per_kg"] == 0.2
    assert left["at_every_phase_ns"] == 0.0 and s["push_phases"] == [0.1, 0.3]
