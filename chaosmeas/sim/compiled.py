"""The simulator's compiled kernels and their numba cache, as the user meets them.

Every kernel is compiled by numba on its first call and cached on disk (``cache=True``),
so only the first run on a machine (or after the sources or numba changed) pays the
compilation, about half a minute for the engine. :func:`announce_compilation` tells the
user so, once per process, before that wait, instead of a silent half minute.

Whether a kernel is cached is read from its numba cache index (numba's per-function
``.nbi`` file, valid for the current source stamp and numba version); the check needs no
compilation. Where numba keeps no cache for a kernel (``NUMBA_DISABLE_JIT``, caching off)
nothing is announced.
"""

from __future__ import annotations

import sys
from typing import TextIO

_announced = False


def needs_compilation(kernel) -> bool:
    """True when ``kernel`` (a numba dispatcher) will be compiled on its next call: it has
    no compiled signature in this process and its on-disk cache holds no entry for the
    current source and numba version."""
    if getattr(kernel, "signatures", None):
        return False
    cache = getattr(kernel, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:
        return False
    try:
        # numba's own reading of its index: {} when missing, stale or of another version
        return len(cache_file._load_index()) == 0
    except Exception:  # a cache numba cannot read is not ours to diagnose
        return False


def announce_compilation(*kernels, stream: TextIO | None = None) -> bool:
    """Print once per process to stderr that kernels are being compiled and cached, if
    any of ``kernels`` needs compilation. Returns True when it printed."""
    global _announced
    if _announced or not any(needs_compilation(kernel) for kernel in kernels):
        return False
    _announced = True
    where = getattr(getattr(kernels[0], "_cache", None), "cache_path", None)
    place = f" in {where}" if where else ""
    print(
        "chaosmeas: first run: compiling the simulation kernels (numba), this takes up "
        f"to a minute once; they are cached{place} for the next runs",
        file=sys.stderr if stream is None else stream,
        flush=True,
    )
    return True


__all__ = ["announce_compilation", "needs_compilation"]
