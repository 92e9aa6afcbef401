"""A network file's short forms, expanded: ``extends``, the mirror rule, derived ranges,
named couplings.

A circuit is a base plus what differs (:func:`read_network` lays a file over the
one it ``extends``), written once for both sides (STYLE.md, "Both sides from one
description"):

- ``[joints.HipPitch]`` with ``mirror = true`` declares two joints, ``LHipPitch``
  and then ``RHipPitch``, at that place in the file's joint order.  The table is
  written for the left joint; the right one is its mirror image: a leading
  ``L``/``R`` of a joint name (in ``nao``, ``label`` and ``angle:JOINT`` signals)
  and ``:left``/``:right`` of a per-foot signal trade places.  ``left = {...}``
  and ``right = {...}`` (or ``[joints.HipPitch.right]``) override keys of one
  side, written in that side's own terms.  ``side`` is ``"left"``/``"right"``
  and ``label`` defaults to the side letter and the name's initials (``LH-P``).
- ``range`` defaults to ``posture`` +- 1 rad (see :func:`derived_range`).
- ``[coupling.NAME]`` tables are named couplings: a file that extends another
  changes one by naming it (``[coupling.hip_to_knee] weight = 2``), removes one
  with ``remove = true`` and adds new ones after the base's; ``mirror = true``
  adds the other side's copy right after the entry.  ``[programs.NAME]
  remove = true`` removes a motor program the same way.  A ``[[coupling]]`` list is
  the unnamed form: it replaces the base's couplings whole.
"""
import re
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.resources import find_network
from mlmp_brian.validate import check_keys, get_flag, key_in, read_toml, table

#: the keys of one joint (the mirror rule's keys come on top for a pair)
JOINT_KEYS = {"table", "M", "sign", "range", "posture", "sensors", "parameters", "nao",
              "side", "label"}
_PAIR_KEYS = (JOINT_KEYS - {"side"}) | {"mirror", "left", "right"}
COUPLING_KEYS = {"source", "target", "weight", "via"}
_SWAP = {"L": "R", "R": "L"}
_FEET = {"left": "right", "right": "left"}
#: a joint name with a side: a leading L or R followed by an upper-case letter
_SIDED = re.compile(r"^[LR][A-Z]")


