"""Fig. 8 as a walk: the same push held for a whole step, with and without phase resetting.

The ``phase-reset`` scenario of :func:`mlmp_brian.experiments.walk.run_walk`:
:func:`fig8_push` scales the paper's push (10 N on a 22 kg biped, held one step) to
this robot and circuit, and :func:`phase_reset_comparison` runs the walk twice.
"""
import copy

from mlmp_brian.experiments.walk import COMPARED, plots, simulate, summary_of


def gait_period(spec):
    """Period (s) of the hip pitch rhythm of a network, from an open-loop run of its RG."""
    import numpy as np
    from brian2 import second

    from mlmp_brian import engine
    from mlmp_brian.network import build
    from mlmp_brian.simulate import antiphase_pulses, run_network
    engine.configure()
    cpg = build(spec, open_loop=True, name="period")
    k = cpg.rg_index(spec.joint_names[0], "E")
    for name in spec.joint_names:
        if name.endswith("HipPitch"):
            k = cpg.rg_index(name, "E")
            break
    res = run_network(cpg, 4.0, antiphase_pulses(0.0, 0.05, 2.0), record=[("RG", "V")],
                      record_dt=float(spec.dt / second))
    v = res["RG.V"][:, k]
    t = res["t"]
    up = t[np.flatnonzero((v[1:] > 0) & (v[:-1] <= 0))]
    up = up[up > 1.0]
    return float(np.median(np.diff(up))) if len(up) > 2 else 0.75


def fig8_push(spec):
    """Fig. 8's push for this body and circuit: the same force per kg, held one step."""
    from mlmp_brian import scenarios
    from mlmp_brian.body import NaoBody
    with NaoBody() as body:
        mass = body.total_mass()
    return (scenarios.phase_reset_force(mass), 0.5 * gait_period(spec), 6.0, 0.0)


def phase_reset_comparison(sc, spec, config, settings, out, video=False, progress=None):
    """Fig. 8: the same push held for a step, with and without phase resetting.

    Writes ``recording_with_resetting.npz``, ``recording_without_resetting.npz``,
    their plots in ``with_resetting/`` and ``without_resetting/``, ``fig8.png`` and
    ``summary.json`` (the run with resetting, plus ``comparison`` and ``push_scaling``).
    """
    from mlmp_brian import walk_plots
    from mlmp_brian.provenance import write_json

    if not config.pushes:
        config.pushes = [fig8_push(spec)]
    runs, recs = {}, {}
    for on in (True, False):
        cfg = copy.deepcopy(config)
        cfg.phase_resetting = on
        label = "with_resetting" if on else "without_resetting"
        facts, rec = simulate(spec, cfg, out, video=video and on, label=f"walk-{label}",
                              record_name=f"recording_{label}.npz", progress=progress)
        runs[label] = summary_of(sc, cfg, facts, config.seed, settings)
        recs[label] = rec
        plots(rec, facts, out / label, f"{sc.name} {label.replace('_', ' ')}")
    summary = dict(runs["with_resetting"])
    summary["comparison"] = {k: {f: v[f] for f in COMPARED} for k, v in runs.items()}
    f, d, s, a = config.pushes[0]
    summary["push_scaling"] = ("Fig. 8 used 10 N on a 22 kg biped held for a whole step; the "
                               f"same force per kg on this {runs['with_resetting']['total_mass_kg']:.2f}"
                               f" kg robot is {f:.2f} N, held {d:.3f} s (one step)")
    walk_plots.phase_reset_comparison(recs, out / "fig8.png", config.pushes)
    write_json(out / "summary.json", summary)
    return summary
