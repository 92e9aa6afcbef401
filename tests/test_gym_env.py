"""The Gymnasium environment (mlmp_brian.gym) and the stepped closed loop under it."""
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import mlmp_brian.gym  # noqa: E402  (registers mlmp/NaoWalk-v0)
from mlmp_brian.errors import InputError  # noqa: E402
from mlmp_brian.gym.env import NaoWalkEnv  # noqa: E402


def _episode(env, seed, actions=None, n=None):
    """Observations, rewards and the last step's flags of one episode."""
    obs, _ = env.reset(seed=seed)
    if actions is not None:
        env.action_space.seed(actions)
    out, rewards = [obs], []
    while True:
        a = env.action_space.sample() if actions is not None else env.unwrapped.default_action
        obs, r, terminated, truncated, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if terminated or truncated or (n is not None and len(rewards) >= n):
            return np.array(out), np.array(rewards), terminated, truncated, info


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env
    env = gymnasium.make("mlmp/NaoWalk-v0", max_duration=1.0, render_mode="rgb_array")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # its advice on normalised/infinite Box bounds
            check_env(env.unwrapped)
    finally:
        env.close()


def test_the_same_seed_gives_the_same_trajectory_and_another_seed_another():
    env = NaoWalkEnv(max_duration=1.0)
    try:
        a = _episode(env, 3, actions=7)
        b = _episode(env, 3, actions=7)
        c = _episode(env, 4, actions=7)
    finally:
        env.close()
    assert a[0].shape[1] == env.observation_space.shape[0] and len(a[0]) > 2
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[2:4] == b[2:4] and (a[2] or a[3])      # ended the same way (fall or 1 s)
    assert not np.array_equal(a[0][:3], c[0][:3])


def test_the_default_action_walks_the_circuit_exactly():
    """The constant policy of the file's values is the bare loop with its descending
    controller off: the same recording bit for bit."""
    from mlmp_brian.closed_loop import ClosedLoop
    env = NaoWalkEnv(max_duration=1.5)
    try:
        _episode(env, 0)
        rec_env = {k: v.copy() for k, v in env.unwrapped.recording().items()}
        loop = ClosedLoop(env.spec_network, env.loop_config(0))
        try:
            loop.run()
            rec = loop.recorder.arrays()
            assert set(rec) == set(rec_env)
            for k in rec:
                assert np.array_equal(rec[k], rec_env[k]), k
        finally:
            loop.close()
    finally:
        env.close()


def test_a_fall_terminates_the_episode():
    env = NaoWalkEnv(max_duration=5.0, reflex=False, pushes=["100:0.2:0.5"], fall_penalty=10.0)
    try:
        obs, rewards, terminated, truncated, info = _episode(env, 0)
        assert terminated and not truncated
        assert info["fell"] and info["fall_time_s"] < 3.0
        assert rewards[-1] < -5.0 and np.all(rewards[:-1] > -5.0)   # the penalty once
        with pytest.raises(RuntimeError, match="reset"):
            env.step(env.action_space.sample())
    finally:
        env.close()


def test_a_10s_random_action_episode_runs_headless():
    """Random descending controls topple the robot within a second or two; with
    ``terminate_on_fall=False`` the episode still runs its whole 10 s."""
    env = gymnasium.make("mlmp/NaoWalk-v0", max_duration=10.0, terminate_on_fall=False)
    try:
        obs, rewards, terminated, truncated, info = _episode(env, 1, actions=1)
        assert truncated and not terminated and "failure" not in info
        assert info["time_s"] == pytest.approx(10.0) and len(rewards) == 100
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
        rec = env.unwrapped.recording()
        assert len(rec["t"]) == 1000
    finally:
        env.close()


def test_actions_reach_the_network_and_are_clipped():
    env = NaoWalkEnv(max_duration=1.0, controls=[("*AnklePitch.PF.theta_MLR", -0.5, 0.5),
                                                 ("*HipPitch.RG.sigma_s", 10.0, 20.0)])
    try:
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([0.25, 99.0]))
        assert np.allclose(info["action"], [0.25, 20.0])
        g = env.unwrapped.loop.cpg.groups
        j = env.unwrapped.spec_network.joint_names
        pf = g["PF"].variables["theta_MLR"].get_value()
        rg = g["RG"].variables["sigma_s"].get_value()
        for side in "LR":
            k = j.index(f"{side}AnklePitch")
            assert np.allclose(pf[2 * k:2 * k + 2], 0.25)
            k = j.index(f"{side}HipPitch")
            assert np.allclose(rg[2 * k:2 * k + 2], 20.0)
        k = j.index("LKneePitch")
        assert np.allclose(rg[2 * k:2 * k + 2], 17.5)        # not controlled
        with pytest.raises(InputError, match="shape"):
            env.step(np.zeros(3))
    finally:
        env.close()


