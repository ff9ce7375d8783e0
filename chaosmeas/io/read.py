"""Reading measured signals: a lab file -> :class:`Series`.

This is the boundary between the lab and the analysis (section 5 of Popp & Stelter 1990:
a scalar time history z(t) measured by a laser interferometer). Everything a lab
produces is validated here once, so the stages after it can trust a :class:`Series`:
finite float64 samples, a uniform sampling grid (or none stated), a non-constant signal.
Every refusal is an :class:`~chaosmeas.errors.InputError` whose one-line message says
what is wrong and what to do; parser exceptions never escape as tracebacks.

The format is decided by the file's content (magic bytes), not its name
(:func:`chaosmeas.io.formats.detect_format`): CSV/text (also UTF-16 and gzip/bz2/xz/zip
compressed, laid out by :mod:`chaosmeas.io.sniff`), WAV (memory-mapped), and through
the ``chaosmeas[formats]`` extra FLAC/OGG, TDMS, UFF58, MATLAB and HDF5
(:mod:`chaosmeas.io.formats`). Every reader hands a
:class:`~chaosmeas.io.checks.RawSignal` to the same checks (:mod:`chaosmeas.io.checks`).

Conventions: column and channel indices are 0-based; times are in seconds; line numbers
in messages are 1-based lines of the file as an editor shows them.
"""

from __future__ import annotations

import lzma
import os
import re
import warnings as _warnings
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from chaosmeas.errors import InputError
from chaosmeas.io import checks, formats, sniff
from chaosmeas.io.checks import (
    RATE_TOLERANCE,
    TREND_WARNING_FRACTION,
    UNIFORM_TOLERANCE,
    RawSignal,
)

__all__ = [
    "DEFAULT_MAX_SAMPLES",
    "RATE_TOLERANCE",
    "TREND_WARNING_FRACTION",
    "UNIFORM_TOLERANCE",
    "WAV_FULL_READ_LIMIT",
    "Series",
    "read_csv",
    "read_series",
    "read_wav",
]

#: Samples read at most; a longer recording is cut to its first ``max_samples`` samples
#: (stated in the warnings). 2e6 float64 samples are 16 MB, whatever the file size.
DEFAULT_MAX_SAMPLES = 2_000_000

#: WAV encodings that cannot be memory-mapped (24-bit) are read whole only up to this size.
WAV_FULL_READ_LIMIT = 1 << 30

_HEAD_BYTES = 256 * 1024
_HEAD_LINES = 400


@dataclass(frozen=True)
class Series:
    """A measured scalar time series, ready for analysis.

    ``values`` are finite float64 samples on a uniform grid of ``sampling_rate`` Hz
    (``None`` when the file states no rate: delays are then in samples only). ``time``
    holds the time stamps in seconds when the file had a time column. ``metadata``
    records where the numbers came from (path, format, column or channel, dtype, the
    file's own key/value lines, how the rate was found, every signal the file holds in
    ``signals`` and why this one was taken in ``choice``); ``warnings`` what was done
    to them (filled gaps, resampling, spikes, a cut-off recording).
    """

    values: np.ndarray
    sampling_rate: float | None = None
    unit: str | None = None
    time: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.values.shape[0])

    @property
    def duration(self) -> float | None:
        """Length of the record in seconds, when the sampling rate is known."""
        if self.sampling_rate is None:
            return None
        return len(self) / self.sampling_rate


# ----------------------------------------------------------------------------------------
# entry points


