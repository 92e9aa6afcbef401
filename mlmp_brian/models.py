"""Neuron models as text: reading and checking ``.eqs`` files.

An equation file has three sections::

    [equations]     Brian2 equation syntax, every line with its unit
    [parameters]    name = value [unit]   # comment      (one per line)
    [ports]         output = VAR            what downstream synapses read
                    state = VAR, VAR        (optional) the state variables
                    coupling = VAR          (optional) what RG -> RG synapses read
                    slow_coupling = VAR     (optional) what a ``via = "slow"`` coupling reads

Every parameter becomes a per-neuron ``(constant)`` variable of the group, so
that each joint (or each cell of a parameter map) can have its own value.
Inputs from another population X arrive in a variable ``I_x`` (lower case) that
the model declares, e.g. ``I_rg : 1``; the network builder fills them with
summed synapses.
"""
import re
from dataclasses import dataclass, field
from pathlib import Path

from mlmp_brian.errors import InputError
from mlmp_brian.resources import equations_dir

_SECTIONS = ("equations", "parameters", "ports")
_PORT_KEYS = ("output", "coupling", "slow_coupling", "state")
_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _units_namespace():
    from brian2.units import allunits, fundamentalunits, stdunits
    ns = {}
    for module in (allunits, stdunits):
        for name in dir(module):
            obj = getattr(module, name)
            if isinstance(obj, fundamentalunits.Unit):
                ns[name] = obj
    return ns


_UNITS = None


def parse_quantity(text, source=None, key=None):
    """Parse ``"0.1 second"``, ``"50 ms"``, ``"4.6"`` (or a number) into a Brian2 quantity.

    Raises
    ------
    InputError
        If the text is not a number followed by an optional Brian2 unit.
    """
    global _UNITS
    from brian2.units.fundamentalunits import Quantity
    if isinstance(text, bool):
        raise InputError(f"expected a number (with a unit where it has one), got {text!r}",
                         source, key)
    if isinstance(text, (int, float)):
        return float(text)
    if isinstance(text, Quantity):
        return text
    m = _NUMBER.match(str(text))
    if not m:
        raise InputError(f"expected a number with an optional unit (e.g. '0.1 second', "
                         f"'50 ms', '4.6'), got {text!r}", source, key)
    value = float(m.group(1))
    unit_text = m.group(2).strip().lstrip("*").strip()
    if not unit_text:
        return value
    if _UNITS is None:
        _UNITS = _units_namespace()
    try:
        unit = eval(unit_text, {"__builtins__": {}}, _UNITS)  # units only, no builtins
    except Exception:
        raise InputError(f"unknown unit {unit_text!r} in {text!r} (use Brian2 unit names: "
                         "second, ms, Hz, ...)", source, key) from None
    return value * unit


def same_dimensions(a, b):
    """True if quantities (or floats) ``a`` and ``b`` have the same physical dimensions."""
    from brian2.units.fundamentalunits import get_dimensions
    return get_dimensions(a) == get_dimensions(b)


def unit_name(value):
    """Brian2 unit string of a default value, for equation declarations (``second``, ``1``)."""
    from brian2.units.fundamentalunits import get_dimensions, get_unit
    dims = get_dimensions(value)
    if dims.is_dimensionless:
        return "1"
    return repr(get_unit(dims))


def check_value(name, value, default, source, key=None, bare_is_si=False):
    """Parse ``value`` and check it has the dimensions of the model's ``default``.

    A bare number for a dimensioned parameter is an error in files (``tau_m = 50``
    is ambiguous) unless ``bare_is_si`` (the command line, where ``tau_m=0.1`` means
    0.1 s, as ``--help`` says).
    """
    q = parse_quantity(value, source, key or name)
    if bare_is_si and isinstance(q, float) and not same_dimensions(1.0, default):
        from brian2.units.fundamentalunits import get_dimensions, get_unit
        q = q * get_unit(get_dimensions(default))
    if not same_dimensions(q, default):
        raise InputError(f"wrong unit for {name}: got {value!r}, expected a quantity in "
                         f"{unit_name(default)} (e.g. '{_example(default)}')", source,
                         key or name)
    return q


def _example(default):
    u = unit_name(default)
    return "1.5" if u == "1" else f"{float(default / _base(default)):g} {u}"


def _base(default):
    from brian2.units.fundamentalunits import get_dimensions, get_unit
    return get_unit(get_dimensions(default))


