"""The ``mlmp`` command line.

Each subcommand lives in ``mlmp_brian/commands/<name>.py`` with two functions:
``register(subparsers)`` (argparse only, no heavy imports) and ``run(args)``
(returns the exit status).  Bad input raises :class:`~mlmp_brian.errors.InputError`,
reported here as one line on stderr with exit status 2; a simulation that stops on
invalid state (:class:`~mlmp_brian.errors.SimulationFailed`) is one line and exit 1.
"""
import argparse
import importlib
import sys

from mlmp_brian import __version__
from mlmp_brian.errors import InputError, SimulationFailed

#: subcommand modules (``joint_program`` is ``mlmp joint-program``), in the order ``mlmp --help`` lists them
COMMANDS = ("cell", "figure", "network", "stand", "walk", "joint_program", "sweep", "tune")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line and exit 2, as ours
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser():
    parser = _Parser(
        prog="mlmp",
        description=("The multi-layered multi-pattern CPG of Nassour et al. (2014) in Brian2, "
                     "driving a simulated NAO H25 in PyBullet."),
        epilog="Run 'mlmp COMMAND --help' for the options of each command.",
    )
    parser.add_argument("--version", action="version", version=f"mlmp-brian {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"mlmp_brian.commands.{name}").register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:    # --help, --version (0) or a malformed command line (2)
        return exc.code
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        from mlmp_brian.engine import check_environment
        check_environment()
        status = args.func(args)
    except InputError as exc:
        print(f"mlmp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationFailed as exc:   # the run's result, not a bug: no traceback
        print(f"mlmp {args.command}: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mlmp {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0 if status is None else int(status)


def entry():
    """The ``mlmp`` command: on Linux x86-64 with the portable flags it first starts
    itself again with the libraries' CPU dispatch pinned (:mod:`mlmp_brian.cpu_pin`),
    so that a command computes the same bits on every x86-64 CPU; then :func:`main`."""
    from mlmp_brian.cpu_pin import exec_pinned
    exec_pinned(sys.argv[1:])
    return main()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(entry())