def read_series(
    path: str | os.PathLike,
    *,
    column: str | int | None = None,
    channel: str | int | None = None,
    rate: float | None = None,
    fill: str | None = None,
    resample: bool = False,
    detrend: bool = False,
    despike: bool = False,
    rate_variable: str | None = None,
    max_samples: int = DEFAULT_MAX_SAMPLES,
) -> Series:
    """Read one signal of a lab file, deciding the format by its content.

    ``column`` (CSV: name or 0-based index; MAT: variable; HDF5: dataset path) or
    ``channel`` (WAV/FLAC: 0-based index or ``left``/``right``; TDMS: ``group/channel``
    or a channel name; UFF58: record index or name) picks the signal; without one, the
    displacement or velocity signal (by unit or name) or else the first is read, and a
    warning names the others. ``rate`` (Hz) supplies or overrides the sampling rate (it
    may override a header or metadata rate, with a warning, but not a time column that
    disagrees); ``rate_variable`` names the MAT variable or HDF5 attribute holding it.
    ``fill`` = ``"interpolate"`` or ``"drop"`` accepts NaN/Inf samples; ``resample``
    accepts an irregular time column by linear interpolation onto a uniform grid;
    ``despike`` replaces isolated spikes and dropouts by interpolation; ``detrend``
    removes a least-squares line.
    """
    path = check_path(path)
    kind = formats.detect_format(read_head(path, formats.MAGIC_BYTES), path.suffix)
    if kind == "wav":
        if column is not None:
            raise InputError(
                f"{path.name} is a WAV file: it has channels, not columns; "
                "use --channel instead of --column"
            )
        raw = _read_wav_raw(path, channel, max_samples)
    elif kind in formats.TEXT_KINDS:
        if channel is not None:
            raise InputError(
                f"{path.name} is a text file: it has columns, not channels; "
                "use --column instead of --channel"
            )
        if path.suffix.lower() in (".wav", ".wave"):
            raise InputError(
                f"{path.name} has a .wav name but no RIFF/WAVE header: it is not a WAV "
                "recording; export it again as WAV or CSV"
            )
        raw = _read_csv_raw(path, column, max_samples, compression=formats.COMPRESSION[kind])
    else:
        raw = formats.read_raw(
            kind,
            path,
            signal=channel if channel is not None else column,
            rate_variable=rate_variable,
            max_samples=max_samples,
        )
    return _finish(raw, rate=rate, fill=fill, resample=resample, detrend=detrend, despike=despike)


def read_csv(path: str | os.PathLike, *, column: str | int | None = None, **options) -> Series:
    """Read a CSV/text export (see :func:`read_series` for ``options``)."""
    path = check_path(path)
    kind = formats.detect_format(read_head(path, formats.MAGIC_BYTES), path.suffix)
    compression = formats.COMPRESSION.get(kind)
    raw = _read_csv_raw(
        path, column, options.pop("max_samples", DEFAULT_MAX_SAMPLES), compression=compression
    )
    return _finish(raw, **_finish_options(options))


def read_wav(path: str | os.PathLike, *, channel: str | int | None = None, **options) -> Series:
    """Read a WAV recording (see :func:`read_series` for ``options``)."""
    path = check_path(path)
    if formats.detect_format(read_head(path, formats.MAGIC_BYTES), "") != "wav":
        raise InputError(f"{path.name} has no RIFF/WAVE header; it is not a WAV recording")
    raw = _read_wav_raw(path, channel, options.pop("max_samples", DEFAULT_MAX_SAMPLES))
    return _finish(raw, **_finish_options(options))


def _finish_options(options: dict) -> dict:
    allowed = {"rate", "fill", "resample", "detrend", "despike"}
    unknown = set(options) - allowed
    if unknown:
        raise TypeError(f"unexpected options {sorted(unknown)}; allowed: {sorted(allowed)}")
    return {
        "rate": None, "fill": None, "resample": False, "detrend": False, "despike": False,
        **options,
    }  # fmt: skip


# ----------------------------------------------------------------------------------------
# the file itself


def check_path(path: str | os.PathLike) -> Path:
    """The path of a readable, non-empty file, or an InputError that says what is wrong."""
    path = Path(path)
    if not path.exists():
        hint = ""
        if path.parent.is_dir():
            near = [p.name for p in path.parent.iterdir() if p.name.startswith(path.stem[:3])]
            if near:
                hint = f" (similar names there: {', '.join(sorted(near)[:3])})"
        raise InputError(f"no such file: {path}{hint}; check the path")
    if path.is_dir():
        raise InputError(f"{path} is a directory; give the measured file inside it")
    if not os.access(path, os.R_OK):
        raise InputError(f"no permission to read {path}; fix it with chmod u+r or copy the file")
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}; check the file") from exc
    if size == 0:
        raise InputError(f"{path} is empty (0 bytes); the export did not write any data")
    return path


def read_head(path: Path, n_bytes: int = _HEAD_BYTES) -> bytes:
    """The first ``n_bytes`` of a file (InputError when it cannot be read)."""
    try:
        with open(path, "rb") as handle:
            return handle.read(n_bytes)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}; check the file") from exc


# ----------------------------------------------------------------------------------------
# CSV / text


