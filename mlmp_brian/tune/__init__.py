"""``mlmp tune``: search a circuit's values with Optuna, walks on Dask, resumable.

The steps, each in its own module:

- :mod:`~mlmp_brian.tune.tune_file`: read and validate a tune file (:func:`load_tune`);
- :mod:`~mlmp_brian.tune.keys` and :mod:`~mlmp_brian.tune.check`: the file against
  its circuits (``--set`` keys, walk options, metrics), before any walk;
- :mod:`~mlmp_brian.tune.objective`: a walk's summary -> its score, a trial's value;
- :mod:`~mlmp_brian.tune.study`: the Optuna study, one generation at a time;
- :mod:`~mlmp_brian.tune.outputs` and :mod:`~mlmp_brian.tune.best_file`: what it writes;
- :mod:`~mlmp_brian.tune.run`: the driver (:func:`run_tune`).

The file format, the outputs and resuming are described in ``docs/tuning.md``.
"""
from mlmp_brian.tune.check import check_tune, initial_point  # noqa: F401
from mlmp_brian.tune.run import run_tune  # noqa: F401
from mlmp_brian.tune.tune_file import find_tune, load_tune, shipped_tunes  # noqa: F401
