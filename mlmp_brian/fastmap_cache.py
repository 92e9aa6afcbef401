"""A cache of compiled standalone maps, keyed by the project's generated source.

Compiling a :class:`mlmp_brian.fastmap.StandaloneMap` takes about a minute;
the binary depends only on the project's source files and makefile (the
network, its size, the duration, the constants compiled in, the compiler
flags), not on the arrays it reads at start-up (``static_arrays/``) or on the
values given per run.  So the binary is stored under a hash of those files
and of the compiler's version, next to Brian2's own compiled-code cache
(``prefs.codegen.runtime.cython.cache_dir``, or Brian2's default; with
``MLMP_BRIAN_CACHE`` or ``MLMP_BRIAN_FLAGS=portable`` it moves with it), in
``mlmp_standalone/<hash>/main``.
"""
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: project files that do not enter the binary (inputs and outputs of a run, build products)
_SKIPPED = ("results", "static_arrays")
_SUFFIXES = (".cpp", ".h", ".hpp", ".c")
# Brian2 writes the clocks' resets to t = 0 before a run, and the clocks it adds to the
# network without code, in the order of a set, which changes from process to process;
# neither order changes the binary's results (distinct variables; the network keeps its
# clocks in a std::set): each run of such lines is hashed sorted
_UNORDERED = re.compile(r"(?:^[ \t]*_array_\w+_clock_(?:timestep|t)\[0\] = [^;\n]+;[ \t]*\n)+"
                        r"|(?:^[ \t]*network\w*\.add\(&\w+, NULL\);[ \t]*\n)+", re.M)


def _normalised(text):
    return _UNORDERED.sub(lambda m: "".join(sorted(m.group(0).splitlines(True))), text)


def cache_root():
    """Directory of the cached binaries (created on first store)."""
    from mlmp_brian.engine import cache_dir
    return Path(cache_dir()) / "mlmp_standalone"


def _compiler_version():
    compiler = os.environ.get("CXX", "g++")
    try:
        return subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    except OSError:             # no compiler: the build that follows says so
        return ""


def project_key(directory):
    """SHA-256 (hex) of a generated project's sources, makefile and compiler version."""
    directory = Path(directory)
    h = hashlib.sha256(_compiler_version().encode())
    files = [p for p in directory.rglob("*") if p.is_file()
             and p.relative_to(directory).parts[0] not in _SKIPPED
             and (p.suffix in _SUFFIXES or p.name == "makefile")]
    for path in sorted(files):
        h.update(str(path.relative_to(directory)).encode() + b"\0")
        h.update(_normalised(path.read_text(errors="replace")).encode() + b"\0")
    return h.hexdigest()


def fetch(directory, key):
    """Copy the cached binary of ``key`` into the project; True if there was one."""
    cached = cache_root() / key / "main"
    if not cached.is_file():
        return False
    shutil.copy2(cached, Path(directory, "main"))
    return True


def store(directory, key):
    """Put the project's compiled ``main`` into the cache (atomic rename)."""
    target = cache_root() / key
    target.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target, prefix=".main-")
    os.close(fd)
    shutil.copy2(Path(directory, "main"), tmp)
    os.replace(tmp, target / "main")
