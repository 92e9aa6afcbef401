"""mlmp-brian: the multi-layered multi-pattern CPG (Nassour et al. 2014) in Brian2.

The neural controller of the paper as editable Brian2 equation files and circuit
files (``mlmp_brian.networks``), a NAO H25 body in PyBullet (``mlmp_brian.robot``),
metrics (``mlmp_brian.analysis``) and one script per paper figure
(``mlmp_brian.figures``).
"""
import logging as _logging
import os as _os

__version__ = "0.1.0"

# In a source checkout the data and code folders of the design card sit beside
# this package (``analysis/``, ``figures/``, ``networks/``, ``robot/``); once
# installed, setup.py maps them inside it.  Extending ``__path__`` lets
# ``import mlmp_brian.analysis`` work the same way in both cases.
_here = _os.path.dirname(_os.path.abspath(__file__))
_checkout = _os.path.dirname(_here)
if not _os.path.isdir(_os.path.join(_here, "analysis")) and _os.path.isfile(
        _os.path.join(_checkout, "setup.py")):
    __path__.append(_checkout)  # noqa: F821  (module attribute of a package)


# Brian2 logs, as it is imported (logger "brian2.brian2", its __init__), an INFO notice when its
# compiled-code cache passes 1 GB; it would come before every message of ours (an
# error is one line).  The engine shows warnings and errors only (engine.configure),
# so records below WARNING of that one module's logger are dropped from the start.  The cache
# is cleared with ``brian2.clear_cache("cython")`` or by deleting MLMP_BRIAN_CACHE.
def _below_warning(record):
    return record.levelno >= _logging.WARNING


_logging.getLogger("brian2.brian2").addFilter(_below_warning)


def walk(scenario="flat", out=None, progress=True, **options):
    """Run one walk (as ``mlmp walk``) and return it as a
    :class:`~mlmp_brian.walk_result.WalkResult`; see :func:`mlmp_brian.walk_result.walk`."""
    from mlmp_brian.walk_result import walk as _walk
    return _walk(scenario, out, progress, **options)