def _read_csv_raw(
    path: Path, column: str | int | None, max_samples: int, compression: str | None = None
) -> RawSignal:
    import pandas as pd

    head = formats.text_head(path, compression, _HEAD_BYTES) if compression else read_head(path)
    decoded = sniff.decode(head, path.name)
    lines = sniff.split_lines(decoded.text, cut_last=len(head) == _HEAD_BYTES)[:_HEAD_LINES]
    layout = sniff.sniff_layout(lines, path.name)
    dialect, n_fields, first_line = layout.dialect, layout.n_fields, layout.first_line
    names = None if layout.names is None else list(layout.names)
    read_names = layout.column_names
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            table = pd.read_csv(
                path,
                sep=r"\s+" if dialect.delimiter == "ws" else dialect.delimiter,
                decimal=dialect.decimal,
                thousands=dialect.thousands,
                header=None,
                skiprows=first_line,
                nrows=max_samples + 1,
                comment=layout.comment_char,
                skipinitialspace=True,
                encoding="utf-8" if decoded.encoding == "utf-8-sig" else decoded.encoding,
                encoding_errors="replace",
                compression=compression,
                engine="c",
                index_col=False,
                low_memory=False,
            )
    except pd.errors.EmptyDataError as exc:
        raise InputError(f"{path.name} holds no data rows after its header") from exc
    except (zlib.error, lzma.LZMAError, zipfile.BadZipFile, EOFError, OSError) as exc:
        if compression is None and isinstance(exc, OSError) and exc.strerror:
            raise InputError(f"cannot read {path}: {exc.strerror}; check the file") from exc
        if compression is None and not isinstance(exc, EOFError):
            raise InputError(f"cannot read {path}: {exc}; check the file") from exc
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(
            f"{path.name} is a {compression or 'text'} file that cannot be decompressed or "
            f"read to its end ({detail}); the archive is damaged or cut short: compress "
            "the export again"
        ) from exc
    except (pd.errors.ParserError, ValueError, UnicodeError, OverflowError) as exc:
        detail = " ".join(str(exc).split()).removeprefix("Error tokenizing data. C error: ")
        raise InputError(
            f"{path.name} cannot be parsed as {dialect.label} text ({detail}); "
            "check the export for a footer, merged files or stray delimiters"
        ) from exc
    if table.shape[1] == n_fields + 1 and dialect.delimiter != "ws":
        # a trailing delimiter on every row makes an empty last column
        if table.iloc[:, -1].isna().all():
            table = table.iloc[:, :-1]
    if table.shape[1] != n_fields:
        raise InputError(
            f"{path.name}: rows have {table.shape[1]} fields but the first rows {n_fields} "
            f"({dialect.label}); check the export for merged files"
        )
    table.columns = range(n_fields)

    warnings: list[str] = list(decoded.warnings)
    if len(table) > max_samples:
        table = table.iloc[:max_samples]
        size_mb = path.stat().st_size / 1e6
        warnings.append(
            f"the file ({size_mb:.0f} MB) holds more than {max_samples} rows: only the first "
            f"{max_samples} were read (a contiguous subsample); cut the file or raise the limit"
        )
    if len(table) == 0:
        raise InputError(f"{path.name} holds no data rows after its header")

    columns, text_columns, stamps = _numeric_columns(table, read_names, first_line)
    time_index, time_scale, index_columns, how = _find_time(
        columns, read_names, names, column, stamps
    )
    signals = [i for i in columns if i != time_index and i not in index_columns and i not in stamps]
    signal_index, choice = _select_column(
        column, columns, text_columns, read_names, time_index, index_columns, path,
        [(read_names[i], _unit_of(read_names[i], names)) for i in signals], signals,
    )  # fmt: skip
    values = columns[signal_index]
    if time_index is None:
        time = None
    elif time_index in stamps:
        time = stamps[time_index][0]
    else:
        time = columns[time_index] * time_scale

    name = read_names[signal_index]
    unit = _unit_of(name, names)
    if unit is None:
        unit = next(
            (
                v
                for k, v in layout.entries.items()
                if k.strip().lower() in ("unit", "units", "y unit", "yunit")
            ),
            None,
        )
    if how == "name":
        time_unit = sniff.split_unit(read_names[time_index])[1]
        if time_unit is not None and sniff.seconds_per_unit(time_unit) is None:
            warnings.append(
                f"the time column '{read_names[time_index]}' has the unknown unit "
                f"{time_unit!r}: read as seconds; rename it (s, ms, us, ns) or check the rate"
            )
    if how == "increasing":
        warnings.append(
            f"column {time_index} ('{read_names[time_index]}') was taken as time in seconds "
            "because it increases strictly; name the time column 't' or 'time' to be sure"
        )
    skipped = [i for i in text_columns if i != signal_index]
    if skipped:
        listing = ", ".join(
            f"'{read_names[i]}' ({text_columns[i][1]!r} at line {text_columns[i][0]})"
            for i in skipped[:5]
        )
        warnings.append(
            f"{len(skipped)} column(s) hold text, not numbers, and were not read: {listing}"
        )
    if len(signals) > 1 and column is None:
        warnings.append(
            sniff.several_signals_warning([read_names[i] for i in signals], name, choice)
        )
    file_rate, rate_source = checks.agree_file_rates(layout.file_rates, path.name)
    metadata = {
        "path": str(path),
        "format": "csv" if compression is None else f"csv ({compression})",
        "delimiter": dialect.delimiter if dialect.delimiter != "ws" else "whitespace",
        "decimal": dialect.decimal,
        "thousands": dialect.thousands,
        "encoding": decoded.encoding,
        "columns": read_names,
        "column": name,
        "column_index": signal_index,
        "signals": [read_names[i] for i in signals],
        "choice": choice,
        "time_column": None if time_index is None else read_names[time_index],
        "header_lines": list(layout.metadata_lines[:50]),
        "file_metadata": layout.entries,
        "first_data_line": first_line + 1,
        "dtype": "float64",
    }
    if time_index in stamps:
        metadata["start_time"] = stamps[time_index][1]
    kind = layout.entries.get("chaosmeas-kind")
    if kind is not None:  # written by the simulator: "map" for section (map) records
        metadata["kind"] = kind.strip().lower()
    return RawSignal(
        values=values,
        time=time,
        name=f"'{name}'",
        position="line",
        first_position=first_line + 1,
        unit=unit,
        file_rate=file_rate,
        file_rate_source=rate_source,
        metadata=metadata,
        warnings=warnings,
    )


