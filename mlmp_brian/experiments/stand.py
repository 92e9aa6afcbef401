"""The stand experiment: hold the walking posture and measure how the body stands.

:func:`simulate` runs it (optionally with pushes and a video), :func:`plot`
draws its time series, :func:`run` does both and writes the folder that
``mlmp stand`` writes: ``summary.json`` (total mass, fell, CoM drift, mean
vertical foot force against the weight, provenance), ``stand.png`` and, with a
video, ``stand.mp4`` and ``stand_snapshot.png``.
"""
import math

import numpy as np

from mlmp_brian.errors import InputError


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
        summary = _summary(body, series, first.com, fell_at, slope)
        if cam is not None:
            cam.write_video(video_dir / "stand.mp4", fps=1.0 / (frame_every * body.control_dt))
            cam.snapshot(video_dir / "stand_snapshot.png")
        return summary, series


def _summary(body, series, com0, fell_at, slope):
    """The stand's measures from its series (see :func:`simulate`); ``com0`` the first CoM (m)."""
    from mlmp_brian.body import GRAVITY

    com = series[:, 1:4]
    weight = body.total_mass() * GRAVITY
    # the FSRs measure the force along the sole normal: weight * cos(slope) when standing
    vertical = series[:, 4:6].sum(axis=1) / math.cos(math.radians(slope))
    return {
        "total_mass_kg": body.total_mass(),
        "weight_n": weight,
        "fell": fell_at is not None,
        "fell_at_s": fell_at,
        "com_drift_m": float(np.max(np.linalg.norm(com - com0, axis=1))),
        "com_final_displacement_m": (com[-1] - com0).tolist(),
        "mean_vertical_foot_force_n": float(vertical.mean()),
        "foot_force_over_weight": float(vertical.mean() / weight),
        "duration_s": body.time,
        "physics_dt_s": body.physics_dt,
        "control_dt_s": body.control_dt,
    }


def plot(series, path, title):
    """Draw the stand's CoM displacement, foot forces and torso angles against time.

    Parameters
    ----------
    series : ndarray, shape (ticks, 8)
        As :func:`simulate` returns it.
    path : Path
        The PNG file to write (atomically).
    title : str
    """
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


def run(out, duration=10.0, slope=0.0, friction=1.0, pushes=(), video=False):
    """Run the stand experiment and write its folder.

    Parameters
    ----------
    out : str or Path
        Output folder (made if missing).
    duration : float
        Simulated time (s).
    slope, friction : float
        Ground slope (deg) and sole-ground friction coefficient.
    pushes : sequence of tuple
        ``(force N, duration s, start s, direction deg)`` for each push.
    video : bool
        Also write ``stand.mp4`` and ``stand_snapshot.png``.

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    from mlmp_brian.provenance import output_folder, provenance, write_json

    pushes = [tuple(push) for push in pushes]
    out = output_folder(out)
    summary, series = simulate(duration, slope, friction, pushes,
                               video_dir=out if video else None)
    plot(series, out / "stand.png", f"NAO walking posture, slope {slope} deg, friction {friction}")
    parameters = {"duration_s": duration, "slope_deg": slope, "friction": friction,
                  "pushes": pushes, "video": bool(video)}
    summary.update(provenance(seed=None, parameters=parameters))
    write_json(out / "summary.json", summary)
    return summary
