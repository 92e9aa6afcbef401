"""Plots of a closed-loop walk (PNG written atomically, or a Figure for a notebook).

Each function takes the recording (dict of arrays, :mod:`mlmp_brian.recording`)
and a path: it writes the PNG there, or with ``path=None`` returns the
:class:`matplotlib.figure.Figure` (a notebook shows it).  None uses pyplot, so
none changes the user's matplotlib backend or opens a window.
"""
import numpy as np

from mlmp_brian.provenance import atomic_path


class _Figures:
    """What the plots need of pyplot (``figure``, ``subplots``), without pyplot's
    global state: figures are plain :class:`~matplotlib.figure.Figure` objects."""

    @staticmethod
    def figure(figsize=None):
        from matplotlib.figure import Figure
        return Figure(figsize=figsize)

    @staticmethod
    def subplots(nrows=1, ncols=1, figsize=None, **kwargs):
        fig = _Figures.figure(figsize)
        return fig, fig.subplots(nrows, ncols, **kwargs)


def _plt():
    return _Figures


def _save(fig, path):
    """Write ``fig`` as a PNG to ``path`` and return the path; ``path`` None: return ``fig``."""
    fig.tight_layout()
    if path is None:
        return fig
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return path


def _names(rec, key):
    return [str(x) for x in rec[key]]


def joint_angles(rec, path, title=""):
    """Commanded (dashed) and measured joint angles of every driven NAO joint."""
    plt = _plt()
    t = rec["t"]
    names = _names(rec, "target_names")
    body = _names(rec, "body_joint_names")
    groups = [("ShoulderPitch",), ("HipPitch",), ("HipRoll", "AnkleRoll"), ("KneePitch",),
              ("AnklePitch",)]
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 10), sharex=True)
    for ax, g in zip(axes, groups):
        for k, n in enumerate(names):
            if any(n.endswith(x) for x in g):
                line, = ax.plot(t, rec["q"][:, body.index(n)], lw=0.8, label=n)
                ax.plot(t, rec["target"][:, k], "--", lw=0.6, color=line.get_color())
        ax.set_ylabel("rad")
        ax.legend(loc="upper right", fontsize=7, ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or "joint angles (solid measured, dashed target)")
    return _save(fig, path)


def neurons(rec, path, title=""):
    """RG membrane potentials, PF and MN outputs of every joint (E solid, F dashed)."""
    plt = _plt()
    t = rec["t"]
    joints = _names(rec, "cpg_joint_names")
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    for ax, key, label in zip(axes, ("RG_V", "PF", "MN"), ("RG V", "PF", "MN")):
        if key not in rec:
            continue
        x = rec[key]
        for k, n in enumerate(joints):
            if not n.startswith("L"):
                continue
            line, = ax.plot(t, x[:, 2 * k], lw=0.7, label=n)
            ax.plot(t, x[:, 2 * k + 1], "--", lw=0.6, color=line.get_color())
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or "left-side neurons (E solid, F dashed)")
    return _save(fig, path)


def torso(rec, path, title=""):
    """Torso roll and pitch, gyro and forward specific force."""
    plt = _plt()
    t = rec["t"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(t, rec["torso_rpy"][:, 0], label="roll")
    axes[0].plot(t, rec["torso_rpy"][:, 1], label="pitch")
    axes[0].set_ylabel("torso angle (rad)")
    axes[0].legend(fontsize=8)
    for k, n in enumerate("xyz"):
        axes[1].plot(t, rec["gyro"][:, k], lw=0.7, label=f"gyro {n}")
    axes[1].set_ylabel("rad/s")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, rec["accel"][:, 0], lw=0.7, label="accel x (forward)")
    axes[2].plot(t, rec["accel"][:, 1], lw=0.7, label="accel y (left)")
    axes[2].set_ylabel("m/s^2")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(fontsize=8)
    fig.suptitle(title or "torso")
    return _save(fig, path)