def _unit_of(name: str, header: list[str] | None) -> str | None:
    return sniff.split_unit(name)[1] if header is not None else None


def _numeric_columns(table, names: list[str], first_line: int) -> tuple[dict, dict, dict]:
    """float64 arrays of the numeric columns; for the text columns their first text
    cell; for the columns of ISO 8601 time stamps (seconds from the first, its text)."""
    import pandas as pd

    numeric: dict[int, np.ndarray] = {}
    text: dict[int, tuple[int, str, int]] = {}
    stamps: dict[int, tuple[np.ndarray, str]] = {}
    for index in table.columns:
        series = table[index]
        if pd.api.types.is_numeric_dtype(series.dtype) and not pd.api.types.is_bool_dtype(
            series.dtype
        ):
            numeric[index] = series.to_numpy(dtype=np.float64, na_value=np.nan)
            continue
        coerced = pd.to_numeric(series, errors="coerce")
        bad = np.flatnonzero(coerced.isna().to_numpy() & series.notna().to_numpy())
        if len(bad) == 0:
            numeric[index] = coerced.to_numpy(dtype=np.float64, na_value=np.nan)
            continue
        seconds = _timestamps(series)
        if seconds is not None:
            stamps[index] = seconds
            continue
        cell = str(series.iloc[bad[0]])[:20]
        text[index] = (int(bad[0]) + first_line + 1, cell, len(bad))
    return numeric, text, stamps


def _timestamps(cells) -> tuple[np.ndarray, str] | None:
    """A column of date-times as seconds since its first stamp (NaN where a cell is
    missing), and the first stamp as written; None for any other text. ISO 8601 stamps
    are parsed exactly; other forms pandas parses (``01.03.2024 12:00:00.5``: day first
    with dots, ``3/1/2024 12:00 PM``: month first with slashes) through its mixed
    format parser."""
    import pandas as pd

    present = cells.dropna()
    if present.empty:
        return None
    head = [str(c) for c in present.iloc[:200]]
    if all(sniff.is_timestamp(c) for c in head):
        options = {"format": "ISO8601"}
    elif all(sniff.is_datetime(c) for c in head):
        options = {"format": "mixed", "dayfirst": "." in head[0].split()[0]}
    else:
        return None
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            parsed = pd.to_datetime(
                cells.astype("string").str.replace(",", ".", regex=False),
                utc=True,
                errors="coerce",
                **options,
            )
    except (ValueError, TypeError, OverflowError):
        return None
    if parsed.notna().sum() < present.size:
        return None  # some cells are text that is not a time stamp
    first = parsed.dropna().iloc[0]
    seconds = (parsed - first).dt.total_seconds().to_numpy(dtype=np.float64, na_value=np.nan)
    return seconds, str(present.iloc[0]).strip()


