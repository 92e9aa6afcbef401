"""Terrain of segments (``--terrain``), the course scenario and the initial posture jitter."""
import math

import numpy as np
import pybullet as p
import pytest

from mlmp_brian.body import WALKING_POSTURE, NaoBody
from mlmp_brian.cli import main
from mlmp_brian.errors import InputError
from mlmp_brian.terrain import Terrain, parse_terrain
from mlmp_brian.world import jitter_posture

COURSE = "1.5:0,1.5:11,1:0,1.5:-8,2:0"


def test_course_profile_corners_slopes_and_continuity():
    t = parse_terrain(COURSE)
    assert t.segments == ((1.5, 0.0), (1.5, 11.0), (1.0, 0.0), (1.5, -8.0), (2.0, 0.0))
    c11, s11 = math.cos(math.radians(11)), math.sin(math.radians(11))
    c8, s8 = math.cos(math.radians(8)), math.sin(math.radians(8))
    assert np.allclose(t.starts, [0, 1.5, 1.5 + 1.5 * c11, 2.5 + 1.5 * c11,
                                  2.5 + 1.5 * c11 + 1.5 * c8])
    assert math.isclose(t.end_start, 2.5 + 1.5 * c11 + 1.5 * c8)
    assert np.allclose(t.vertices[:, 1], [0, 0, 1.5 * s11, 1.5 * s11, 1.5 * (s11 - s8),
                                          1.5 * (s11 - s8)])
    # continuous at every joint, and the slope between joints is the segment's
    eps = 1e-9
    for x in t.starts[1:]:
        assert abs(t.height_at(x - eps) - t.height_at(x + eps)) < 1e-8
    for k, (_, slope) in enumerate(t.segments):
        a, b = t.vertices[k, 0], t.vertices[k + 1, 0]
        x = np.linspace(a, b, 7)[1:-1]
        assert np.allclose(t.slope_at(x), slope)
        grad = np.gradient(t.height_at(x), x)
        assert np.allclose(np.degrees(np.arctan(grad)), slope)
    # the first slope continues behind the start, the last past the end
    assert t.slope_at(-5.0) == 0.0 and t.height_at(-5.0) == 0.0
    assert math.isclose(t.height_at(t.end_start + 30.0), 1.5 * (s11 - s8))
    assert t.as_list() == [[1.5, 0.0], [1.5, 11.0], [1.0, 0.0], [1.5, -8.0], [2.0, 0.0]]


@pytest.mark.parametrize("text", ["1.5", "a:b", "1.5:0,", "-1:0", "0:5", "nan:0", "1:inf",
                                  "1:0:2", ""])
def test_bad_terrain_text(text):
    with pytest.raises(InputError, match="--terrain"):
        parse_terrain(text)


def test_bad_segments_given_as_numbers():
    with pytest.raises(InputError, match="segment 2"):
        Terrain([(1.0, 0.0), (-2.0, 3.0)])
    with pytest.raises(InputError, match="terrain"):
        Terrain([])


def _cli(capsys, *args):
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("args, needle", [
    (["--terrain", "1.5"], "expected LENGTH:SLOPE"),
    (["--terrain", "a:b"], "expected LENGTH:SLOPE"),
    (["--terrain", "1:0,0:4"], "segment 2"),
    (["--terrain", "1:0,1:50"], "segment 2: slope of 50.0 deg"),
    (["--terrain", "1:0", "--slope", "3"], "not both"),
    (["--posture-jitter", "-0.1"], "--posture-jitter"),
])
def test_cli_terrain_errors_are_one_line_exit_2(capsys, tmp_path, args, needle):
    code, err = _cli(capsys, "walk", *args, "--duration", "0.1", "--out", str(tmp_path / "o"))
    assert code == 2 and len(err) == 1, err
    assert needle in err[0]
    if "--posture-jitter" not in args:
        assert "--terrain" in err[0]
    assert not (tmp_path / "o").exists()


