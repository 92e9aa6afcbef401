"""A walk as a Python object: what a notebook builds, runs and looks at.

:func:`walk` is ``mlmp walk`` as a function: the same scenarios, options and
summary, but the recording stays in memory and nothing is written unless an
output folder is given.  The :class:`WalkResult` it returns holds the summary,
the recording (arrays, or a pandas frame with :meth:`WalkResult.frame`) and
draws the CLI's plots as figures (:meth:`WalkResult.plot`).

Example (docs/python-api.md)::

    import mlmp_brian
    w = mlmp_brian.walk("flat", duration=5.0, seed=0)
    w.summary["distance_m"], w.frame()["torso_rpy:pitch"].max()
    w.plot("joints")                       # a matplotlib Figure
"""
from dataclasses import dataclass

#: the plots of :meth:`WalkResult.plot`: name -> what it draws
PLOTS = {"joints": "commanded and measured joint angles",
         "neurons": "RG, PF and MN of the left side",
         "torso": "torso inclination, gyrometer and accelerometer",
         "gait": "foot forces, landings, phase resets and the CoM path",
         "descending": "the descending controller's slope estimate and controls",
         "program": "the motor-program switch (Fig. 12)",
         "poincare": "Poincaré analysis of the torso pitch (Figs. 10-11)"}


@dataclass
class WalkResult:
    """One finished walk.

    Attributes
    ----------
    summary : dict
        The ``summary.json`` fields (docs/cli.md).
    recording : dict of ndarray
        One row per control tick (``recording.npz``'s arrays and names).
    facts : dict
        What the loop reported (landings, phase-reset times, the program switch).
    """

    summary: dict
    recording: dict
    facts: dict

    def frame(self):
        """The recording as a pandas DataFrame indexed by time (s)
        (:func:`mlmp_brian.recording.to_frame`)."""
        from mlmp_brian.recording import to_frame
        return to_frame(self.recording)

    def plot(self, name="gait"):
        """One of :data:`PLOTS` as a :class:`matplotlib.figure.Figure`."""
        from mlmp_brian import walk_plots
        from mlmp_brian.errors import InputError
        rec, f, title = self.recording, self.facts, self.summary["scenario"]
        if name not in PLOTS:
            raise InputError(f"unknown plot {name!r}; expected one of {', '.join(PLOTS)}",
                             key="plot")
        if name == "joints":
            return walk_plots.joint_angles(rec, None, f"{title}: joint angles")
        if name == "neurons":
            return walk_plots.neurons(rec, None, f"{title}: RG, PF, MN (left side)")
        if name == "torso":
            return walk_plots.torso(rec, None, f"{title}: torso")
        if name == "gait":
            return walk_plots.gait(rec, None, f["landings"], f["phase_resets"], f"{title}: gait")
        if name == "descending":
            if "descending_slope_deg" not in rec:
                raise InputError("this walk ran without the descending controller", key="plot")
            return walk_plots.descending(rec, None, rec.get("true_slope_deg", f["slope_deg"]),
                                         f"{title}: descending controller")
        if name == "program":
            return walk_plots.pattern_switch(rec, f["program_switched_at_s"], None,
                                             f"{title}: motor program switch")
        from mlmp_brian.experiments.walk_metrics import poincare_fit
        fp, cut = poincare_fit(rec, f)
        return walk_plots.poincare(cut, fp, None, "torso inclination (pitch): phase diagram, "
                                   "return map, cobweb")


def walk(scenario="flat", out=None, progress=True, **options):
    """Run one walk of ``mlmp walk`` and return it as a :class:`WalkResult`.

    Parameters
    ----------
    scenario : str
        A scenario of ``mlmp walk --scenario`` (``flat``, ``uphill``, ``push`` ...).
    out : str or Path, optional
        Also write what ``mlmp walk --out`` writes (summary, recording, plots) there.
    progress : bool
        Show a progress bar (in a notebook, its widget; never in CI).
    **options
        Any field of :class:`~mlmp_brian.experiments.walk.WalkOptions`: ``duration``,
        ``seed``, ``slope``, ``terrain``, ``pushes``, ``speed``, ``network``,
        ``settings`` (``{"KEY": value}``, as ``--set``), ``descending`` ...

    Raises
    ------
    InputError
        A bad option (one line; before anything runs).
    """
    from mlmp_brian.errors import InputError
    from mlmp_brian.experiments.walk import WalkOptions, prepare, walk_run
    from mlmp_brian.progress import bar
    from mlmp_brian.provenance import output_folder
    try:
        options = WalkOptions(scenario=scenario, **options)
    except TypeError as exc:                 # an unknown keyword
        raise InputError(str(exc).split(") ", 1)[-1], key="walk") from None
    sc, spec, config, settings = prepare(options)
    if sc.compare_phase_resetting:
        raise InputError("the phase-reset scenario runs two walks; run it with "
                         "`mlmp walk --scenario phase-reset` or call walk() twice with "
                         "phase_resetting=True/False", key="scenario")
    folder = output_folder(out) if out is not None else None

    def shown(total, label):
        return bar(total, label, enabled=None if progress else False)
    summary, rec, facts = walk_run(sc, spec, config, settings, folder, options.video, shown)
    return WalkResult(summary, rec, facts)
