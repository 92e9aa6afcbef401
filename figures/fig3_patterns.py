"""Paper Fig. 3: the six intrinsic patterns of the Rowat–Selverston cell.

Claim (Sect. 2.2): with different values of sigma_s, sigma_f and i_inj one cell
shows quiescence (Q), almost an oscillator (A), endogenous oscillation (O),
plateau (P), depolarisation (D) and hyperpolarisation (H).

Q, A, O and P use the authors' parameter table (reference/mlmp_parameters.md:
tau_m = 0.1 s, tau_s = 2 s, A_f = 5, E_s = 0) and a 80 ms current pulse at
t = 1 s times the pattern's factor.  D and H are the oscillator cell under a
sustained depolarising or hyperpolarising step of i_inj (t = 4 to 8 s): the
rhythm stops in a depolarised or hyperpolarised steady state and resumes after
the step.  All six cells are one vectorised Brian2 run (RG -> RG synapses off).
"""
import numpy as np

from . import common

NAME = "fig3_patterns"
PULSE = (1.0, 1.08)
STEP = (4.0, 8.0)
#: label -> (sigma_f, sigma_s, pulse amplitude, step amplitude)
PATTERNS = {
    "Q": (0.5, 0.5, 5.0, 0.0),
    "A": (0.9, 5.0, 1.0, 0.0),
    "O": (1.5, 10.0, 1.0, 0.0),
    "P": (5.0, 0.1, 1.0, 0.0),
    "D": (1.5, 10.0, 1.0, 30.0),
    "H": (1.5, 10.0, 1.0, -30.0),
}
TITLES = {"Q": "quiescent", "A": "almost an oscillator", "O": "oscillator",
          "P": "plateau", "D": "depolarisation", "H": "hyperpolarisation"}


def compute(duration=12.0, record_dt=0.002):
    """Simulate the six cells; return traces and the measured character of each."""
    from mlmp_brian.simulate import Pulse, run_network
    common.setup()
    labels = list(PATTERNS)
    n = len(labels)
    cpg = common.single_cells(n)
    sf = np.array([PATTERNS[k][0] for k in labels])
    ss = np.array([PATTERNS[k][1] for k in labels])
    cpg.set_parameter("RG", "sigma_f", np.repeat(sf, 2))
    cpg.set_parameter("RG", "sigma_s", np.repeat(ss, 2))
    # channel r drives the E cell of replica r; F cells (unused) share channel n
    channels = np.full(2 * n, n)
    channels[0::2] = np.arange(n)
    pulses = []
    for r, k in enumerate(labels):
        _, _, amp, step = PATTERNS[k]
        pulses.append(Pulse(*PULSE, amp, r))
        if step:
            pulses.append(Pulse(*STEP, step, r))
    out = run_network(cpg, duration, pulses, record=[("RG", "V"), ("RG", "q")],
                      record_dt=record_dt, channels=channels)
    t = out["t"]
    V = out["RG.V"][:, 0::2]
    q = out["RG.q"][:, 0::2]
    measures = {}
    for r, k in enumerate(labels):
        v = V[:, r]
        late = t > duration - 3.0
        during = (t > STEP[0] + 2.0) & (t < STEP[1])
        after_pulse = t > PULSE[1]
        d = np.diff(np.sign(np.diff(v[after_pulse])))
        measures[k] = {
            "late_peak_to_peak": float(np.ptp(v[late])),
            "final_V": float(v[-1]),
            "max_after_pulse": float(np.max(v[after_pulse])),
            "extrema_after_pulse": int(np.count_nonzero(d)),
            "period_s": common.period(t, v, 3.0) if k == "O" else None,
            "step_mean_V": float(np.mean(v[during])) if PATTERNS[k][3] else None,
            "step_peak_to_peak": float(np.ptp(v[during])) if PATTERNS[k][3] else None,
        }
    return {"t": t, "V": V, "q": q, "labels": labels, "measures": measures,
            "parameters": {k: dict(zip(("sigma_f", "sigma_s", "pulse", "step"), v))
                           for k, v in PATTERNS.items()}}


def draw(data, out_dir):
    plt = common.pyplot()
    t, V = data["t"], data["V"]
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for ax, (r, k) in zip(axes.ravel(), enumerate(data["labels"])):
        ax.plot(t, V[:, r], color="k", lw=1)
        ax.axvspan(*PULSE, color="0.8")
        if PATTERNS[k][3]:
            ax.axvspan(*STEP, color="tab:orange" if PATTERNS[k][3] > 0 else "tab:cyan",
                       alpha=0.2)
        sf, ss, amp, step = PATTERNS[k]
        ax.set_title(f"{k}: {TITLES[k]} (σf={sf}, σs={ss}"
                     + (f", step {step:+g})" if step else ")"), fontsize=9)
        ax.set_ylabel("V")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Fig. 3: six intrinsic patterns of the Rowat–Selverston cell")
    fig.tight_layout()
    header = ["t"] + [f"V_{k}" for k in data["labels"]]
    files = common.write_outputs(out_dir, NAME, fig, data["measures"], data["parameters"],
                                 csv=(header, np.column_stack([t, V])))
    plt.close(fig)
    return files


def main(out_dir, quick=False):
    data = compute(duration=10.0 if quick else 12.0, record_dt=0.005 if quick else 0.002)
    return draw(data, out_dir)
