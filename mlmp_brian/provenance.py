"""Reproducibility and safe output: versions, seeds, atomic writes.

Every run stores its seed, parameters and package versions with its output, and
every file is written to a temporary name and then renamed, so that a file that
exists under its final name is complete.
"""
import contextlib
import datetime
import json
import os
import platform
import tempfile
from importlib import metadata
from pathlib import Path

_PACKAGES = ("mlmp-brian", "brian2", "numpy", "scipy", "pybullet", "matplotlib",
             "dask", "distributed")


def versions():
    """Versions of Python and of the packages a result depends on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def provenance(seed=None, parameters=None, **extra):
    """A dictionary to store beside a result: seed, parameters, versions, time."""
    info = {
        "seed": seed,
        "parameters": parameters if parameters is not None else {},
        "versions": versions(),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
    }
    info.update(extra)
    return info


def output_folder(path):
    """Create the output folder ``path`` (and its parents); an existing file there is
    an :class:`~mlmp_brian.errors.InputError`.  Returns it as a :class:`Path`."""
    from mlmp_brian.errors import InputError
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("output path exists and is not a folder", source=out)
    out.mkdir(parents=True, exist_ok=True)
    return out


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it to ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); give it the usual permissions
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _json_default(obj):
    try:
        import numpy as np
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_json(path, data):
    """Write ``data`` as pretty JSON, atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, default=_json_default, allow_nan=True)
            fh.write("\n")
    return Path(path)


def dumps_line(data):
    """One-line JSON (for command summaries printed on stdout)."""
    return json.dumps(data, default=_json_default)
