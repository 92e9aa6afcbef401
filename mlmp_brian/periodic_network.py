"""A Brian2 ``Network`` whose run loop follows a schedule worked out once.

Brian2's runtime ``Network.run`` decides at every time step which clocks are due
(comparing every clock's time), walks every active object to keep those on a
due clock, and calls each through ``BrianObject.run`` -> ``CodeObject.__call__``
-> ``run_block``.  In the closed loop (the RG layer on a 1 ms clock, everything
else on the 10 ms control tick) that bookkeeping costs more than the compiled
code it calls (about 0.2 ms of every tick's 0.4 ms of Brian2,
``benchmarks/profile_closed_loop.py``).

When every clock's ``dt`` is a whole multiple of the fastest clock's and the
clocks start together, the schedule repeats every ``lcm`` of those multiples:
:class:`PeriodicNetwork` computes, once per run, which objects run at each step
of the period (in Brian2's own order, ``Network.sorted_objects``) and calls the
compiled code of their code objects directly.  The same code objects run in the
same order on the same arrays, so a run is the same to the last bit as with
``Network.run`` (``tests/test_periodic_network.py``); stopping (``net.stop()``),
the end time, the clocks' ``t``/``timestep`` and ``after_run`` behave as there.
Anything else (a report, profiling, clocks that do not divide, a device other
than the runtime one) is left to Brian2's own loop.
"""
import functools
import gc
import math
import time

from brian2 import Network
from brian2.core.base import BrianObject
from brian2.devices.device import RuntimeDevice, get_device
from brian2.groups.group import Group


def _steps(clock, base):
    """``clock.dt`` in steps of the ``base`` clock, or None if not a whole number."""
    k = float(clock.dt_) / float(base.dt_)
    n = round(k)
    return n if n >= 1 and abs(k - n) < 1e-9 else None


def _callables(obj):
    """What running ``obj`` once calls: its compiled code blocks, or its own ``run``."""
    if type(obj).run is not BrianObject.run:        # e.g. a network operation
        return [obj.run]
    calls = []
    for codeobj in obj._code_objects:
        compiled = getattr(codeobj, "compiled_code", None)
        if compiled is None or getattr(codeobj, "nonconstant_values", None):
            calls.append(codeobj)                   # not Cython, or a namespace to refresh
            continue
        block = compiled.get("run")
        if block is not None:                       # None: an empty block, nothing to call
            calls.append(functools.partial(block.main, codeobj.namespace))
    return calls


class PeriodicNetwork(Network):
    """A ``brian2.Network`` that runs with a precomputed periodic schedule when it can
    (see the module docstring); otherwise it is Brian2's ``Network`` unchanged."""

    def _multiples(self, objects):
        """(base clock, {clock: its dt in base steps}) if the schedule is periodic, else None.

        Periodic: every ``dt`` a whole multiple of the fastest, the clocks at the same
        time now and due to end together (``Clock.set_interval`` has been called)."""
        clocks = {obj.clock for obj in objects}
        base = min(clocks, key=lambda c: c.dt_)
        multiples = {c: _steps(c, base) for c in clocks}
        if None in multiples.values():
            return None
        start = int(base.variables["timestep"].get_value()[0])
        for c, k in multiples.items():
            if (int(c.variables["timestep"].get_value()[0]) * k != start
                    or c._i_end * k != base._i_end):
                return None
        return base, multiples

    @staticmethod
    def _steps(objects, base, multiples):
        """[(calls, clocks to advance)] for each step of the period; a clock to advance
        is ``[timestep array, t array, dt (float), its timestep (int)]``."""
        start = int(base.variables["timestep"].get_value()[0])
        arrays = {c: [c.variables["timestep"].get_value(), c.variables["t"].get_value(),
                      float(c.variables["dt"].get_value()[0]),
                      int(c.variables["timestep"].get_value()[0])] for c in multiples}
        calls_of = [(obj, _callables(obj)) for obj in objects if obj.active]
        steps = []
        for i in range(math.lcm(*multiples.values())):
            due = {c for c, k in multiples.items() if (start + i) % k == 0}
            calls = [f for obj, fs in calls_of if obj.clock in due for f in fs]
            steps.append((calls, [arrays[c] for c in due]))
        return steps

    def run(self, duration, report=None, report_period=None, namespace=None, profile=None,
            level=0, **kwargs):
        device = get_device()
        objects = self.sorted_objects
        if (report is None and not profile and not kwargs and namespace is not None
                and objects and type(device) is RuntimeDevice
                and not device.build_options.get("profile", False)):
            t_end = self.t + duration
            self._clocks = {obj.clock for obj in objects}
            for clock in self._clocks:
                clock.set_interval(self.t, t_end)
            plan = self._multiples(objects)
            if plan is not None:
                return self._run_periodic(objects, *plan, duration, t_end, namespace)
        kw = {} if report_period is None else {"report_period": report_period}
        return super().run(duration, report=report, namespace=namespace, profile=profile,
                           level=level + 1, **kw, **kwargs)

    def _run_periodic(self, objects, base, multiples, duration, t_end, namespace):
        """Network.run's work (before_run, the loop, the end) with a periodic loop."""
        gc.collect()                                # as Network.run: warns of stray objects
        t_start = self.t
        self.before_run(namespace)                  # makes this run's code objects
        steps = self._steps(objects, base, multiples)
        timestep, t_base = (base.variables["timestep"].get_value(),
                            base.variables["t"].get_value())
        n_steps, period = int(base._i_end - timestep[0]), len(steps)
        device = get_device()
        start_time = time.time()
        Network._globally_running = True
        try:
            for n in range(n_steps):
                if self._stopped or Network._globally_stopped:
                    break
                self.t_ = t_base[0]
                calls, advance = steps[n % period]
                for call in calls:
                    call()
                for clock in advance:               # as Brian2: t = timestep * dt
                    step = clock[3] = clock[3] + 1
                    clock[0][0] = step
                    clock[1][0] = step * clock[2]
        finally:
            Network._globally_running = False
        end_time = time.time()
        self.t_ = base.t_ if (self._stopped or Network._globally_stopped) else float(t_end)
        device._last_run_time = end_time - start_time
        device._last_run_completed_fraction = ((self.t - t_start) / duration
                                               if duration > 0 else 1.0)
        for obj in objects:
            if isinstance(obj, Group):
                obj._check_for_invalid_states()
        self.after_run()
        self._profiling_info = None
