"""``mlmp cell``: simulate one rhythm-generator cell and write its trace."""
import argparse

_EPILOG = """\
example:
  mlmp cell --param sigma_s=4.6 --param sigma_f=1.5 --param tau_m=0.1 \\
            --pulse 1.0:1.08:1.0 --duration 30 --out trace.csv

Parameter values are numbers in SI units (tau_m=0.1 is 0.1 s) or quantities with a
Brian2 unit ('tau_m=100*ms').  Parameters of the built-in Rowat-Selverston model:
tau_m, tau_s, sigma_f, sigma_s, sigma_in, sigma_out (eq. 8; negative = sigma_s),
A_f, E_s, i_inj.  The trace CSV has columns t (s) and the model's state variables
(V, q for Rowat-Selverston, in model units); a one-line JSON summary (period,
peak-to-peak amplitude of V over the second half, final state) goes to stdout.
"""


def register(sub):
    p = sub.add_parser("cell", help="simulate one RG cell (paper eqs. 1-8)",
                       description="Simulate one rhythm-generator cell, write its trace "
                                   "and print a JSON summary.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a model parameter (repeatable)")
    p.add_argument("--pulse", action="append", default=[], metavar="START:END:AMP",
                   help="current pulse from START to END seconds of amplitude AMP (repeatable)")
    p.add_argument("--duration", type=float, default=30.0, help="model time in s (default 30)")
    p.add_argument("--dt", type=float, default=0.001, help="integration step in s (default 0.001)")
    p.add_argument("--method", default="rk4", choices=("rk4", "euler", "rk2", "heun"),
                   help="integration method (default rk4, as the authors)")
    p.add_argument("--model", default="rowat_selverston",
                   help="built-in model name or .eqs file (default rowat_selverston)")
    p.add_argument("--out", default=None, metavar="FILE.csv", help="trace CSV to write")
    p.set_defaults(func=run)


def parse_assignments(items, source):
    """``["a=1", "b=2 ms"]`` -> ``{"a": "1", "b": "2 ms"}`` (InputError on a bad item)."""
    from mlmp_brian.errors import InputError
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise InputError(f"expected NAME=VALUE, got {item!r}", source)
        out[name.strip()] = value.strip()
    return out


def check_time_constants(params, source="--param"):
    """Time constants (parameters in seconds) must be > 0: each divides a derivative.

    ``params`` are the checked quantities of
    :func:`mlmp_brian.single_cell.cell_parameters`; a zero or negative one is an
    :class:`~mlmp_brian.errors.InputError` naming it (Brian2 would divide by it).
    """
    from brian2 import second
    from brian2.units.fundamentalunits import get_dimensions
    from mlmp_brian.errors import InputError
    for name, value in params.items():
        if get_dimensions(value) == second.dim and not float(value / second) > 0:
            raise InputError(f"expected a time constant > 0 s, got {float(value / second):g} s",
                             source, name)


def run(args):
    from mlmp_brian.errors import InputError
    from mlmp_brian.models import load_model
    from mlmp_brian.provenance import dumps_line, output_file, provenance, write_json
    from mlmp_brian.simulate import parse_pulse
    from mlmp_brian.single_cell import cell_parameters, simulate_cell, summarize, write_trace
    if args.duration <= 0 or args.dt <= 0 or args.dt >= args.duration:
        raise InputError("expected 0 < dt < duration", "--duration/--dt")
    params = parse_assignments(args.param, "--param")
    check_time_constants(cell_parameters(load_model(args.model), params))
    pulses = [parse_pulse(p) for p in args.pulse]
    if args.out:   # checked before the run, which may be long
        output_file(args.out)
        output_file(str(args.out) + ".json")
    trace = simulate_cell(params, args.duration, pulses, model=args.model, dt=args.dt,
                          method=args.method)
    m = trace["model"]
    summary = summarize(trace, m.output)
    if args.out:
        write_trace(trace, args.out)
        write_json(str(args.out) + ".json", dict(summary=summary, **provenance(
            seed=None, parameters=dict(params, pulses=args.pulse, duration=args.duration,
                                       dt=args.dt, method=args.method, model=args.model))))
    print(dumps_line(summary))
    return 0