def _find_time(
    columns: dict, names: list[str], header: list[str] | None, column, stamps: dict
) -> tuple:
    """(time column index or None, seconds per unit, index-like columns, how it was found)."""
    chosen = None if column is None else str(column).strip().lower()
    index_columns: set[int] = set()
    if header is not None:
        for i, name in enumerate(header):
            if i not in columns or name.strip().lower() == chosen:
                continue
            if sniff.is_index_name(name):
                index_columns.add(i)
    if stamps:
        return next(iter(stamps)), 1.0, index_columns, "timestamps"
    if header is not None:
        for i, name in enumerate(header):
            if i in columns:  # naming the time column as --column is refused later
                scale = sniff.time_scale(name)
                if scale is not None:
                    return i, scale, index_columns, "name"
    # no named time column: the first column is time when it increases strictly and
    # another numeric column remains for the signal
    numeric = [i for i in columns if i not in index_columns]
    if len(numeric) >= 2 and (
        chosen is None or chosen not in (names[numeric[0]].lower(), str(numeric[0]))
    ):
        first = columns[numeric[0]]
        with np.errstate(invalid="ignore"):
            steps = np.diff(first)
        if len(steps) >= 2 and np.all(np.isfinite(first)) and np.all(steps > 0):
            return numeric[0], 1.0, index_columns, "increasing"
        if header is None and len(steps) >= 8 and np.mean(steps > 0) >= 0.9:
            # mostly increasing: a damaged time column, which the time checks reject
            # with the exact place; analysing it as the signal would be a lie
            return numeric[0], 1.0, index_columns, "increasing"
    return None, 1.0, index_columns, None


def _select_column(
    column, columns, text_columns, names, time_index, index_columns, path, candidates, signals
) -> tuple[int, str]:
    """The signal column and why: the one asked for, else the preferred of ``signals``."""
    present = ", ".join(f"{i}: '{n}'" for i, n in enumerate(names))
    if column is not None:
        wanted = str(column).strip()
        matches = [i for i, n in enumerate(names) if n == wanted]
        matches = matches or [i for i, n in enumerate(names) if n.lower() == wanted.lower()]
        matches = matches or [
            i for i, n in enumerate(names) if sniff.split_unit(n)[0].lower() == wanted.lower()
        ]
        if not matches and re.fullmatch(r"-?\d+", wanted):
            k = int(wanted)
            if 0 <= k < len(names):
                matches = [k]
        if not matches:
            raise InputError(
                f"no column {wanted!r} in {path.name}; present: {present} "
                "(pass --column NAME or a 0-based INDEX)"
            )
        index = matches[0]
        if index == time_index:
            raise InputError(
                f"column {wanted!r} is the time column of {path.name}; choose a signal "
                f"column with --column (present: {present})"
            )
        if index in text_columns or index not in columns:
            line, cell, count = text_columns.get(index, (0, "a time stamp", len(names)))
            raise InputError(
                f"column '{names[index]}' is not numeric: line {line} holds {cell!r} "
                f"({count} such cells); clean the file or choose another --column"
            )
        return index, "asked for by --column"
    for index in range(len(names)):
        if index == time_index or index in index_columns:
            continue
        if index in columns:
            break
        if index in text_columns:
            line, cell, count = text_columns[index]
            if count < 0.5 * _column_length(columns, text_columns):
                # mostly numbers with some junk: this is the signal, and it is damaged
                raise InputError(
                    f"column '{names[index]}' is not numeric: line {line} holds {cell!r} "
                    f"({count} such cells); clean the file or choose another --column"
                )
    if signals:
        k, reason = sniff.preferred_signal(candidates)
        return signals[k], reason
    if text_columns:
        index, (line, cell, _) = next(iter(text_columns.items()))
        raise InputError(
            f"{path.name} has no numeric signal column: column '{names[index]}' holds text "
            f"such as {cell!r} at line {line}; export numbers or choose a --column"
        )
    raise InputError(
        f"{path.name} has no signal column besides the time column; present: {present}; "
        "export the measured signal too"
    )


