"""``mlmp figure NAME``: regenerate a paper figure (PNG, data, JSON with provenance)."""
from mlmp_brian.errors import InputError


def register(subparsers):
    from mlmp_brian.figures import REGISTRY
    names = "\n".join(f"  {k:16s} {v[1]}" for k, v in REGISTRY.items())
    parser = subparsers.add_parser(
        "figure", help="regenerate a figure of the paper (PNG + data + JSON)",
        description="Regenerate a figure: writes DIR/NAME.png, the data behind it (.csv or "
                    ".npz) and DIR/NAME.json (measured numbers, provenance).\n\nfigures:\n"
                    + names + "\n  all              every figure above",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    parser.add_argument("name", metavar="NAME", help="figure name (see above) or 'all'")
    parser.add_argument("--out", default="figures_out", help="output folder (default "
                        "figures_out)")
    parser.add_argument("--quick", action="store_true",
                        help="smaller, shorter runs (for checks)")
    parser.set_defaults(func=run)


def run(args):
    from mlmp_brian.figures import REGISTRY, load
    from mlmp_brian.provenance import dumps_line, output_folder
    names = list(REGISTRY) if args.name == "all" else [args.name]
    if args.name != "all" and args.name not in REGISTRY:
        raise InputError(f"unknown figure {args.name!r}; expected one of "
                         f"{', '.join(REGISTRY)} or all", "mlmp figure")
    output_folder(args.out)   # checked before the first figure's simulations
    for name in names:
        files = load(name).main(args.out, quick=args.quick)
        print(dumps_line({"figure": name, **{k: str(v) for k, v in files.items()}}))
    return 0
