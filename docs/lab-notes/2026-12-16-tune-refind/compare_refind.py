"""Walk the shipped flat circuit and a re-found one on the same seeds and tabulate them.

Used by docs/lab-notes/2026-12-16-tune-refind.md.  Each walk is a plain ``mlmp walk``
(two at a time); a walk's score is the tune file's, computed from its ``summary.json``
by ``mlmp tune``'s own scoring (``mlmp_brian.tune.objective.walk_scores``).

Usage::

    python compare_refind.py --tune networks/tunes/refind_nao_walking_long_steps.toml \
        --found /tmp/refind/best.toml --seeds 10-14 --duration 20 --out /tmp/refind-check
"""
import argparse
import json
import statistics
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path


def seeds_of(text):
    """``"10-14"`` or ``"0,1,2"`` -> a list of ints."""
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def walk(network, seed, duration, out):
    """One ``mlmp walk`` (skipped when its summary exists); its summary."""
    path = Path(out) / "summary.json"
    if not path.exists():
        subprocess.run(["mlmp", "walk", "--network", network, "--seed", str(seed),
                        "--duration", str(duration), "--out", str(out)],
                       check=False, capture_output=True)
    return json.loads(path.read_text())


def score(summary, spec):
    """The tune file's score of one walk (``spec``: the tune's Score and the duration)."""
    from mlmp_brian.tune.objective import walk_scores
    return walk_scores(summary, spec["score"], spec["duration"])[0]


def row(name, sums, spec):
    """Rates and ranges over the seeds of one circuit."""
    up = [s for s in sums if not s["fell"]]

    def rng(key, factor=1.0):
        vals = [s[key] * factor for s in sums]
        return f"{min(vals):.3g}-{max(vals):.3g}"
    return {"circuit": name, "walks": len(sums), "no fall": len(up),
            "speed m/s": rng("mean_speed_mps"), "step cm": rng("step_length_m", 100),
            "drift m": rng("lateral_drift_m"),
            "mean score": round(statistics.mean(score(s, spec) for s in sums), 4)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tune", required=True)
    ap.add_argument("--found", required=True, help="the re-found network (best.toml)")
    ap.add_argument("--shipped", default="nao_walking_long_steps")
    ap.add_argument("--seeds", default="10-14")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    from mlmp_brian.tune.tune_file import load_tune
    spec = {"score": load_tune(args.tune).score, "duration": args.duration}
    jobs = [(name, net, s) for name, net in (("shipped", args.shipped), ("found", args.found))
            for s in seeds_of(args.seeds)]
    with ThreadPoolExecutor(2) as pool:
        sums = list(pool.map(lambda j: walk(j[1], j[2], args.duration,
                                            Path(args.out) / f"{j[0]}-{j[2]}"), jobs))
    per = {}
    for (name, _, seed), s in zip(jobs, sums):
        per.setdefault(name, []).append(s)
        print(json.dumps({"circuit": name, "seed": seed, "fell": s["fell"],
                          "fall_time_s": s["fall_time_s"],
                          "speed": round(s["mean_speed_mps"], 4),
                          "step_cm": round(100 * s["step_length_m"], 2),
                          "drift_m": round(s["lateral_drift_m"], 3),
                          "score": round(score(s, spec), 4)}))
    for name, ss in per.items():
        print(json.dumps(row(name, ss, spec)))


if __name__ == "__main__":
    main()
