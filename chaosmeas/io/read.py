"""Reading measured signals: CSV/text exports and WAV recordings -> :class:`Series`.

This is the boundary between the lab and the analysis (section 5 of Popp & Stelter 1990:
a scalar time history z(t) measured by a laser interferometer). Everything a lab
produces is validated here once, so the stages after it can trust a :class:`Series`:
finite float64 samples, a uniform sampling grid (or none stated), a non-constant signal.
Every refusal is an :class:`~chaosmeas.errors.InputError` whose one-line message says
what is wrong and what to do; parser exceptions never escape as tracebacks.

Conventions: column and channel indices are 0-based; times are in seconds; line numbers
in messages are 1-based lines of the file as an editor shows them.
"""

from __future__ import annotations

import csv
import math
import os
import re
import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from chaosmeas.errors import InputError

#: Samples read at most; a longer recording is cut to its first ``max_samples`` samples
#: (stated in the warnings). 2e6 float64 samples are 16 MB, whatever the file size.
DEFAULT_MAX_SAMPLES = 2_000_000

#: Grid tolerance: a time column is uniform when every stamp lies within this fraction
#: of a step of the least-squares grid t0 + i*dt. Generous enough for stamps printed
#: with 5-6 significant digits, tight enough to catch a single dropped sample.
UNIFORM_TOLERANCE = 0.1

#: Two sampling rates (time column, metadata, --rate) agree within this relative error.
RATE_TOLERANCE = 1e-3

#: WAV encodings that cannot be memory-mapped (24-bit) are read whole only up to this size.
WAV_FULL_READ_LIMIT = 1 << 30

#: A linear fit explaining more than this fraction of the variance earns a warning.
TREND_WARNING_FRACTION = 0.25

_HEAD_BYTES = 256 * 1024
_HEAD_LINES = 400
_COMMENT_PREFIXES = ("#", "%", "//", "!")
_NA_TOKENS = frozenset({"", "nan", "-nan", "na", "n/a", "null", "none", "inf", "-inf", "+inf"})

_TIME_NAMES = frozenset({"t", "time", "times", "zeit", "timestamp", "time stamp", "elapsed"})
_INDEX_NAMES = frozenset(
    {"index", "idx", "n", "sample", "samples", "sample no", "sample nr", "nr", "no", "#"}
)
# seconds per unit of a time column
_TIME_UNITS = {
    "s": 1.0,
    "sec": 1.0,
    "secs": 1.0,
    "second": 1.0,
    "seconds": 1.0,
    "ms": 1e-3,
    "msec": 1e-3,
    "us": 1e-6,
    "µs": 1e-6,
    "μs": 1e-6,
    "usec": 1e-6,
    "ns": 1e-9,
    "min": 60.0,
}
# unit suffixes recognised after an underscore (``displacement_um``); bracketed units
# (``z [nm]``) are taken whatever they say
_SUFFIX_UNITS = frozenset(
    {
        "m", "mm", "um", "µm", "μm", "nm", "pm",
        "m_s", "mm_s", "um_s", "ms2", "m_s2", "g",
        "v", "mv", "uv", "n", "pa", "a", "ma", "db",
        "s", "ms", "us", "µs", "μs", "ns",
    }
)  # fmt: skip
_RATE_UNITS = {"hz": 1.0, "khz": 1e3, "mhz": 1e6, "s/s": 1.0, "ks/s": 1e3, "sps": 1.0, "1/s": 1.0}


