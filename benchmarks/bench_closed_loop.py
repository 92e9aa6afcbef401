"""Cost of the neural side and the coupling against the physics alone, and peak memory.

1. A closed-loop ``flat`` walk (Brian2 CPG + network_operation + PyBullet) of
   ``--duration`` s, recording the joint targets it sent.
2. In the same process, a fresh body replaying exactly those targets, one
   control tick at a time (``set_targets``, ``step``, ``sensors``): the physics
   alone.
3. The ratio of the two real-time factors (issue 22's goal >= 0.9: the neural
   side and the coupling at most a tenth of the tick's time), and what the
   neural side and the coupling cost per control tick (ms); the same from the
   process's CPU time (``ratio_cpu``), which a shared machine's waits for a core
   do not inflate.  The replay starts as the walk did (posture, jitter, seed) and
   gets the targets exactly as sent, so it walks the same walk bit for bit
   (``same_walk``: the final centre of mass equal).  ``ratio_in_loop`` is the
   physics' share of the walk's own wall time (the body's calls timed inside the
   walk, tick by tick): the same quantity, immune to the machine's speed
   drifting between the walk and the replay.
4. ``--repeat N`` pairs (walk, replay), each pair under the same machine load:
   the median ratio and its spread, with the load average before and after.
5. With ``--memory``, the peak resident memory of ``mlmp walk --scenario long``
   (250 s, with its analysis and plots) in a child process (goal < 500 MB).

The output names the compiler flags the network's code was built with
(``MLMP_BRIAN_FLAGS``: portable by default, or native).

Run: ``python benchmarks/bench_closed_loop.py [--duration 20] [--repeat 3] [--memory]``.
"""
import argparse
import json
import os
import statistics
import resource
import subprocess
import sys
import tempfile
import time
import warnings


def closed_loop(duration):
    from mlmp_brian.closed_loop import ClosedLoop, LoopConfig
    from mlmp_brian.loop.motor_map import start_posture
    from mlmp_brian.network import load_network
    from mlmp_brian.scenarios import get_scenario
    spec = load_network(get_scenario("flat").network)      # the default walking network
    loop = ClosedLoop(spec, LoopConfig(duration=duration, reflex=False))
    sent = []                 # the targets exactly as sent (the recording keeps float32)
    in_body = [0.0]           # s spent in the body's calls during the walk (the physics)
    body = loop.body

    def timed(call, keep=False):
        def wrapper(*args):
            t = time.perf_counter()
            if keep:
                sent.append(args[0][1].copy())
            out = call(*args)
            in_body[0] += time.perf_counter() - t
            return out
        return wrapper
    body.set_targets = timed(body.set_targets, keep=True)
    body.step, body.sensors = timed(body.step), timed(body.sensors)
    try:
        # compile the generated code before timing (first run of a fresh cache)
        t0, c0 = time.perf_counter(), time.process_time()
        loop.run()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return {"simulated_s": float(loop.body.time), "wall_s": wall, "cpu_s": cpu,
                "physics_in_loop_s": in_body[0],
                "targets": sent, "names": list(loop.target_names),
                "com_x_m": float(loop.body.com()[0]),
                "fell_at": loop.fell_at, "sole_spin": loop.body.sole_spin,
                # what else the loop's body was made with: a replay given these starts
                # where the walk started (bench_physics.py)
                "body_options": {"posture_jitter": loop.body.posture_jitter,
                                 "seed": loop.body.seed,
                                 "posture": start_posture(spec, 0.0)
                                 if spec.body["start"] == "network" else None}}
    finally:
        loop.close()


def physics_only(names, targets, control_dt=0.01, sole_spin=0.0, prepare=None, **body_options):
    """Replay ``targets`` (ticks, joints) on a fresh body, physics only; timings (s).

    ``body_options`` go to :class:`~mlmp_brian.body.NaoBody` and ``prepare(body)``
    runs before the clock starts (benchmarks/bench_physics.py varies the physics
    with them).  ``step_s`` and ``sensors_s`` split the wall time between
    ``body.step()`` and ``body.sensors()``; ``fell`` is whether the replayed body
    lies fallen at the end (a fallen body's contacts cost differently), ``com_x_m``
    how far forward its centre of mass got (m).
    """
    from mlmp_brian.body import NaoBody
    with NaoBody(control_dt=control_dt, sole_spin=sole_spin, **body_options) as body:
        if prepare is not None:
            prepare(body)
        step_s = sensors_s = 0.0
        t0, c0 = time.perf_counter(), time.process_time()
        for row in targets:
            body.set_targets((names, row))
            t1 = time.perf_counter()
            body.step()
            t2 = time.perf_counter()
            body.sensors()
            sensors_s += time.perf_counter() - t2
            step_s += t2 - t1
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return {"simulated_s": float(body.time), "wall_s": wall, "cpu_s": cpu, "step_s": step_s,
                "sensors_s": sensors_s, "fell": body.fell(),
                "com_x_m": float(body.com()[0])}


