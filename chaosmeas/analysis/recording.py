"""A recording, whole: read a lab file and analyse each signal asked for.

``analyse_file(path, ...)`` is what ``chaosmeas analyse-file`` and each task of
``chaosmeas analyse-batch`` run: :func:`chaosmeas.io.read_series` ->
:func:`chaosmeas.analysis.pipeline.analyse` (section 5 and fig. 15 of Popp & Stelter
1990) for one signal, several, or every signal of the file (``columns="all"``), so a
notebook gets the same answer as the command line.

Nothing the analysis has to say is lost on the terminal: every Python or numpy warning
raised while analysing (overflow, a degenerate fit) is caught here and appended, as text,
to the analysis's ``warnings``, which the report and the JSON carry.
"""

from __future__ import annotations

import os
import warnings as _warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from chaosmeas.errors import InputError
from chaosmeas.io import DEFAULT_MAX_SAMPLES, Series, read_series

__all__ = [
    "ReadOptions",
    "RecordingAnalysis",
    "SignalAnalysis",
    "analyse_file",
    "signal_folders",
]


@dataclass(frozen=True)
class ReadOptions:
    """How the file is read (the ``reading the file`` options of ``analyse-file``);
    see :func:`chaosmeas.io.read_series`. ``max_samples=None``: the preset's cap, else
    :data:`chaosmeas.io.DEFAULT_MAX_SAMPLES`."""

    rate: float | None = None
    fill: str | None = None
    resample: bool = False
    detrend: bool = False
    despike: bool = False
    rate_variable: str | None = None
    max_samples: int | None = None


@dataclass(frozen=True)
class SignalAnalysis:
    """One signal of the file and its analysis (``error`` set, ``analysis`` None, when
    this signal could not be analysed while others of the file could)."""

    signal: str
    series: Series | None
    analysis: object | None  # chaosmeas.analysis.pipeline.Analysis
    error: str | None = None

    def summary(self) -> dict:
        """The JSON contract (:func:`chaosmeas.analysis.report.summary_dict`) with the
        signal's name under ``signal``."""
        from chaosmeas.analysis.report import summary_dict

        if self.analysis is None:
            return {"signal": self.signal, "error": self.error}
        return {"signal": self.signal, **summary_dict(self.analysis, self.series)}


@dataclass(frozen=True)
class RecordingAnalysis:
    """Every signal analysed from one file, in the order asked; ``signals`` names all
    the signals the file holds (columns, channels, variables)."""

    path: str
    signals: tuple[str, ...]
    results: tuple[SignalAnalysis, ...]

    @property
    def single(self) -> SignalAnalysis:
        """The result when exactly one signal was analysed."""
        if len(self.results) != 1:
            raise ValueError(f"{len(self.results)} signals were analysed, not one")
        return self.results[0]