def _column_length(columns: dict, text_columns: dict) -> int:
    for values in columns.values():
        return len(values)
    return max((count for _, _, count in text_columns.values()), default=1) * 2


# ----------------------------------------------------------------------------------------
# WAV


@dataclass(frozen=True)
class WavDataChunk:
    """Where a WAV file's samples are: what its RIFF header says and what is there."""

    offset: int  # byte offset of the first sample
    declared_bytes: int  # the data chunk's size field
    available_bytes: int  # bytes present in the file from ``offset``
    block_align: int  # bytes per frame (all channels)


def wav_data_chunk(path: Path) -> WavDataChunk | None:
    """Walk the RIFF chunks to the ``data`` chunk (None when the header is not plain
    RIFF/RIFX with a data chunk; RF64 keeps its size in ``ds64``, scipy reads those)."""
    head = read_head(path, 1 << 16)
    if head[:4] not in (b"RIFF", b"RIFX") or head[8:12] != b"WAVE":
        return None
    order = "little" if head[:4] == b"RIFF" else "big"
    size = path.stat().st_size
    block_align = None
    offset = 12
    with open(path, "rb") as handle:
        while offset + 8 <= size:
            handle.seek(offset)
            header = handle.read(8)
            if len(header) < 8:
                return None
            chunk, length = header[:4], int.from_bytes(header[4:8], order)
            if chunk == b"fmt ":
                body = handle.read(min(length, 16))
                if len(body) < 14:
                    return None
                block_align = int.from_bytes(body[12:14], order)
            elif chunk == b"data":
                if not block_align:
                    return None
                return WavDataChunk(offset + 8, length, size - offset - 8, block_align)
            offset += 8 + length + (length & 1)
    return None


def _read_wav_raw(path: Path, channel: str | int | None, max_samples: int) -> RawSignal:
    from scipy.io import wavfile

    warnings: list[str] = []
    caught: list[_warnings.WarningMessage] = []
    chunk = wav_data_chunk(path)
    if chunk is not None and chunk.declared_bytes > chunk.available_bytes:
        # the header promises more than the file holds (a recording cut short): scipy
        # would read it whole into memory; map the frames that are there instead
        have = chunk.available_bytes // chunk.block_align
        promised = chunk.declared_bytes // chunk.block_align
        warnings.append(
            f"the WAV file is truncated: its header promises {promised} samples "
            f"({chunk.declared_bytes} bytes) but the file holds {have} "
            f"({chunk.available_bytes} bytes); the {have} present were read"
        )
    try:
        with _warnings.catch_warnings(record=True) as caught:
            _warnings.simplefilter("always")
            try:
                if chunk is not None and chunk.declared_bytes > chunk.available_bytes:
                    rate, data = _read_truncated_wav(path, chunk)
                else:
                    rate, data = wavfile.read(path, mmap=True)
            except ValueError as exc:
                if "mmap" not in str(exc):
                    raise
                # 24-bit samples cannot be memory-mapped: read them whole, within a limit
                size = path.stat().st_size
                if size > WAV_FULL_READ_LIMIT:
                    raise InputError(
                        f"{path.name} is a {size / 2**30:.1f} GiB 24-bit WAV; chaosmeas reads "
                        f"such files whole only up to {WAV_FULL_READ_LIMIT / 2**30:.0f} GiB: "
                        "convert it to 16/32-bit PCM or float (they are memory-mapped)"
                    ) from exc
                rate, data = wavfile.read(path, mmap=False)
    except InputError:
        raise
    except Exception as exc:  # scipy raises ValueError, struct.error, EOFError, OSError...
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(
            f"{path.name} is not a readable WAV file ({detail}); the header is truncated "
            "or corrupt, or the encoding is not PCM/float: re-export it as 16/24/32-bit "
            "PCM or float WAV"
        ) from exc
    for item in caught:
        message = " ".join(str(item.message).split())
        if "prematurely" in message or "EOF" in message:
            if not warnings:
                warnings.append(
                    f"the WAV file is truncated ({message}); the samples present were read"
                )
        elif "chunk" in message.lower():
            continue  # unknown chunks (LIST, bext ...) are common and harmless
        else:
            warnings.append(f"WAV reader: {message}")

    if data.ndim == 1:
        data = data[:, np.newaxis]
    n_frames, n_channels = data.shape
    if n_frames == 0:
        raise InputError(
            f"{path.name} has a zero-length data chunk: the recording holds no samples"
        )
    labels = {0: "left", 1: "right"} if n_channels == 2 else {}
    names = [f"{i}" + (f" ({labels[i]})" if i in labels else "") for i in range(n_channels)]
    listing = ", ".join(names)
    if channel is None:
        index, choice = 0, "the first signal"
        if n_channels > 1:
            warnings.append(
                f"the file holds {n_channels} channels ({listing}): analysed channel 0 "
                "(the first); pass --channel INDEX for another, or --channel all for each"
            )
    else:
        text = str(channel).strip().lower()
        lookup = {v: k for k, v in labels.items()}
        if text in lookup:
            index = lookup[text]
        elif re.fullmatch(r"\d+", text) and int(text) < n_channels:
            index = int(text)
        else:
            raise InputError(
                f"{path.name} has no channel {channel!r}; present: {listing} (0-based)"
            )
        choice = "asked for by --channel"
    if n_frames > max_samples:
        warnings.append(
            f"the recording holds {n_frames} samples: only the first {max_samples} were read "
            "(a contiguous subsample); cut the file or raise the limit"
        )
    samples = data[:max_samples, index]
    dtype = samples.dtype
    values = pcm_to_float(samples)
    bits = 8 * dtype.itemsize
    if dtype.kind == "i":
        bits = _wav_bits_per_sample(path) or bits  # scipy widens 24-bit to int32
    del data, samples  # release the memory map
    return RawSignal(
        values=values,
        time=None,
        name=f"channel {index}",
        position="sample",
        first_position=0,
        unit="full scale",
        file_rate=float(rate) if rate > 0 else None,
        file_rate_source="WAV header",
        metadata={
            "path": str(path),
            "format": "wav",
            "channel": index,
            "n_channels": n_channels,
            "signals": [str(i) for i in range(n_channels)],
            "choice": choice,
            "dtype": f"{dtype}",
            "encoding": f"{'float' if dtype.kind == 'f' else 'PCM'} {bits}-bit",
            "header_rate_hz": int(rate),
        },
        warnings=warnings,
    )