def _polyline_distance(terrain, points):
    """Distance (m) of each x-z point (n, 2) from the profile (its corners, and 30 m
    more on either side)."""
    ends = np.array([terrain.vertices[0, 0] - 30.0, terrain.vertices[-1, 0] + 30.0])
    v = np.vstack([[ends[0], terrain.height_at(ends[0])], terrain.vertices,
                   [ends[1], terrain.height_at(ends[1])]])
    a, b = v[:-1], v[1:]
    u = b - a
    w = points[:, None, :] - a[None]
    s = np.clip(np.einsum("nkj,kj->nk", w, u) / np.einsum("kj,kj->k", u, u), 0, 1)
    return np.linalg.norm(w - s[..., None] * u[None], axis=2).min(axis=1)


def test_ground_boxes_follow_the_profile_without_steps_or_gaps():
    """A 2 mm sphere 1 cm above the profile, all along the course and across every joint:
    its distance to the boxes is its distance to the profile (sphere-box contacts are
    exact away from the edges; Bullet rounds the boxes' edges by its collision margin, so
    at a crest the ground lies up to 0.12 mm lower, measured)."""
    terrain = parse_terrain(COURSE)
    r = 0.002
    with NaoBody(terrain=COURSE) as body:
        kw = {"physicsClientId": body.client}
        probe = p.createMultiBody(0, p.createCollisionShape(p.GEOM_SPHERE, radius=r, **kw),
                                  basePosition=(0, 3, 1), **kw)
        xs = np.concatenate([np.linspace(-19.0, 27.0, 400)] +
                            [x + np.linspace(-0.01, 0.01, 41) for x in terrain.starts[1:]])
        centres = np.column_stack([xs, terrain.height_at(xs) + 0.01])
        got = []
        for x, z in centres:
            p.resetBasePositionAndOrientation(probe, (x, 3.0, z), (0, 0, 0, 1), **kw)
            got.append(min(c[8] for c in p.getClosestPoints(probe, body.ground_id, 1.0, **kw)))
        err = np.array(got) - (_polyline_distance(terrain, centres) - r)
        assert err.min() > -1e-6          # nothing sticks up: no step
        assert err.max() < 3e-4           # nothing opens: no gap
        flat = np.abs(xs[:, None] - terrain.starts[None, 1:]).min(axis=1) > 0.01
        assert np.abs(err[flat]).max() < 1e-6     # away from the joints: exact


def test_standing_on_an_11_deg_segment_neither_slides_nor_falls():
    with NaoBody(terrain="1.5:11,1.5:0") as body:
        assert body.slope_deg == 11.0
        feet0 = [body._robot.foot_pose(k)[0] for k in (0, 1)]
        for _ in range(100):
            body.step()
        s = body.sensors()
        feet1 = [body._robot.foot_pose(k)[0] for k in (0, 1)]
        assert not body.fell() and s.contact.all()
        assert max(np.linalg.norm(a - b) for a, b in zip(feet0, feet1)) < 1e-3
        # the soles carry the weight
        assert abs(s.fsr.sum() - body.total_mass() * 9.81) < 0.05 * body.total_mass() * 9.81
        assert body.ground_slope_deg(float(s.com[0])) == 11.0
        assert body.ground_slope_deg(2.0) == 0.0


def test_a_terrain_and_a_different_slope_are_refused():
    with pytest.raises(InputError, match="slope_deg"):
        NaoBody(slope_deg=3.0, terrain="1:0")
    with pytest.raises(InputError, match="terrain: segment 1"):
        NaoBody(terrain="1:70")


def test_course_scenario():
    from mlmp_brian.scenarios import get_scenario
    sc = get_scenario("course")
    assert sc.terrain == COURSE and sc.duration == 150.0
    assert sc.network == get_scenario("flat").network
    assert sc.slope_deg == 0.0 and not sc.pushes


