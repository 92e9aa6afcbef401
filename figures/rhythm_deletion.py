"""Rhythm deletion without phase resetting (paper Sect. 2.3, Rybak et al. 2006).

Claim: a supraspinal drive to the pattern-formation layer can silence the
motoneurons for a while; the RG neurons keep oscillating, and when the drive
ends the motor rhythm returns in its old phase (no resetting).

Two replicas of the one-joint oscillator in one build: replica 0 undisturbed,
replica 1 with a deletion window in which both of its PF cells get a large
threshold (theta_MLR = -side * DRIVE, i.e. theta + DRIVE for E and F), written
by a ``run_regularly`` operation from a ``TimedArray``.  Measured: the MN
peak-to-peak during the window (against the undisturbed run) and, after the
window, the shift of the RG and MN rhythm against the undisturbed replica as a
fraction of the period.
"""
import numpy as np

from . import common

NAME = "rhythm_deletion"
PULSE = (1.0, 1.08, 1.0)
DRIVE = 20.0


def _phase_shift(t, x, x_ref, t_from, period):
    """Mean offset (fraction of a period, in [-0.5, 0.5)) between the upward mean
    crossings of ``x`` and the nearest ones of ``x_ref`` after ``t_from``."""
    m = t >= t_from
    level = np.mean(x_ref[m])
    a = common.crossing_times(t[m], x[m], level)
    b = common.crossing_times(t[m], x_ref[m], level)
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    d = np.array([(ta - b[np.argmin(np.abs(b - ta))]) / period for ta in a])
    d = (d + 0.5) % 1.0 - 0.5
    return float(np.mean(d))


def compute(duration=24.0, window=(8.0, 14.0), record_dt=0.005):
    from brian2 import TimedArray, second
    from mlmp_brian.network import build, load_network
    from mlmp_brian.simulate import antiphase_pulses, run_network
    common.setup()
    cpg = build(load_network("one_joint"), replicas=2)
    pf = cpg.groups["PF"]
    dt = float(cpg.spec.dt / second)
    steps = int(np.ceil(duration / dt)) + 1
    tt = np.arange(steps) * dt
    pf.namespace["deletion"] = TimedArray(
        np.where((tt >= window[0]) & (tt < window[1]), DRIVE, 0.0), dt=dt * second)
    # only replica 1 (neurons 2, 3) is disturbed
    pf.run_regularly("theta_MLR = -side * deletion(t) * int(i >= 2)", dt=pf.clock.dt,
                     when="start", name="cpg_pf_deletion")
    out = run_network(cpg, duration, antiphase_pulses(*PULSE),
                      record=[("RG", "V"), ("PF", "PF"), ("MN", "MN"), ("JOINT", "angle")],
                      record_dt=record_dt)
    t = out["t"]
    rg, mn = out["RG.V"], out["MN.MN"]
    period = common.period(t, rg[:, 0], 3.0)
    settle = window[1] + 2 * period
    inside = (t >= window[0] + 0.5) & (t < window[1])
    before = (t >= 3.0) & (t < window[0])
    summary = {
        "window_s": list(window), "drive": DRIVE, "rg_period_s": period,
        "mn_ptp_before": float(np.ptp(mn[before, 2])),
        "mn_ptp_window": float(np.ptp(mn[inside, 2])),
        "mn_ptp_window_undisturbed": float(np.ptp(mn[inside, 0])),
        "rg_ptp_window": float(np.ptp(rg[inside, 2])),
        "rg_phase_shift_periods": _phase_shift(t, rg[:, 2], rg[:, 0], window[1], period),
        "rg_phase_shift_in_window_periods": _phase_shift(
            t[inside], rg[inside, 2], rg[inside, 0], window[0] + 0.5, period),
        "mn_phase_shift_periods": _phase_shift(t, mn[:, 2] - mn[:, 3], mn[:, 0] - mn[:, 1],
                                               settle, period),
        "mn_max_difference_after": float(np.max(np.abs(mn[t >= settle, 2] -
                                                       mn[t >= settle, 0]))),
    }
    return {"t": t, "RG": rg, "PF": out["PF.PF"], "MN": mn, "angle": out["JOINT.angle"],
            "summary": summary}


def draw(data, out_dir):
    plt = common.pyplot()
    t, s = data["t"], data["summary"]
    fig, axes = plt.subplots(4, 1, figsize=(11, 7.5), sharex=True)
    for ax, layer in zip(axes, ("RG", "PF", "MN")):
        ax.plot(t, data[layer][:, 2], color=common.COLOR_E, lw=1, label="E")
        ax.plot(t, data[layer][:, 3], color=common.COLOR_F, lw=1, label="F")
        ax.plot(t, data[layer][:, 0], color="k", lw=0.6, ls=":", label="E, undisturbed")
        ax.set_ylabel(layer)
    axes[3].plot(t, data["angle"][:, 1], color="k", lw=1, label="deleted")
    axes[3].plot(t, data["angle"][:, 0], color="0.6", lw=0.8, ls="--", label="undisturbed")
    axes[3].set_ylabel("angle (rad)")
    axes[3].set_xlabel("t (s)")
    for ax in axes:
        ax.axvspan(*s["window_s"], color="0.9")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[3].legend(fontsize=7, loc="upper right")
    fig.suptitle("Rhythm deletion without phase resetting: RG phase shift "
                 f"{s['rg_phase_shift_periods']:+.3f}, MN phase shift "
                 f"{s['mn_phase_shift_periods']:+.3f} periods after the window", fontsize=10)
    fig.tight_layout()
    header = ["t", "RG_E", "RG_F", "PF_E", "PF_F", "MN_E", "MN_F", "angle",
              "RG_E_ref", "MN_E_ref", "angle_ref"]
    table = np.column_stack([t, data["RG"][:, 2], data["RG"][:, 3], data["PF"][:, 2],
                             data["PF"][:, 3], data["MN"][:, 2], data["MN"][:, 3],
                             data["angle"][:, 1], data["RG"][:, 0], data["MN"][:, 0],
                             data["angle"][:, 0]])
    files = common.write_outputs(out_dir, NAME, fig, s, {"drive": DRIVE, "pulse": PULSE},
                                 csv=(header, table))
    plt.close(fig)
    return files


def main(out_dir, quick=False):
    data = compute(duration=18.0 if quick else 24.0,
                   window=(6.0, 10.0) if quick else (8.0, 14.0),
                   record_dt=0.01 if quick else 0.005)
    return draw(data, out_dir)