def _read_truncated_wav(path: Path, chunk: WavDataChunk):
    """(rate, frames) of a WAV whose data chunk is cut short: scipy parses the header of
    a copy with the size field corrected, the samples are mapped from the file itself."""
    import io

    from scipy.io import wavfile

    frames = chunk.available_bytes // chunk.block_align
    header = bytearray(read_head(path, chunk.offset))
    order = "little" if header[:4] == b"RIFF" else "big"
    header[chunk.offset - 4 : chunk.offset] = (frames * chunk.block_align).to_bytes(4, order)
    header[4:8] = (len(header) - 8 + frames * chunk.block_align).to_bytes(4, order)
    # one frame of real bytes tells scipy the dtype and the channel count
    with open(path, "rb") as handle:
        handle.seek(chunk.offset)
        first = handle.read(chunk.block_align)
    probe = bytes(header)
    probe = probe[: chunk.offset - 4] + len(first).to_bytes(4, order) + first
    probe = probe[:4] + (len(probe) - 8).to_bytes(4, order) + probe[8:]
    rate, sample = wavfile.read(io.BytesIO(probe))
    if frames == 0:
        return rate, sample[:0]
    n_channels = 1 if sample.ndim == 1 else sample.shape[1]
    if sample.dtype.itemsize * n_channels != chunk.block_align:
        # 24-bit and other packed containers: small, read whole (bounded by the file)
        rate, data = wavfile.read(io.BytesIO(bytes(header) + _bytes_from(path, chunk)))
        return rate, data
    data = np.memmap(
        path, dtype=sample.dtype, mode="r", offset=chunk.offset, shape=(frames * n_channels,)
    )
    return rate, data.reshape(frames, n_channels) if n_channels > 1 else data


def _bytes_from(path: Path, chunk: WavDataChunk) -> bytes:
    frames = chunk.available_bytes // chunk.block_align
    with open(path, "rb") as handle:
        handle.seek(chunk.offset)
        return handle.read(frames * chunk.block_align)


