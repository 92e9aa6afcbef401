"""The installed package carries every data file of the checkout, under mlmp_brian."""
from pathlib import Path

import pytest

import mlmp_brian
from mlmp_brian.resources import networks_dir, robot_dir

CHECKOUT = Path(__file__).resolve().parent.parent


def data_files(root, patterns=("*.toml", "*.eqs", "*.urdf", "*.json")):
    return sorted(str(p.relative_to(root)) for pat in patterns for p in root.rglob(pat)
                  if "__pycache__" not in p.parts)


@pytest.mark.skipif(not (CHECKOUT / "setup.py").is_file(), reason="needs the source checkout")
@pytest.mark.parametrize("name,installed", [("networks", networks_dir), ("robot", robot_dir)])
def test_installed_data_matches_checkout(name, installed):
    expected = data_files(CHECKOUT / name)
    assert expected, f"no data files found in {CHECKOUT / name}"
    assert data_files(installed()) == expected


def test_subpackages_importable_under_mlmp_brian():
    import mlmp_brian.analysis
    import mlmp_brian.figures
    assert Path(mlmp_brian.analysis.__file__).parent.name in ("analysis",)
    assert mlmp_brian.__version__


def test_installed_python_modules_match_checkout():
    """Every module of the checkout's mlmp_brian/ (commands included) is installed."""
    pkg = Path(mlmp_brian.__file__).resolve().parent
    src = CHECKOUT / "mlmp_brian"
    if not src.is_dir():
        pytest.skip("needs the source checkout")
    expected = sorted(str(p.relative_to(src)) for p in src.rglob("*.py"))
    assert sorted(str(p.relative_to(pkg)) for p in pkg.rglob("*.py")
                  if p.parts[len(pkg.parts)] not in ("analysis", "figures", "networks", "robot")
                  ) == expected


def test_cli_lists_every_command():
    from mlmp_brian.cli import COMMANDS, build_parser
    text = build_parser().format_help()
    for name in COMMANDS:           # module joint_program is the command joint-program
        assert name.replace("_", "-") in text
