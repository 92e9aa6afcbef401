"""Figure scripts of mlmp-brian (installed as ``mlmp_brian.figures``).

One module per paper figure; each has ``compute(...)`` returning the data,
``draw(data, out_dir)`` writing ``NAME.png``, the data behind it and
``NAME.json`` (measured numbers and provenance), and ``main(out_dir, quick)``.
``mlmp figure NAME`` runs them.
"""

#: figure name -> (module, what the paper claims)
REGISTRY = {
    "fig3": ("fig3_patterns", "six intrinsic patterns of the cell: Q, A, O, P, D, H"),
    "fig4": ("fig4_pf_modulation", "PF activation: theta_MLR shifts, alpha_MLR tilts eq. 9"),
    "fig5": ("fig5_pattern_map", "map of plateau/quiescent/almost/oscillator over "
             "(sigma_s, sigma_f); energy orders them"),
    "fig6": ("fig6_domination", "theta_MLR = +0.5 / -0.5 gives extensor / flexor "
             "domination, with and without sensory feedback"),
    "fig8": ("fig8_phase_reset", "survival against a push held one step, with and without "
             "phase resetting (a sweep over forces and seeds)"),
    "survival": ("survival_maps", "maps of pushes survived, impulse x gait phase, from four "
                 "directions, with and without the recovery program (a sweep; Sect. 5.3)"),
    "rhythm_deletion": ("rhythm_deletion", "PF drive silences MN, RG keeps its phase, the "
                        "motor rhythm returns in its old phase"),
}


def load(name):
    """The module of figure ``name`` (a key of :data:`REGISTRY`)."""
    import importlib
    from mlmp_brian.errors import InputError
    if name not in REGISTRY:
        raise InputError(f"unknown figure {name!r}; expected one of "
                         f"{', '.join(REGISTRY)} or all", "mlmp figure")
    return importlib.import_module(f"{__name__}.{REGISTRY[name][0]}")