def merged(over, base):
    """``over`` laid over ``base``: tables merge key by key, anything else replaces."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(value, out[key])
        else:
            out[key] = value
    return out


def read_network(path, seen=()):
    """A network file's tables, with ``[network] extends = "BASE"`` resolved.

    The file's tables are laid over BASE's (a shipped name, or a path relative to
    the file): ``[joints.X]``, ``[joints.X.sensors]`` or ``[coupling.NAME]`` need
    state only what differs; a ``[[coupling]]`` list replaces BASE's couplings.
    Tables, equations and relative paths are looked up next to the extending file.
    """
    data = read_toml(path, "network file")
    net = table(data.get("network", {}), path, "network")
    base = net.get("extends")
    if base is None:
        return data
    if not isinstance(base, str):
        raise InputError("expected the name or path of a network file", path,
                         "network.extends")
    base_path = Path(path).parent / (base if base.endswith(".toml") else f"{base}.toml")
    if not base_path.exists():          # next to the file first, then the shipped ones
        base_path = find_network(base)
    if not base_path.exists():
        raise InputError(f"network {base!r} not found (looked next to the file and among "
                         "the shipped networks)", path, "network.extends")
    key = base_path.resolve()
    if key in seen or key == Path(path).resolve():
        raise InputError(f"network {base!r} extends itself (through {len(seen)} files)", path,
                         "network.extends")
    parent = read_network(base_path, seen + (Path(path).resolve(),))
    parent.get("network", {}).pop("extends", None)
    data["network"] = {k: v for k, v in net.items() if k != "extends"}
    return merged(data, parent)


def other_side(name):
    """``LHipPitch`` -> ``RHipPitch`` (and back); a name without a side is unchanged."""
    return _SWAP[name[0]] + name[1:] if _SIDED.match(name) else name


def mirror_signal(signal):
    """The other side's signal: ``force_rear:left`` -> ``force_rear:right``,
    ``angle:LHipPitch`` -> ``angle:RHipPitch``; anything else is unchanged."""
    if not isinstance(signal, str) or ":" not in signal:
        return signal
    base, _, arg = signal.partition(":")
    return f"{base}:{_FEET.get(arg) or other_side(arg)}"


def _mirror_image(tbl):
    """The right joint of a pair table written for the left one."""
    out = dict(tbl)
    if isinstance(tbl.get("nao"), str):
        out["nao"] = other_side(tbl["nao"])
    elif isinstance(tbl.get("nao"), list):
        out["nao"] = [other_side(n) if isinstance(n, str) else n for n in tbl["nao"]]
    if isinstance(tbl.get("label"), str):
        out["label"] = other_side(tbl["label"])
    if isinstance(tbl.get("sensors"), dict):
        out["sensors"] = {role: (dict(sd, signal=mirror_signal(sd["signal"]))
                                 if isinstance(sd, dict) and "signal" in sd else sd)
                          for role, sd in tbl["sensors"].items()}
    return out


def _initials(name):
    """``HipPitch`` -> ``H-P``: the default label of a pair (after the side letter)."""
    words = re.findall(r"[A-Z][a-z0-9]*", name)
    return "-".join(w[0] for w in words) if words else name


def expand_joints(raw, src):
    """``{name: joint table}`` with every mirrored pair replaced by its two joints.

    Keys are checked as written (``joints.HipPitch.left.posture``); the tables
    returned are one per joint, in the order the builder indexes them.
    """
    out, pair_of = {}, {}
    for name, jd in table(raw, src, "joints").items():
        where = key_in("joints", name)
        table(jd, src, where)
        if not get_flag(jd, "mirror", src, where):
            for side in ("left", "right"):
                if side in jd:
                    raise InputError(f"{side!r} overrides one side of a mirrored pair, but "
                                     f"{name} is one joint (mirror = true declares L{name} "
                                     f"and R{name})", src, f"{where}.{side}")
            _add(out, pair_of, name, {k: v for k, v in jd.items() if k != "mirror"}, None,
                 src, where)
            continue
        check_keys(jd, _PAIR_KEYS, src, where)
        if _SIDED.match(name):
            raise InputError(f"a mirrored pair is named without its side letter "
                             f"([joints.{name[1:]}] declares L{name[1:]} and R{name[1:]})",
                             src, where)
        base = {k: v for k, v in jd.items() if k not in ("mirror", "left", "right")}
        base.setdefault("label", "L" + _initials(name))
        for letter, side, tbl in (("L", "left", base), ("R", "right", _mirror_image(base))):
            over = table(jd.get(side, {}), src, f"{where}.{side}")
            check_keys(over, JOINT_KEYS - {"side"}, src, f"{where}.{side}")
            _add(out, pair_of, letter + name, merged(over, dict(tbl, side=side)), name, src,
                 where)
    return out


def _add(out, pair_of, name, tbl, pair, src, where):
    if name in out:
        first = pair_of.get(name)
        side = "left" if name.startswith("L") else "right"
        hint = (f"; it is the {side} side of [joints.{first}]: change it in "
                f"[joints.{first}.{side}]" if first else "")
        raise InputError(f"joint {name} is declared twice{hint}", src, where)
    out[name] = tbl
    if pair is not None:
        pair_of[name] = pair


def derived_range(posture):
    """A joint's default range: ``[posture - 1, posture + 1]`` rad.

    Rounded to 1e-9 rad, so that a posture written with up to nine decimals
    gives exactly the range written out in decimals (``1.45 - 1`` is
    0.44999999999999996 in binary floating point, the file's ``0.45`` is not).
    """
    return [round(posture - 1.0, 9), round(posture + 1.0, 9)]


def without_removed(raw, src, where, example):
    """The named entries of ``raw`` (tables), minus those a file marks ``remove = true``.

    ``remove`` must name an entry of the base: a merged entry holding nothing but
    ``remove`` was never declared, which is an error naming the key.
    """
    table(raw, src, where, example)
    out = {}
    for name, entry in raw.items():
        w = key_in(where, name)
        table(entry, src, w)
        if not get_flag(entry, "remove", src, w):
            out[name] = {k: v for k, v in entry.items() if k != "remove"}
        elif set(entry) == {"remove"}:
            known = [n for n, d in raw.items() if isinstance(d, dict) and set(d) != {"remove"}]
            raise InputError(f"no {where} entry {name!r} to remove; the base declares "
                             f"{', '.join(known) or 'none'}", src, f"{w}.remove")
    return out


def expand_couplings(raw, src):
    """``[(key, coupling table)]`` in build order, from named tables or a list.

    A named entry with ``remove = true`` is dropped (it must name a coupling of
    the base); ``mirror = true`` adds the other side's copy right after it.
    """
    if isinstance(raw, list):
        return [(f"coupling[{n}]", c) for n, c in enumerate(raw)]
    out = []
    for name, c in without_removed(raw, src, "coupling", "[coupling.hip_to_knee]").items():
        where = key_in("coupling", name)
        check_keys(c, COUPLING_KEYS | {"mirror"}, src, where)
        entry = {k: v for k, v in c.items() if k != "mirror"}
        out.append((where, entry))
        if get_flag(c, "mirror", src, where):
            image = dict(entry)
            for end in ("source", "target"):
                if isinstance(entry.get(end), str):
                    image[end] = other_side(entry[end])
            if image == entry:
                raise InputError("mirror = true, but neither source nor target names a "
                                 "joint with a side (L.../R...)", src, f"{where}.mirror")
            out.append((f"{where} (mirrored)", image))
    return out
