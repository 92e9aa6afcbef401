"""Progress bars: shown on a terminal, quiet in batches and CI (one rule for all)."""
import os
import sys

#: values of the ``CI`` environment variable that mean "running in CI"
CI_VALUES = ("1", "true", "yes")


def quiet():
    """Whether progress bars stay hidden: in CI (``CI=true``) or when stderr is no terminal."""
    return os.environ.get("CI", "").strip().lower() in CI_VALUES or not sys.stderr.isatty()


def bar(total, desc=None, unit="tick", enabled=None, **kwargs):
    """A tqdm bar on stderr; ``enabled`` None: shown unless :func:`quiet`."""
    from tqdm import tqdm
    disable = quiet() if enabled is None else not enabled
    return tqdm(total=total, desc=desc, unit=unit, disable=disable, dynamic_ncols=True,
                leave=False, **kwargs)