@dataclass(frozen=True)
class Series:
    """A measured scalar time series, ready for analysis.

    ``values`` are finite float64 samples on a uniform grid of ``sampling_rate`` Hz
    (``None`` when the file states no rate: delays are then in samples only). ``time``
    holds the time stamps in seconds when the file had a time column. ``metadata``
    records where the numbers came from (path, format, column or channel, dtype, the
    file's own key/value lines, how the rate was found); ``warnings`` what was done to
    them (filled gaps, resampling, a cut-off recording).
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
    max_samples: int = DEFAULT_MAX_SAMPLES,
) -> Series:
    """Read a CSV/text export or a WAV recording, deciding the format by its content.

    ``column`` (CSV: name or 0-based index) or ``channel`` (WAV: 0-based index, or
    ``left``/``right``) picks the signal; ``rate`` (Hz) supplies or overrides the
    sampling rate (it may override a header or metadata rate, with a warning, but not
    a time column that disagrees). ``fill`` = ``"interpolate"`` or ``"drop"`` accepts
    NaN/Inf samples; ``resample`` accepts an irregular time column by linear
    interpolation onto a uniform grid; ``detrend`` removes a least-squares line.
    """
    path = _check_path(path)
    if _is_wav(path):
        if column is not None:
            raise InputError(
                f"{path.name} is a WAV file: it has channels, not columns; "
                "use --channel instead of --column"
            )
        raw = _read_wav_raw(path, channel, max_samples)
    else:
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
        raw = _read_csv_raw(path, column, max_samples)
    return _finish(raw, rate=rate, fill=fill, resample=resample, detrend=detrend)


def read_csv(path: str | os.PathLike, *, column: str | int | None = None, **options) -> Series:
    """Read a CSV/text export (see :func:`read_series` for ``options``)."""
    path = _check_path(path)
    raw = _read_csv_raw(path, column, options.pop("max_samples", DEFAULT_MAX_SAMPLES))
    return _finish(raw, **_finish_options(options))


def read_wav(path: str | os.PathLike, *, channel: str | int | None = None, **options) -> Series:
    """Read a WAV recording (see :func:`read_series` for ``options``)."""
    path = _check_path(path)
    if not _is_wav(path):
        raise InputError(f"{path.name} has no RIFF/WAVE header; it is not a WAV recording")
    raw = _read_wav_raw(path, channel, options.pop("max_samples", DEFAULT_MAX_SAMPLES))
    return _finish(raw, **_finish_options(options))


def _finish_options(options: dict) -> dict:
    allowed = {"rate", "fill", "resample", "detrend"}
    unknown = set(options) - allowed
    if unknown:
        raise TypeError(f"unexpected options {sorted(unknown)}; allowed: {sorted(allowed)}")
    return {"rate": None, "fill": None, "resample": False, "detrend": False, **options}


# ----------------------------------------------------------------------------------------
# the file itself


def _check_path(path: str | os.PathLike) -> Path:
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


def _read_head(path: Path, n_bytes: int = _HEAD_BYTES) -> bytes:
    try:
        with open(path, "rb") as handle:
            return handle.read(n_bytes)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}; check the file") from exc


def _is_wav(path: Path) -> bool:
    head = _read_head(path, 12)
    return head[:4] in (b"RIFF", b"RIFX", b"RF64") and head[8:12] == b"WAVE"


# ----------------------------------------------------------------------------------------
# an intermediate result: what a format reader found, before the common checks


@dataclass
class _Raw:
    values: np.ndarray
    time: np.ndarray | None
    name: str  # column name or channel label, for messages
    position: str  # "line" or "sample": how a row is named in messages
    first_position: int  # the number of row 0 in that naming
    unit: str | None = None
    file_rate: float | None = None  # from metadata or the WAV header
    file_rate_source: str | None = None
    metadata: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def where(self, indices: np.ndarray, limit: int = 3) -> str:
        shown = ", ".join(str(int(i) + self.first_position) for i in indices[:limit])
        more = ", ..." if len(indices) > limit else ""
        plural = "s" if len(indices) > 1 else ""
        return f"{self.position}{plural} {shown}{more}"


# ----------------------------------------------------------------------------------------
# CSV / text


@dataclass(frozen=True)
class _Dialect:
    delimiter: str  # "ws" for runs of whitespace
    decimal: str

    def split(self, line: str) -> list[str]:
        line = line.strip()
        if self.delimiter == "ws":
            return line.split()
        if line.endswith(self.delimiter):  # instruments often end every row with one
            line = line[: -len(self.delimiter)]
        try:
            return [tok.strip() for tok in next(csv.reader([line], delimiter=self.delimiter))]
        except (csv.Error, StopIteration):
            return [tok.strip() for tok in line.split(self.delimiter)]

    def split_header(self, line: str) -> list[str]:
        if self.delimiter != "ws":
            return [tok.strip().strip("'\"") for tok in self.split(line)]
        # "t [ms]  z (nm)": keep a bracketed unit with the name before it
        return [
            tok.strip("'\"")
            for tok in re.findall(r"[^\s\[(]+(?:\s*[\[(][^\])]*[\])])?|[\[(][^\])]*[\])]", line)
        ]

    def is_number(self, token: str) -> bool:
        token = token.strip().strip("'\"")
        if token.lower() in _NA_TOKENS:
            return True
        if self.decimal == ",":
            if "." in token:
                return False
            token = token.replace(",", ".")
        try:
            float(token)
        except ValueError:
            return False
        return True

    @property
    def label(self) -> str:
        names = {"ws": "whitespace", "\t": "tab", ",": "comma", ";": "semicolon"}
        return f"{names[self.delimiter]}-separated, decimal {self.decimal!r}"


# in order of preference when two dialects explain the rows equally well
_DIALECTS = (
    _Dialect("\t", "."),
    _Dialect("\t", ","),
    _Dialect(";", "."),
    _Dialect(";", ","),
    _Dialect(",", "."),
    _Dialect("ws", "."),
    _Dialect("ws", ","),
)


def _decode(head: bytes, path: Path) -> tuple[str, str]:
    # binary junk: NUL bytes or many control characters never occur in a text export
    if b"\x00" in head:
        raise InputError(
            f"{path.name} is binary, not text (it contains NUL bytes); export the "
            "measurement as CSV/text or as WAV"
        )
    controls = sum(1 for b in head if b < 32 and b not in (9, 10, 12, 13))
    if controls > max(2, len(head) // 100):
        raise InputError(
            f"{path.name} is binary, not text ({controls} control bytes in its first "
            f"{len(head)}); export the measurement as CSV/text or as WAV"
        )
    for encoding in ("utf-8-sig", "cp1252", "latin-1"):
        try:
            return head.decode(encoding), encoding
        except UnicodeDecodeError as exc:
            # a multi-byte character cut at the end of the head block is not an error
            if encoding == "utf-8-sig" and exc.start >= len(head) - 3:
                return head[: exc.start].decode(encoding), encoding
    raise AssertionError("latin-1 decodes every byte")  # pragma: no cover


def _strip_comment(line: str) -> str | None:
    stripped = line.strip()
    for prefix in _COMMENT_PREFIXES:
        if stripped.startswith(prefix):
            return stripped[len(prefix) :].strip()
    return None


def _choose_dialect(rows: list[str]) -> tuple[_Dialect, tuple[int, tuple[bool, ...]]] | None:
    """The dialect that turns the last rows of the head into the most numbers.

    Only the later half of the head is used: metadata and header lines sit at the top.
    """
    tail = rows[len(rows) // 2 :] if len(rows) > 3 else rows
    best = None
    for rank, dialect in enumerate(_DIALECTS):
        signatures: dict[tuple[int, tuple[bool, ...]], int] = {}
        for line in tail:
            mask = tuple(dialect.is_number(tok) for tok in dialect.split(line))
            signatures[(len(mask), mask)] = signatures.get((len(mask), mask), 0) + 1
        signature, count = max(signatures.items(), key=lambda kv: kv[1])
        n_numeric = sum(signature[1])
        if n_numeric == 0 or count < 0.8 * len(tail):
            continue
        key = (n_numeric - (signature[0] - n_numeric), signature[0], -rank)
        if best is None or key > best[0]:
            best = (key, dialect, signature)
    if best is None:
        return None
    return best[1], best[2]


def _parse_number(text: str, decimal: str = ".") -> float | None:
    text = text.strip()
    if decimal == "," and "." not in text:
        text = text.replace(",", ".")
    try:
        return float(text)
    except ValueError:
        return None


def _value_with_unit(text: str, decimal: str) -> tuple[float, str] | None:
    match = re.match(r"^\s*([-+]?[\d.,]+(?:[eE][-+]?\d+)?)\s*([^\s\d].*?)?\s*$", text)
    if not match:
        return None
    number = _parse_number(match.group(1), decimal)
    if number is None:
        return None
    return number, (match.group(2) or "").strip()


def _parse_metadata(lines: list[str], decimal: str) -> tuple[dict, list[tuple[str, float]]]:
    """Key/value pairs of the lines before the header, and the sampling rates they state."""
    entries: dict[str, str] = {}
    rates: list[tuple[str, float]] = []
    for line in lines:
        match = re.match(r"^\s*([^:=\t,;]+?)\s*[:=\t,;]\s*(.+?)\s*$", line)
        if not match:
            continue
        key, value = match.group(1).strip(), match.group(2).strip().strip("'\"")
        entries.setdefault(key, value)
        words = re.sub(r"[^a-z0-9]+", " ", key.lower()).strip()
        parsed = _value_with_unit(value, decimal)
        if parsed is None or not math.isfinite(parsed[0]) or parsed[0] <= 0:
            continue
        number, unit = parsed
        unit = unit.lower().replace(" ", "")
        is_rate = words in {"fs", "rate", "samplerate", "sr", "sps"} or (
            any(w in words for w in ("sample", "sampling", "scan", "acquisition"))
            and any(w in words for w in ("rate", "freq"))
        )
        is_step = words in {
            "dt",
            "delta t",
            "time step",
            "timestep",
            "xincrement",
            "x increment",
        } or (
            any(w in words for w in ("sample", "sampling"))
            and any(w in words for w in ("interval", "period", "time"))
        )
        if is_rate and (unit in _RATE_UNITS or unit == ""):
            rates.append((f"{key}: {value}", number * _RATE_UNITS.get(unit, 1.0)))
        elif is_step and (unit in _TIME_UNITS or unit == ""):
            rates.append((f"{key}: {value}", 1.0 / (number * _TIME_UNITS.get(unit, 1.0))))
    return entries, rates


def _split_unit(name: str) -> tuple[str, str | None]:
    """``'z [nm]'`` -> ('z', 'nm'); ``'displacement_um'`` -> ('displacement', 'um')."""
    name = name.strip()
    match = re.match(r"^(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]\s*$", name)
    if match and match.group(1):
        return match.group(1).strip(), match.group(2) or None
    match = re.match(r"^(.*?)\s+in\s+(\S+)$", name, flags=re.IGNORECASE)
    if match:
        return match.group(1), match.group(2)
    if "/" in name:
        base, unit = name.split("/", 1)
        if base.strip():
            return base.strip(), unit.strip().strip("()") or None
    if "_" in name:
        parts = name.rsplit("_", 2)
        # "velocity_mm_s" -> mm/s before "velocity_mm" -> s
        if len(parts) == 3 and parts[0] and f"{parts[1]}_{parts[2]}".lower() in _SUFFIX_UNITS:
            return parts[0], f"{parts[1]}/{parts[2]}"
        base, suffix = name.rsplit("_", 1)
        if base and suffix.lower() in _SUFFIX_UNITS:
            return base, suffix
    return name, None


def _time_scale(name: str) -> float | None:
    """Seconds per unit when ``name`` names a time column, else None."""
    base, unit = _split_unit(name)
    if base.strip().lower() not in _TIME_NAMES:
        return None
    if unit is None:
        return 1.0
    return _TIME_UNITS.get(unit.strip().lower(), 1.0)


def _looks_like_header(line: str, dialect: _Dialect, n_fields: int) -> bool:
    """Column names: as many as there are fields (one more or less is forgiven), no
    numbers, and not a ``key: value`` metadata line."""
    if re.search(r"[:=]\s*[-+]?\d", line):
        return False
    tokens = dialect.split_header(line)
    if any(dialect.is_number(t) and t.strip() for t in tokens):
        return False
    return len(tokens) == n_fields or (n_fields > 1 and abs(len(tokens) - n_fields) == 1)


def _read_csv_raw(path: Path, column: str | int | None, max_samples: int) -> _Raw:
    import pandas as pd

    head = _read_head(path)
    text, encoding = _decode(head, path)
    # split as the pandas C parser does (\n, \r\n, \r), so line numbers agree with it
    lines = re.split(r"\r\n|\n|\r", text)
    if len(head) == _HEAD_BYTES and lines:
        lines = lines[:-1]  # the last line of the head block may be cut
    lines = lines[:_HEAD_LINES]

    # (physical line index, text) of lines that may be metadata, header or data
    candidates: list[tuple[int, str]] = []
    comments: list[str] = []
    for index, line in enumerate(lines):
        if not line.strip():
            continue
        comment = _strip_comment(line)
        if comment is not None:
            comments.append(comment)
        else:
            candidates.append((index, line))
    if not candidates:
        raise InputError(
            f"{path.name} holds no data rows (only {'comments' if comments else 'blank lines'}); "
            "export the measurement with its data"
        )
    choice = _choose_dialect([line for _, line in candidates])
    if choice is None and len(candidates) == 1:
        raise InputError(
            f"{path.name} holds only a header ({candidates[0][1].strip()[:40]!r}) and no data "
            "rows; export the measurement with its data"
        )
    if choice is None:
        raise InputError(
            f"{path.name} holds no numeric data rows: no delimiter (comma, semicolon, tab, "
            "spaces) splits its lines into numbers; export the measurement as CSV"
        )
    dialect, (n_fields, mask) = choice

    # data start: the first row with the modal signature after which the field count
    # no longer changes (a metadata "key,value" line has the count but not the pattern)
    start = None
    for k, (_, line) in enumerate(candidates):
        tokens = dialect.split(line)
        if len(tokens) == n_fields and tuple(dialect.is_number(t) for t in tokens) == mask:
            if all(len(dialect.split(rest)) == n_fields for _, rest in candidates[k + 1 :]):
                start = k
                break
    if start is None:
        raise InputError(
            f"{path.name}: the number of fields changes from row to row ({dialect.label}); "
            "check the export for a footer or merged files"
        )
    first_line = candidates[start][0]  # 0-based physical line of the first data row
    names: list[str] | None = None
    pre = [line for _, line in candidates[:start]]
    if pre and _looks_like_header(pre[-1], dialect, n_fields):
        names = dialect.split_header(pre[-1])
        pre = pre[:-1]
    if names is None and first_line > 0:
        # numpy.savetxt and many loggers write the header as a comment: "# t,z"
        previous = _strip_comment(lines[first_line - 1])
        if previous and _looks_like_header(previous, dialect, n_fields):
            tokens = dialect.split_header(previous)
            if len(tokens) == n_fields:
                names = tokens
    metadata_lines = comments + [line.strip() for line in pre]
    entries, file_rates = _parse_metadata(metadata_lines, dialect.decimal)

    if names is not None and len(names) != n_fields:
        # a header with a missing or extra name: keep the rows, name what is unnamed
        names = (names + [f"column {i}" for i in range(len(names), n_fields)])[:n_fields]
    read_names = names if names is not None else [f"column {i}" for i in range(n_fields)]

    comment_char = next(
        (c for c in ("#", "%") if any(ln.lstrip().startswith(c) for ln in lines)), "#"
    )
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            table = pd.read_csv(
                path,
                sep=r"\s+" if dialect.delimiter == "ws" else dialect.delimiter,
                decimal=dialect.decimal,
                header=None,
                skiprows=first_line,
                nrows=max_samples + 1,
                comment=comment_char,
                skipinitialspace=True,
                encoding="utf-8" if encoding == "utf-8-sig" else encoding,
                encoding_errors="replace",
                engine="c",
                index_col=False,
                low_memory=False,
            )
    except pd.errors.EmptyDataError as exc:
        raise InputError(f"{path.name} holds no data rows after its header") from exc
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}; check the file") from exc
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

    warnings: list[str] = []
    if len(table) > max_samples:
        table = table.iloc[:max_samples]
        size_mb = path.stat().st_size / 1e6
        warnings.append(
            f"the file ({size_mb:.0f} MB) holds more than {max_samples} rows: only the first "
            f"{max_samples} were read (a contiguous subsample); cut the file or raise the limit"
        )
    if len(table) == 0:
        raise InputError(f"{path.name} holds no data rows after its header")

    columns, text_columns = _numeric_columns(table, read_names, first_line)
    time_index, time_scale, index_columns, how = _find_time(columns, read_names, names, column)
    signal_index = _select_column(
        column, columns, text_columns, read_names, time_index, index_columns, path
    )
    values = columns[signal_index]
    time = None if time_index is None else columns[time_index] * time_scale

    name = read_names[signal_index]
    unit = _split_unit(name)[1] if names is not None else None
    if unit is None:
        unit = next(
            (
                v
                for k, v in entries.items()
                if k.strip().lower() in ("unit", "units", "y unit", "yunit")
            ),
            None,
        )
    if how == "name":
        time_unit = _split_unit(read_names[time_index])[1]
        if time_unit is not None and time_unit.strip().lower() not in _TIME_UNITS:
            warnings.append(
                f"the time column '{read_names[time_index]}' has the unknown unit "
                f"{time_unit!r}: read as seconds; rename it (s, ms, us, ns) or check the rate"
            )
    if how == "increasing":
        warnings.append(
            f"column {time_index} ('{read_names[time_index]}') was taken as time in seconds "
            "because it increases strictly; name the time column 't' or 'time' to be sure"
        )
    file_rate, rate_source = _agree_file_rates(file_rates, path)
    return _Raw(
        values=values,
        time=time,
        name=f"'{name}'",
        position="line",
        first_position=first_line + 1,
        unit=unit,
        file_rate=file_rate,
        file_rate_source=rate_source,
        metadata={
            "path": str(path),
            "format": "csv",
            "delimiter": dialect.delimiter if dialect.delimiter != "ws" else "whitespace",
            "decimal": dialect.decimal,
            "encoding": encoding,
            "columns": read_names,
            "column": name,
            "column_index": signal_index,
            "time_column": None if time_index is None else read_names[time_index],
            "header_lines": metadata_lines[:50],
            "file_metadata": entries,
            "first_data_line": first_line + 1,
            "dtype": "float64",
        },
        warnings=warnings,
    )


def _numeric_columns(table, names: list[str], first_line: int) -> tuple[dict, dict]:
    """float64 arrays of the numeric columns; for the others, their first text cell."""
    import pandas as pd

    numeric: dict[int, np.ndarray] = {}
    text: dict[int, tuple[int, str, int]] = {}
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
        else:
            cell = str(series.iloc[bad[0]])[:20]
            text[index] = (int(bad[0]) + first_line + 1, cell, len(bad))
    return numeric, text


def _find_time(columns: dict, names: list[str], header: list[str] | None, column) -> tuple:
    """(time column index or None, seconds per unit, index-like columns, how it was found)."""
    chosen = None if column is None else str(column).strip().lower()
    index_columns: set[int] = set()
    if header is not None:
        for i, name in enumerate(header):
            if i not in columns or name.strip().lower() == chosen:
                continue
            base, unit = _split_unit(name)
            if unit is None and base.strip().lower() in _INDEX_NAMES:
                index_columns.add(i)
        for i, name in enumerate(header):
            if i in columns:  # naming the time column as --column is refused later
                scale = _time_scale(name)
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
            # mostly increasing: a damaged time column, which _finish will reject with
            # the exact place; analysing it as the signal would be a lie
            return numeric[0], 1.0, index_columns, "increasing"
    return None, 1.0, index_columns, None


def _select_column(column, columns, text_columns, names, time_index, index_columns, path) -> int:
    present = ", ".join(f"{i}: '{n}'" for i, n in enumerate(names))
    if column is not None:
        wanted = str(column).strip()
        matches = [i for i, n in enumerate(names) if n == wanted]
        matches = matches or [i for i, n in enumerate(names) if n.lower() == wanted.lower()]
        matches = matches or [
            i for i, n in enumerate(names) if _split_unit(n)[0].lower() == wanted.lower()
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
        if index in text_columns:
            line, cell, count = text_columns[index]
            raise InputError(
                f"column '{names[index]}' is not numeric: line {line} holds {cell!r} "
                f"({count} such cells); clean the file or choose another --column"
            )
        return index
    for index in range(len(names)):
        if index == time_index or index in index_columns:
            continue
        if index in columns:
            return index
        if index in text_columns:
            line, cell, count = text_columns[index]
            if count < 0.5 * _column_length(columns, text_columns):
                # mostly numbers with some junk: this is the signal, and it is damaged
                raise InputError(
                    f"column '{names[index]}' is not numeric: line {line} holds {cell!r} "
                    f"({count} such cells); clean the file or choose another --column"
                )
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


def _agree_file_rates(
    rates: list[tuple[str, float]], path: Path
) -> tuple[float | None, str | None]:
    if not rates:
        return None, None
    source, value = rates[0]
    for other_source, other in rates[1:]:
        if abs(other - value) > RATE_TOLERANCE * value:
            raise InputError(
                f"{path.name} states two sampling rates: '{source}' ({value:g} Hz) and "
                f"'{other_source}' ({other:g} Hz); correct the metadata or pass --rate"
            )
    return value, f"metadata '{source}'"


# ----------------------------------------------------------------------------------------
# WAV


def _read_wav_raw(path: Path, channel: str | int | None, max_samples: int) -> _Raw:
    from scipy.io import wavfile

    warnings: list[str] = []
    caught: list[_warnings.WarningMessage] = []
    try:
        with _warnings.catch_warnings(record=True) as caught:
            _warnings.simplefilter("always")
            try:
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
            warnings.append(f"the WAV file is truncated ({message}); the samples present were read")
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
    listing = ", ".join(
        f"{i}" + (f" ({labels[i]})" if i in labels else "") for i in range(n_channels)
    )
    if channel is None:
        if n_channels > 1:
            raise InputError(
                f"{path.name} has {n_channels} channels ({listing}); choose one with --channel"
            )
        index = 0
    else:
        text = str(channel).strip().lower()
        names = {v: k for k, v in labels.items()}
        if text in names:
            index = names[text]
        elif re.fullmatch(r"\d+", text) and int(text) < n_channels:
            index = int(text)
        else:
            raise InputError(
                f"{path.name} has no channel {channel!r}; present: {listing} (0-based)"
            )
    if n_frames > max_samples:
        warnings.append(
            f"the recording holds {n_frames} samples: only the first {max_samples} were read "
            "(a contiguous subsample); cut the file or raise the limit"
        )
    samples = np.asarray(data[:max_samples, index])
    dtype = samples.dtype
    # PCM is scaled to [-1, 1] ("full scale"); scipy returns 24-bit left-justified in int32
    if dtype == np.uint8:
        values = (samples.astype(np.float64) - 128.0) / 128.0
        bits = 8
    elif dtype.kind == "i":
        bits = 8 * dtype.itemsize
        values = samples.astype(np.float64) / float(2 ** (bits - 1))
    elif dtype.kind == "f":
        with np.errstate(invalid="ignore"):  # signalling NaNs; they are reported below
            values = samples.astype(np.float64)
        bits = 8 * dtype.itemsize
    else:  # pragma: no cover - scipy returns only these
        raise InputError(f"{path.name}: unsupported WAV sample type {dtype}; re-export as PCM")
    if dtype.kind == "i":
        bits = _wav_bits_per_sample(path) or bits  # scipy widens 24-bit to int32
    del data  # release the memory map
    return _Raw(
        values=np.ascontiguousarray(values),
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
            "dtype": f"{dtype}",
            "encoding": f"{'float' if dtype.kind == 'f' else 'PCM'} {bits}-bit",
            "header_rate_hz": int(rate),
        },
        warnings=warnings,
    )


def _wav_bits_per_sample(path: Path) -> int | None:
    """Bits per sample from the 'fmt ' chunk (for the report only)."""
    head = _read_head(path, 1 << 16)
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


def _finish(raw: _Raw, *, rate, fill, resample, detrend) -> Series:
    if fill not in (None, "interpolate", "drop"):
        raise InputError(f"unknown fill {fill!r}; use --fill interpolate or --fill drop")
    if rate is not None:
        given = rate
        try:
            rate = float(rate)
        except (TypeError, ValueError):
            rate = float("nan")
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"--rate must be a positive number of Hz, not {given!r}")
    values, time, warnings = raw.values, raw.time, list(raw.warnings)
    metadata = dict(raw.metadata)

    values, time = _handle_non_finite(raw, values, time, fill, warnings)
    if len(values) < 2:
        raise InputError(
            f"{raw.metadata['path']} holds {len(values)} usable sample(s); a time series needs many"
        )

    time_rate = None
    if time is not None:
        time_rate, time, values = _check_time(raw, time, values, resample, warnings)

    sampling_rate, source = _reconcile_rates(raw, time_rate, rate, warnings)
    metadata["rate_source"] = source

    with np.errstate(over="ignore"):
        span = float(np.ptp(values))
    if not math.isfinite(span):
        raise InputError(
            f"the signal {raw.name} spans more than the float64 range ({values.min():g} to "
            f"{values.max():g}); rescale the data at the source"
        )
    if span == 0.0:
        what = "all zero" if values[0] == 0 else f"constant at {values[0]:g}"
        raise InputError(
            f"the signal {raw.name} is {what}: there is nothing to analyse; check the "
            "sensor, the gain or the chosen --column/--channel"
        )
    if span <= 64 * np.finfo(np.float64).eps * float(np.abs(values).max()):
        # a few float64 ulps of the level: rounding noise, not a measured signal
        raise InputError(
            f"the signal {raw.name} varies only by {span:g} around {values.mean():g} "
            "(below the float64 resolution): remove the offset at the source or check the sensor"
        )

    values = np.ascontiguousarray(values, dtype=np.float64)
    trend = _linear_trend_fraction(values)
    if detrend:
        index = np.arange(len(values), dtype=np.float64)
        slope, intercept = np.polyfit(index, values, 1)
        values = values - (slope * index + intercept)
        metadata["detrended"] = {"slope_per_sample": float(slope), "intercept": float(intercept)}
        if float(np.ptp(values)) == 0.0:
            raise InputError(
                f"the signal {raw.name} is a straight line: after --detrend nothing is left"
            )
    elif trend > TREND_WARNING_FRACTION:
        warnings.append(
            f"the signal drifts: a straight line explains {100 * trend:.0f} % of its variance; "
            "pass --detrend to remove it before the analysis"
        )
    metadata["n_samples"] = len(values)
    return Series(
        values=values,
        sampling_rate=sampling_rate,
        unit=raw.unit,
        time=time,
        metadata=metadata,
        warnings=tuple(warnings),
    )


def _handle_non_finite(raw: _Raw, values, time, fill, warnings) -> tuple:
    bad = ~np.isfinite(values)
    bad_time = np.zeros_like(bad) if time is None else ~np.isfinite(time)
    if bad_time.any() and fill != "drop":
        where = np.flatnonzero(bad_time)
        raise InputError(
            f"the time column has {len(where)} missing or non-finite stamps "
            f"({raw.where(where)}); repair the file or pass --fill drop"
        )
    if not bad.any() and not bad_time.any():
        return values, time
    where = np.flatnonzero(bad)
    n_nan = int(np.isnan(values).sum())
    n_inf = len(where) - n_nan
    counts = " and ".join(
        part
        for part in (
            f"{n_nan} {'NaN/empty' if raw.position == 'line' else 'NaN'}" if n_nan else "",
            f"{n_inf} Inf" if n_inf else "",
        )
        if part
    )
    if fill is None:
        raise InputError(
            f"the signal {raw.name} has {counts} values (first at {raw.where(where)}); "
            "repair the file or pass --fill interpolate or --fill drop"
        )
    if fill == "drop":
        keep = ~(bad | bad_time)
        if not keep.any():
            raise InputError(f"the signal {raw.name} has no finite values at all; check the file")
        dropped = int((~keep).sum())
        warnings.append(
            f"dropped {dropped} rows with NaN/Inf ({raw.where(np.flatnonzero(~keep))}); "
            + (
                "the time column now has gaps"
                if time is not None
                else "later samples move earlier in time"
            )
        )
        return values[keep], (None if time is None else time[keep])
    # interpolate: linear in the sample index (uniform grid) or in time, inside the record;
    # leading and trailing gaps have no neighbour on one side and are cut off
    good = np.flatnonzero(~bad)
    if len(good) < 2:
        raise InputError(f"the signal {raw.name} has fewer than 2 finite values; check the file")
    first, last = good[0], good[-1]
    axis = np.arange(len(values), dtype=np.float64) if time is None else time
    filled = values.copy()
    filled[bad] = np.interp(axis[bad], axis[good], values[good])
    n_cut = first + (len(values) - 1 - last)
    warnings.append(
        f"interpolated {len(where) - n_cut} NaN/Inf values linearly ({raw.where(where)})"
        + (f" and cut {n_cut} at the ends" if n_cut else "")
    )
    filled = filled[first : last + 1]
    return filled, (None if time is None else time[first : last + 1])


def _check_time(
    raw: _Raw, time, values, resample, warnings
) -> tuple[float, np.ndarray, np.ndarray]:
    steps = np.diff(time)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        line_a = k + raw.first_position
        kind = "duplicate" if steps[k] == 0 else "decreasing"
        advice = (
            "remove the repeated rows"
            if kind == "duplicate"
            else "sort the rows or split merged recordings"
        )
        raise InputError(
            f"{kind} time stamps: lines {line_a} and {line_a + 1} hold {time[k]:.9g} s and "
            f"{time[k + 1]:.9g} s; {advice}"
        )
    n = len(time)
    index = np.arange(n, dtype=np.float64)
    dt, t0 = np.polyfit(index, time, 1)
    residual = np.abs(time - (t0 + dt * index))
    worst = int(np.argmax(residual))
    if residual[worst] <= UNIFORM_TOLERANCE * dt:
        return _tidy_rate(1.0 / dt), time, values
    median_step = float(np.median(steps))
    k = int(np.argmax(np.abs(steps - median_step)))
    description = (
        f"the step between lines {k + raw.first_position} and {k + raw.first_position + 1} is "
        f"{steps[k]:.6g} s against a typical {median_step:.6g} s"
    )
    if not resample:
        raise InputError(
            f"irregular sampling: {description}; pass --resample to interpolate onto a "
            "uniform grid, or repair the gaps"
        )
    # the grid step: count every step in whole typical steps (a gap of two samples is
    # two), then fit the stamps against that count; unlike the median step this is
    # unbiased under jitter, and unlike the mean step it is not lengthened by gaps
    counts = np.maximum(1.0, np.round(steps / median_step))
    ticks = np.concatenate(([0.0], np.cumsum(counts)))
    step = float(np.polyfit(ticks, time, 1)[0])
    n_new = math.floor((time[-1] - time[0]) / step * (1 + 1e-12)) + 1
    if not n_new <= 1.5 * n:
        # a grid mostly made of interpolated points would be invented data (and a huge
        # span from one wild stamp would exhaust memory)
        raise InputError(
            f"irregular sampling ({description}) with gaps so large that resampling would "
            f"turn {n} samples into {n_new:.3g}; cut the record at the gaps instead"
        )
    grid = time[0] + step * np.arange(n_new)
    resampled = np.interp(grid, time, values)
    warnings.append(
        f"irregular sampling ({description}): resampled linearly onto a uniform grid of "
        f"{step:.6g} s ({n} -> {n_new} samples)"
    )
    return _tidy_rate(1.0 / step), grid, resampled


def _tidy_rate(rate: float) -> float:
    # 1/dt of printed stamps gives 5000.000000000001 Hz; 12 digits are more than enough
    return float(f"{rate:.12g}")


def _reconcile_rates(raw: _Raw, time_rate, rate, warnings) -> tuple[float | None, str | None]:
    file_rate, file_source = raw.file_rate, raw.file_rate_source
    if time_rate is not None and file_rate is not None:
        if abs(time_rate - file_rate) > RATE_TOLERANCE * file_rate:
            raise InputError(
                f"conflicting sampling rates: the time column gives {time_rate:.6g} Hz but the "
                f"{file_source} says {file_rate:g} Hz; correct the metadata or the time column"
            )
    if rate is not None:
        if time_rate is not None and abs(time_rate - rate) > RATE_TOLERANCE * rate:
            raise InputError(
                f"conflicting sampling rates: --rate {rate:g} Hz but the time column gives "
                f"{time_rate:.6g} Hz; drop --rate or choose the right file"
            )
        if file_rate is not None and abs(file_rate - rate) > RATE_TOLERANCE * rate:
            warnings.append(f"--rate {rate:g} Hz overrides the {file_source} ({file_rate:g} Hz)")
        return rate, "--rate"
    if time_rate is not None:
        return float(time_rate), "time column"
    if file_rate is not None:
        return float(file_rate), file_source
    return None, None


def _linear_trend_fraction(values: np.ndarray) -> float:
    """Fraction of the variance a least-squares straight line explains (R^2)."""
    n = len(values)
    index = np.arange(n, dtype=np.float64)
    scaled = values / np.abs(values).max()  # R^2 is scale-free; this avoids overflow
    centred = scaled - scaled.mean()
    total = float(centred @ centred)
    if total == 0.0 or n < 3:
        return 0.0
    index -= index.mean()
    slope = float(index @ centred) / float(index @ index)
    return slope * slope * float(index @ index) / total
