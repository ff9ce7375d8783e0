"""Writing recordings and tables: the one CSV writer and the one WAV writer.

Every file goes through :func:`chaosmeas._files.atomic_write` (a temporary file renamed
into place, mode 0666 minus the umask), so an interrupted run leaves no half file.

CSV
    ``# key: value`` comment lines (the layout of a vibrometer export, which
    :func:`chaosmeas.io.read_series` reads back as metadata), then one header line of
    column names, then the rows. Numbers are written as the shortest text that reads
    back to the same float (Python's ``repr``: ``0.1``, not ``0.10000000000000001``).
    Units go into a ``# units:`` comment line. A record says what it is in its first
    line, ``# chaosmeas-kind: KIND``: ``flow`` for samples of a motion in time, ``map``
    for Poincaré-section points (an iterated map rather than a sampled flow); the
    analysis reads it back (:func:`chaosmeas.analysis.kind.kind_from_metadata`) and
    analyses a map as a map. A table of results (not a record) has no such line.

WAV
    16-bit PCM, mean removed, peak at 90 % of full scale: what a recorder's analogue
    input produces and every audio tool plays. The 10 % headroom keeps a re-recorded or
    resampled copy from clipping; 16 bits resolve 1/29000 of the peak, below the
    fringe quantisation of the interferometer surrogates.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Mapping, Sequence

import numpy as np

from chaosmeas._files import atomic_write
from chaosmeas.errors import InputError

__all__ = [
    "KINDS",
    "KIND_KEY",
    "WAV_PEAK_FRACTION",
    "csv_text",
    "save_figure",
    "wav_bytes",
    "wav_rate",
    "write_csv",
    "write_json",
    "write_wav",
]

KIND_KEY = "chaosmeas-kind"
"""The comment key of a CSV's first line that says what its rows are."""

KINDS = ("flow", "map")
"""What a record can be (the kinds :mod:`chaosmeas.analysis.kind` reads; a test keeps the
two lists equal)."""

WAV_PEAK_FRACTION = 0.9
"""Peak of the written signal as a fraction of the 16-bit full scale."""


def _number(value: float) -> str:
    # repr of a Python float is the shortest string that round-trips (Steele & White /
    # Gay's algorithm), unlike "%.17g"
    return repr(float(value))


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool | int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return _number(value)
    text = str(value)
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def csv_text(
    columns: Sequence[str],
    table: np.ndarray | Sequence[Sequence[object]],
    metadata: Mapping[str, object] | None = None,
    *,
    kind: str | None = None,
) -> str:
    """The CSV of ``table``: ``# chaosmeas-kind: KIND`` (a record; None: a table of
    results), ``metadata`` as ``# key: value`` lines, the header, the rows.

    ``table`` is a float array (rows x columns) or a sequence of rows whose cells are
    numbers, text or None (an empty cell).
    """
    if kind is not None and kind not in KINDS:
        raise InputError(f"kind {kind!r} of a record must be one of {', '.join(KINDS)}")
    out = io.StringIO()
    if kind is not None:
        out.write(f"# {KIND_KEY}: {kind}\n")
    for key, value in (metadata or {}).items():
        out.write(f"# {key}: {value}\n")
    out.write(",".join(columns) + "\n")
    if isinstance(table, np.ndarray):
        table = np.asarray(table, dtype=np.float64).reshape(-1, len(columns))
        for row in table.tolist():
            out.write(",".join(map(_number, row)) + "\n")
        return out.getvalue()
    for row in table:
        if len(row) != len(columns):
            raise InputError(f"a row of {len(row)} cells under {len(columns)} column names")
        out.write(",".join(map(_cell, row)) + "\n")
    return out.getvalue()


def write_csv(
    path: str | os.PathLike,
    columns: Sequence[str],
    table: np.ndarray | Sequence[Sequence[object]],
    metadata: Mapping[str, object] | None = None,
    *,
    kind: str | None = None,
    what: str = "--out",
) -> None:
    """Write :func:`csv_text` to ``path`` atomically."""
    atomic_write(path, csv_text(columns, table, metadata, kind=kind), what=what)


def wav_rate(rate: float) -> int:
    """The whole number of samples per second a WAV header needs, or an InputError."""
    if not np.isfinite(rate) or abs(rate - round(rate)) > 1e-9 * rate or round(rate) < 1:
        raise InputError(
            f"a WAV file needs a whole number of samples per second, got {rate:g}; "
            "pass an integer --rate (or sampling rate in the scene's measurement chain)"
        )
    return round(rate)


def wav_bytes(values: np.ndarray, rate: float) -> bytes:
    """``values`` as a mono 16-bit PCM WAV file (mean removed, peak at 90 % of full scale;
    a constant signal stays silent)."""
    from scipy.io import wavfile

    values = np.asarray(values, dtype=np.float64)
    centred = values - values.mean() if values.size else values
    peak = (float(np.max(np.abs(centred))) if centred.size else 0.0) or 1.0
    pcm = np.round(centred / peak * WAV_PEAK_FRACTION * 32767).astype(np.int16)
    buffer = io.BytesIO()
    wavfile.write(buffer, wav_rate(rate), pcm)
    return buffer.getvalue()


def write_wav(path: str | os.PathLike, values: np.ndarray, rate: float, *, what="--out") -> None:
    """Write :func:`wav_bytes` to ``path`` atomically."""
    atomic_write(path, wav_bytes(values, rate), what=what)


def write_json(path: str | os.PathLike, data: object, *, what: str = "--json") -> None:
    """``data`` as indented JSON (NaN refused: JSON has none), written atomically."""
    atomic_write(path, json.dumps(data, indent=2, allow_nan=False) + "\n", what=what)


def save_figure(figure, path: str | os.PathLike, *, dpi: int = 120, what="--plot") -> None:
    """A matplotlib figure as PNG at ``path``, written atomically."""
    atomic_write(path, lambda stream: figure.savefig(stream, format="png", dpi=dpi), what=what)
