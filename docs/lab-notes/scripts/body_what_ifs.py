"""Two what-ifs of the body behind the lab note of 2026-12-16 (no value of them is used by
any shipped circuit): the hip pitch motors' effort scaled, and softer sole contacts.

    python docs/lab-notes/scripts/body_what_ifs.py hip-effort --scale 2
    python docs/lab-notes/scripts/body_what_ifs.py sole-contact --stiffness 1e5 --damping 1e3

``hip-effort``: the retired ``nao_walking_long_steps`` circuit (no recovery program)
pushed by 34 N for 0.1 s from behind at each ``--push-times`` (one walk each, seed
``--seed``), with both hip pitch motors' effort (N m) times ``--scale``; prints when
each walk fell.  ``sole-contact``: the same circuit with Bullet's ``contactStiffness``
(N/m) and ``contactDamping`` (N s/m) on both feet, ``--duration`` s walks on seeds
``--seeds A-B`` (``--set KEY=VALUE`` as ``mlmp walk``'s); prints how many stayed up.
The note's numbers came from the first version of these experiments (initial posture
without jitter, as here: ``posture_jitter = 0``).
"""
import argparse
import json
from pathlib import Path

import pybullet as p

CIRCUIT = (Path(__file__).resolve().parents[1] / "2026-12-17-retired-circuits" / "networks"
           / "nao_walking_long_steps.toml")


def _loop(settings, duration, seed, pushes=()):
    from mlmp_brian.closed_loop import ClosedLoop, LoopConfig
    from mlmp_brian.network import load_network
    spec = load_network(str(CIRCUIT), overrides=dict(settings))
    return ClosedLoop(spec, LoopConfig(duration=duration, seed=seed, pushes=list(pushes),
                                       reflex=False, posture_jitter=0.0))


def hip_effort(args):
    out = []
    for t in args.push_times:
        loop = _loop(args.set, t + 3.0, args.seed, [(34.0, 0.1, t, 0.0)])
        try:
            for name in ("LHipPitch", "RHipPitch"):
                loop.body.effort[loop.body.index(name)] *= args.scale
            loop.run()
            out.append({"push_s": t, "fell_at_s": loop.fell_at})
        finally:
            loop.close()
    print(json.dumps({"hip_effort_scale": args.scale, "walks": out}))


def sole_contact(args):
    a, b = (int(v) for v in args.seeds.split("-"))
    up = []
    for seed in range(a, b + 1):
        loop = _loop(args.set, args.duration, seed)
        try:
            for link in loop.body._foot_links:
                p.changeDynamics(loop.body.robot_id, link, contactStiffness=args.stiffness,
                                 contactDamping=args.damping, physicsClientId=loop.body.client)
            loop.run()
            up.append(loop.fell_at is None)
        finally:
            loop.close()
    print(json.dumps({"stiffness_n_per_m": args.stiffness, "damping_ns_per_m": args.damping,
                      "seeds": [a, b], "stayed_up": sum(up), "of": len(up)}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    h = sub.add_parser("hip-effort")
    h.add_argument("--scale", type=float, default=2.0)
    h.add_argument("--push-times", type=float, nargs="+", default=[9.0, 9.2, 9.4])
    h.add_argument("--seed", type=int, default=0)
    s = sub.add_parser("sole-contact")
    s.add_argument("--stiffness", type=float, required=True)
    s.add_argument("--damping", type=float, required=True)
    s.add_argument("--seeds", default="0-9")
    s.add_argument("--duration", type=float, default=60.0)
    for q in (h, s):
        q.add_argument("--set", action="append", default=[], type=lambda x: x.split("=", 1),
                       metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    {"hip-effort": hip_effort, "sole-contact": sole_contact}[args.what](args)


if __name__ == "__main__":
    main()
