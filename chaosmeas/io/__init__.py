"""Reading recordings: a file becomes a :class:`Series` (values, sampling rate, unit,
metadata), or an :class:`~chaosmeas.errors.InputError` that says what to do.

``from chaosmeas.io import read_series`` is the entry point. The readers live in
:mod:`chaosmeas.io.read` (CSV/text, WAV, and the dispatch) and :mod:`chaosmeas.io.formats`
(format detection by magic bytes, TDMS, UFF58, MAT, HDF5, FLAC/OGG); :mod:`chaosmeas.io.sniff`
lays out text (encoding, dialect, header, units) and :mod:`chaosmeas.io.checks` holds the
checks every reader's samples go through (non-finite values, spikes, time grid, rates).
"""

# the package's public names are io.read's, listed once there
from chaosmeas.io.read import *  # noqa: F403
from chaosmeas.io.read import __all__  # noqa: F401
