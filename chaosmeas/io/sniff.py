"""Sniffing a text export: pure text -> layout (no file access, no pandas).

Given the decoded first lines of an instrument export, decide how it is laid out: the
encoding (from the byte-order mark, else UTF-8, else Windows-1252/Latin-1 with a
warning), the dialect (delimiter, decimal mark, thousands separator), where the data rows
start, the column names and their units, and the ``key: value`` metadata above them with
the sampling rates they state. :mod:`chaosmeas.io.read` turns the layout into numbers.

Conventions: physical line indices are 0-based; names keep the file's spelling.
"""

from __future__ import annotations

import codecs
import csv
import math
import re
from dataclasses import dataclass

from chaosmeas.errors import InputError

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


# ISO 8601 date-times ("2024-03-01T12:00:00.125", with "Z" or an offset); with a space
# between date and time only where the delimiter is not whitespace
_TIMESTAMP = re.compile(
    r"^\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?(?:Z|[+-]\d{2}(?::?\d{2})?)?$"
)
# a number with grouped thousands: "1,004.393" (thousands ",") or "1.004,393" (".")
_GROUPED = {
    ",": re.compile(r"^[-+]?\d{1,3}(?:,\d{3})+(?:\.\d*)?(?:[eE][-+]?\d+)?$"),
    ".": re.compile(r"^[-+]?\d{1,3}(?:\.\d{3})+(?:,\d*)?(?:[eE][-+]?\d+)?$"),
}


# other date-times pandas parses: "01.03.2024 12:00:00.125" (day first with dots),
# "3/1/2024 12:00:00 PM" (month first with slashes, as pandas reads them)
_DATETIME = re.compile(
    r"^\d{1,4}[./-]\d{1,2}[./-]\d{1,4}[ T]\d{1,2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?(?:\s?[AaPp][Mm])?$"
)


def is_timestamp(token: str) -> bool:
    """True for an ISO 8601 date-time cell such as ``2024-03-01T12:00:00.125Z``."""
    return bool(_TIMESTAMP.match(token.strip().strip("'\"")))


def is_datetime(token: str) -> bool:
    """True for a date-time cell in another common form (``01.03.2024 12:00:00.5``)."""
    return bool(_DATETIME.match(token.strip().strip("'\"")))


@dataclass(frozen=True)
class Dialect:
    """How a row splits into cells and a cell into a number.

    ``delimiter`` is ``"ws"`` for runs of whitespace; ``thousands`` is the grouping
    mark, accepted only where it cannot be the delimiter or the decimal mark.
    """

    delimiter: str
    decimal: str
    thousands: str | None = None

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

    def number(self, token: str) -> float | None:
        """The cell as a float (NaN for the usual missing-value tokens), else None."""
        token = token.strip().strip("'\"")
        if token.lower() in _NA_TOKENS:
            return math.nan
        if self.thousands is not None and _GROUPED[self.thousands].match(token):
            token = token.replace(self.thousands, "")
        if self.decimal == ",":
            if "." in token:
                return None
            token = token.replace(",", ".")
        try:
            return float(token)
        except ValueError:
            return None

    def is_number(self, token: str) -> bool:
        """A number or a missing value: a cell of a data row."""
        return self.number(token) is not None

    def is_cell(self, token: str) -> bool:
        """A number, a missing value or a time stamp: what a data row is made of."""
        return self.is_number(token) or is_timestamp(token)

    @property
    def label(self) -> str:
        names = {"ws": "whitespace", "\t": "tab", ",": "comma", ";": "semicolon"}
        grouping = f", thousands {self.thousands!r}" if self.thousands else ""
        return f"{names[self.delimiter]}-separated, decimal {self.decimal!r}{grouping}"


# in order of preference when two dialects explain the rows equally well; a thousands
# mark only where it is neither the delimiter nor the decimal mark, and after the plain
# dialect, so "1,004" in a decimal-comma file stays 1.004
DIALECTS = (
    Dialect("\t", "."),
    Dialect("\t", ","),
    Dialect(";", "."),
    Dialect(";", ","),
    Dialect(",", "."),
    Dialect("ws", "."),
    Dialect("ws", ","),
    Dialect("\t", ".", ","),
    Dialect("\t", ",", "."),
    Dialect(";", ".", ","),
    Dialect(";", ",", "."),
)


@dataclass(frozen=True)
class Decoded:
    """The head of a text file as text, the codec that decoded it, and what to say."""

    text: str
    encoding: str  # a name pandas and open() accept
    warnings: tuple[str, ...] = ()