@dataclass
class NeuronModel:
    """One population's neuron model, read from an ``.eqs`` file.

    Attributes
    ----------
    name : str
        The model's name (the file stem).
    path : Path
        The file it came from.
    equations : str
        The ``[equations]`` section, Brian2 syntax.
    parameters : dict
        Default value of each parameter (float or Brian2 quantity).
    output : str
        Variable read by downstream synapses.
    state : tuple of str
        State variables (for phase plots and checks).
    coupling : str
        Variable read by synapses from the same population (RG -> RG); the output
        unless the file names another.
    slow_coupling : str or None
        Variable read by couplings declared ``via = "slow"`` (a signal that lags the
        coupling variable, e.g. the slow current), if the file declares one.
    """

    name: str
    path: Path
    equations: str
    parameters: dict
    output: str
    state: tuple = ()
    coupling: str = None
    slow_coupling: str = None
    comments: dict = field(default_factory=dict)

    def full_equations(self, extra=""):
        """Brian2 equations including one ``(constant)`` line per parameter."""
        lines = [self.equations.rstrip()]
        for pname, default in self.parameters.items():
            lines.append(f"{pname} : {unit_name(default)} (constant)")
        if extra:
            lines.append(extra)
        return "\n".join(lines) + "\n"

    def variables(self):
        """Names declared in the equations (state variables and subexpressions)."""
        from brian2 import Equations
        return set(Equations(self.equations).names)

    def input_ports(self):
        """Variables named ``I_<population>`` that synapses may fill."""
        return {v for v in self.variables() if v.startswith("I_")}


def resolve_model_path(spec, relative_to=None):
    """A model given as a built-in name (``rowat_selverston``) or as a file path."""
    p = Path(spec)
    candidates = []
    if p.suffix:
        if relative_to is not None and not p.is_absolute():
            candidates.append(Path(relative_to).parent / p)
        candidates.append(p)
    else:
        candidates.append(equations_dir() / f"{spec}.eqs")
    for c in candidates:
        if c.is_file():
            return c
    return candidates[0]


def builtin_models():
    """Names of the shipped models."""
    return sorted(p.stem for p in equations_dir().glob("*.eqs"))


def load_model(spec, relative_to=None, referenced_from=None):
    """Read and check an equation file.

    Parameters
    ----------
    spec : str or Path
        Built-in model name or path of an ``.eqs`` file.
    relative_to : Path, optional
        A relative path is looked up beside this file first (the network file).
    referenced_from : tuple (file, key), optional
        Where the model was named, for the error message if it is missing.

    Raises
    ------
    InputError
        Missing file, unknown section or key, malformed parameter, equations that
        do not parse, or an output port that is not declared.
    """
    path = resolve_model_path(spec, relative_to)
    if not path.is_file():
        src, key = referenced_from or (None, None)
        raise InputError(f"equation file {str(path)!r} not found (built-in models: "
                         f"{', '.join(builtin_models())})", src, key)
    sections = _sections(path.read_text(encoding="utf-8"), path)
    params, comments = _parameters(sections["parameters"], path)
    ports = _ports(sections["ports"], path)
    eq_lines = [raw for _, raw in sections["equations"]]
    eq_lineno = [lineno for lineno, _ in sections["equations"]]
    equations = "\n".join(eq_lines)
    eqs = _parse_equations(eq_lines, eq_lineno, params, path)
    output, state, coupling, slow = _check_ports(ports, eqs.names, path)
    return NeuronModel(path.stem, path, equations, params, output, state, coupling=coupling,
                       slow_coupling=slow, comments=comments)


def _sections(text, path):
    """The file's lines by section: ``{section: [(line number, raw line), ...]}``."""
    sections = {s: [] for s in _SECTIONS}
    current = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        stripped = raw.strip()
        m = re.match(r"^\[(\w+)\]\s*(#.*)?$", stripped)
        if m:
            current = m.group(1)
            if current not in _SECTIONS:
                raise InputError(f"unknown section [{current}], expected one of "
                                 f"{', '.join('[' + s + ']' for s in _SECTIONS)}",
                                 path, f"line {lineno}")
            continue
        if not stripped or stripped.startswith("#"):
            continue
        if current is None:
            raise InputError("text before the first section; expected [equations]", path,
                             f"line {lineno}")
        sections[current].append((lineno, raw))
    if not sections["equations"]:
        raise InputError("no [equations] section", path)
    return sections


