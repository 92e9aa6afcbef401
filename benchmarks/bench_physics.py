"""Physics-only stepping of the NAO body: stand 60 s of simulated time, print the real-time factor.

No sensors are read and nothing is rendered: this is the floor that the closed
loop (Brian2 network + body) is measured against.  Run::

    python benchmarks/bench_physics.py [--seconds 60] [--physics-dt 0.001]

Prints a human line and a JSON line (real-time factor = simulated s / wall s).
"""
import argparse
import json
import time

from mlmp_brian.body import NaoBody


def bench(seconds=60.0, physics_dt=0.001, control_dt=0.01):
    """Stand for ``seconds`` (s) of simulated time; return timings and the final state."""
    with NaoBody(physics_dt=physics_dt, control_dt=control_dt) as body:
        c0 = body.com()
        ticks = int(round(seconds / body.control_dt))
        start = time.perf_counter()
        for _ in range(ticks):
            body.step()
        wall = time.perf_counter() - start
        drift = float(((body.com() - c0) ** 2).sum() ** 0.5)
        return {"benchmark": "physics_stand", "simulated_s": body.time, "wall_s": wall,
                "real_time_factor": body.time / wall, "physics_dt_s": physics_dt,
                "control_dt_s": control_dt, "com_drift_m": drift, "fell": body.fell()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--physics-dt", type=float, default=0.001)
    args = parser.parse_args()
    result = bench(args.seconds, args.physics_dt)
    print(f"NAO stand, physics only: {result['simulated_s']:.1f} s simulated in "
          f"{result['wall_s']:.1f} s wall, real-time factor {result['real_time_factor']:.2f} "
          f"(physics dt {args.physics_dt * 1000:g} ms, CoM drift {result['com_drift_m'] * 1000:.2f} mm)")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
