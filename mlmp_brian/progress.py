"""Progress bars: shown on a terminal, quiet in batches and CI (one rule for all)."""
import os
import sys

#: values of the ``CI`` environment variable that mean "running in CI"
CI_VALUES = ("1", "true", "yes")


def in_notebook():
    """Whether this is a Jupyter kernel (its stderr is no terminal, but a person watches)."""
    return "ipykernel" in sys.modules


def quiet():
    """Whether progress bars stay hidden: in CI (``CI=true``), or when stderr is no
    terminal outside a notebook."""
    if os.environ.get("CI", "").strip().lower() in CI_VALUES:
        return True
    return not (sys.stderr.isatty() or in_notebook())


def bar(total, desc=None, unit="tick", enabled=None, **kwargs):
    """A tqdm bar (on stderr; in a notebook its widget); ``enabled`` None: shown
    unless :func:`quiet`."""
    if in_notebook():
        from tqdm.auto import tqdm
    else:
        from tqdm import tqdm
    disable = quiet() if enabled is None else not enabled
    return tqdm(total=total, desc=desc, unit=unit, disable=disable, dynamic_ncols=True,
                leave=False, **kwargs)