def pcm_to_float(samples: np.ndarray) -> np.ndarray:
    """PCM codes as float64 in [-1, 1] ("full scale"), float samples as float64.

    Converted chunk by chunk into one output array: reading a memory-mapped 16-bit
    record makes no full-size temporary beside the float64 result. 8-bit PCM is
    unsigned around 128; scipy returns 24-bit left-justified in int32.
    """
    dtype = samples.dtype
    out = np.empty(samples.shape[0], dtype=np.float64)
    if dtype == np.uint8:
        scale, offset = 1.0 / 128.0, -128.0
    elif dtype.kind == "i":
        scale, offset = 1.0 / float(2 ** (8 * dtype.itemsize - 1)), 0.0
    elif dtype.kind == "f":
        scale, offset = 1.0, 0.0
    else:  # pragma: no cover - scipy returns only these
        raise InputError(f"unsupported sample type {dtype}; re-export as PCM or float")
    step = 1 << 20
    with np.errstate(invalid="ignore"):  # signalling NaNs; they are reported later
        for a in range(0, out.size, step):
            part = out[a : a + step]
            part[:] = samples[a : a + step]
            if offset:
                part += offset
            if scale != 1.0:
                part *= scale
    return out


def _wav_bits_per_sample(path: Path) -> int | None:
    """Bits per sample from the 'fmt ' chunk (for the report only)."""
    head = read_head(path, 1 << 16)
    offset = 12
    while offset + 8 <= len(head):
        chunk, size = (
            head[offset : offset + 4],
            int.from_bytes(head[offset + 4 : offset + 8], "little"),
        )
        if chunk == b"fmt " and offset + 24 <= len(head):
            return int.from_bytes(head[offset + 22 : offset + 24], "little")
        offset += 8 + size + (size & 1)
    return None


# ----------------------------------------------------------------------------------------
# checks common to every format


def _finish(raw: RawSignal, *, rate, fill, resample, detrend, despike: bool = False) -> Series:
    """The checks of :mod:`chaosmeas.io.checks`, in order, and the Series."""
    if fill not in (None, "interpolate", "drop"):
        raise InputError(f"unknown fill {fill!r}; use --fill interpolate or --fill drop")
    rate = checks.check_rate_option(rate)
    values, time, warnings = raw.values, raw.time, list(raw.warnings)
    metadata = dict(raw.metadata)

    values, time = checks.handle_non_finite(raw, values, time, fill, warnings)
    if len(values) < 2:
        raise InputError(
            f"{raw.metadata['path']} holds {len(values)} usable sample(s); a time series needs many"
        )
    values = np.ascontiguousarray(values, dtype=np.float64)

    # spikes and dropouts before anything that sums or squares the samples
    spikes = checks.find_spikes(values)
    if len(spikes):
        metadata["spikes"] = spikes.as_dict(raw, replaced=despike)
        if despike:
            values = checks.replace_spikes(values, spikes)
            warnings.append(
                f"--despike replaced {spikes.describe(raw)} by linear interpolation "
                "between their neighbours"
            )
        elif spikes.largest_ratio >= checks.DROPOUT_FACTOR:
            raise InputError(
                f"the signal {raw.name} has {spikes.describe(raw)}: dropout values that would "
                "make every statistic theirs; pass --despike to replace them by interpolation"
            )
        else:
            warnings.append(
                f"the signal {raw.name} has {spikes.describe(raw)}: they distort D2 (each "
                "adds distant pairs and a spurious dimension); pass --despike to replace "
                "them by interpolation"
            )

    time_rate = None
    if time is not None:
        time_rate, time, values = checks.check_time(raw, time, values, resample, warnings)

    sampling_rate, source = checks.reconcile_rates(raw, time_rate, rate, warnings)
    metadata["rate_source"] = source

    checks.check_span(raw, values)
    if detrend:
        values, metadata["detrended"] = checks.remove_trend(raw, values)
    else:
        trend = checks.linear_trend_fraction(values)
        if trend > TREND_WARNING_FRACTION:
            warnings.append(
                f"the signal drifts: a straight line explains {100 * trend:.0f} % of its "
                "variance; pass --detrend to remove it before the analysis"
            )
    metadata["n_samples"] = len(values)
    return Series(
        values=np.ascontiguousarray(values, dtype=np.float64),
        sampling_rate=sampling_rate,
        unit=raw.unit,
        time=time,
        metadata=metadata,
        warnings=tuple(warnings),
    )
