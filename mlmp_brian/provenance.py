"""Reproducibility and safe output: versions, compiler flags, seeds, atomic writes.

Every run stores its seed, parameters, package versions and the flags its
Brian2 code was compiled with beside its output, and every file is written to a
temporary name and then renamed, so that a file that exists under its final
name is complete.  Output folders and files are checked before a run starts.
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
             "dask", "distributed", "gymnasium")


def cpu():
    """The processor a result was computed on: architecture, model name and the SIMD
    extensions ``-march=native`` code may use (Linux ``/proc/cpuinfo``; elsewhere
    only the architecture)."""
    out = {"machine": platform.machine(), "model": None, "simd": None}
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return out
    fields = {}
    for line in text.splitlines():
        if ":" in line:
            k, v = (x.strip() for x in line.split(":", 1))
            fields.setdefault(k, v)
    out["model"] = fields.get("model name")
    flags = set(fields.get("flags", "").split())
    out["simd"] = sorted(f for f in flags if f.startswith(("sse", "avx", "fma")) or f == "ssse3")
    return out


def versions():
    """Versions of Python and of the packages a result depends on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def compiler():
    """How Brian2 turns the equations into code: target, compiler and its flags.

    Closed-loop walks differ in the last bits between CPUs and flags
    (``-march=native``, ``-ffast-math``), so a result keeps the flags it was made with.
    """
    import sys
    import sysconfig
    import threading
    if "brian2" not in sys.modules and threading.current_thread() is not threading.main_thread():
        return None   # importing Brian2 installs a signal handler: main thread only
    try:
        from brian2 import prefs
        from brian2.codegen.cpp_prefs import get_compiler_and_args
    except ImportError:  # pragma: no cover - brian2 is a dependency
        return None
    from mlmp_brian.cpu_pin import state
    name, flags = get_compiler_and_args()
    return {"target": str(prefs.codegen.target), "compiler": name, "cpu": cpu(),
            "cpu_dispatch": state(),
            "cc": sysconfig.get_config_var("CC"), "cflags": sysconfig.get_config_var("CFLAGS"),
            "extra_compile_args": list(flags),
            "extra_link_args": list(prefs.codegen.cpp.extra_link_args),
            "define_macros": [list(m) for m in prefs.codegen.cpp.define_macros]}


def provenance(seed=None, parameters=None, **extra):
    """A dictionary to store beside a result: seed, parameters, versions, compiler, time."""
    info = {
        "seed": seed,
        "parameters": parameters if parameters is not None else {},
        "versions": versions(),
        "compiler": compiler(),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
    }
    info.update(extra)
    return info


def _missing_parents(path):
    """``path`` and its ancestors that do not exist yet, deepest first."""
    missing = []
    for p in [path, *path.parents]:
        if p.exists():
            break
        missing.append(p)
    return missing


def _writable(folder, option, what):
    """Probe ``folder`` with a temporary file; InputError if nothing can be written."""
    from mlmp_brian.errors import InputError
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise InputError(f"cannot write into {folder} ({exc.strerror or exc}); expected "
                         f"{what}", option) from None


def output_folder(path, option="--out"):
    """Create the output folder ``path`` (and its parents) and check it is writable.

    Everything is checked before a run, so that a long simulation never fails at
    its end on a bad folder: a path that is a file, cannot be created or cannot be
    written is an :class:`~mlmp_brian.errors.InputError` naming ``option``, and
    folders made for it are removed again.  Returns the folder as a :class:`Path`.
    """
    from mlmp_brian.errors import InputError
    out = Path(path)
    what = "a folder that can be created and written"
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} exists and is not a folder; expected {what}", option)
    created = _missing_parents(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        _writable(out, option, what)
    except BaseException as exc:
        for p in created:       # deepest first: leave the file system as it was
            with contextlib.suppress(OSError):
                p.rmdir()
        if isinstance(exc, OSError):
            raise InputError(f"cannot create the folder {out} ({exc.strerror or exc}); "
                             f"expected {what}", option) from None
        raise
    return out


def output_file(path, option="--out"):
    """Check before a run that the file ``path`` can be written (its folder is made).

    An existing folder at ``path``, or a folder that cannot be created or written,
    is an :class:`~mlmp_brian.errors.InputError` naming ``option``.
    """
    from mlmp_brian.errors import InputError
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path} is a folder; expected a file name", option)
    output_folder(path.parent if str(path.parent) else ".", option)
    return path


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


def network_identity(spec):
    """``{"name", "sha256"}`` of a network: its name and a hash of the merged file (the
    file with everything it ``extends`` merged in, before ``--set``; those are stored
    as the run's ``settings``), so two runs can tell whether they ran the same circuit."""
    import hashlib
    text = json.dumps(spec.raw, sort_keys=True, default=str, separators=(",", ":"))
    return {"name": spec.name, "sha256": hashlib.sha256(text.encode("utf-8")).hexdigest()}
