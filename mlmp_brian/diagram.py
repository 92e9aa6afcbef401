"""Draw a network file as a circuit diagram (the same file the builder reads).

Each joint is a column: RG, PF and MN layers from top to bottom with the
extensor (E, blue) cell on the left and the flexor (F, red) cell on the right,
its sensory neurons below.  Excitatory synapses are solid, inhibitory dashed;
line width follows |weight|.  Inter-joint couplings (Fig. 7) are drawn in grey
between the RG cells of the columns.
"""


_LAYER_Y = {"RG": 3.0, "PF": 2.0, "MN": 1.0}
_COLOR = {"E": "tab:blue", "F": "tab:red"}


def layout(spec):
    """Node positions: ``{(joint, role): (x, y)}``."""
    pos = {}
    for k, j in enumerate(spec.joints):
        x0 = 3.0 * k
        for layer, y in _LAYER_Y.items():
            pos[(j.name, f"{layer}-E")] = (x0, y)
            pos[(j.name, f"{layer}-F")] = (x0 + 1.2, y)
        for n, role in enumerate(j.sensors):
            pos[(j.name, role)] = (x0 - 0.3 + 0.6 * n, -0.2 - 0.5 * (n % 2))
    return pos


def edges(spec):
    """All synapses of the file: ``[(src node, tgt node, weight, kind)]``."""
    out = []
    for j in spec.joints:
        for src, targets in j.weights.items():
            for tgt, w in targets.items():
                out.append(((j.name, src), (j.name, tgt), w, "table"))
    for sj, sr, tj, tr, w, _via in spec.couplings:
        out.append(((sj, sr), (tj, tr), w, "coupling"))
    return out


def draw(spec, path, title=None):
    """Write the diagram of ``spec`` to ``path`` (PNG or SVG, by suffix)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mlmp_brian.provenance import atomic_path

    pos = layout(spec)
    J = len(spec.joints)
    fig, ax = plt.subplots(figsize=(max(6.0, 2.4 * J), 5.5))
    for (s, t, w, kind) in edges(spec):
        (x1, y1), (x2, y2) = pos[s], pos[t]
        color = "0.55" if kind == "coupling" else ("k" if w > 0 else "tab:purple")
        rg_to_rg = s[1].startswith("RG") and t[1].startswith("RG")
        rad = 0.25 if kind == "coupling" or rg_to_rg else 0.0
        ax.annotate("", xy=(x2, y2), xytext=(x1, y1),
                    arrowprops=dict(arrowstyle="-|>" if w > 0 else "-[", color=color,
                                    lw=0.6 + 1.2 * min(abs(w), 1.5),
                                    linestyle="-" if w > 0 else "--",
                                    connectionstyle=f"arc3,rad={rad}",
                                    shrinkA=9, shrinkB=9), zorder=1)
    for (jname, role), (x, y) in pos.items():
        side = role[-1] if "-" in role else None
        ax.scatter([x], [y], s=520, color=_COLOR.get(side, "tab:green"), zorder=2,
                   edgecolor="k", linewidth=0.6)
        ax.text(x, y, role.replace("-", "\n") if side else role, ha="center", va="center",
                fontsize=6.5, color="w", zorder=3, weight="bold")
    for k, j in enumerate(spec.joints):
        ax.text(3.0 * k + 0.6, 3.65, j.label, ha="center", fontsize=9)
        ax.text(3.0 * k + 0.6, -1.25, j.table, ha="center", fontsize=7, color="0.4")
    ax.set_title(title or f"{spec.name}: {spec.description}", fontsize=10)
    ax.set_xlim(-1.0, 3.0 * J - 0.4)
    ax.set_ylim(-1.5, 4.0)
    ax.axis("off")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, format=str(path).rsplit(".", 1)[-1])
    plt.close(fig)
    return path


def describe(spec):
    """A short text description of a network file: populations, joints, synapses."""
    lines = [f"network {spec.name}: {spec.description}", f"file {spec.path}",
             f"RG step {spec.dt} ({spec.method})", "populations:"]
    for pop, m in spec.models.items():
        vals = dict(m.parameters)
        vals.update(spec.parameters.get(pop, {}))
        ps = ", ".join(f"{k}={v}" for k, v in vals.items())
        lines.append(f"  {pop:5s} {m.name} ({m.path.name}); {ps}")
    lines.append(f"joints ({len(spec.joints)}):")
    for j in spec.joints:
        sens = ", ".join(f"{r}<-{s.signal}" for r, s in j.sensors.items()) or "none"
        lines.append(f"  {j.name}: table {j.table}, M={j.M:g}, sign={j.sign:+g}, "
                     f"posture={j.posture:g}, range=[{j.range[0]:g}, {j.range[1]:g}], "
                     f"sensors: {sens}")
    n_syn = sum(len(t) for j in spec.joints for t in j.weights.values())
    lines.append(f"synapses: {n_syn} within joints, {len(spec.couplings)} couplings:")
    for sj, sr, tj, tr, w, via in spec.couplings:
        lines.append(f"  {sj}:{sr} -> {tj}:{tr} {w:g} ({via})")
    return "\n".join(lines)


