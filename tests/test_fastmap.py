"""The C++ standalone fast path (mlmp_brian.fastmap) against the Cython runtime path."""
import numpy as np
import pytest

from mlmp_brian.fastmap import vectorise_source

PULSE = (1.0, 1.08, 5.0)


def _grid(n):
    g = np.linspace(0.0, 5.0, n)
    ss, sf = np.meshgrid(g, g, indexing="ij")
    return {"RG.sigma_s": np.repeat(ss.ravel(), 2), "RG.sigma_f": np.repeat(sf.ravel(), 2)}


def _cython_energy(n, duration, params):
    from mlmp_brian import engine
    from mlmp_brian.network import build, load_network
    from mlmp_brian.simulate import antiphase_pulses, run_network
    engine.configure("cython")
    cpg = build(load_network("one_joint"), replicas=n * n)
    for key, v in params.items():
        cpg.set_parameter(*key.split("."), v)
    out = run_network(cpg, duration, antiphase_pulses(*PULSE),
                      record=[("JOINT", "angle")], record_dt=0.01)
    return out


def test_vectorise_source_skips_colliding_scatter():
    loop = ("    for(int _idx=0; _idx<_ptr_array_s_N[0]; _idx++)\n    {\n"
            "        _ptr_array_g_x[_ptr_array_s__synaptic_post[_idx]] += w;\n    }\n")
    assert vectorise_source(loop, unique_post=())[1] == 0
    src, n = vectorise_source(loop, unique_post={"s"})
    assert n == 1 and "#pragma omp simd\n    for(int _idx" in src
    elementwise = ("    for(int _idx=0; _idx<_N; _idx++)\n    {\n"
                   "        _ptr_array_g_v[_idx] = v;\n    }\n")
    assert vectorise_source(elementwise)[1] == 1
    other = elementwise.replace("_ptr_array_g_v[_idx] =", "_ptr_array_g_v[j] =")
    assert vectorise_source(other)[1] == 0


def test_standalone_map_matches_cython_runtime():
    from mlmp_brian.fastmap import StandaloneMap
    from mlmp_brian.simulate import antiphase_pulses
    n, duration = 6, 3.0
    params = _grid(n)
    fm = StandaloneMap("one_joint", n * n, duration, antiphase_pulses(*PULSE), params,
                       record=["JOINT.angle"], record_dt=0.01)
    assert "cpg_rg_stateupdater_codeobject" in fm.vectorised
    assert "cpg_mn_to_joint_summed_variable_I_mn_post_codeobject" not in fm.vectorised
    fast = fm.run(params)
    ref = _cython_energy(n, duration, params)
    np.testing.assert_allclose(fast["energy"], ref["energy"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(fast["JOINT.angle"], ref["JOINT.angle"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(fast["t"], ref["t"])
    # a re-run with new values, no recompilation, against a new runtime build
    swapped = {"RG.sigma_s": params["RG.sigma_f"], "RG.sigma_f": params["RG.sigma_s"]}
    again = fm.run(swapped)
    ref2 = _cython_energy(n, duration, swapped)
    np.testing.assert_allclose(again["energy"], ref2["energy"], rtol=1e-6, atol=1e-9)
    assert not np.allclose(again["energy"], fast["energy"])
