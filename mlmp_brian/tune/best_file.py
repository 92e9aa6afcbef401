"""``best.toml``: a network file that ``extends`` the base with a trial's values.

Each searched key becomes the network-file entry that ``--set`` would change
(docs/network-file.md): ``POP.param`` goes to ``[parameters.POP]`` (and, as
``--set`` does, replaces the per-joint values of that parameter); a joint's key
goes to its own table, ``[joints.NAME]``, or for a side of a mirrored pair to
``[joints.PAIR.left]`` / ``[joints.PAIR.right]``, as ``parameters.POP.param``,
``M`` or ``posture`` (with the base's ``range``, which ``--set posture`` keeps);
a motor program's value to ``[programs.NAME.joints.JOINT.PF]`` or ``[....SN.ROLE]``;
a descending controller's value to ``[descending]`` or ``[descending.slope_estimate]``,
and a point of a control's map (``descending.controls.NAME.MAP.FIELD.I``) as that whole
map, ``[descending.controls.NAME] MAP = { at = [...], FIELD = [...] }`` with the base's
other points (a file that extends another replaces an array whole).
``load_network(best.toml)`` equals ``load_network(base, overrides=values)``.
"""
from pathlib import Path

from mlmp_brian.network_file import POPULATIONS


def _text(value, default):
    """A value as a network file writes it: bare if dimensionless, else with its unit."""
    from mlmp_brian.models import unit_name
    unit = unit_name(default)
    return repr(float(value)) if unit == "1" else f'"{float(value)!r} {unit}"'


def _joint_table(raw_joints, name):
    """The table path that declares joint ``name``: ("NAME",) or ("PAIR", "left")."""
    if name in raw_joints:
        return (name,)
    pair = name[1:]
    if name[:1] in ("L", "R") and raw_joints.get(pair, {}).get("mirror"):
        return (pair, "left" if name[0] == "L" else "right")
    return (name,)


def _array(values):
    return "[" + ", ".join(repr(float(x)) for x in values) + "]"


def _descending_entries(spec, values, out):
    """The ``descending.*`` keys of ``values`` into ``out`` (see the module doc)."""
    maps = {}
    for key, v in values.items():
        parts = key.split(".")
        if parts[1] == "controls":           # descending.controls.NAME.MAP.FIELD.I
            _, _, name, which, field, index = parts
            m = maps.setdefault((name, which), {
                f: [float(x) for x in a] for f, a in spec.descending["controls"][name][which]
                .items()})
            m[field][int(index)] = float(v)
        else:                                # descending.KEY, descending.slope_estimate.KEY
            out.setdefault(tuple(parts[:-1]), {})[parts[-1]] = repr(float(v))
    for (name, which), m in maps.items():
        text = ", ".join(f"{f} = {_array(a)}" for f, a in m.items())
        out.setdefault(("descending", "controls", name), {})[which] = "{ " + text + " }"


def entries(spec, raw_joints, values):
    """``{table path: {dotted key: TOML value text}}`` for expanded ``--set`` values."""
    out = {}
    _descending_entries(spec, {k: v for k, v in values.items()
                               if k.split(".")[0] == "descending"}, out)
    for key, v in values.items():
        parts = key.split(".")
        if parts[0] == "descending":
            continue
        if parts[0] == "programs":   # [programs.NAME.joints.JOINT.PF] / [....SN.ROLE]
            out.setdefault(tuple(parts[:-1]), {})[parts[-1]] = repr(float(v))
        elif len(parts) == 2 and parts[0] in POPULATIONS:
            pop, name = parts
            text = _text(v, spec.models[pop].parameters[name])
            out.setdefault(("parameters", pop), {})[name] = text
            for j in spec.joints:    # --set POP.param replaces the per-joint values
                if name in j.parameters.get(pop, {}):
                    out.setdefault(("joints",) + _joint_table(raw_joints, j.name), {})[
                        f"parameters.{pop}.{name}"] = text
        elif len(parts) == 2:
            jname, field = parts
            tbl = out.setdefault(("joints",) + _joint_table(raw_joints, jname), {})
            tbl[field] = repr(float(v))
            if field == "posture":
                lo, hi = spec.joint(jname).range
                tbl["range"] = f"[{float(lo)!r}, {float(hi)!r}]"
        else:
            jname, pop, name = parts
            out.setdefault(("joints",) + _joint_table(raw_joints, jname), {})[
                f"parameters.{pop}.{name}"] = _text(v, spec.models[pop].parameters[name])
    return out


def best_network_text(base, values, header, name="best"):
    """The text of a network file extending ``base`` with ``values``.

    Parameters
    ----------
    base : str
        The base network: a shipped name or an absolute path.
    values : dict
        Expanded ``--set`` key -> value (SI).
    header : list of str
        Comment lines for the top of the file.
    """
    from mlmp_brian.network import load_network
    from mlmp_brian.network_expand import read_network
    spec = load_network(base)
    raw_joints = read_network(spec.path).get("joints", {})
    lines = [f"# {h}" if h else "#" for h in header]
    lines += ["[network]", f"name = {name!r}", f"extends = {str(base)!r}", ""]
    for path, tbl in entries(spec, raw_joints, values).items():
        lines.append("[" + ".".join(path) + "]")
        lines += [f"{k} = {v}" for k, v in tbl.items()]
        lines.append("")
    return "\n".join(lines)


def write_best(path, base, values, header, name="best"):
    """Write :func:`best_network_text` to ``path`` atomically."""
    from mlmp_brian.provenance import atomic_path
    with atomic_path(path) as tmp:
        Path(tmp).write_text(best_network_text(base, values, header, name), encoding="utf-8")
    return Path(path)
