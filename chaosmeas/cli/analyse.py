"""``chaosmeas analyse-file FILE``: from a vibrometer export to a verdict with its evidence.

A thin shell: :func:`chaosmeas.io.read_series` -> :func:`chaosmeas.analysis.analyse` ->
:mod:`chaosmeas.analysis.report`. Exit codes: 0 analysed, 2 unusable input (one line on stderr,
raised as InputError and printed by :mod:`chaosmeas.cli`), 1 internal error.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback

from chaosmeas.errors import InputError
from chaosmeas.presets import ANALYSIS_PRESETS, PRESET_NAMES, help_text


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "analyse-file",
        help="regular, chaotic or noise? analyse a measured CSV or WAV file",
        description="Estimate the correlation dimension of a measured signal and decide "
        "whether it is regular, chaotic or noise (Popp & Stelter 1990, section 5).",
    )
    parser.add_argument("file", metavar="FILE", help="CSV/text export or WAV recording")
    source = parser.add_argument_group("reading the file")
    source.add_argument("--column", help="CSV signal column: NAME or 0-based INDEX")
    source.add_argument("--channel", help="WAV channel: 0-based INDEX, or left/right")
    source.add_argument("--rate", type=_positive_float, help="sampling rate in Hz")
    source.add_argument(
        "--fill", choices=("interpolate", "drop"), help="accept NaN/Inf samples this way"
    )
    source.add_argument(
        "--resample",
        action="store_true",
        help="interpolate an irregular time column onto a uniform grid",
    )
    source.add_argument("--detrend", action="store_true", help="remove a least-squares line")
    source.add_argument(
        "--max-samples",
        type=_positive_int,
        default=None,
        help="read at most this many samples (default 2000000)",
    )
    method = parser.add_argument_group("analysis")
    method.add_argument("--delay", type=_positive_int, help="delay T in samples (default: chosen)")
    method.add_argument("--max-dim", type=_positive_int, default=10, help="largest m (default 10)")
    method.add_argument("--theiler", type=_non_negative_int, help="Theiler window in samples")
    method.add_argument("--norm", choices=("max", "euclidean"), default="max")
    method.add_argument("--seed", type=int, default=0, help="seed of the surrogates (default 0)")
    method.add_argument(
        "--preset",
        choices=PRESET_NAMES,
        help="accuracy/time trade measured in docs/accuracy_vs_time.md (no preset = default; "
        "--max-samples wins over a preset's sample cap): " + help_text(ANALYSIS_PRESETS),
    )
    output = parser.add_argument_group("output")
    output.add_argument("--out", metavar="DIR", help="write summary.json, PNGs and report.html")
    output.add_argument("--json", metavar="PATH", help="write the machine-readable result")
    output.add_argument("--no-plots", action="store_true", help="no PNGs in --out")
    output.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except (InputError, KeyboardInterrupt):
        raise  # exit codes 2 and 130, printed by chaosmeas.cli.main
    except Exception as exc:
        if os.environ.get("CHAOSMEAS_DEBUG"):
            traceback.print_exc()
        detail = " ".join(str(exc).split())
        print(
            f"chaosmeas analyse-file: internal error: {type(exc).__name__}: {detail}; "
            "please report it with the input file (CHAOSMEAS_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


def _run(args: argparse.Namespace) -> int:
    from chaosmeas.io import DEFAULT_MAX_SAMPLES, read_series

    series = read_series(
        args.file,
        column=args.column,
        channel=args.channel,
        rate=args.rate,
        fill=args.fill,
        resample=args.resample,
        detrend=args.detrend,
        max_samples=args.max_samples or _preset_max_samples(args) or DEFAULT_MAX_SAMPLES,
    )
    # imported after the file is read: bad input is refused before numba/matplotlib load
    from chaosmeas.analysis import pipeline
    from chaosmeas.analysis.report import format_summary, summary_dict, write_json, write_report

    config = pipeline.AnalysisConfig(
        max_dim=args.max_dim,
        delay=args.delay,
        theiler=args.theiler,
        norm=args.norm,
        seed=args.seed,
    )
    if args.preset is not None:
        from chaosmeas.presets import analysis_config

        config = analysis_config(args.preset, config)
    with _ProgressBar(enabled=not args.quiet and sys.stderr.isatty()) as progress:
        analysis = pipeline.analyse(series.values, series.sampling_rate, config, progress=progress)
    if args.out:
        write_report(analysis, series, args.out, plots=not args.no_plots)
    if args.json:
        write_json(summary_dict(analysis, series), args.json)
    if not args.quiet:
        print(format_summary(analysis, series))
    return 0


def _preset_max_samples(args: argparse.Namespace) -> int | None:
    if args.preset is None:
        return None
    return ANALYSIS_PRESETS[args.preset].max_samples


class _ProgressBar:
    """``progress(stage, fraction)`` for :func:`analyse`, drawn by tqdm on stderr."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None

    def __enter__(self):
        if self.enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=100, file=sys.stderr, leave=False, unit="%", bar_format=(
                "{desc:>12} |{bar}| {n:.0f}% {elapsed}"
            ))  # fmt: skip
        return self

    def __call__(self, stage: str, fraction: float) -> None:
        if self.bar is None:
            return
        if self.bar.desc != stage:
            self.bar.set_description_str(stage, refresh=False)
        self.bar.n = max(0.0, min(100.0, 100.0 * float(fraction)))
        self.bar.refresh()

    def __exit__(self, *exc_info) -> None:
        if self.bar is not None:
            self.bar.close()


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value
