"""Where a closed-loop walk's time goes: the body's calls, each part of the tick, Brian2.

1. A flat walk of ``--duration`` s (the default circuit, recovery program off, as
   ``bench_closed_loop.py``) with every part of the tick timed inside the walk
   (the body's ``set_targets``, ``step``, ``sensors``; the descending controller,
   the sensor map, phase resetting, the recorder, the checks, ...); what is left of
   the wall time is Brian2's: the start of ``Network.run`` (code generation) and,
   between ticks, its code objects and scheduler.
2. The same network run with an empty tick (nothing but Brian2): its cost per tick.

Run: ``python benchmarks/profile_closed_loop.py [--duration 20]``; prints one JSON
object (ms per control tick, and the load average).  Absolute times follow the
machine's speed; compare the parts within one run.
"""
import argparse
import functools
import json
import os
import time

TICK_PARTS = {"descending": ("descending", "step"), "ramp": ("ramp", "step"),
              "schedule": ("schedule", "step"), "joint_layer": (None, "joint_angle"),
              "motor_map": ("motor", "step"), "latency": ("delay", "step"),
              "sensor_noise": ("noise", "apply"), "sensor_map": ("sensor_map", "step"),
              "phase_reset": ("phase_reset", "step"), "programs": ("programs", "step"),
              "pulses": ("pulses", "current"), "recorder": ("recorder", "record")}
BODY_PARTS = ("set_targets", "step", "sensors", "fell", "ground_slope_deg")


def _timed(obj, name, key, acc):
    f = getattr(obj, name)

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            acc[key] = acc.get(key, 0.0) + time.perf_counter() - t
    setattr(obj, name, wrapper)


def _loop(duration):
    from mlmp_brian.closed_loop import ClosedLoop, LoopConfig
    from mlmp_brian.network import load_network
    from mlmp_brian.scenarios import get_scenario
    spec = load_network(get_scenario("flat").network)
    return ClosedLoop(spec, LoopConfig(duration=duration, reflex=False))


def profiled_walk(duration):
    """One walk with its parts timed (ms per tick) and Brian2's share."""
    import mlmp_brian.closed_loop as cl
    loop = _loop(duration)
    acc, first = {}, []
    try:
        for name in BODY_PARTS:
            _timed(loop.body, name, f"body.{name}", acc)
        for key, (owner, name) in TICK_PARTS.items():
            obj = loop if owner is None else getattr(loop, owner)
            if obj is not None:
                _timed(obj, name, key, acc)
        for name in ("network_problem", "body_problem"):
            _timed(cl, name, f"checks.{name}", acc)
        _timed(loop, "tick", "tick", acc)
        tick = loop.tick
        loop.tick = lambda: (first or first.append(time.perf_counter()), tick())
        t0 = time.perf_counter()
        loop.run()
        wall = time.perf_counter() - t0
        n = loop.tick_count
    finally:
        loop.close()
    physics = sum(acc.get(f"body.{p}", 0.0) for p in ("set_targets", "step", "sensors"))
    start = first[0] - t0
    ms = {k: round(v / n * 1e3, 4) for k, v in sorted(acc.items(), key=lambda kv: -kv[1])}
    return {"ticks": n, "wall_s": round(wall, 3), "physics_ms": round(physics / n * 1e3, 4),
            "tick_python_ms": round((acc["tick"] - physics) / n * 1e3, 4),
            "brian2_start_s": round(start, 3),
            "brian2_between_ticks_ms": round((wall - acc["tick"] - start) / n * 1e3, 4),
            "ratio_in_loop": round(physics / wall, 4), "parts_ms": ms}


def empty_tick(duration):
    """The network alone: the loop's Brian2 objects with a tick that does nothing."""
    loop = _loop(duration)
    first = []
    loop.tick = lambda: first or first.append(time.perf_counter())
    try:
        t0 = time.perf_counter()
        loop.run()
        wall = time.perf_counter() - t0
    finally:
        loop.close()
    n = round(duration / loop.config.control_dt)
    return {"start_s": round(first[0] - t0, 3),
            "per_tick_ms": round((wall - (first[0] - t0)) / n * 1e3, 4)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated s (default 20)")
    args = ap.parse_args(argv)
    before = os.getloadavg()
    out = {"walk": profiled_walk(args.duration), "empty_tick": empty_tick(args.duration),
           "load_average": {"before": before, "after": os.getloadavg()}}
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
