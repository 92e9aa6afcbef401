"""The ``mlmp`` command pins the libraries' CPU dispatch (mlmp_brian.cpu_pin)."""
import platform
import sys

import pytest

from mlmp_brian import cpu_pin

LINUX_X86 = sys.platform.startswith("linux") and platform.machine() == "x86_64"


def test_the_pinned_environment_masks_glibc_and_numpy_and_keeps_the_rest():
    env = cpu_pin.pinned_environment({"GLIBC_TUNABLES": "glibc.malloc.check=3", "X": "1"})
    assert env["X"] == "1" and env[cpu_pin.PIN_VAR] == "1"
    first, mask = env["GLIBC_TUNABLES"].split(":")
    assert first == "glibc.malloc.check=3" and mask == cpu_pin.GLIBC_MASK
    assert "-FMA" in mask.split("=")[1].split(",") and "-AVX2" in mask
    features = env["NPY_DISABLE_CPU_FEATURES"].split()
    assert features == cpu_pin.numpy_dispatch() and features        # every one NumPy has
    assert cpu_pin.pinned_environment({})["GLIBC_TUNABLES"] == cpu_pin.GLIBC_MASK


@pytest.mark.skipif(not LINUX_X86, reason="the pin applies on Linux x86-64")
def test_the_command_starts_itself_again_pinned_once(monkeypatch):
    calls = []
    monkeypatch.setattr(cpu_pin.os, "execve", lambda *a: calls.append(a))
    for name in (cpu_pin.PIN_VAR, "MLMP_BRIAN_FLAGS"):
        monkeypatch.delenv(name, raising=False)
    cpu_pin.exec_pinned(["walk", "--duration", "1"])
    (exe, argv, env), = calls
    assert exe == sys.executable
    assert argv == [sys.executable, "-m", "mlmp_brian", "walk", "--duration", "1"]
    assert env[cpu_pin.PIN_VAR] == "1" and cpu_pin.GLIBC_MASK in env["GLIBC_TUNABLES"]
    monkeypatch.setenv(cpu_pin.PIN_VAR, "1")             # pinned already: not again
    cpu_pin.exec_pinned(["walk"])
    monkeypatch.delenv(cpu_pin.PIN_VAR)
    monkeypatch.setenv("MLMP_BRIAN_FLAGS", "native")     # native: CPU-specific, no pin
    cpu_pin.exec_pinned(["walk"])
    assert len(calls) == 1
    assert cpu_pin.state()["pinned"] is False


def test_a_run_records_what_it_pinned(monkeypatch):
    from mlmp_brian.provenance import compiler
    monkeypatch.setenv(cpu_pin.PIN_VAR, "1")
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "AVX2")
    assert compiler()["cpu_dispatch"] == {"pinned": True, "npy_disable_cpu_features": "AVX2",
                                          "glibc_tunables": cpu_pin.os.environ.get(
                                              "GLIBC_TUNABLES")}
