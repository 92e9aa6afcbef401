"""What a walk's summary says about a push: upright, walking again, the gait phase."""
import numpy as np
import pytest

from mlmp_brian.experiments.walk_metrics import gait_phase, push_outcome

LANDINGS = [(1.0, 0), (1.3, 1), (2.0, 0), (2.3, 1), (3.0, 0)]


@pytest.mark.parametrize("t, phase", [(2.5, 0.5), (1.0, 0.0), (2.9, 0.9), (3.2, 0.2),
                                      (0.5, None)])
def test_gait_phase_is_the_fraction_of_the_stride_since_the_left_landing(t, phase):
    got = gait_phase(t, LANDINGS)
    assert got == pytest.approx(phase) if phase is not None else got is None


BOUNCES = [(1.0, 0), (1.3, 1), (2.0, 0), (2.1, 0), (2.3, 1), (2.35, 1), (3.0, 0), (3.05, 0)]


@pytest.mark.parametrize("t, phase", [(2.5, 0.5), (2.05, 0.05), (3.2, 0.2), (3.9, 0.9),
                                      (4.2, None)])
def test_a_bouncing_sole_lands_once_and_a_stopped_gait_has_no_phase(t, phase):
    """Two landings of one foot in a row (a bounce) are one, at the first: strides of
    0.05 s made phases of 5 in the 2026-12-22 ball sweep; past the stride before,
    with no later left landing, the phase is None, not a fraction over 1."""
    got = gait_phase(t, BOUNCES)
    assert got == pytest.approx(phase) if phase is not None else got is None


def _walk(speed_after, fall=None, duration=20.0):
    t = np.arange(0, duration, 0.01)
    x = np.where(t < 5.1, 0.05 * t, 0.05 * 5.1 + speed_after * (t - 5.1))
    rec = {"t": t, "com": np.column_stack([x, 0 * t, 0.3 + 0 * t])}
    facts = {"fall_time_s": fall, "simulated_s": duration, "landings": LANDINGS}
    return rec, facts




def test_a_walk_that_goes_on_is_walking_again():
    rec, facts = _walk(0.05)
    out = push_outcome(rec, facts, [(5.0, 5.1)])
    assert out["upright_5s_after_push"] and out["walking_again"]
    assert out["distance_after_push_m"] == pytest.approx(0.05 * (19.99 - 5.1), abs=1e-3)
    # the left landings end at 3.0 s, a stride (1 s) before the push: no phase to tell
    assert out["push_phase"] is None
    facts["landings"] = LANDINGS + [(3.5, 1), (4.0, 0), (4.5, 1), (5.5, 0)]
    assert push_outcome(rec, facts, [(5.0, 5.1)])["push_phase"] == pytest.approx(1.0 / 1.5)


def test_standing_still_is_upright_but_not_walking_again():
    rec, facts = _walk(0.0)
    out = push_outcome(rec, facts, [(5.0, 5.1)])
    assert out["upright_5s_after_push"] and not out["walking_again"]
    assert out["distance_after_push_m"] == pytest.approx(0.0, abs=1e-9)


def test_a_fall_within_10s_is_not_walking_again_even_after_0_3m():
    rec, facts = _walk(0.1, fall=12.0)         # 0.3 m by 8.1 s, then falls
    out = push_outcome(rec, facts, [(5.0, 5.1)])
    assert out["upright_5s_after_push"] and not out["walking_again"]
    assert out["distance_after_push_m"] == pytest.approx(0.1 * (12.0 - 5.1), abs=2e-3)
    rec, facts = _walk(0.1, duration=12.0)      # 0.3 m, but the run ends before 15.1 s
    assert not push_outcome(rec, facts, [(5.0, 5.1)])["walking_again"]
    rec, facts = _walk(0.1, fall=8.0)
    out = push_outcome(rec, facts, [(5.0, 5.1)])
    assert not out["upright_5s_after_push"] and not out["walking_again"]


@pytest.mark.parametrize("text, needle", [("0.5:6.8", "MASS:SPEED:TIME"), ("0:6.8:9", "mass > 0"),
                                          ("0.5:-1:9", "speed > 0"), ("0.5:6.8:-1", "time >= 0"),
                                          ("a:b:c", "numbers"), ("0.5:6.8:9:nan", "finite")])
def test_bad_balls_are_one_line(text, needle):
    from mlmp_brian.errors import InputError
    from mlmp_brian.perturbations import parse_ball
    with pytest.raises(InputError, match=needle) as err:
        parse_ball(text)
    assert err.value.key == "--ball"


def test_a_ball_is_thrown_and_reported(tmp_path):
    """The paper's disturbance: a 0.5 kg ball at 6.8 m/s (3.4 N s, as 34 N x 0.1 s) from
    behind hits the torso, and the summary says when and what it did."""
    from mlmp_brian.experiments.walk import WalkOptions, run_walk
    s = run_walk(WalkOptions(duration=3.0, balls=["0.5:6.8:2.5"], reflex=False, seed=0),
                 tmp_path)
    ball = s["ball"][0]
    assert ball["momentum_ns"] == pytest.approx(3.4) and ball["arrives_s"] == pytest.approx(
        2.5 + 0.4 / 6.8)
    # the ball passes on most of its momentum, not more than an elastic bounce would
    assert 0.5 * 3.4 < ball["impulse_ns"] <= 2 * 3.4
    assert {"upright_5s_after_push", "walking_again", "distance_after_push_m",
            "push_phase"} <= set(s)
    import numpy as np
    from mlmp_brian.recording import load
    rec = load(tmp_path / "recording.npz")
    hit = (rec["t"] > 2.55) & (rec["t"] < 2.65)
    quiet = (rec["t"] > 2.2) & (rec["t"] < 2.5)
    # the hit is a jolt the torso's accelerometer feels (forward, x)
    assert np.abs(rec["accel"][hit, 0]).max() > 3 * np.abs(rec["accel"][quiet, 0]).max()
