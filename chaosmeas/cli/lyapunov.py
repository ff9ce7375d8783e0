"""``chaosmeas lyapunov``: Lyapunov spectrum of a stick-slip scene, a thin shell.

    chaosmeas lyapunov SCENE [--periods N] [--transient P] [--blocks B]
                             [--method saltation|eq19] [--integrator DP54|DOP853]
                             [--set NAME=VALUE ...] [--json PATH]

``saltation`` (default): Benettin QR with the variational equations and saltation matrices
(:mod:`chaosmeas.sim.lyapunov`), any model. ``eq19``: the paper's mapping approach for
model A with law I (:mod:`chaosmeas.sim.breakaway_map`), much cheaper, refused where its
assumptions (small u0, eta away from 1) fail (:mod:`chaosmeas.sim.eq19`). ``--periods``
counts forcing periods 2 pi/eta of forced scenes and natural periods 2 pi of the model time
of autonomous ones; ``--transient`` counts forcing periods or section crossings, as in
every command (:mod:`chaosmeas.sim.protocols`).
"""

from __future__ import annotations

import math
from pathlib import Path

from chaosmeas.cli.arguments import add_scene_overrides, scene_with_overrides
from chaosmeas.cli.simulate import TRANSIENT_HELP, add_integrator_method, with_integrator_method
from chaosmeas.errors import InputError

DEFAULT_PERIODS = 1000
DEFAULT_TRANSIENT = 2000


def register(subparsers) -> None:
    cmd = subparsers.add_parser(
        "lyapunov",
        help="Lyapunov exponents of a scene (saltation matrices or the eq. 19 map)",
        description="Lyapunov spectrum of a stick-slip scene: lambda1 with its uncertainty "
        "and the verdict periodic / quasi-periodic / chaotic.",
    )
    cmd.add_argument("scene", help="scene TOML file or bundled scene name (e.g. model_a)")
    cmd.add_argument(
        "--periods",
        type=float,
        default=DEFAULT_PERIODS,
        help=f"periods measured after the transient: forcing periods, or natural periods "
        f"2 pi of an autonomous scene (default {DEFAULT_PERIODS})",
    )
    cmd.add_argument(
        "--transient",
        type=float,
        default=DEFAULT_TRANSIENT,
        metavar="P",
        help=f"discard first: {TRANSIENT_HELP} (default {DEFAULT_TRANSIENT}; slow orbits of "
        "model A need thousands)",
    )
    cmd.add_argument("--blocks", type=int, default=10, help="blocks for the uncertainty (10)")
    cmd.add_argument(
        "--method",
        choices=("saltation", "eq19"),
        default="saltation",
        help="saltation (any model) or eq19 (model A, law I, small u0)",
    )
    add_integrator_method(cmd)
    cmd.add_argument("--json", help="write the result as JSON to this file")
    add_scene_overrides(cmd, "override a scene value (repeatable): eta=2.2, D=0.05")
    cmd.set_defaults(func=run_lyapunov)


def _check(args) -> None:
    if not (math.isfinite(args.periods) and args.periods > 0):
        raise InputError(f"--periods must be a positive number, got {args.periods}")
    if not (math.isfinite(args.transient) and args.transient >= 0):
        raise InputError(f"--transient must be >= 0, got {args.transient}")
    if args.blocks < 2:
        raise InputError(f"--blocks must be >= 2 (an uncertainty needs blocks), got {args.blocks}")


def run_lyapunov(args) -> int:
    _check(args)
    scene = scene_with_overrides(args)
    model = scene.build_model()
    if args.method == "eq19":
        from chaosmeas.sim.eq19 import eq19_spectrum

        spectrum = eq19_spectrum(model, args.periods, args.transient, args.blocks)
    else:
        from chaosmeas.sim.protocols import lyapunov_after

        spectrum = lyapunov_after(
            model, scene.y0, args.transient, args.periods, section=scene.section,
            options=with_integrator_method(scene.integrator_options(), args),
            n_blocks=args.blocks,
        )  # fmt: skip
    data = spectrum.to_dict()
    data["scene"] = scene.source or args.scene
    data["model"] = scene.model_name
    data["parameters"] = scene.parameters
    data["warm_up"] = {"transient": args.transient, "unit": _transient_unit(scene)}
    if args.json:
        from chaosmeas.io.write import write_json

        write_json(Path(args.json), data)
    print(summary(scene, spectrum, args.transient))
    return 0


def _transient_unit(scene) -> str:
    return "forcing periods" if scene.is_forced else "section crossings"


def summary(scene, spectrum, transient: float) -> str:
    """A few lines a reader can quote: lambda1 ± its uncertainty with the digits the
    uncertainty allows (:func:`chaosmeas.analysis.format.with_uncertainty`), the verdict,
    the spectrum and the block estimates to the same resolution, the notes."""
    from chaosmeas.analysis.format import to_resolution, with_uncertainty

    unit = "forcing periods" if scene.is_forced else "natural periods (2 pi)"
    resolution = spectrum.uncertainty if spectrum.uncertainty > 0 else None

    def value(e: float) -> str:
        if math.isinf(e):
            return "-inf"
        # the decimals of lambda1 ± uncertainty (two significant digits of the uncertainty)
        return to_resolution(e, resolution / 10) if resolution else f"{e:.4g}"

    exps = ", ".join(value(e) for e in spectrum.exponents)
    # the structures run in seconds, the paper's models in the phase tau
    per = "1/s" if scene.spec.time_unit == "s" else spectrum.unit
    lines = [
        f"model {scene.model_name} ({scene.title or scene.source or 'scene'}), "
        f"method {spectrum.method}: {spectrum.n_periods} {unit} after "
        f"{transient:g} {_transient_unit(scene)} of transient",
        f"lambda1 = {with_uncertainty(spectrum.lambda1, spectrum.uncertainty, per)}"
        f" -> {spectrum.classification} (uncertainty: twice the standard error of "
        f"{len(spectrum.block_estimates)} blocks, at least 1/duration)",
        f"spectrum: [{exps}]",
        "block estimates: " + " ".join(value(b) for b in spectrum.block_estimates),
    ]
    lines += [f"note: {note}" for note in spectrum.notes]
    return "\n".join(lines)


__all__ = ["register", "run_lyapunov", "summary"]
