"""Reading recordings: a file becomes a :class:`Series` (values, sampling rate, unit,
metadata), or an :class:`~chaosmeas.errors.InputError` that says what to do.

``from chaosmeas.io import read_series`` is the entry point; the readers live in
:mod:`chaosmeas.io.read`.
"""

from chaosmeas.io.read import (
    DEFAULT_MAX_SAMPLES,
    RATE_TOLERANCE,
    TREND_WARNING_FRACTION,
    UNIFORM_TOLERANCE,
    WAV_FULL_READ_LIMIT,
    Series,
    read_csv,
    read_series,
    read_wav,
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
