"""The derived state-update code kept on disk, and the network's two clocks."""
import os
import subprocess
import sys

import pytest

KEY = """
from brian2 import Equations
from mlmp_brian.network import load_network
from mlmp_brian.stateupdater_cache import cache_key
m = load_network("one_joint").models["RG"]
print(cache_key("rk4", Equations(m.full_equations("side : 1 (constant)")), None, None))
"""


@pytest.fixture
def cache(tmp_path):
    from brian2 import prefs
    before = prefs.codegen.runtime.cython.cache_dir
    prefs.codegen.runtime.cython.cache_dir = str(tmp_path)
    yield tmp_path / "stateupdaters"
    prefs.codegen.runtime.cython.cache_dir = before


def _rg_equations():
    from brian2 import Equations
    from mlmp_brian.network import load_network
    return Equations(load_network("one_joint").models["RG"].full_equations(""))


def test_the_cached_code_is_brian2s_and_is_read_back(cache, monkeypatch):
    from brian2.stateupdaters.explicit import rk4
    from mlmp_brian.stateupdater_cache import CachedMethod
    eqs = _rg_equations()
    method = CachedMethod("rk4")
    code = method(eqs)
    assert code == rk4(eqs) and "__k_4_V" in code
    assert [p.suffix for p in cache.iterdir()] == [".txt"]

    def derive(*args):
        raise AssertionError("derived again")
    monkeypatch.setattr(method, "method", derive)
    assert method(eqs) == code                      # from the file
    other = _rg_equations().substitute(tau_m="tau_x")
    with pytest.raises(AssertionError):             # other equations: another file
        method(other)


def test_the_key_does_not_depend_on_the_hash_seed():
    keys = {subprocess.run([sys.executable, "-c", KEY], capture_output=True, text=True,
                           check=True, env=dict(os.environ, PYTHONHASHSEED=str(seed))
                           ).stdout.split()[-1] for seed in (1, 4, 7)}
    assert len(keys) == 1


def test_an_unknown_or_listed_method_is_left_to_brian2():
    from mlmp_brian.stateupdater_cache import CachedMethod, cached_method
    assert isinstance(cached_method("euler"), CachedMethod)
    assert cached_method("no_such_method") == "no_such_method"
    assert cached_method(["rk4", "euler"]) == ["rk4", "euler"]


def test_every_object_of_a_closed_loop_network_runs_on_one_of_two_clocks():
    from brian2 import second
    from mlmp_brian.network import build, load_network
    spec = load_network("nao_walking")
    cpg = build(spec, open_loop=False, static_dt=0.01 * second, name="loop")  # as the loop
    assert {o.clock for o in cpg.objects} == {cpg.rg_clock, cpg.static_clock}
    assert cpg.rg_clock.dt == spec.dt and cpg.static_clock.dt == 0.01 * second
    open_loop = build(spec)
    assert open_loop.rg_clock is open_loop.static_clock
