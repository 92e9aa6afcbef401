"""Paper Fig. 6: extensor- and flexor-dominated rhythm, with and without
sensory feedback.

Claim (Sect. 3.2): the descending control theta_MLR = +0.5 makes the motion
extensor-dominated and theta_MLR = -0.5 flexor-dominated, with and without the
feedback of the sensory neurons (ES, FS -> MN, Table 1), while the RG rhythm is
unchanged.

One vectorised build holds six replicas of the one-joint oscillator
(sigma_s = 4.6, sigma_f = 1.5): theta_MLR in {0, +0.5, -0.5}, each with the
ES/FS -> MN weights of Table 1 (-0.4) and with them set to zero.  Activity is
measured as the duty cycle of each motoneuron: the fraction of time it is above
the midpoint of its own range in the theta_MLR = 0 run of the same feedback
condition.  E blue, F red.
"""
import numpy as np

from . import common

NAME = "fig6_domination"
THETAS = (0.0, 0.5, -0.5)
FEEDBACK = (True, False)
PULSE = (1.0, 1.08, 1.0)


def compute(duration=20.0, t_from=5.0, record_dt=0.005):
    from mlmp_brian.network import build, load_network
    from mlmp_brian.simulate import antiphase_pulses, run_network
    common.setup()
    cases = [(th, fb) for fb in FEEDBACK for th in THETAS]
    cpg = build(load_network("one_joint"), replicas=len(cases))
    cpg.set_parameter("PF", "theta_MLR", np.repeat([th for th, _ in cases], 2))
    sn_mn = cpg.synapses[("SN", "MN")]
    replica = np.asarray(sn_mn.j[:]) // 2          # one joint: MN 2r, 2r+1 -> replica r
    no_fb = np.array([not fb for _, fb in cases])
    sn_mn.w = np.where(no_fb[replica], 0.0, np.asarray(sn_mn.w[:]))
    out = run_network(cpg, duration, antiphase_pulses(*PULSE),
                      record=[("RG", "V"), ("PF", "PF"), ("MN", "MN"), ("JOINT", "angle")],
                      record_dt=record_dt)
    t = out["t"]
    mn = out["MN.MN"]
    results = []
    for r, (th, fb) in enumerate(cases):
        ref = cases.index((0.0, fb))
        m = t >= t_from
        row = {"theta_MLR": th, "feedback": fb}
        for side, col in (("E", 0), ("F", 1)):
            ref_trace = mn[m, 2 * ref + col]
            level = 0.5 * (ref_trace.min() + ref_trace.max())
            row[f"duty_{side}"] = common.duty_cycle(t, mn[:, 2 * r + col], level, t_from)
        row["rg_period_s"] = common.period(t, out["RG.V"][:, 2 * r], t_from)
        row["mean_angle"] = float(np.mean(out["JOINT.angle"][m, r]))
        results.append(row)
    return {"t": t, "RG": out["RG.V"], "PF": out["PF.PF"], "MN": mn,
            "angle": out["JOINT.angle"], "cases": cases, "results": results}


def draw(data, out_dir):
    plt = common.pyplot()
    t = data["t"]
    shown = [c for c in data["cases"] if c[0] != 0.0]
    fig, axes = plt.subplots(3, len(shown), figsize=(13, 6.5), sharex=True)
    window = (t >= t[-1] - 6.0)
    for col, case in enumerate(shown):
        r = data["cases"].index(case)
        res = data["results"][r]
        for row, layer in enumerate(("RG", "PF", "MN")):
            ax = axes[row, col]
            ax.plot(t[window], data[layer][window, 2 * r], color=common.COLOR_E, lw=1)
            ax.plot(t[window], data[layer][window, 2 * r + 1], color=common.COLOR_F, lw=1)
            if col == 0:
                ax.set_ylabel(layer)
        th, fb = case
        axes[0, col].set_title(f"θ_MLR={th:+g}, {'with' if fb else 'without'} SN\n"
                               f"MN duty E {res['duty_E']:.2f} / F {res['duty_F']:.2f}",
                               fontsize=9)
        axes[-1, col].set_xlabel("t (s)")
    fig.suptitle("Fig. 6: extensor (θ_MLR=+0.5) and flexor (θ_MLR=−0.5) domination; "
                 "E blue, F red")
    fig.tight_layout()
    header = ["t"]
    cols = [t]
    for th, fb in data["cases"]:
        r = data["cases"].index((th, fb))
        tag = f"theta{th:+g}_{'fb' if fb else 'nofb'}"
        for layer in ("RG", "PF", "MN"):
            for side, k in (("E", 0), ("F", 1)):
                header.append(f"{layer}_{side}_{tag}")
                cols.append(data[layer][:, 2 * r + k])
    files = common.write_outputs(out_dir, NAME, fig, data["results"],
                                 {"theta_MLR": THETAS, "pulse": PULSE},
                                 csv=(header, np.column_stack(cols)))
    plt.close(fig)
    return files


def main(out_dir, quick=False):
    data = compute(duration=12.0 if quick else 20.0, t_from=4.0 if quick else 5.0,
                   record_dt=0.01 if quick else 0.005)
    return draw(data, out_dir)
