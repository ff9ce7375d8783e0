"""Command line: ``chaosmeas <command> ...``, a thin shell over the library.

Each command lives in its own module exposing ``register(subparsers)``, which adds a
sub-parser whose ``func`` attribute takes the parsed namespace and returns an exit code.
Exit codes: 0 done, 2 unusable input (one line on stderr, no traceback), 1 internal error.

Start-up stays light: a command module imports only argparse-level names at its top and
imports numpy, numba, scipy and matplotlib inside the function that runs the command, so
``chaosmeas --help`` and ``chaosmeas COMMAND --help`` load none of them
(benchmarks/bench_cli_startup.py measures it; tests/test_cli_startup.py checks it). A run
of one command imports that command's module only (:func:`build_parser`).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from chaosmeas.errors import InputError, SimulationError

# every command and the module that registers it, in the order of the --help listing
COMMANDS = {
    "analyse-file": "chaosmeas.cli.analyse",
    "simulate": "chaosmeas.cli.simulate",
    "bifurcation": "chaosmeas.cli.simulate",
    "lyapunov": "chaosmeas.cli.lyapunov",
    "synth": "chaosmeas.cli.synth",
    "map": "chaosmeas.cli.map",
    "analyse-batch": "chaosmeas.cli.batch",
    "denoise": "chaosmeas.cli.denoise",
}
COMMAND_MODULES = tuple(dict.fromkeys(COMMANDS.values()))


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or, when ``argv`` names a command, of that command
    alone: a run imports one command module, not all seven (each brings its own imports:
    the presets, the map settings, ...)."""
    parser = argparse.ArgumentParser(
        prog="chaosmeas",
        description="Regular, chaotic or noise? Analyse measured vibration signals and "
        "simulate stick-slip oscillators (Popp & Stelter 1990).",
    )
    from chaosmeas import __version__

    parser.add_argument("--version", action="version", version=f"chaosmeas {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    command = next((arg for arg in argv or () if not arg.startswith("-")), None)
    modules = (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES
    for name in modules:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"chaosmeas {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"chaosmeas {args.command}: simulation stopped: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"chaosmeas {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
