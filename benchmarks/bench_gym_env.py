"""The Gymnasium environment's step overhead over the bare closed loop (issue: <= 10 %).

In one process, alternating, ``--repeat`` times:

1. the bare closed loop: :class:`~mlmp_brian.closed_loop.ClosedLoop` of the
   environment's own configuration (flat, its descending controller off), one
   ``Network.run`` of ``--duration`` s;
2. an episode of ``mlmp/NaoWalk-v0`` of the same duration, stepped every
   ``--interval`` s with the constant action ``default_action`` (the network's own
   values).

Both are timed from building the body and the network (the loop's construction;
the episode's ``reset``) to the end of the walk.

The two walks are the same walk (the benchmark checks their recordings are
equal), so the difference is the environment's cost: pausing the run, writing
the action, building the observation and the reward.  Prints one JSON line per
repeat and the median overhead ``env / bare - 1``.

Run: ``python benchmarks/bench_gym_env.py [--duration 20] [--interval 0.1] [--repeat 3]``.
"""
import argparse
import json
import statistics
import time
import warnings


def bare(env, duration, seed):
    from mlmp_brian.closed_loop import ClosedLoop
    t0 = time.perf_counter()
    loop = ClosedLoop(env.spec_network, env.loop_config(seed))
    try:
        loop.run()
        wall = time.perf_counter() - t0
        return wall, {k: v.copy() for k, v in loop.recorder.arrays().items()}
    finally:
        loop.close()


def episode(env, seed):
    t0 = time.perf_counter()
    env.reset(seed=seed)
    action = env.default_action
    steps = 0
    while True:
        _, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    wall = time.perf_counter() - t0
    return wall, steps, {k: v.copy() for k, v in env.recording().items()}


def same(a, b):
    import numpy as np
    return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="simulated s per run")
    ap.add_argument("--interval", type=float, default=0.1, help="decision interval (s)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    from mlmp_brian.gym.env import NaoWalkEnv
    env = NaoWalkEnv(max_duration=args.duration, decision_interval=args.interval)
    try:
        bare(env, 1.0, args.seed)           # compile the generated code before timing
        overheads = []
        for k in range(args.repeat):
            w_bare, rec_bare = bare(env, args.duration, args.seed)
            w_env, steps, rec_env = episode(env, args.seed)
            overheads.append(w_env / w_bare - 1.0)
            print(json.dumps({"repeat": k, "bare_wall_s": round(w_bare, 3),
                              "env_wall_s": round(w_env, 3), "steps": steps,
                              "overhead": round(overheads[-1], 4),
                              "same_walk": same(rec_bare, rec_env)}), flush=True)
    finally:
        env.close()
    from mlmp_brian.provenance import compiler, versions
    print(json.dumps({"median_overhead": round(statistics.median(overheads), 4),
                      "min": round(min(overheads), 4), "max": round(max(overheads), 4),
                      "goal": "<= 0.10", "duration_s": args.duration,
                      "interval_s": args.interval, "versions": versions(),
                      "compiler": compiler()}))


if __name__ == "__main__":
    main()
