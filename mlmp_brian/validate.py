"""The one set of validators for every file and option a user writes.

Network files, sweep files, motor programs, joint programs and command-line
values are all checked with these functions, so that every problem reads the
same way: one :class:`~mlmp_brian.errors.InputError` naming the file (or
option), the key and what was expected.  Keys are dotted paths into the file
(``joints.LHipPitch.sensors.AS``); ``where`` is the table a key lives in
(``""`` for the top level).
"""
import math
import tomllib
from pathlib import Path

from mlmp_brian.errors import InputError


def key_in(where, name):
    """The dotted key of ``name`` inside the table ``where``."""
    return f"{where}.{name}" if where else str(name)


def read_toml(path, what="file"):
    """Parse a TOML file; a missing, unreadable or malformed file is an InputError."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the {what}: {exc}", path) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", path) from None


def table(value, src, key, example=None):
    """``value`` if it is a table (dict), else an error (``example`` shows one)."""
    if not isinstance(value, dict):
        hint = f", e.g. {example}" if example else ""
        raise InputError(f"expected a table{hint}, got {type(value).__name__}", src, key)
    return value


def check_keys(tbl, allowed, src, where=""):
    """Every key of ``tbl`` is one of ``allowed`` (unknown keys are errors, never ignored)."""
    table(tbl, src, where or None)
    bad = sorted(set(tbl) - set(allowed))
    if bad:
        raise InputError(f"unknown key {bad[0]!r}; expected one of {', '.join(sorted(allowed))}",
                         src, key_in(where, bad[0]))
    return tbl


def head_table(data, name, allowed, src, contents):
    """The file's required ``[name]`` table (``contents`` says what it holds), its keys
    checked against ``allowed``."""
    if data.get(name) is None:
        raise InputError(f"missing the [{name}] table ({contents})", src, name)
    return check_keys(table(data[name], src, name), allowed, src, name)


def require(tbl, names, src, where="", expected=None):
    """Every key of ``names`` is in ``tbl``."""
    for name in names:
        if name not in tbl:
            hint = f": expected {expected}" if expected else ""
            raise InputError(f"missing {name!r}{hint}", src, key_in(where, name))
    return tbl


def number(value, src, key, *, positive=False, minimum=None, above=None, integer=False,
           unit=""):
    """A finite number (not a boolean), optionally a positive one, ``>= minimum``,
    ``> above`` or an integer; returned as float (int with ``integer``)."""
    kind = "an integer" if integer else "a number"
    ok_type = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, ok_type) or \
            (not integer and not math.isfinite(value)):
        raise InputError(f"expected {kind}, got {value!r}", src, key)
    u = f" {unit}" if unit else ""
    if positive and not value > 0:
        raise InputError(f"expected {kind} > 0{u}, got {value!r}", src, key)
    if minimum is not None and value < minimum:
        raise InputError(f"expected {kind} >= {minimum}{u}, got {value!r}", src, key)
    if above is not None and not value > above:
        raise InputError(f"expected {kind} > {above}{u}, got {value!r}", src, key)
    return int(value) if integer else float(value)


def get_number(tbl, name, src, where="", default=None, **checks):
    """``tbl[name]`` (or ``default``) checked by :func:`number`."""
    return number(tbl.get(name, default), src, key_in(where, name), **checks)


def flag(value, src, key):
    """A boolean."""
    if not isinstance(value, bool):
        raise InputError(f"expected true or false, got {value!r}", src, key)
    return value


def get_flag(tbl, name, src, where="", default=False):
    return flag(tbl.get(name, default), src, key_in(where, name))


def choice(value, choices, src, key):
    """One of ``choices``."""
    if value not in choices:
        shown = ", ".join(repr(c) if isinstance(c, str) else str(c) for c in choices)
        raise InputError(f"expected one of {shown}, got {value!r}", src, key)
    return value


def text(value, src, key, what="a name"):
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"expected {what} (a string), got {value!r}", src, key)
    return value


def strings(value, src, key, what="names"):
    """A list of strings."""
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(f"expected a list of {what}", src, key)
    return value


def parse_number(text, src, key):
    """A number written as text (a command-line value)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"expected a number, got {text!r}", src, key) from None
    if not math.isfinite(value):
        raise InputError(f"expected a finite number, got {text!r}", src, key)
    return value
