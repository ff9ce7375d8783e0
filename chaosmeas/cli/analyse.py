"""``chaosmeas analyse-file FILE``: from a lab file to a verdict with its evidence.

A thin shell over :func:`chaosmeas.analysis.recording.analyse_file` (read -> analyse, per
signal) and :mod:`chaosmeas.analysis.report`; this module parses and prints only, and
imports nothing heavy until a file is analysed. Exit codes: 0 analysed, 2 unusable input
(one line on stderr, raised as InputError and printed by :mod:`chaosmeas.cli`), 1
internal error.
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
        help="regular, chaotic or noise? analyse a measured recording (CSV, WAV, TDMS, ...)",
        description="Estimate the correlation dimension of a measured signal and decide "
        "whether it is regular, chaotic or noise (Popp & Stelter 1990, section 5). Reads "
        "CSV/text (also UTF-16 and gzip/bz2/xz/zip), WAV, and with chaosmeas[formats] "
        "FLAC/OGG, TDMS, UFF58, MATLAB and HDF5; the format is told by the content.",
    )
    parser.add_argument("file", metavar="FILE", help="the recording")
    source = parser.add_argument_group("reading the file")
    source.add_argument(
        "--column",
        action="append",
        help="signal column (CSV), variable (MAT) or dataset path (HDF5): NAME or 0-based "
        "INDEX; repeat it for several, or 'all' for every signal, one result each",
    )
    source.add_argument(
        "--channel",
        action="append",
        help="channel (WAV/FLAC: 0-based INDEX or left/right; TDMS: GROUP/CHANNEL or a "
        "channel name; UFF58: record INDEX or name); repeatable, or 'all'",
    )
    source.add_argument("--rate", type=_positive_float, help="sampling rate in Hz")
    source.add_argument(
        "--rate-variable",
        metavar="NAME",
        help="MAT variable or HDF5 attribute holding the rate (Hz) or the step dt (s)",
    )
    source.add_argument(
        "--fill", choices=("interpolate", "drop"), help="accept NaN/Inf samples this way"
    )
    source.add_argument(
        "--resample",
        action="store_true",
        help="interpolate an irregular time column onto a uniform grid",
    )
    source.add_argument(
        "--despike",
        action="store_true",
        help="replace isolated spikes and dropouts by linear interpolation",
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
        "--kind",
        choices=("flow", "map"),
        help="record kind: samples of a flow, or section/stroboscopic/map values (default: "
        "what the file states in a '# chaosmeas-kind:' line, else told from the data)",
    )
    method.add_argument(
        "--denoise",
        choices=("projective", "simple"),
        help="nonlinear noise reduction before the analysis (locally projective, Grassberger "
        "et al. 1993, or simple, Schreiber 1993); the surrogates are denoised the same way",
    )
    method.add_argument(
        "--no-stationarity",
        action="store_true",
        help="skip the stationarity test (segments of the record compared)",
    )
    method.add_argument(
        "--preset",
        choices=PRESET_NAMES,
        help="accuracy/time trade measured in docs/accuracy_vs_time.md (no preset = default; "
        "--max-samples wins over a preset's sample cap): " + help_text(ANALYSIS_PRESETS),
    )
    output = parser.add_argument_group("output")
    output.add_argument(
        "--out",
        metavar="DIR",
        help="write summary.json, PNGs and report.html (one sub-folder per signal when "
        "several are analysed)",
    )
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


def analysis_config(args: argparse.Namespace):
    """The :class:`~chaosmeas.analysis.pipeline.AnalysisConfig` the options ask for
    (without the preset, which :func:`analyse_file` applies)."""
    from chaosmeas.analysis import pipeline

    return pipeline.AnalysisConfig(
        max_dim=args.max_dim,
        delay=args.delay,
        theiler=args.theiler,
        norm=args.norm,
        seed=args.seed,
        kind=args.kind,
        denoise=args.denoise,
        stationarity=not args.no_stationarity,
    )


def _run(args: argparse.Namespace) -> int:
    # imported here: `chaosmeas --help` loads no numpy, pandas or numba
    from chaosmeas.analysis.recording import ReadOptions, analyse_file, signal_folders

    options = ReadOptions(
        rate=args.rate,
        fill=args.fill,
        resample=args.resample,
        detrend=args.detrend,
        despike=args.despike,
        rate_variable=args.rate_variable,
        max_samples=args.max_samples,
    )
    with _ProgressBar(enabled=not args.quiet and sys.stderr.isatty()) as progress:
        recording = analyse_file(
            args.file,
            columns=args.column,
            channel=args.channel,
            options=options,
            config=analysis_config(args),
            preset=args.preset,
            progress=progress,
        )
    from chaosmeas.analysis.report import format_summary, summary_dict, write_json, write_report

    done = [r for r in recording.results if r.analysis is not None]
    if len(recording.results) == 1:
        result = done[0]
        if args.out:
            write_report(result.analysis, result.series, args.out, plots=not args.no_plots)
        if args.json:  # the contract of summary.json, unchanged for one signal
            write_json(summary_dict(result.analysis, result.series), args.json)
        if not args.quiet:
            print(format_summary(result.analysis, result.series))
        return 0
    if not done:
        raise InputError(
            "no signal of the file could be analysed: "
            + "; ".join(f"{r.signal}: {r.error}" for r in recording.results)
        )
    folders = signal_folders([r.signal for r in recording.results])
    if args.out:
        for result, folder in zip(recording.results, folders):
            if result.analysis is not None:
                write_report(
                    result.analysis, result.series, os.path.join(args.out, folder),
                    plots=not args.no_plots,
                )  # fmt: skip
    if args.json:
        write_json(
            {
                "path": recording.path,
                "signals": list(recording.signals),
                "results": [r.summary() for r in recording.results],
            },
            args.json,
        )
    if not args.quiet:
        for result in recording.results:
            print(f"== {result.signal} ==")
            if result.analysis is None:
                print(f"  not analysed: {result.error}")
            else:
                print(format_summary(result.analysis, result.series))
        print(_table(recording))
    return 0


def _table(recording) -> str:
    """One line per signal: the batch table of one file."""
    lines = [f"{'signal':<24} {'verdict':<13} {'D2':>14}"]
    for result in recording.results:
        if result.analysis is None:
            lines.append(f"{result.signal[:24]:<24} {'(error)':<13} {'':>14}")
            continue
        d = result.analysis.dimension
        d2 = "-" if d.value is None else f"{d.value:.3g} +- {d.uncertainty or 0:.2g}"
        lines.append(f"{result.signal[:24]:<24} {result.analysis.verdict.label:<13} {d2:>14}")
    return "\n".join(lines)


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