def test_summary_and_recording_on_a_terrain(tmp_path):
    from mlmp_brian.experiments.walk import WalkOptions, run_walk
    from mlmp_brian.recording import load
    summary = run_walk(WalkOptions(terrain="1:4,1:0", duration=2.0), tmp_path)
    assert summary["terrain"] == [[1.0, 4.0], [1.0, 0.0]]
    assert summary["reached_end"] is False and summary["reached_end_at"] is None
    assert summary["slope_deg"] == 4.0 and summary["posture_jitter_rad"] == 0.005
    assert not summary["fell"]
    rec = load(tmp_path / "recording.npz")
    assert len(rec["true_slope_deg"]) == len(rec["t"]) > 100
    assert np.all(rec["true_slope_deg"] == 4.0)


def test_reached_end_counts_only_before_a_fall():
    from mlmp_brian.experiments.walk import reached_end_at
    terrain = parse_terrain("1:0,1:5")
    t = np.arange(0, 10, 0.01)
    com = np.zeros((len(t), 3))
    com[:, 0] = 0.2 * t                     # passes x = 1 at t = 5 s
    assert reached_end_at({"t": t, "com": com}, terrain, None) == pytest.approx(5.0)
    assert reached_end_at({"t": t, "com": com}, terrain, 6.0) == pytest.approx(5.0)
    assert reached_end_at({"t": t, "com": com}, terrain, 4.0) is None
    assert reached_end_at({"t": t, "com": com}, None, None) is None


def test_posture_jitter_differs_between_seeds_and_is_bounded():
    base = dict(WALKING_POSTURE)
    a, b, a2 = (jitter_posture(base, 0.005, s) for s in (0, 1, 0))
    assert a == a2 and a != b
    moved = {k for k in a if a[k] != base.get(k, 0.0)}
    legs = {s + j for s in "LR" for j in ("HipRoll", "HipPitch", "KneePitch", "AnklePitch",
                                          "AnkleRoll")} | {"LHipYawPitch"}
    assert moved == legs
    assert all(abs(a[k] - base.get(k, 0.0)) <= 0.005 for k in a)
    assert jitter_posture(base, 0.0, 3) == base


def test_body_starts_jittered_by_seed_and_exactly_without_jitter():
    def start(**kw):
        with NaoBody(**kw) as body:
            return body.targets, body.sensors().q
    t0, q0 = start(posture_jitter=0.005, seed=0)
    t1, q1 = start(posture_jitter=0.005, seed=1)
    tz, _ = start(posture_jitter=0.0, seed=1)
    tn, _ = start()
    assert np.array_equal(tz, tn)
    assert np.abs(t0 - t1).max() > 1e-4 and np.abs(q0 - q1).max() > 1e-4
    assert np.abs(t0 - tn).max() <= 0.005


def test_walk_options_posture_jitter_zero_turns_it_off():
    from mlmp_brian.cli import build_parser
    from mlmp_brian.commands.walk import options_from
    from mlmp_brian.experiments.walk import prepare
    args = build_parser().parse_args(["walk", "--posture-jitter", "0", "--duration", "1"])
    assert prepare(options_from(args))[2].posture_jitter == 0.0
    args = build_parser().parse_args(["walk", "--duration", "1"])
    assert prepare(options_from(args))[2].posture_jitter == 0.005


def test_sweep_walk_task_takes_terrain_keys():
    from mlmp_brian.tasks import WalkTask
    task = WalkTask()
    task.check_params({"scenario": "course"}, {"terrain": ["1:0,1:5"],
                                               "posture_jitter": [0.0, 0.01]}, "s.toml")
    with pytest.raises(InputError, match="base.terrain"):
        task.check_base({"scenario": "flat", "terrain": "1:x"}, "s.toml")
    with pytest.raises(InputError, match="not both"):
        task.check_params({"scenario": "flat", "slope": 3.0}, {"terrain": ["1:0"]}, "s.toml")
    opts = task.options({"scenario": "course", "posture_jitter": 0.0}, {"terrain": "1:0,1:5"}, 3)
    assert opts.terrain == "1:0,1:5" and opts.posture_jitter == 0.0 and opts.seed == 3
