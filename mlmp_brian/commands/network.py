"""``mlmp network``: check, describe and draw network files."""
import argparse

_EPILOG = """\
examples:
  mlmp network list
  mlmp network check networks/one_joint.toml
  mlmp network check nao_walking --resolved > walking.json
  mlmp network draw one_joint --out one_joint.png
A NAME without a path is a shipped network (see 'mlmp network list').
"""


def register(sub):
    p = sub.add_parser("network", help="check, describe or draw a network file",
                       description="Validate a network file, describe it, or draw it as a "
                                   "circuit diagram.", epilog=_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("action", choices=("list", "check", "draw"),
                   help="list shipped networks, check (validate and describe) or draw a file")
    p.add_argument("network", nargs="?", default="one_joint", help="file or shipped name")
    p.add_argument("--out", default=None, help="image to write with 'draw' (.png or .svg)")
    p.add_argument("--build", action="store_true",
                   help="with 'check': also build the Brian2 objects")
    p.add_argument("--resolved", action="store_true",
                   help="with 'check': print the circuit as the builder reads it, as JSON: "
                        "'extends' merged, mirrored pairs and named couplings expanded, "
                        "every joint's range filled in (docs/network-file.md)")
    p.set_defaults(func=run)


def run(args):
    from mlmp_brian.resources import networks_dir
    if args.action == "list":
        for f in sorted(networks_dir().glob("*.toml")):
            print(f.stem)
        return 0
    from mlmp_brian.network import load_network
    spec = load_network(args.network)
    if args.action == "check":
        from mlmp_brian.diagram import describe
        print(resolved(spec) if args.resolved else describe(spec))
        if args.build:
            from mlmp_brian import engine
            from brian2 import Network
            from mlmp_brian.network import build
            engine.configure()
            cpg = build(spec)
            Network(*cpg.objects)  # owned by a network: Brian2 does not warn of unused objects
            print("built: " + ", ".join(f"{k} {len(g)}" for k, g in cpg.groups.items()))
        return 0
    from mlmp_brian.diagram import draw
    from mlmp_brian.provenance import output_file
    out = args.out or f"{spec.name}.png"
    if not str(out).lower().endswith((".png", ".svg")):
        from mlmp_brian.errors import InputError
        raise InputError(f"expected an image file ending in .png or .svg, got {out!r}", "--out")
    output_file(out)
    draw(spec, out)
    print(out)
    return 0


def resolved(spec):
    """The network's tables after ``extends``, the mirror rule and named couplings, as
    JSON text; each joint with the range it is built with (given or derived)."""
    import copy
    import json
    data = copy.deepcopy(spec.raw)
    for j in spec.joints:
        data["joints"][j.name]["range"] = list(j.range)
    return json.dumps(data, indent=1)