def test_render_gives_an_rgb_frame():
    env = NaoWalkEnv(max_duration=1.0, render_mode="rgb_array", camera_size=(64, 48))
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    finally:
        env.close()


@pytest.mark.parametrize("kwargs, key", [
    ({"controls": [("*Elbow.PF.alpha_MLR", 0, 1)]}, "Elbow"),
    ({"controls": [("*HipPitch.PF.tau", 0, 1)]}, "tau"),
    ({"controls": [("*HipPitch.PF.alpha_MLR", 1, 0)]}, "low < high"),
    ({"controls": [("*HipPitch.RG.tau_m", 0, 1)]}, "dimensionless"),
    ({"decision_interval": 0.015}, "multiple"),
    ({"max_duration": -1.0}, "max_duration"),
    ({"reward": "joy"}, "joy"),
    ({"render_mode": "human"}, "render"),
    ({"walkspeed": 3}, "walkspeed"),
    ({"slope": float("nan")}, "slope"),
])
def test_bad_options_are_one_clear_error(kwargs, key):
    with pytest.raises(InputError, match=key):
        NaoWalkEnv(**kwargs)


def test_unknown_reset_options_are_errors():
    env = NaoWalkEnv(max_duration=1.0)
    try:
        with pytest.raises(InputError, match="reset options.*gravity"):
            env.reset(seed=0, options={"gravity": 3})
        obs, _ = env.reset(seed=0, options={"slope": 4.0})
        assert env.unwrapped.loop.config.slope_deg == 4.0 and obs.shape == (91,)
    finally:
        env.close()


def test_the_stepped_run_stops_on_a_failure_and_keeps_the_recording():
    from mlmp_brian.closed_loop import ClosedLoop, LoopConfig
    from mlmp_brian.loop.stepper import SteppedRun
    from mlmp_brian.network import load_network
    loop = ClosedLoop(load_network("nao_walking"), LoopConfig(duration=2.0, inject_nan_at=0.255))
    try:
        run = SteppedRun(loop, 10)
        assert run.start()
        steps = 0
        while run.advance():
            steps += 1
        assert run.finished and run.failure is not None and "non-finite" in run.failure.reason
        assert steps == 2 and 25 <= loop.recorder.n <= 27
        with pytest.raises(RuntimeError):
            run.advance()
    finally:
        loop.close()


def test_the_observation_table_in_the_docs_matches_the_code():
    """docs/gym.md lists every observation index of the walking circuit."""
    import re
    from pathlib import Path
    from mlmp_brian.gym.observations import observation_names
    from mlmp_brian.network import load_network
    doc = Path(__file__).resolve().parents[1] / "docs" / "gym.md"
    if not doc.exists():
        pytest.skip("docs not in this tree")
    rows = re.findall(r"^\| (\d+) \| `([^`]+)` \|", doc.read_text(encoding="utf-8"), re.M)
    names = observation_names(load_network("nao_walking").joint_names)
    assert [(int(i), n) for i, n in rows] == list(enumerate(names))


def test_the_pages_example_runs(capsys):
    """docs/gym.md's first example, as written (a 10 s episode of the default controls)."""
    import re
    from pathlib import Path
    doc = Path(__file__).resolve().parents[1] / "docs" / "gym.md"
    block = re.findall(r"```python\n(.*?)```", doc.read_text(encoding="utf-8"), re.S)[0]
    ns = {}
    exec(compile(block, str(doc), "exec"), ns)
    assert ns["info"]["time_s"] == pytest.approx(10.0) and not ns["info"]["fell"]
    distance, fell = capsys.readouterr().out.split()
    assert float(distance) > 0.2 and fell == "False"


def test_the_learning_example_runs_a_short_search(tmp_path):
    """docs/examples/learn_descending_policy.py with 2 generations of 3 candidates of
    1 s episodes: its log and its learning curve."""
    import importlib.util
    import json
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "docs" / "examples" / "learn_descending_policy.py"
    spec = importlib.util.spec_from_file_location("learn_descending_policy", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        module.main(["--out", str(tmp_path), "--generations", "2", "--popsize", "3",
                     "--episode", "1", "--train-seeds", "0", "--test-seeds", "1"])
    log = json.loads((tmp_path / "learning.json").read_text())
    assert [g["generation"] for g in log["generations"]] == [1, 2]
    assert all(len(g["fitness"]) == 3 for g in log["generations"])
    assert len(log["best_params"]) == 20 and log["default_on_test"]["distance_m"][0] > 0
    assert (tmp_path / "learning_curve.png").stat().st_size > 10_000
    result = module.main(["--out", str(tmp_path), "--evaluate", "3-4"])
    assert result["seeds"] == [3, 4] and len(result["best"]["distance_m"]) == 2
    assert json.loads((tmp_path / "evaluation.json").read_text())["default"] == result["default"]