_BOMS = (
    (codecs.BOM_UTF8, "utf-8-sig"),
    (codecs.BOM_UTF16_LE, "utf-16"),  # the "utf-16" codec reads and drops either BOM
    (codecs.BOM_UTF16_BE, "utf-16"),
)


def decode(head: bytes, name: str) -> Decoded:
    """Decode the first bytes of a text export, or refuse binary data.

    The byte-order mark decides (UTF-8-SIG, UTF-16 LE/BE: Excel's "Unicode text");
    without one UTF-8 is tried, then Windows-1252 and Latin-1, with a warning, since
    those decode any byte and a wrong guess only garbles non-ASCII characters (units).
    """
    for bom, encoding in _BOMS:
        if head.startswith(bom):
            body = head[: len(head) - (len(head) - len(bom)) % 2] if "16" in encoding else head
            text = body.decode(encoding, errors="replace")
            return Decoded(text.lstrip("\ufeff"), encoding)
    # binary junk: NUL bytes or many control characters never occur in a text export
    if b"\x00" in head:
        raise InputError(
            f"{name} is binary, not text (it contains NUL bytes) and not a format chaosmeas "
            "reads (CSV/text, WAV, FLAC/OGG, TDMS, UFF58, MAT, HDF5); export it as CSV or WAV"
        )
    controls = sum(1 for b in head if b < 32 and b not in (9, 10, 12, 13))
    if controls > max(2, len(head) // 100):
        raise InputError(
            f"{name} is binary, not text ({controls} control bytes in its first "
            f"{len(head)}); export the measurement as CSV/text or as WAV"
        )
    try:
        return Decoded(head.decode("utf-8"), "utf-8")
    except UnicodeDecodeError as exc:
        # a multi-byte character cut at the end of the head block is not an error
        if exc.start >= len(head) - 3:
            try:
                return Decoded(head[: exc.start].decode("utf-8"), "utf-8")
            except UnicodeDecodeError:
                pass
        offset = exc.start
        bad = head[offset : offset + 1].hex()
    for encoding, label in (("cp1252", "Windows-1252"), ("latin-1", "Latin-1")):
        try:
            text = head.decode(encoding)
        except UnicodeDecodeError:
            continue
        return Decoded(
            text,
            encoding,
            (
                f"the file is not UTF-8 (byte 0x{bad} at offset {offset}): decoded as "
                f"{label}; check non-ASCII text such as units (µm) or save it as UTF-8",
            ),
        )
    raise AssertionError("latin-1 decodes every byte")  # pragma: no cover


def split_lines(text: str, cut_last: bool = False) -> list[str]:
    """Lines as the pandas C parser splits them (\\n, \\r\\n, \\r), so line numbers agree.

    ``cut_last`` drops the last line, which a head block may have cut in two.
    """
    lines = re.split(r"\r\n|\n|\r", text)
    return lines[:-1] if cut_last and lines else lines


def strip_comment(line: str) -> str | None:
    """The text after a comment mark (``#``, ``%``, ``//``, ``!``), or None."""
    stripped = line.strip()
    for prefix in _COMMENT_PREFIXES:
        if stripped.startswith(prefix):
            return stripped[len(prefix) :].strip()
    return None


def choose_dialect(
    rows: list[str], dialects: tuple[Dialect, ...] = DIALECTS
) -> tuple[Dialect, tuple[int, tuple[bool, ...]]] | None:
    """The dialect that turns the last rows of the head into the most cells, with the
    modal (field count, cell mask) signature of those rows.

    Only the later half of the head is used: metadata and header lines sit at the top.
    """
    tail = rows[len(rows) // 2 :] if len(rows) > 3 else rows
    best = None
    for rank, dialect in enumerate(dialects):
        signatures: dict[tuple[int, tuple[bool, ...]], int] = {}
        for line in tail:
            mask = tuple(dialect.is_cell(tok) for tok in dialect.split(line))
            signatures[(len(mask), mask)] = signatures.get((len(mask), mask), 0) + 1
        signature, count = max(signatures.items(), key=lambda kv: kv[1])
        n_numeric = sum(signature[1])
        if n_numeric == 0 or count < 0.8 * len(tail):
            continue
        key = (n_numeric - (signature[0] - n_numeric), signature[0], count, -rank)
        if best is None or key > best[0]:
            best = (key, dialect, signature)
    if best is None:
        return None
    return best[1], best[2]


def parse_number(text: str, decimal: str = ".") -> float | None:
    """A metadata value as a float (decimal point or comma), else None."""
    text = text.strip()
    if decimal == "," and "." not in text:
        text = text.replace(",", ".")
    try:
        return float(text)
    except ValueError:
        return None


def value_with_unit(text: str, decimal: str) -> tuple[float, str] | None:
    """``"5 kHz"`` -> (5.0, "kHz"); None when the text does not start with a number."""
    match = re.match(r"^\s*([-+]?[\d.,]+(?:[eE][-+]?\d+)?)\s*([^\s\d].*?)?\s*$", text)
    if not match:
        return None
    number = parse_number(match.group(1), decimal)
    if number is None:
        return None
    return number, (match.group(2) or "").strip()


def parse_metadata(lines: list[str], decimal: str) -> tuple[dict, list[tuple[str, float]]]:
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
        parsed = value_with_unit(value, decimal)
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


def split_unit(name: str) -> tuple[str, str | None]:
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


def time_scale(name: str) -> float | None:
    """Seconds per unit when ``name`` names a time column, else None."""
    base, unit = split_unit(name)
    if base.strip().lower() not in _TIME_NAMES:
        return None
    if unit is None:
        return 1.0
    return _TIME_UNITS.get(unit.strip().lower(), 1.0)


def looks_like_header(line: str, dialect: Dialect, n_fields: int) -> bool:
    """Column names: as many as there are fields (one more or less is forgiven), no
    numbers, and not a ``key: value`` metadata line."""
    if re.search(r"[:=]\s*[-+]?\d", line):
        return False
    tokens = dialect.split_header(line)
    if any(dialect.is_number(t) and t.strip() for t in tokens):
        return False
    return len(tokens) == n_fields or (n_fields > 1 and abs(len(tokens) - n_fields) == 1)


def is_index_name(name: str) -> bool:
    """A column of sample numbers ("index", "n", "sample no"), not a signal."""
    base, unit = split_unit(name)
    return unit is None and base.strip().lower() in _INDEX_NAMES


def seconds_per_unit(unit: str) -> float | None:
    """Seconds per ``unit`` of a time column ("ms" -> 1e-3), None for an unknown unit."""
    return _TIME_UNITS.get(unit.strip().lower())


@dataclass(frozen=True)
class TextLayout:
    """Where the numbers of a text export are: what :func:`sniff_layout` found.

    ``first_line`` is the 0-based physical line of the first data row; ``names`` the
    column names (None without a header line); ``metadata_lines`` the comment and
    metadata lines above the data, ``entries`` their ``key: value`` pairs and
    ``file_rates`` the sampling rates they state, as (source text, Hz).
    """

    dialect: Dialect
    n_fields: int
    first_line: int
    names: tuple[str, ...] | None
    metadata_lines: tuple[str, ...]
    entries: dict
    file_rates: tuple[tuple[str, float], ...]
    comment_char: str

    @property
    def column_names(self) -> list[str]:
        """The names, or ``column i`` for a file without a header."""
        if self.names is not None:
            return list(self.names)
        return [f"column {i}" for i in range(self.n_fields)]


def sniff_layout(lines: list[str], name: str) -> TextLayout:
    """The layout of a text export from its first lines (decoded, split by
    :func:`split_lines`); ``name`` names the file in the InputError of a text that holds
    no table.

    A header line settles what the rows leave open: under ``z`` the rows ``1,337`` are
    one column with a decimal comma, not two integer columns (the header has one name);
    when the header's count of names disagrees with the chosen dialect's fields, a
    dialect under which they agree is taken if one explains the rows.
    """
    layout = _sniff_layout(lines, name, DIALECTS)
    if layout.names is None or layout.first_line == 0:
        return layout
    header = lines[layout.first_line - 1]
    if len(layout.dialect.split_header(header)) == layout.n_fields:
        return layout
    agreeing = tuple(d for d in DIALECTS if d != layout.dialect and len(d.split_header(header)) > 0)
    for dialect in agreeing:
        try:
            other = _sniff_layout(lines, name, (dialect,))
        except InputError:
            continue
        if other.names is not None and len(dialect.split_header(header)) == other.n_fields:
            if other.first_line == layout.first_line:
                return other
    return layout


def _sniff_layout(lines: list[str], name: str, dialects: tuple[Dialect, ...]) -> TextLayout:
    # (physical line index, text) of lines that may be metadata, header or data
    candidates: list[tuple[int, str]] = []
    comments: list[str] = []
    for index, line in enumerate(lines):
        if not line.strip():
            continue
        comment = strip_comment(line)
        if comment is not None:
            comments.append(comment)
        else:
            candidates.append((index, line))
    if not candidates:
        raise InputError(
            f"{name} holds no data rows (only {'comments' if comments else 'blank lines'}); "
            "export the measurement with its data"
        )
    choice = choose_dialect([line for _, line in candidates], dialects)
    if choice is None and len(candidates) == 1:
        raise InputError(
            f"{name} holds only a header ({candidates[0][1].strip()[:40]!r}) and no data "
            "rows; export the measurement with its data"
        )
    if choice is None:
        raise InputError(
            f"{name} holds no numeric data rows: no delimiter (comma, semicolon, tab, "
            "spaces) splits its lines into numbers; export the measurement as CSV"
        )
    dialect, (n_fields, mask) = choice

    # data start: the first row with the modal signature after which the field count
    # no longer changes (a metadata "key,value" line has the count but not the pattern)
    start = None
    for k, (_, line) in enumerate(candidates):
        tokens = dialect.split(line)
        if len(tokens) == n_fields and tuple(dialect.is_cell(t) for t in tokens) == mask:
            if all(len(dialect.split(rest)) == n_fields for _, rest in candidates[k + 1 :]):
                start = k
                break
    if start is None:
        raise InputError(
            f"{name}: the number of fields changes from row to row ({dialect.label}); "
            "check the export for a footer or merged files"
        )
    first_line = candidates[start][0]
    names: list[str] | None = None
    pre = [line for _, line in candidates[:start]]
    if pre and looks_like_header(pre[-1], dialect, n_fields):
        names = dialect.split_header(pre[-1])
        pre = pre[:-1]
    if names is None and first_line > 0:
        # numpy.savetxt and many loggers write the header as a comment: "# t,z"
        previous = strip_comment(lines[first_line - 1])
        if previous and looks_like_header(previous, dialect, n_fields):
            tokens = dialect.split_header(previous)
            if len(tokens) == n_fields:
                names = tokens
    metadata_lines = comments + [line.strip() for line in pre]
    entries, file_rates = parse_metadata(metadata_lines, dialect.decimal)
    if names is not None and len(names) != n_fields:
        # a header with a missing or extra name: keep the rows, name what is unnamed
        names = (names + [f"column {i}" for i in range(len(names), n_fields)])[:n_fields]
    comment_char = next(
        (c for c in ("#", "%") if any(ln.lstrip().startswith(c) for ln in lines)), "#"
    )
    return TextLayout(
        dialect=dialect,
        n_fields=n_fields,
        first_line=first_line,
        names=None if names is None else tuple(names),
        metadata_lines=tuple(metadata_lines),
        entries=entries,
        file_rates=tuple(file_rates),
        comment_char=comment_char,
    )


_DISPLACEMENT_UNITS = frozenset({"m", "mm", "um", "µm", "μm", "nm", "pm"})
_VELOCITY_UNITS = frozenset({"m/s", "mm/s", "um/s", "µm/s", "μm/s", "nm/s", "m_s", "mm_s"})
_DISPLACEMENT_WORDS = ("displacement", "disp", "position", "deflection", "auslenkung", "weg")
_VELOCITY_WORDS = ("velocity", "vel", "geschwindigkeit", "schnelle")


def preferred_signal(signals: list[tuple[str, str | None]]) -> tuple[int, str]:
    """Which of several signals (name, unit) to analyse, and why.

    The paper's observable is a displacement or a velocity (section 5 of Popp & Stelter
    1990: the interferometer measures the displacement z(t)): the first signal that is
    one by its unit, else by its name, else the first signal.
    """
    for kind, units, words in (
        ("displacement", _DISPLACEMENT_UNITS, _DISPLACEMENT_WORDS),
        ("velocity", _VELOCITY_UNITS, _VELOCITY_WORDS),
    ):
        for k, (_, unit) in enumerate(signals):
            if unit is not None and unit.strip().lower().replace(" ", "") in units:
                return k, f"a {kind} by its unit {unit!r}"
        for k, (name, _) in enumerate(signals):
            base = split_unit(name)[0].strip().lower()
            if any(base.startswith(word) for word in words):
                return k, f"a {kind} by its name"
    return 0, "the first signal"


def several_signals_warning(names: list[str], chosen: str, choice: str) -> str:
    """The warning of a file with several signals: all of them, the one read and why."""
    listing = ", ".join(f"'{n}'" for n in names)
    return (
        f"the file holds {len(names)} signals ({listing}): analysed '{chosen}' ({choice}); "
        "pass --column NAME (--channel for channels) for another, or --column all for each"
    )