def gait(rec, path, landings=(), resets=(), title=""):
    """Foot forces and contacts, CoM path seen from above, landings and phase resets."""
    plt = _plt()
    t = rec["t"]
    fig = plt.figure(figsize=(9, 8))
    a1 = fig.add_subplot(3, 1, 1)
    a1.plot(t, rec["fsr"][:, 0].sum(axis=1), lw=0.7, label="left foot")
    a1.plot(t, rec["fsr"][:, 1].sum(axis=1), lw=0.7, label="right foot")
    for tl, foot in landings:
        a1.axvline(tl, color="C0" if foot == 0 else "C1", lw=0.4, alpha=0.5)
    for tr, foot in resets:
        a1.plot(tr, 0, "v", color="k", ms=4)
    a1.set_ylabel("FSR force (N)")
    a1.set_xlabel("time (s)  (lines: landings, triangles: phase resets)")
    a1.legend(fontsize=8)
    a2 = fig.add_subplot(3, 1, 2)
    a2.plot(t, rec["com"][:, 0] - rec["com"][0, 0], label="CoM x (forward)")
    a2.plot(t, rec["com"][:, 1] - rec["com"][0, 1], label="CoM y (left)")
    a2.set_ylabel("m")
    a2.set_xlabel("time (s)")
    a2.legend(fontsize=8)
    a3 = fig.add_subplot(3, 1, 3)
    a3.plot(rec["com"][:, 0], rec["com"][:, 1], lw=0.7)
    a3.set_xlabel("CoM x (m)")
    a3.set_ylabel("CoM y (m)")
    a3.set_aspect("equal", adjustable="datalim")
    fig.suptitle(title or "gait")
    return _save(fig, path)


def poincare(rec, fp, path, title=""):
    """Figs. 10-11: phase diagram of torso inclination, return map and cobweb."""
    plt = _plt()
    from mlmp_brian.analysis.poincare import smooth
    t = rec["t"]
    dt = float(t[1] - t[0])
    th = smooth(rec["torso_rpy"][:, 1], dt, 0.08)
    v = np.gradient(th, dt)
    r = np.asarray(fp["r"])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5))
    axes[0].plot(th, v, lw=0.3)
    axes[0].plot(r, np.zeros_like(r), ".", ms=3, color="C3", label="section (velocity 0)")
    axes[0].set_xlabel("torso inclination (rad)")
    axes[0].set_ylabel("inclination velocity (rad/s)")
    axes[0].legend(fontsize=8)
    if len(r) > 1:
        lo, hi = float(r.min()), float(r.max())
        pad = 0.1 * (hi - lo + 1e-6)
        grid = np.array([lo - pad, hi + pad])
        axes[1].plot(r[:-1], r[1:], ".", ms=3)
        axes[1].plot(grid, grid, "k-", lw=0.6, label="diagonal")
        if fp.get("map_slope") is not None:
            axes[1].plot(grid, fp["map_slope"] * grid + fp["intercept"], "C3-", lw=0.8,
                         label=f"fit, slope {fp['map_slope']:.2f}")
        if fp.get("r_star") is not None:
            axes[1].plot(fp["r_star"], fp["r_star"], "o", color="C3",
                         label=f"r* = {fp['r_star']:.3f} rad")
        axes[1].set_xlabel("r_n (rad)")
        axes[1].set_ylabel("r_n+1 (rad)")
        axes[1].legend(fontsize=8)
        # cobweb of the first returns
        n = min(len(r) - 1, 12)
        xs, ys = [r[0]], [r[0]]
        for k in range(n):
            xs += [r[k], r[k + 1]]
            ys += [r[k + 1], r[k + 1]]
        axes[2].plot(grid, grid, "k-", lw=0.6)
        axes[2].plot(xs, ys, "C0-", lw=0.8)
        if fp.get("map_slope") is not None:
            axes[2].plot(grid, fp["map_slope"] * grid + fp["intercept"], "C3-", lw=0.8)
        axes[2].set_xlabel("r_n (rad)")
        axes[2].set_ylabel("r_n+1 (rad)")
        axes[2].set_title(f"cobweb, first {n} returns", fontsize=9)
    fig.suptitle(title or "Poincaré analysis of torso inclination")
    return _save(fig, path)


