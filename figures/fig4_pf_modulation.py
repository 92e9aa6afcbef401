"""Paper Fig. 4: the activation function of a pattern-formation neuron under the
descending (MLR) controls.

Claim (Sect. 2.3, eq. 9): theta_MLR moves the centre of the sigmoid (panel a,
black line theta_MLR = 0) and alpha_MLR changes its slope (panel b, black line
alpha_MLR = 1).  The curves are read from the PF equation file itself: the PF
layer of a replicated one-joint build is given inputs I_rg and its ``PF``
subexpression is evaluated (extensor cells, side = +1, for which
theta_MLR > 0 lowers the threshold; the flexor curve is its mirror).
"""
import numpy as np

from . import common

NAME = "fig4_pf_modulation"
THETA_MLR = (-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0)
ALPHA_MLR = (0.25, 0.5, 1.0, 2.0, 4.0)


def _curves(values, name, inputs):
    from brian2 import BrianLogger
    from mlmp_brian.network import build, load_network
    BrianLogger.suppress_name("unused_brian_object")   # evaluated, never run
    n = len(values)
    cpg = build(load_network("one_joint"), replicas=n * len(inputs))
    pf = cpg.groups["PF"]
    # neuron 2 (r) is the extensor cell of replica r: replica = (value, input) pair
    v = np.repeat(np.asarray(values, float), len(inputs))
    x = np.tile(np.asarray(inputs, float), n)
    pf.__setattr__(name, np.repeat(v, 2))
    pf.I_rg = np.repeat(x, 2) * pf.n_in[:]     # so that the averaged input I equals x
    pf.I_sn = 0.0
    out = np.asarray(pf.PF[:])[0::2].reshape(n, len(inputs))
    return out, float(pf.alpha[0]), float(pf.theta[0])


def compute(n_inputs=201):
    common.setup()
    inputs = np.linspace(-10.0, 10.0, n_inputs)
    a, alpha, theta = _curves(THETA_MLR, "theta_MLR", inputs)
    b, _, _ = _curves(ALPHA_MLR, "alpha_MLR", inputs)
    # measured half-activation input and maximal slope of every curve
    centre_a = [float(np.interp(0.5, c, inputs)) for c in a]
    slope_b = [float(np.max(np.gradient(c, inputs))) for c in b]
    summary = {"alpha": alpha, "theta": theta,
               "theta_MLR": list(THETA_MLR), "half_activation_input": centre_a,
               "alpha_MLR": list(ALPHA_MLR), "max_slope": slope_b}
    return {"inputs": inputs, "theta_curves": a, "alpha_curves": b, "summary": summary}


def draw(data, out_dir):
    plt = common.pyplot()
    x = data["inputs"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for v, c in zip(THETA_MLR, data["theta_curves"]):
        ax1.plot(x, c, color="k" if v == 0 else None, lw=2 if v == 0 else 1,
                 label=f"θ_MLR={v:+g}")
    for v, c in zip(ALPHA_MLR, data["alpha_curves"]):
        ax2.plot(x, c, color="k" if v == 1 else None, lw=2 if v == 1 else 1,
                 label=f"α_MLR={v:g}")
    ax1.set_title("(a) centre: θ_MLR (extensor cell)")
    ax2.set_title("(b) slope: α_MLR")
    for ax in (ax1, ax2):
        ax.set_xlabel("input I")
        ax.set_ylabel("PF")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 4: PF activation under the descending control (eq. 9)")
    fig.tight_layout()
    header = ["I"] + [f"theta_MLR={v:g}" for v in THETA_MLR] + [f"alpha_MLR={v:g}"
                                                                  for v in ALPHA_MLR]
    table = np.column_stack([x, data["theta_curves"].T, data["alpha_curves"].T])
    files = common.write_outputs(out_dir, NAME, fig, data["summary"],
                                 {"theta_MLR": THETA_MLR, "alpha_MLR": ALPHA_MLR},
                                 csv=(header, table))
    plt.close(fig)
    return files


def main(out_dir, quick=False):
    return draw(compute(n_inputs=81 if quick else 201), out_dir)
