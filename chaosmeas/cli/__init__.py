"""Command line: ``chaosmeas <command> ...``, a thin shell over the library.

Each command lives in its own module exposing ``register(subparsers)``, which adds a
sub-parser whose ``func`` attribute takes the parsed namespace and returns an exit code.
Exit codes: 0 done, 2 unusable input (one line on stderr, no traceback), 1 internal error.

Start-up stays light: a command module imports only argparse-level names at its top and
imports numpy, numba, scipy and matplotlib inside the function that runs the command, so
``chaosmeas --help`` and ``chaosmeas COMMAND --help`` load none of them
(benchmarks/bench_cli_startup.py measures it; tests/test_cli_startup.py checks it).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from chaosmeas.errors import InputError, SimulationError

# every command module, in the order of the --help listing
COMMAND_MODULES = (
    "chaosmeas.cli.analyse",
    "chaosmeas.cli.simulate",
    "chaosmeas.cli.lyapunov",
    "chaosmeas.cli.synth",
    "chaosmeas.cli.map",
    "chaosmeas.cli.batch",
    "chaosmeas.cli.denoise",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="chaosmeas",
        description="Regular, chaotic or noise? Analyse measured vibration signals and "
        "simulate stick-slip oscillators (Popp & Stelter 1990).",
    )
    from chaosmeas import __version__

    parser.add_argument("--version", action="version", version=f"chaosmeas {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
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
