"""Where the shipped data lives: network/equation files and the robot model.

Works both from an installed package (data inside ``mlmp_brian``) and from a
source checkout (data in the top-level ``networks/`` and ``robot/`` folders).
"""
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _data_dir(name):
    inside = _PKG / name
    if inside.is_dir():
        return inside
    beside = _PKG.parent / name
    if beside.is_dir():
        return beside
    raise FileNotFoundError(f"mlmp_brian data folder '{name}' not found next to {_PKG}")


def networks_dir():
    """Folder of the shipped network files (``*.toml``)."""
    return _data_dir("networks")


def equations_dir():
    """Folder of the shipped neuron-model equation files (``*.eqs``)."""
    return networks_dir() / "equations"


def robot_dir():
    """Folder of the shipped NAO model."""
    return _data_dir("robot")


def find_network(name_or_path):
    """Resolve a network given as a path or as the name of a shipped file."""
    p = Path(name_or_path)
    if p.suffix == "" and not p.exists():
        p = networks_dir() / f"{name_or_path}.toml"
    elif not p.exists() and (networks_dir() / p.name).exists():
        p = networks_dir() / p.name
    return p


def find_shipped(folder, name_or_path):
    """A path, or the name of a file shipped in ``networks/FOLDER/NAME.toml`` (sweeps, tunes)."""
    p = Path(name_or_path)
    if not p.exists() and p.suffix == "":
        shipped = networks_dir() / folder / f"{p.name}.toml"
        if shipped.is_file():
            return shipped
    return p


def shipped(folder):
    """Paths of the files shipped in ``networks/FOLDER/`` (sweeps, tunes)."""
    return sorted((networks_dir() / folder).glob("*.toml"))