def analyse_file(
    path: str | os.PathLike,
    *,
    columns: str | int | Sequence[str | int] | None = None,
    channel: str | int | None = None,
    options: ReadOptions | None = None,
    config=None,
    preset: str | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> RecordingAnalysis:
    """Read ``path`` and analyse the signals asked for.

    ``columns``: None (the file's preferred signal, see :func:`chaosmeas.io.read_series`),
    a name or index, several, or ``"all"`` (every signal the file holds; ``channel="all"``
    means the same). ``config`` is an :class:`~chaosmeas.analysis.pipeline.AnalysisConfig`
    (default: a fresh one), with ``preset``'s settings applied on top. With one signal an
    unusable file or signal raises :class:`~chaosmeas.errors.InputError`; with several, a
    signal that cannot be analysed gets its ``error`` and the others go on.
    ``progress(stage, fraction)`` is called through the read (stage ``"read"``) and
    every stage of the analysis (see :func:`chaosmeas.analysis.pipeline.analyse`).
    """
    from chaosmeas.analysis import pipeline
    from chaosmeas.presets import ANALYSIS_PRESETS, analysis_config

    options = options or ReadOptions()
    config = pipeline.AnalysisConfig() if config is None else config
    if preset is not None:
        config = analysis_config(preset, config)
    max_samples = options.max_samples
    if max_samples is None and preset is not None:
        max_samples = ANALYSIS_PRESETS[preset].max_samples
    read = {
        "rate": options.rate,
        "fill": options.fill,
        "resample": options.resample,
        "detrend": options.detrend,
        "despike": options.despike,
        "rate_variable": options.rate_variable,
        "max_samples": max_samples or DEFAULT_MAX_SAMPLES,
    }
    wanted = _wanted(columns, channel)
    selector = "channel" if _by_channel(path, columns, channel) else "column"

    if wanted is None or (len(wanted) == 1 and wanted[0] != "all"):
        name = None if wanted is None else wanted[0]
        series = read_series(path, **{selector: name}, **read, progress=progress)
        signal = _signal_name(series)
        analysis = _analyse(series, config, progress)
        return RecordingAnalysis(
            str(path), _signals_of(series), (SignalAnalysis(signal, series, analysis),)
        )

    if "all" in wanted:
        first = _listing_read(path, selector, read)
        wanted = list(_signals_of(first)) or [_signal_name(first)]
    results = []
    signals: tuple[str, ...] = ()
    for name in wanted:
        try:
            series = read_series(path, **{selector: name}, **read, progress=progress)
            signals = signals or _signals_of(series)
            results.append(SignalAnalysis(str(name), series, _analyse(series, config, progress)))
        except InputError as exc:
            results.append(SignalAnalysis(str(name), None, None, str(exc)))
    if all(r.analysis is None for r in results) and len(results) == 1:
        raise InputError(results[0].error)
    return RecordingAnalysis(str(path), signals, tuple(results))


#: Samples read to list a file's signals (``--column all``): the list does not depend on
#: the record's length, so a long record is not read whole just to name its signals.
LISTING_SAMPLES = 4096


def _listing_read(path, selector: str, read: dict) -> Series:
    """The file's preferred signal, read only far enough to list every signal (the whole
    read, with its own error, when so short a prefix does not pass the checks)."""
    short = {**read, "max_samples": min(read["max_samples"], LISTING_SAMPLES)}
    try:
        return read_series(path, **{selector: None}, **short)
    except InputError:
        return read_series(path, **{selector: None}, **read)


def _wanted(columns, channel) -> list | None:
    if channel is not None and columns is not None:
        raise InputError("give --column or --channel, not both")
    chosen = channel if channel is not None else columns
    if chosen is None:
        return None
    if isinstance(chosen, (str, int, np.integer)):
        chosen = [chosen]
    chosen = [c.strip() if isinstance(c, str) else c for c in chosen]
    if not chosen:
        return None
    if any(str(c).lower() == "all" for c in chosen):
        return ["all"]
    return chosen


def _by_channel(path, columns, channel) -> bool:
    """Whether the selector goes to ``channel`` (WAV, FLAC, TDMS, UFF58) or ``column``."""
    if channel is not None:
        return True
    if columns is None:
        return False
    from chaosmeas.io.formats import CHANNEL_KINDS, MAGIC_BYTES, detect_format

    try:
        with open(path, "rb") as handle:
            head = handle.read(MAGIC_BYTES)
    except OSError:
        return False  # read_series says what is wrong with the path
    return detect_format(head, os.path.splitext(str(path))[1]) in CHANNEL_KINDS


def _signal_name(series: Series) -> str:
    metadata = series.metadata
    for key in ("column", "channel", "variable", "dataset"):
        if metadata.get(key) is not None:
            return str(metadata[key])
    return "signal"


def _signals_of(series: Series) -> tuple[str, ...]:
    return tuple(str(s) for s in series.metadata.get("signals") or ())


def _analyse(series: Series, config, progress):
    """:func:`pipeline.analyse` with every warning it raises kept as text; a record
    whose file states its kind (``# chaosmeas-kind: map``, written by the simulator's
    section CSVs) is analysed as that kind unless the config already names one, and a
    record read with ``--detrend`` as detrended (``AnalysisConfig.detrended``)."""
    from chaosmeas.analysis import pipeline
    from chaosmeas.analysis.kind import kind_from_metadata

    if config.kind is None:
        stated = kind_from_metadata(series.metadata)
        if stated is not None:
            config = replace(config, kind=stated, kind_source="file")
    if "detrended" in series.metadata and not config.detrended:
        config = replace(config, detrended=True)

    with _warnings.catch_warnings(record=True) as caught, np.errstate(all="warn"):
        _warnings.simplefilter("always")
        analysis = pipeline.analyse(series.values, series.sampling_rate, config, progress=progress)
    extra = _warning_texts(caught)
    if extra:
        analysis = replace(analysis, warnings=(*analysis.warnings, *extra))
    return analysis


def _warning_texts(caught) -> list[str]:
    texts: list[str] = []
    for item in caught:
        message = " ".join(str(item.message).split())
        origin = os.path.basename(str(item.filename))
        text = f"{item.category.__name__} in {origin}:{item.lineno}: {message}"
        if text not in texts:
            texts.append(text)
    return texts


def signal_folders(signals: list[str]) -> list[str]:
    """File-system-safe, distinct folder names for the reports of several signals
    (``group/channel`` -> ``group_channel``)."""
    folders: list[str] = []
    for signal in signals:
        base = "".join(c if c.isalnum() or c in "-_." else "_" for c in signal).strip("._")
        name, k = base or "signal", 2
        while name in folders:
            name, k = f"{base}-{k}", k + 1
        folders.append(name)
    return folders
