"""The Brian2 RG cell against an independent integration of paper eqs. 1-2 (and 8).

The reference is written here from the paper's equations, not from the package's
equation file, and integrated with SciPy's adaptive Runge-Kutta at tight tolerance.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mlmp_brian.simulate import Pulse
from mlmp_brian.single_cell import period_and_amplitude, simulate_cell

# (name, sigma_f, sigma_s, tau_m, pulse amplitude): mlmp_parameters.md, i_inj factor 5
# for the quiescent cell
SETTINGS = [
    ("oscillator", 1.5, 4.6, 0.1, 1.0),
    ("plateau", 5.0, 0.1, 0.1, 1.0),
    ("quiescent", 0.5, 0.5, 0.1, 5.0),
    ("almost", 0.9, 5.0, 0.1, 1.0),
]
PULSE = (1.0, 1.08)
DURATION = 30.0


def reference(sigma_f, sigma_s, tau_m, amp, A_f=5.0, E_s=0.0, sigma_in=None,
              sigma_out=None):
    tau_s = 20 * tau_m
    s_in = sigma_s if sigma_in is None else sigma_in
    s_out = sigma_s if sigma_out is None else sigma_out

    def rhs(t, y, i_inj):
        V, q = y
        fast = V - A_f * np.tanh((sigma_f / A_f) * V)
        q_inf = (s_in if V < E_s else s_out) * (V - E_s)
        return [-(fast + q - i_inj) / tau_m, (-q + q_inf) / tau_s]

    t_all, y_all = [], []
    y0 = [0.0, 0.0]
    for (a, b, i) in ((0.0, PULSE[0], 0.0), (PULSE[0], PULSE[1], amp), (PULSE[1], DURATION, 0.0)):
        t_eval = np.arange(np.ceil(a / 1e-3 - 1e-9), np.floor(b / 1e-3 + 1e-9)) * 1e-3
        sol = solve_ivp(rhs, (a, b), y0, args=(i,), method="DOP853", rtol=1e-10,
                        atol=1e-12, t_eval=t_eval, dense_output=True)
        t_all.append(sol.t)
        y_all.append(sol.y)
        y0 = sol.sol(b)
    return np.concatenate(t_all), np.concatenate(y_all, axis=1)


def damped_period(t, v, t0):
    """Mean interval between the first successive maxima after t0 (damped oscillation)."""
    sel = t > t0
    t, v = t[sel], v[sel]
    peaks = np.nonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > 1e-9))[0] + 1
    return float(np.mean(np.diff(t[peaks[:3]]))) if peaks.size >= 2 else float("nan")


@pytest.mark.parametrize("name,sigma_f,sigma_s,tau_m,amp", SETTINGS)
def test_cell_matches_independent_integration(name, sigma_f, sigma_s, tau_m, amp):
    trace = simulate_cell({"sigma_f": sigma_f, "sigma_s": sigma_s, "tau_m": tau_m,
                           "tau_s": 20 * tau_m},
                          DURATION, [Pulse(PULSE[0], PULSE[1], amp)])
    t, V = trace["t"], trace["V"][:, 0]
    tr, yr = reference(sigma_f, sigma_s, tau_m, amp)
    n = min(t.size, tr.size)
    assert np.allclose(t[:n], tr[:n])
    V, Vr = V[:n], yr[0, :n]
    # amplitude of the response (whole run after the pulse) within 1 %
    after = t[:n] >= PULSE[0]
    amp_b, amp_r = np.ptp(V[after]), np.ptp(Vr[after])
    assert amp_r > 0.05
    assert abs(amp_b - amp_r) <= 0.01 * amp_r, (amp_b, amp_r)
    if name == "oscillator":
        pb, ab = period_and_amplitude(t[:n], V)
        pr, ar = period_and_amplitude(t[:n], Vr)
        assert np.isfinite(pr) and pr > 0.3
        assert abs(pb - pr) <= 0.01 * pr
        assert abs(ab - ar) <= 0.01 * ar
    elif name == "almost":
        pb, pr = damped_period(t[:n], V, PULSE[1]), damped_period(t[:n], Vr, PULSE[1])
        assert np.isfinite(pr)
        assert abs(pb - pr) <= 0.01 * pr
        assert abs(V[-1]) < 0.05 * amp_r  # decays back to rest
    elif name == "plateau":
        # stays on the depolarised branch after the pulse
        assert Vr[-1] > 1.0 and abs(V[-1] - Vr[-1]) <= 0.01 * abs(Vr[-1])
    elif name == "quiescent":
        assert abs(Vr[-1]) < 1e-3 and abs(V[-1]) < 1e-3


def test_asymmetric_slow_conductance_eq8():
    kw = dict(sigma_f=1.5, sigma_s=4.6, tau_m=0.1, amp=1.0, sigma_in=2.0, sigma_out=6.0)
    trace = simulate_cell({"sigma_f": 1.5, "sigma_s": 4.6, "tau_m": 0.1, "tau_s": 2.0,
                           "sigma_in": 2.0, "sigma_out": 6.0},
                          DURATION, [Pulse(PULSE[0], PULSE[1], 1.0)])
    tr, yr = reference(**kw)
    n = min(trace["t"].size, tr.size)
    pb, ab = period_and_amplitude(trace["t"][:n], trace["V"][:n, 0])
    pr, ar = period_and_amplitude(tr[:n], yr[0, :n])
    assert abs(pb - pr) <= 0.01 * pr and abs(ab - ar) <= 0.01 * ar
    # and eq. 8 really changes the cell: the symmetric cell has another period
    ts, ys = reference(1.5, 4.6, 0.1, 1.0)
    ps, _ = period_and_amplitude(ts, ys[0])
    assert abs(ps - pr) > 0.02 * pr


def test_linear_analysis_onset_of_oscillation():
    """Near rest the cell oscillates only above sigma_f = 1 + tau_m / tau_s."""
    sf = np.array([0.9, 1.0, 1.1, 1.3])
    trace = simulate_cell({"sigma_f": sf, "sigma_s": np.full(4, 4.6), "tau_m": 0.1,
                           "tau_s": 2.0}, 40.0, [Pulse(1.0, 1.08, 1.0)], n=4, record_dt=0.01)
    late = trace["t"] > 30
    ptp = np.ptp(trace["V"][late], axis=0)
    assert ptp[0] < 1e-3 and ptp[1] < 1e-3      # below 1.05: decays
    assert ptp[2] > 1.0 and ptp[3] > 1.0        # above: sustained oscillation
