"""PeriodicNetwork runs the same code objects in the same order as Brian2's Network.run."""
import numpy as np
import pytest


def _small(net_class, stop_at=None, dts=(1.0, 10.0), duration=0.2):
    """Two groups on a fast and a slow clock, a summed variable from the fast into
    the slow one, a network operation writing into the fast one and monitors on both."""
    from brian2 import (Clock, NeuronGroup, StateMonitor, Synapses, ms, network_operation,
                        second)
    from mlmp_brian import engine
    engine.configure()
    fast, slow = Clock(dts[0] * ms, name="t_fast"), Clock(dts[1] * ms, name="t_slow")
    a = NeuronGroup(3, "dv/dt = (-v + drive + sin(2*pi*5*t/second)) / (20*ms) : 1\ndrive : 1",
                    method="rk4", clock=fast, namespace={}, name="t_a")
    b = NeuronGroup(2, "x = tanh(y) : 1\ny : 1", clock=slow, namespace={}, name="t_b")
    s = Synapses(a, b, "w : 1\ny_post = w * v_pre : 1 (summed)", clock=slow, namespace={},
                 name="t_ab")
    s.connect(True)
    s.w = "0.1 * (i + 1) - 0.2 * j"
    a.v = [0.1, -0.2, 0.3]
    seen = []

    @network_operation(clock=slow, when="start", name="t_op")
    def op():
        seen.append(float(a.v_[0]))
        a.drive_[:] = np.cos(len(seen) * 0.3) * np.arange(3)
        if stop_at is not None and len(seen) == stop_at:
            net.stop()

    mon_a = StateMonitor(a, "v", record=True, clock=fast, name="t_mon_a")
    mon_b = StateMonitor(b, "x", record=True, clock=slow, name="t_mon_b")
    net = net_class(a, b, s, op, mon_a, mon_b)
    net.run(duration * second, namespace={})
    return {"v": np.array(mon_a.v), "t_a": np.array(mon_a.t_), "x": np.array(mon_b.x),
            "t_b": np.array(mon_b.t_), "seen": np.array(seen), "net_t": _value(net.t_),
            "clock_t": tuple(float(c.variables["t"].get_value()[0]) for c in (fast, slow))}


def _value(t):
    """A network's ``t_``: a float, or after a stop (as Brian2 sets it) the clock's view."""
    return t if isinstance(t, float) else float(t[:])


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k


@pytest.mark.parametrize("stop_at", [None, 7])
def test_the_same_run_as_brian2s_loop(stop_at):
    from brian2 import Network
    from mlmp_brian.periodic_network import PeriodicNetwork
    ours, brian2s = _small(PeriodicNetwork, stop_at), _small(Network, stop_at)
    _same(ours, brian2s)
    assert len(ours["seen"]) == (20 if stop_at is None else stop_at)
    # a stop ends the run after the step it came in (here the slow clock's 7th, at 60 ms)
    assert len(ours["t_a"]) == (200 if stop_at is None else 10 * (stop_at - 1) + 1)


def test_clocks_that_do_not_divide_run_brian2s_loop():
    from brian2 import Network
    from mlmp_brian.periodic_network import PeriodicNetwork
    _same(_small(PeriodicNetwork, dts=(1.0, 1.5)), _small(Network, dts=(1.0, 1.5)))


def test_the_schedule_is_periodic_only_when_the_clocks_divide():
    from brian2 import Clock, NeuronGroup, ms, second
    from mlmp_brian.periodic_network import PeriodicNetwork

    def plan(dt_slow, duration):
        fast, slow = Clock(1 * ms), Clock(dt_slow * ms)
        net = PeriodicNetwork(NeuronGroup(1, "v : 1", clock=fast, namespace={}),
                              NeuronGroup(1, "u : 1", clock=slow, namespace={}))
        for c in (fast, slow):
            c.set_interval(net.t, duration * second)
        return net._multiples(net.sorted_objects)

    base, multiples = plan(10.0, 0.2)
    assert float(base.dt_) == pytest.approx(1e-3)
    assert sorted(multiples.values()) == [1, 10]
    assert plan(1.5, 0.2) is None            # not a whole multiple
    assert plan(10.0, 0.015) is None         # the slow clock would run past the end


def test_a_walk_is_the_same_as_with_brian2s_loop(monkeypatch):
    """A closed-loop walk's whole recording equals, bit for bit, that of the same walk
    run by Brian2's own Network.run."""
    from brian2 import Network
    from mlmp_brian import periodic_network
    from mlmp_brian.closed_loop import ClosedLoop, LoopConfig
    from mlmp_brian.network import load_network
    from mlmp_brian.scenarios import get_scenario

    def walk():
        loop = ClosedLoop(load_network(get_scenario("flat").network), LoopConfig(duration=3.0))
        try:
            loop.run()
            rec = {k: np.array(v) for k, v in loop.recorder.arrays().items()}
            return rec, loop.tick_count, float(loop.net.t_)
        finally:
            loop.close()

    ours = walk()
    monkeypatch.setattr(periodic_network.PeriodicNetwork, "run",
                        lambda self, duration, **kw: Network.run(self, duration, **kw))
    brian2s = walk()
    assert ours[1:] == brian2s[1:] == (300, pytest.approx(3.0))
    assert ours[0].keys() == brian2s[0].keys()
    for k in ours[0]:
        assert np.array_equal(ours[0][k], brian2s[0][k],
                              equal_nan=ours[0][k].dtype.kind == "f"), k
