"""What the subcommands' parsers share: value types, so that every command refuses a bad
number the same way (argparse prints ``expected ..., got 'TEXT'`` and exits with 2 before
any work starts), and the scene argument with its ``--set`` overrides. Only argparse is
imported at the top (start-up stays light)."""

from __future__ import annotations

import argparse
import math

__all__ = [
    "add_scene_overrides",
    "non_negative_int",
    "positive_float",
    "positive_int",
    "scene_with_overrides",
]


def positive_int(text: str) -> int:
    """An integer >= 1 (a count: dimension, delay, neighbours, passes)."""
    return _integer_at_least(text, 1, "a positive integer")


def non_negative_int(text: str) -> int:
    """An integer >= 0 (a window that may be empty, e.g. the Theiler window)."""
    return _integer_at_least(text, 0, "an integer >= 0")


def positive_float(text: str) -> float:
    """A finite number > 0 (a rate in Hz, a radius)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _integer_at_least(text: str, minimum: int, expected: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def add_scene_overrides(parser: argparse.ArgumentParser, help: str) -> None:
    """The repeatable ``--set NAME=VALUE`` of the scene commands (simulate, bifurcation,
    lyapunov, map); :func:`scene_with_overrides` applies it."""
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=help)


def scene_with_overrides(args: argparse.Namespace):
    """The scene ``args.scene`` names (TOML file or bundled name) with every ``--set``
    applied (:meth:`chaosmeas.sim.scene.Scene.with_overrides`)."""
    from chaosmeas.sim.scene import load_scene, parse_assignment

    scene = load_scene(args.scene)
    if args.set:
        scene = scene.with_overrides(dict(parse_assignment(item) for item in args.set))
    return scene
