"""``chaosmeas denoise FILE --out clean.csv``: nonlinear noise reduction, a thin shell.

:func:`chaosmeas.io.read_series` -> ``projective_noise_reduction`` of
:mod:`chaosmeas.analysis.noise_reduction` (Grassberger et al. 1993, default) or
``simple_noise_reduction`` (Schreiber 1993) -> a CSV
with the original and the cleaned samples, written atomically. Prints the noise level
before and after (relative to the standard deviation) and the size of the correction,
and warns when the record looks noise-dominated (then the method manufactures structure).
"""

from __future__ import annotations

import argparse
import io
import sys

from chaosmeas.errors import InputError


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "denoise",
        help="nonlinear noise reduction of a measured signal (locally projective or simple)",
        description="Remove observational noise from a record of low-dimensional dynamics "
        "(Grassberger et al. 1993; Schreiber 1993) and report the noise level before and "
        "after. Pure noise is not cleaned but smoothed: the command warns when the record "
        "looks noise-dominated.",
    )
    parser.add_argument("file", metavar="FILE", help="CSV/text export or WAV recording")
    parser.add_argument("--out", required=True, metavar="CSV", help="write the cleaned series")
    parser.add_argument("--column", help="CSV signal column: NAME or 0-based INDEX")
    parser.add_argument("--channel", help="WAV channel: 0-based INDEX, or left/right")
    parser.add_argument("--rate", type=float, help="sampling rate in Hz")
    parser.add_argument(
        "--method", choices=("projective", "simple"), default="projective", help="(projective)"
    )
    parser.add_argument("--dim", type=_positive_int, default=7, help="embedding dimension (7)")
    parser.add_argument("--delay", type=_positive_int, default=1, help="delay in samples (1)")
    parser.add_argument(
        "--manifold-dim", type=_positive_int, default=2, help="local manifold dimension q (2)"
    )
    parser.add_argument("--neighbours", type=_positive_int, default=15, help="per vector (15)")
    parser.add_argument("--passes", type=_positive_int, default=3, help="passes (3)")
    parser.add_argument(
        "--theiler",
        type=_non_negative_int,
        help="Theiler window in samples (default: the delay chosen for the correlation "
        "analysis, 1 for map-like data)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np  # here, not at the top: building the parser imports no numpy

    from chaosmeas._files import atomic_write
    from chaosmeas.io import read_series

    column = args.column
    if column is not None and column.isdigit():
        column = int(column)
    channel = args.channel
    if channel is not None and channel.isdigit():
        channel = int(channel)
    if args.rate is not None and not (np.isfinite(args.rate) and args.rate > 0):
        raise InputError(f"--rate must be a positive number of Hz, got {args.rate}")
    series = read_series(args.file, column=column, channel=channel, rate=args.rate)

    from chaosmeas.analysis.delay import estimate_delay
    from chaosmeas.analysis.noise_reduction import (
        projective_noise_reduction,
        simple_noise_reduction,
    )

    x = series.values
    theiler = args.theiler
    if theiler is None:
        theiler = int(estimate_delay(x).samples)
    common = {
        "dimension": args.dim,
        "delay": args.delay,
        "neighbours": args.neighbours,
        "passes": args.passes,
        "theiler": theiler,
    }
    if args.method == "projective":
        result = projective_noise_reduction(
            x, manifold_dimension=args.manifold_dim, min_neighbours=min(10, args.neighbours),
            **common,
        )  # fmt: skip
    else:
        result = simple_noise_reduction(x, min_neighbours=min(5, args.neighbours), **common)

    buffer = io.StringIO()
    if series.sampling_rate:
        t = np.arange(x.size) / series.sampling_rate
        buffer.write("time_s,original,cleaned\n")
        np.savetxt(buffer, np.column_stack([t, x, result.cleaned]), delimiter=",", fmt="%.10g")
    else:
        buffer.write("original,cleaned\n")
        np.savetxt(buffer, np.column_stack([x, result.cleaned]), delimiter=",", fmt="%.10g")
    atomic_write(args.out, buffer.getvalue(), what="--out")

    q = "" if result.manifold_dimension is None else f", q = {result.manifold_dimension}"
    print(
        f"{result.method} noise reduction of {x.size} samples (m = {result.dimension}, "
        f"delay {result.delay}{q}, {result.neighbours} neighbours, {result.passes} passes, "
        f"Theiler window {result.theiler})\n"
        f"noise level before: {result.noise_before:.4f} of the standard deviation\n"
        f"noise level after:  {result.noise_after:.4f}\n"
        f"correction: rms {result.correction_rms:.4f} of the standard deviation, "
        f"max {np.max(np.abs(result.correction)):.4g}\n"
        f"wrote {args.out}"
    )
    for warning in series.warnings + result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return 0
