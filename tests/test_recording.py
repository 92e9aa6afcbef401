"""The recording's network samples (PF, MN, SN rho) are what a StateMonitor records."""
from types import SimpleNamespace

import numpy as np
import pytest

from mlmp_brian.recording import SAMPLED, Recorder

DT = 0.01


def _reading(t):
    return SimpleNamespace(time=t, q=np.zeros(2), dq=np.zeros(2), fsr=np.zeros((2, 4)),
                           contact=np.zeros(2, bool), torso_rpy=np.zeros(3), gyro=np.zeros(3),
                           accel=np.zeros(3), com=np.zeros(3), base_position=np.zeros(3))


def _run(fail_at=None, duration=0.5):
    """The walking circuit open loop on a 10 ms static clock, recorded two ways: the
    Recorder (samples taken at the start of the next tick, as the closed loop does)
    and StateMonitors of the same subexpressions on the same clock.  A network
    operation changes a descending control every tick (so the samples depend on
    when they are taken) and, at tick ``fail_at``, stops the run without recording
    the tick (as the loop's checks do)."""
    from brian2 import StateMonitor, ms, network_operation, second
    from mlmp_brian import engine
    from mlmp_brian.network import build, load_network
    from mlmp_brian.periodic_network import PeriodicNetwork
    engine.configure()
    # the closed loop's names and structure: its compiled code serves here too
    cpg = build(load_network("nao_walking"), open_loop=False, static_dt=DT * 1000 * ms,
                name="loop", samples=SAMPLED.values())
    cpg.groups["RG"].V = np.random.default_rng(1).normal(0.0, 0.1, len(cpg.groups["RG"]))
    phi = cpg.groups["SN"].variables["phi"].get_value()
    alpha = cpg.groups["PF"].variables["alpha_MLR"].get_value()
    rec = Recorder(duration, DT, 2, 1, {}, {})
    rec.sample_from(cpg.groups)
    ticks = [0]

    @network_operation(clock=cpg.static_clock, when="start", name="rec_op")
    def op():
        rec.take_samples()
        k = ticks[0]
        ticks[0] += 1
        alpha[:] = 0.5 + 0.3 * np.sin(0.7 * k)
        phi[:] = 0.2 * np.cos(0.3 * k)
        if k == fail_at:
            net.stop()
            return
        rec.record(_reading(k * DT), np.zeros(1), {})

    mons = {key: StateMonitor(cpg.groups[pop], var, record=True, clock=cpg.static_clock,
                              when="start", order=1, name=f"rec_mon_{pop.lower()}")
            for key, (pop, var) in SAMPLED.items()}
    net = PeriodicNetwork(*cpg.objects, op, *mons.values())
    net.run(duration * second, namespace={})
    rec.finish()
    out = rec.arrays()
    return out, {key: np.asarray(getattr(mon, SAMPLED[key][1]), np.float32).T
                 for key, mon in mons.items()}


@pytest.mark.parametrize("fail_at", [None, 23])
def test_samples_equal_a_state_monitor_row_for_row(fail_at):
    out, monitored = _run(fail_at)
    n = len(out["t"])
    assert n == (50 if fail_at is None else fail_at)
    for key, values in monitored.items():
        assert out[key].shape == (n, values.shape[1])
        assert np.array_equal(out[key], values[:n]), key
        assert np.ptp(out[key], axis=0).max() > 0, key       # the samples move
