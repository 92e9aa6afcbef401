"""Learn a descending policy on ``mlmp/NaoWalk-v0`` with CMA-ES (a linear policy).

The paper sets the descending controls by hand; here a linear policy sets four
of them every 0.1 s from four of the robot's senses,

    action = clip(default + span/2 * (b + W @ (features / scale)), low, high)

with ``features`` the torso's roll and pitch (rad) and the gyrometer's roll and
pitch rates (rad/s), each less its value at the episode's start (the standing posture).  ``b`` and ``W`` (4 + 16 = 20 numbers) start at zero, the
circuit's own constant controls, and CMA-ES (the ``cmaes`` package) improves
them.  The fitness of a policy is the distance walked (m) in an episode, minus
1 if the robot fell, averaged over the training seeds; the best policy of each
generation and the constant default policy are also walked on test seeds the
search never used.

Writes into ``--out``: ``learning.json`` (every generation's fitnesses, the
test-seed distances, the best parameters, the seeds, versions) and
``learning_curve.png``.  The numbers in docs/gym.md come from::

    python docs/examples/learn_descending_policy.py --out runs/learn

(defaults: 10 generations of 8 candidates, 12 s episodes, training seeds 0-3,
test seeds 100 101 102), and the rate over ten more seeds from::

    python docs/examples/learn_descending_policy.py --out runs/learn --evaluate 200-209

which walks the search's best policy and the default controls on those seeds and
writes ``evaluation.json``.
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np

#: the controls the policy sets: (key, low, high)
CONTROLS = [("*HipPitch.PF.alpha_MLR", 0.5, 1.5),     # the hip swing
            ("*KneePitch.PF.alpha_MLR", 0.5, 1.5),    # the knee swing
            ("*HipRoll.PF.alpha_MLR", 0.5, 1.5),      # the lateral sway
            ("*AnklePitch.PF.theta_MLR", -0.5, 0.5)]  # the ankle's flexion/extension bias
#: the senses it reads: observation name -> a typical size (for scaling)
FEATURES = {"torso_roll": 0.2, "torso_pitch": 0.2, "gyro_x": 2.0, "gyro_y": 2.0}


class LinearPolicy:
    """``action = clip(default + span/2 (b + W f), low, high)``, ``f`` the scaled features."""

    def __init__(self, env, params):
        names = env.unwrapped.observation_names
        self.index = np.array([names.index(n) for n in FEATURES])
        self.scale = np.array(list(FEATURES.values()))
        self.low, self.high = env.action_space.low.astype(float), env.action_space.high.astype(float)
        n = len(self.low)
        self.b, self.W = params[:n], params[n:].reshape(n, len(FEATURES))

    def __call__(self, obs, default, start):
        f = (obs[self.index] - start[self.index]) / self.scale
        a = default + 0.5 * (self.high - self.low) * (self.b + self.W @ f)
        return np.clip(a, self.low, self.high)


def episode(env, params, seed):
    """(fitness, distance m, fell) of one episode of the policy ``params``."""
    obs, _ = env.reset(seed=seed)
    start = obs.copy()
    policy, default = LinearPolicy(env, params), env.unwrapped.default_action
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, default, start))
        if terminated or truncated:
            return info["distance_m"] - (1.0 if info["fell"] else 0.0), info["distance_m"], \
                info["fell"]


def evaluate(env, params, seeds):
    runs = [episode(env, params, s) for s in seeds]
    return {"fitness": float(np.mean([r[0] for r in runs])),
            "distance_m": [float(r[1]) for r in runs], "fell": [bool(r[2]) for r in runs]}


def plot(log, path):
    from matplotlib.figure import Figure
    gens = [g["generation"] for g in log["generations"]]
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    fits = [g["fitness"] for g in log["generations"]]
    ax.plot(gens, [max(f) for f in fits], "o-", label="best candidate (training seeds)")
    ax.plot(gens, [np.mean(f) for f in fits], "s--", label="candidates' mean (training seeds)")
    ax.plot(gens, [np.mean(g["best_on_test"]["distance_m"]) for g in log["generations"]], "^-",
            label="best so far, distance on test seeds")
    ax.axhline(np.mean(log["default_on_test"]["distance_m"]), color="k", lw=0.8,
               label="constant default controls, test seeds")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness / distance (m)")
    ax.set_title(f"CMA-ES over a linear descending policy ({log['episode_s']:g} s episodes)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def evaluate_saved(args):
    """The ``--evaluate A-B`` mode: the saved best policy against the default controls."""
    import gymnasium as gym

    import mlmp_brian.gym  # noqa: F401
    from mlmp_brian.provenance import versions, write_json
    out = Path(args.out)
    log = json.loads((out / "learning.json").read_text())
    a, b = (int(v) for v in args.evaluate.split("-"))
    seeds = list(range(a, b + 1))
    env = gym.make("mlmp/NaoWalk-v0", controls=[tuple(c) for c in log["controls"]],
                   max_duration=log["episode_s"])
    try:
        result = {"seeds": seeds, "episode_s": log["episode_s"], "versions": versions(),
                  "best": evaluate(env, np.array(log["best_params"]), seeds),
                  "default": evaluate(env, np.zeros(len(log["best_params"])), seeds)}
    finally:
        env.close()
    write_json(out / "evaluation.json", result)
    for name in ("best", "default"):
        r = result[name]
        print(json.dumps({"policy": name, "fell": sum(r["fell"]), "of": len(seeds),
                          "distance_m": [round(d, 3) for d in r["distance_m"]]}))
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--generations", type=int, default=10)
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--episode", type=float, default=12.0, help="simulated s per episode")
    ap.add_argument("--sigma", type=float, default=0.15, help="CMA-ES initial step")
    ap.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--test-seeds", type=int, nargs="+", default=[100, 101, 102])
    ap.add_argument("--seed", type=int, default=0, help="the optimiser's seed")
    ap.add_argument("--evaluate", metavar="A-B",
                    help="instead of searching: walk the best policy of OUT/learning.json and "
                         "the default controls on seeds A..B; write OUT/evaluation.json")
    args = ap.parse_args(argv)
    if args.evaluate:
        return evaluate_saved(args)
    import gymnasium as gym
    from cmaes import CMA

    import mlmp_brian.gym  # noqa: F401  (registers the environment)
    from mlmp_brian.provenance import versions, write_json
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("mlmp/NaoWalk-v0", controls=CONTROLS, max_duration=args.episode)
    n = len(CONTROLS) * (1 + len(FEATURES))
    opt = CMA(mean=np.zeros(n), sigma=args.sigma, bounds=np.tile([-1.0, 1.0], (n, 1)),
              population_size=args.popsize, seed=args.seed)
    log = {"command": vars(args), "controls": CONTROLS, "features": FEATURES,
           "episode_s": args.episode, "versions": versions(), "generations": []}
    t0 = time.perf_counter()
    try:
        log["default_on_test"] = evaluate(env, np.zeros(n), args.test_seeds)
        best = (-np.inf, np.zeros(n))
        for g in range(args.generations):
            cands = [opt.ask() for _ in range(opt.population_size)]
            fits = [evaluate(env, x, args.train_seeds)["fitness"] for x in cands]
            opt.tell([(x, -f) for x, f in zip(cands, fits)])      # cmaes minimises
            k = int(np.argmax(fits))
            if fits[k] > best[0]:
                best = (fits[k], cands[k])
            log["generations"].append({"generation": g + 1, "fitness": fits,
                                       "best_on_test": evaluate(env, best[1], args.test_seeds),
                                       "wall_s": time.perf_counter() - t0})
            print(json.dumps({"generation": g + 1, "best": round(max(fits), 4),
                              "mean": round(float(np.mean(fits)), 4),
                              "best_so_far_test_m": log["generations"][-1]["best_on_test"][
                                  "distance_m"]}), flush=True)
        log["best_params"] = [float(v) for v in best[1]]
        log["best_fitness_train"] = float(best[0])
    finally:
        env.close()
    write_json(out / "learning.json", log)
    plot(log, out / "learning_curve.png")
    return log


if __name__ == "__main__":
    main()