def pair(duration):
    """One closed-loop walk and its physics-only replay: RTFs, ratio, ms per tick."""
    cl = closed_loop(duration)
    # the same body, start and commands: the replay walks the walk again, bit for bit
    ph = physics_only(cl["names"], cl["targets"], sole_spin=cl["sole_spin"],
                      **cl["body_options"])
    ticks = len(cl["targets"])
    return {"closed_loop": {"simulated_s": cl["simulated_s"], "wall_s": cl["wall_s"],
                            "real_time_factor": cl["simulated_s"] / cl["wall_s"],
                            "fell_at_s": cl["fell_at"]},
            "physics_only": {"simulated_s": ph["simulated_s"], "wall_s": ph["wall_s"],
                             "real_time_factor": ph["simulated_s"] / ph["wall_s"],
                             "same_walk": ph["com_x_m"] == cl["com_x_m"], "fell": ph["fell"]},
            "ratio": (cl["simulated_s"] / cl["wall_s"]) / (ph["simulated_s"] / ph["wall_s"]),
            "ratio_cpu": ph["cpu_s"] / cl["cpu_s"],
            # the same share measured inside the walk, tick by tick: immune to the
            # machine's speed drifting between the walk and the replay
            "ratio_in_loop": cl["physics_in_loop_s"] / cl["wall_s"],
            "neural_ms_per_tick": (cl["wall_s"] - ph["wall_s"]) / ticks * 1e3,
            "neural_cpu_ms_per_tick": (cl["cpu_s"] - ph["cpu_s"]) / ticks * 1e3,
            "physics_ms_per_tick": ph["wall_s"] / ticks * 1e3}


def peak_memory_long(duration=250.0, out=None):
    """Peak RSS (MB) of ``mlmp walk --scenario long`` in a child process."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = out or tmp
        cmd = [sys.executable, "-m", "mlmp_brian", "walk", "--scenario", "long",
               "--duration", str(duration), "--out", tmp]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
        peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        summary = None
        try:
            with open(f"{tmp}/summary.json") as fh:
                summary = json.load(fh)
        except OSError:
            pass
    return {"peak_rss_mb": peak_kb / 1024.0, "wall_s": wall, "returncode": proc.returncode,
            "summary": summary and {k: summary.get(k) for k in
                                    ("fell", "fall_time_s", "simulated_s", "distance_m",
                                     "poincare")}}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="flat walk (s)")
    parser.add_argument("--memory", action="store_true",
                        help="also measure the peak memory of a 250 s 'long' run")
    parser.add_argument("--repeat", type=int, default=1, help="pairs of walk and replay")
    parser.add_argument("--memory-duration", type=float, default=250.0)
    parser.add_argument("--long-out", default=None, help="keep the long run's output here")
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore")
    # warm up the compiled-code cache so that compilation is not timed
    closed_loop(0.05)
    load_before = os.getloadavg()
    pairs = [pair(args.duration) for _ in range(args.repeat)]
    ratios = [p["ratio"] for p in pairs]
    from mlmp_brian.engine import FLAG_SETS
    from mlmp_brian.provenance import compiler
    cpu = [p["ratio_cpu"] for p in pairs]
    inloop = [p["ratio_in_loop"] for p in pairs]
    out = {"pairs": pairs, "ratio": statistics.median(ratios),
           "ratio_spread": [min(ratios), max(ratios)],
           "ratio_cpu": statistics.median(cpu), "ratio_cpu_spread": [min(cpu), max(cpu)],
           "ratio_in_loop": statistics.median(inloop),
           "ratio_in_loop_spread": [min(inloop), max(inloop)],
           "neural_cpu_ms_per_tick": statistics.median(p["neural_cpu_ms_per_tick"]
                                                       for p in pairs),
           "neural_ms_per_tick": statistics.median(p["neural_ms_per_tick"] for p in pairs),
           "physics_ms_per_tick": statistics.median(p["physics_ms_per_tick"] for p in pairs),
           "goal_ratio": 0.9, "flags": os.environ.get("MLMP_BRIAN_FLAGS", FLAG_SETS[0]),
           "compiler": compiler(), "load_average": {"before": load_before,
                                                    "after": os.getloadavg()}}
    if args.memory:
        out["long_run"] = peak_memory_long(args.memory_duration, args.long_out)
        out["goal_peak_rss_mb"] = 500
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
