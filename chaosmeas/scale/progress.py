"""Progress bars of the long commands (map, analyse-batch), silent off a terminal.

One rule for every bar: drawn on stderr while a person watches (stderr is a terminal),
silent when the output is redirected to a log or a pipe, as tqdm's ``disable=None`` does;
``enabled=False`` (``--no-progress``) silences it everywhere.
"""

from __future__ import annotations

import sys

__all__ = ["progress_bar"]


def progress_bar(total: int, desc: str, unit: str, *, enabled: bool = True):
    """A tqdm bar of ``total`` steps on stderr: shown on a terminal, silent elsewhere."""
    from tqdm.auto import tqdm

    return tqdm(
        total=total, desc=desc, unit=unit, file=sys.stderr, disable=None if enabled else True
    )
