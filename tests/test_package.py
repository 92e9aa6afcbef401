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


def test_portable_flags_are_the_default_with_their_own_cache(tmp_path, monkeypatch):
    """By default the code is built portable (the baseline instruction set, no fast-math, no
    FMA contraction) into a cache of its own (Brian2's cache key does not include the
    flags); MLMP_BRIAN_FLAGS=native gives Brian2's flags in the plain cache; anything else
    is one clear error."""
    import os
    import platform
    import subprocess
    import sys
    code = ("from mlmp_brian import engine; engine.configure(); from brian2 import prefs; "
            "print(prefs.codegen.cpp.extra_compile_args_gcc); "
            "print(prefs.codegen.runtime.cython.cache_dir)")
    env = {k: v for k, v in os.environ.items() if k != "MLMP_BRIAN_FLAGS"}
    env["MLMP_BRIAN_CACHE"] = str(tmp_path / "c")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert "-ffast-math" not in out[0] and "-ffp-contract=off" in out[0]
    assert "-march=native" not in out[0]
    if platform.machine() == "x86_64":
        assert "-march=x86-64" in out[0]
    assert out[1] == str(tmp_path / "c") + "-portable"
    env["MLMP_BRIAN_FLAGS"] = "native"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert "-march=native" in out[0] and "-ffast-math" in out[0]
    assert out[1] == str(tmp_path / "c")
    env["MLMP_BRIAN_FLAGS"] = "turbo"
    res = subprocess.run([sys.executable, "-m", "mlmp_brian", "walk", "--duration", "0.1",
                          "--out", str(tmp_path / "w")], env=env, capture_output=True,
                         text=True)
    assert res.returncode == 2 and "MLMP_BRIAN_FLAGS: unknown value 'turbo'" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr     # before any import
