"""``mlmp stand``: hold the walking posture and check that the body stands.

Writes ``DIR/summary.json`` (total mass, fell, CoM drift, mean vertical foot
force against the weight, provenance), ``DIR/stand.png`` (CoM, foot forces and
torso angles against time) and, with ``--video``, ``DIR/stand.mp4`` and a
snapshot ``DIR/stand_snapshot.png``.
"""
import math

from mlmp_brian.errors import InputError


def register(subparsers):
    parser = subparsers.add_parser(
        "stand", help="hold NAO's walking posture in PyBullet and report how it stands",
        description="Hold the walking posture (hip pitch -0.4, knee 0.7, ankle pitch -0.35 rad) "
                    "and write DIR/summary.json and a plot.")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--slope", type=float, default=0.0,
                        help="ground slope (deg, positive uphill along the heading)")
    parser.add_argument("--friction", type=float, default=1.0, help="sole-ground friction")
    parser.add_argument("--push", action="append", default=[], metavar="N:DURATION:TIME[:DIR]",
                        help="a push of N newtons for DURATION s starting at TIME s, from "
                             "direction DIR deg (0 from behind, 180 from the front, 90 towards "
                             "the left); may be repeated")
    parser.add_argument("--video", action="store_true", help="also write an MP4 and a snapshot")
    parser.set_defaults(func=run)


def parse_push(text):
    """``"N:DURATION:TIME[:DIRECTION]"`` -> (force N, duration s, start s, direction deg)."""
    parts = text.split(":")
    if len(parts) not in (3, 4):
        raise InputError(f"expected N:DURATION:TIME[:DIRECTION], got {text!r}", key="--push")
    try:
        values = [float(x) for x in parts]
    except ValueError:
        raise InputError(f"expected numbers in N:DURATION:TIME[:DIRECTION], got {text!r}",
                         key="--push") from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"push values must be finite, got {text!r}", key="--push")
    if len(values) == 3:
        values.append(0.0)
    return tuple(values)


def simulate(duration, slope=0.0, friction=1.0, pushes=(), video_dir=None, frame_every=4):
    """Hold the walking posture for ``duration`` s; return the summary and time series.

    Parameters
    ----------
    duration : float
        Simulated time (s).
    slope, friction : float
        Ground slope (deg) and friction coefficient.
    pushes : sequence of tuple
        ``(force N, duration s, start s, direction deg)`` for each push.
    video_dir : Path, optional
        If given, write ``stand.mp4`` (one frame every ``frame_every`` control
        ticks) and ``stand_snapshot.png`` there.

    Returns
    -------
    summary : dict
    series : ndarray, shape (ticks, 8)
        time (s), CoM x y z (m), left and right FSR sums (N), torso roll and pitch (rad).
    """
    import numpy as np

    from mlmp_brian.body import NaoBody

    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 s, got {duration}", key="--duration")
    with NaoBody(slope_deg=slope, friction=friction) as body:
        for push in pushes:
            body.add_push(*push)
        cam = None
        if video_dir is not None:
            from mlmp_brian.camera import FollowCamera
            cam = FollowCamera(body)
        n = int(round(duration / body.control_dt))
        first = body.sensors()
        rows = []
        fell_at = None
        for k in range(n):
            body.step()
            s = body.sensors()
            rows.append(np.concatenate([[s.time], s.com, s.fsr.sum(axis=1), s.torso_rpy[:2]]))
            if cam is not None and k % frame_every == 0:
                cam.capture()
            if fell_at is None and body.fell():
                fell_at = s.time
        series = np.array(rows)
        com = series[:, 1:4]
        weight = body.total_mass() * 9.81
        # the FSRs measure the force along the sole normal: weight * cos(slope) when standing
        vertical = series[:, 4:6].sum(axis=1) / math.cos(math.radians(slope))
        summary = {
            "total_mass_kg": body.total_mass(),
            "weight_n": weight,
            "fell": fell_at is not None,
            "fell_at_s": fell_at,
            "com_drift_m": float(np.max(np.linalg.norm(com - first.com, axis=1))),
            "com_final_displacement_m": (com[-1] - first.com).tolist(),
            "mean_vertical_foot_force_n": float(vertical.mean()),
            "foot_force_over_weight": float(vertical.mean() / weight),
            "duration_s": body.time,
            "physics_dt_s": body.physics_dt,
            "control_dt_s": body.control_dt,
        }
        if cam is not None:
            cam.write_video(video_dir / "stand.mp4", fps=1.0 / (frame_every * body.control_dt))
            cam.snapshot(video_dir / "stand_snapshot.png")
        return summary, series


def plot(series, path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mlmp_brian.provenance import atomic_path

    t = series[:, 0]
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for k, name in enumerate("xyz"):
        axes[0].plot(t, (series[:, 1 + k] - series[0, 1 + k]) * 1000, label=f"CoM {name}")
    axes[0].set_ylabel("CoM displacement (mm)")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].plot(t, series[:, 4], label="left foot")
    axes[1].plot(t, series[:, 5], label="right foot")
    axes[1].plot(t, series[:, 4] + series[:, 5], label="sum")
    axes[1].set_ylabel("FSR force (N)")
    axes[1].legend(loc="best", fontsize=8)
    axes[2].plot(t, series[:, 6], label="roll")
    axes[2].plot(t, series[:, 7], label="pitch")
    axes[2].set_ylabel("torso angle (rad)")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


def run(args):
    from mlmp_brian.provenance import dumps_line, output_folder, provenance, write_json

    pushes = [parse_push(x) for x in args.push]
    out = output_folder(args.out)
    summary, series = simulate(args.duration, args.slope, args.friction, pushes,
                               video_dir=out if args.video else None)
    plot(series, out / "stand.png",
         f"NAO walking posture, slope {args.slope} deg, friction {args.friction}")
    parameters = {"duration_s": args.duration, "slope_deg": args.slope,
                  "friction": args.friction, "pushes": pushes, "video": bool(args.video)}
    summary.update(provenance(seed=None, parameters=parameters))
    write_json(out / "summary.json", summary)
    print(dumps_line({k: summary[k] for k in ("total_mass_kg", "fell", "com_drift_m",
                                              "mean_vertical_foot_force_n", "weight_n")}))
    return 0
