"""Sweeps: many runs of one task over parameter values and seeds, on Dask.

The steps, each in its own module:

- :mod:`mlmp_brian.sweep_file`: read, validate and expand a sweep file
  (:func:`load_sweep`; the file format is described there);
- :mod:`mlmp_brian.sweep_run`: one run on a worker (:func:`execute_run`: into
  ``runs/.tmp-*``, then renamed to ``runs/NAME``) and the Dask driver
  (:func:`run_sweep`: skips finished runs, records crashed ones as failed);
- :mod:`mlmp_brian.sweep_results`: the results table (:func:`aggregate`,
  ``results.parquet``) and :func:`plot_results` (heat maps and curves).

This module gathers their public names, which the command, the tests and the
benchmarks import from here.
"""
from mlmp_brian.sweep_file import (Metric, Run, Sweep, check_sweep, find_sweep,  # noqa: F401
                                   load_sweep, run_name, shipped_sweeps)
from mlmp_brian.sweep_results import aggregate, plot_results, results_frame  # noqa: F401
from mlmp_brian.sweep_run import (PrepareWorker, dashboard, dask_client,  # noqa: F401
                                  execute_run, finished, pending_runs,
                                  record_failure, run_sweep, worker_cache)