def _parameters(lines, path):
    """``[parameters]`` lines -> (defaults, comments)."""
    params, comments = {}, {}
    for lineno, raw in lines:
        body, _, comment = raw.partition("#")
        name, eq, value = body.partition("=")
        name = name.strip()
        if not eq or not _IDENT.match(name):
            raise InputError(f"expected 'name = value [unit]', got {raw.strip()!r}", path,
                             f"line {lineno}")
        if name in params:
            raise InputError(f"parameter {name!r} declared twice", path, f"line {lineno}")
        params[name] = parse_quantity(value.strip(), path, f"line {lineno} ({name})")
        comments[name] = comment.strip()
    return params, comments


def _ports(lines, path):
    """``[ports]`` lines -> ``{port: [variable, ...]}``."""
    ports = {}
    for lineno, raw in lines:
        body = raw.partition("#")[0]
        key, eq, value = body.partition("=")
        key = key.strip()
        if not eq or key not in _PORT_KEYS:
            raise InputError(f"unknown port line {raw.strip()!r}; expected one of "
                             f"{', '.join(_PORT_KEYS)} = VARIABLE", path, f"line {lineno}")
        ports[key] = [v.strip() for v in value.split(",") if v.strip()]
    return ports


def _parse_equations(eq_lines, eq_lineno, params, path):
    """Brian2 ``Equations`` of the section; every identifier declared somewhere."""
    from brian2 import Equations
    try:
        eqs = Equations("\n".join(eq_lines))
    except Exception as exc:  # Brian2 raises several types for syntax/unit errors
        bad = _first_bad_line(eq_lines, eq_lineno)
        raise InputError(f"equations do not parse: {str(exc).splitlines()[0] if str(exc) else exc!r}",
                         path, bad or "[equations]") from None
    undefined = sorted(set(eqs.identifiers) - set(params) - _builtin_names())
    if undefined:
        raise InputError(f"{', '.join(undefined)} used in the equations but declared neither "
                         "as a variable nor in [parameters]", path,
                         _line_using(eq_lines, eq_lineno, undefined[0]))
    clash = set(eqs.names) & set(params)
    if clash:
        raise InputError(f"{', '.join(sorted(clash))} declared both as a variable and as a "
                         "parameter", path, "[parameters]")
    return eqs


def _check_ports(ports, names, path):
    """(output, state, coupling, slow_coupling), each a declared variable."""
    if "output" not in ports or len(ports["output"]) != 1:
        raise InputError("missing 'output = VARIABLE' in [ports]", path, "[ports]")
    output = ports["output"][0]
    if output not in names:
        raise InputError(f"output {output!r} is not a variable of the equations "
                         f"(declared: {', '.join(sorted(names))})", path, "[ports] output")
    state = tuple(ports.get("state", ()))
    for s in state:
        if s not in names:
            raise InputError(f"state variable {s!r} is not declared in the equations", path,
                             "[ports] state")
    coupling = ports.get("coupling", [output])[0]
    if coupling not in names:
        raise InputError(f"coupling variable {coupling!r} is not declared in the equations",
                         path, "[ports] coupling")
    slow = ports.get("slow_coupling", [None])[0]
    if slow is not None and slow not in names:
        raise InputError(f"slow coupling variable {slow!r} is not declared in the equations",
                         path, "[ports] slow_coupling")
    return output, state, coupling, slow


#: names the builder and the driver declare for every group, besides a model's own
DRIVER_NAMES = frozenset({"side", "stim_channel"})


def _builtin_names():
    global _UNITS
    from brian2.core.functions import DEFAULT_CONSTANTS, DEFAULT_FUNCTIONS
    if _UNITS is None:
        _UNITS = _units_namespace()
    return (set(DEFAULT_FUNCTIONS) | set(DEFAULT_CONSTANTS) | set(_UNITS) | DRIVER_NAMES
            | {"t", "dt", "i", "N", "xi", "t_in_timesteps"})


def _line_using(lines, numbers, name):
    for raw, lineno in zip(lines, numbers):
        if re.search(rf"\b{re.escape(name)}\b", raw.partition("#")[0]):
            return f"line {lineno}"
    return "[equations]"


def _first_bad_line(lines, numbers):
    """Line number of the first equation line that does not parse on its own."""
    from brian2 import Equations
    for raw, lineno in zip(lines, numbers):
        try:
            Equations(raw)
        except Exception:
            return f"line {lineno}"
    return None
