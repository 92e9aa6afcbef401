"""The tick's latency (docs/concepts-tick.md): the CPG with the loop's updater order and a
``network_operation`` at ``when="start"`` as the loop's, without the body."""
import numpy as np
import pytest

TICK = 0.01     # s


def _run(kick, ticks=7):
    """What ticks 0..ticks-1 read (I_mn, V) when tick 3 writes ``kick`` ("phi" or "drive")."""
    from brian2 import Network, network_operation, second
    from mlmp_brian import engine
    from mlmp_brian.closed_loop import order_summed_updaters
    from mlmp_brian.network import build, load_network
    engine.configure()
    cpg = build(load_network("nao_walking"), open_loop=False, static_dt=TICK * second,
                name="loop")
    order_summed_updaters(cpg)
    v = {p: g.variables for p, g in cpg.groups.items()}
    phi, i_mn = v["SN"]["phi"].get_value(), v["JOINT"]["I_mn"].get_value()
    drive, V = v["RG"]["i_drive"].get_value(), v["RG"]["V"].get_value()
    V[:] = np.linspace(-1e-3, 1e-3, len(V))
    seen = []

    @network_operation(dt=TICK * second, when="start", name="body_coupling")
    def tick(t):
        seen.append((i_mn.copy(), V.copy()))           # what this tick reads
        if int(round(float(t / second) / TICK)) == 3:  # ... and what it writes last
            if kick == "phi":
                phi[:] = phi + 1.0
            elif kick == "drive":
                drive[:] = 5.0

    Network(*cpg.objects, tick).run(ticks * TICK * second, namespace={})
    return seen


@pytest.fixture(scope="module")
def runs():
    return {k: _run(k) for k in (None, "phi", "drive")}


def _first_change(runs, kick, which):
    base = runs[None]
    return next(k for k, seen in enumerate(runs[kick])
                if not np.array_equal(seen[which], base[k][which]))


def test_a_sensor_reading_reaches_the_joint_targets_one_tick_later(runs):
    assert _first_change(runs, "phi", 0) == 4          # I_mn read by tick 4


def test_an_injected_current_reaches_v_next_tick_and_the_targets_two_ticks_later(runs):
    assert _first_change(runs, "drive", 1) == 4        # RG V at t_4
    assert _first_change(runs, "drive", 0) == 5        # I_mn read by tick 5
