"""Compare two runs of docs/lab-notes/redesign-baseline-e5e3ad9/run.sh (OUT dirs): python compare_redesign.py BASE NEW."""
import json, sys, numpy as np, pathlib
base, new = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
SKIP = {"real_time_factor", "wall_s", "compiler"}
def flat(d, p=""):
    out = {}
    for k, v in d.items():
        if k in SKIP: continue
        if isinstance(v, dict): out.update(flat(v, p + k + "."))
        else: out[p + k] = v
    return out
for s in ["flat", "uphill", "long", "push", "phase-reset"]:
    a = flat(json.load(open(base / f"walk-{s}/summary.json")))
    b = flat(json.load(open(new / f"walk-{s}/summary.json")))
    diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    ra = np.load(base / f"walk-{s}/recording.npz") if (base / f"walk-{s}/recording.npz").exists() else None
    rd = []
    if ra is not None:
        rb = np.load(new / f"walk-{s}/recording.npz")
        rd = [k for k in ra.files if k not in rb.files or not np.array_equal(ra[k], rb[k])]
    print(s, "summary diffs:", diff or "none", "| recording diffs:", rd or "none")
a = json.load(open(base / "cell.json")); b = json.load(open(new / "cell.json"))
print("cell", "same" if a == b else (a, b))
fa = json.load(open(base / "fig3/fig3_patterns.json")); fb = json.load(open(new / "fig3/fig3_patterns.json"))
fa.pop("provenance", None); fb.pop("provenance", None)
print("fig3 json", "same" if fa == fb else "differs", sorted(k for k in set(fa)|set(fb) if fa.get(k) != fb.get(k)))
import filecmp
print("fig3 csv", "same" if filecmp.cmp(base/"fig3/fig3_patterns.csv", new/"fig3/fig3_patterns.csv", shallow=False) else "differs")