def pattern_switch(rec, switch_time, path, title=""):
    """Fig. 12: each joint's pattern space (sigma_s, sigma_f) and, in time, its RG
    trace and the pattern its PF layer passes on (PF_E - PF_F: a program that acts
    through the PF shape, theta_MLR's extensor/flexor domination, shows there)."""
    plt = _plt()
    t = rec["t"]
    joints = _names(rec, "cpg_joint_names")
    fig = plt.figure(figsize=(12, 9))
    n = len(joints)
    for k, name in enumerate(joints):
        ax = fig.add_subplot(n // 2, 4, 2 * k + 1)
        sf, ss = rec["RG_sigma_f"][:, 2 * k], rec["RG_sigma_s"][:, 2 * k]
        ax.plot(ss, sf, "o-", ms=3)
        ax.set_xlim(0, 20)
        ax.set_ylim(0, 20)
        ax.set_title(f"{name}: sigma_s, sigma_f", fontsize=7)
        ax.tick_params(labelsize=6)
        ax2 = fig.add_subplot(n // 2, 4, 2 * k + 2)
        ax2.plot(t, rec["RG_V"][:, 2 * k], lw=0.6, label="E")
        ax2.plot(t, rec["RG_V"][:, 2 * k + 1], lw=0.6, label="F")
        if "PF" in rec:
            ax3 = ax2.twinx()
            ax3.plot(t, rec["PF"][:, 2 * k] - rec["PF"][:, 2 * k + 1], color="k", lw=0.8)
            ax3.set_ylim(-1.05, 1.05)
            ax3.tick_params(labelsize=6)
        if switch_time is not None:
            ax2.axvline(switch_time, color="k", lw=0.6)
        ax2.set_title(f"{name}: RG V (E, F); PF E-F (black, right)", fontsize=7)
        ax2.tick_params(labelsize=6)
    fig.suptitle(title or "motor program switch (Fig. 12)")
    return _save(fig, path)


def phase_reset_comparison(runs, path, push, title=""):
    """Fig. 8: CoM forward position and torso pitch, with and without phase resetting."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for label, rec in runs.items():
        t = rec["t"]
        axes[0].plot(t, rec["com"][:, 0] - rec["com"][0, 0], label=label)
        axes[1].plot(t, rec["torso_rpy"][:, 1], label=label, lw=0.8)
    for ax in axes:
        for f, d, s, _ in push:
            ax.axvspan(s, s + d, color="0.85")
    axes[0].set_ylabel("CoM x (m)")
    axes[1].set_ylabel("torso pitch (rad)")
    axes[1].set_xlabel("time (s)  (grey: push)")
    axes[0].legend(fontsize=8)
    fig.suptitle(title or "phase resetting against a push held for a step (Fig. 8)")
    return _save(fig, path)


def descending(rec, path, true_slope_deg, title=""):
    """The descending controller: its slope estimate against the true slope, and the
    controls it set (one panel each).

    ``true_slope_deg``: the ground's slope under the robot per recorded tick (deg, an
    array, or a number for a plane) -- the simulator's truth, drawn for comparison
    only; the controller never reads it."""
    plt = _plt()
    t = rec["t"]
    names = _names(rec, "descending_control_names")
    keys = _names(rec, "descending_control_keys")
    fig, axes = plt.subplots(1 + len(names), 1, figsize=(9, 2.2 * (1 + len(names))),
                             sharex=True, squeeze=False)
    axes = axes[:, 0]
    truth = np.broadcast_to(np.asarray(true_slope_deg, dtype=float), t.shape)
    axes[0].plot(t, truth, "k--", lw=1.0, label="true slope (simulator)")
    axes[0].plot(t, rec["descending_slope_deg"][:, 0], lw=1.0, label="estimated slope")
    axes[0].set_ylabel("deg")
    axes[0].legend(loc="upper right", fontsize=7)
    for k, (ax, name, key) in enumerate(zip(axes[1:], names, keys)):
        ax.plot(t, rec["descending_controls"][:, k], lw=1.0)
        ax.set_ylabel(name)
        ax.set_title(key, fontsize=8, loc="left")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or "descending controller")
    return _save(fig, path)
