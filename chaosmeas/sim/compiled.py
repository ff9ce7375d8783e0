"""The simulator's compiled kernels and their numba cache, as the user meets them.

Every kernel is compiled by numba on its first call and cached on disk (``cache=True``),
so only the first run on a machine (or after the sources or numba changed) pays the
compilation, about half a minute for the engine. :func:`announce_compilation` tells the
user so, once per process, before that wait, instead of a silent half minute.

Whether a kernel is cached is read from its numba cache index (numba's per-function
``.nbi`` file, valid for the current source stamp and numba version); the check needs no
compilation. Where numba keeps no cache for a kernel (``NUMBA_DISABLE_JIT``, caching off)
nothing is announced.

numba's source stamp covers only the file that defines a kernel, while the engine's
kernel compiles in functions of several modules (dynamics, integrator, events, observe,
friction): :func:`refresh_if_sources_changed` keeps a fingerprint of those files beside
the kernel's cache and drops the cache when one of them changed, so an edited callee is
never run from a stale compiled copy.

What a first run compiles is kept to what the scene needs (bench_first_run.py; the
measurements are in the docstring of :data:`COMPILED_ONLY`).
"""

from __future__ import annotations

import functools
import hashlib
import sys
from pathlib import Path
from types import ModuleType
from typing import TextIO

_announced = False

#: numba options of a kernel that is only ever called from other compiled code: cached,
#: error_model="numpy" (see :func:`chaosmeas.sim.engine.integrate`), and without the
#: CPython and C-callable wrappers numba otherwise generates, optimises and emits for
#: every compiled function. Those wrappers box and unbox every argument, the 19 fields of
#: a KernelModel among them, and were 30 % of a first ``simulate model_a`` on the engine
#: before DOP853 (38 -> 27 s CPU); on the current one these options and call arguments
#: that are never literal constants (see :func:`chaosmeas.sim.dynamics.stuck_mask`) take
#: it from 37.6 to 29.4 s CPU (benchmarks/compile_profile.py). A kernel with these
#: options cannot be called from Python (nor from the tests).
COMPILED_ONLY = {
    "cache": True,
    "error_model": "numpy",
    "no_cpython_wrapper": True,
    "no_cfunc_wrapper": True,
}


def needs_compilation(kernel, args: tuple | None = None) -> bool:
    """True when ``kernel`` (a numba dispatcher) will be compiled on its next call: it has
    no compiled signature in this process and its on-disk cache holds no entry for the
    current source and numba version.

    With ``args``, the arguments of that call, only their signature counts: a kernel
    specialised by the type of an argument (``method`` and ``partial_stick`` of
    :func:`chaosmeas.sim.engine.integrate`) may be cached for one scene and not yet for
    another."""
    signature = None
    if args is None:
        if getattr(kernel, "signatures", None):
            return False
    else:
        try:
            signature = tuple(kernel.typeof_pyval(arg) for arg in args)
        except Exception:  # not a numba dispatcher: nothing to announce
            return False
        if signature in kernel.overloads:
            return False
    cache = getattr(kernel, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:
        return False
    try:
        # numba's own reading of its index: {} when missing, stale or of another version;
        # its keys are (argument types, codegen, bytecode hashes)
        index = cache_file._load_index()
    except Exception:  # a cache numba cannot read is not ours to diagnose
        return False
    if signature is None:
        return len(index) == 0
    return not any(key[0] == signature for key in index)


def _fingerprint(modules: tuple[ModuleType, ...]) -> str:
    stamps = []
    for module in modules:
        path = Path(module.__file__)
        stat = path.stat()
        stamps.append((str(path), stat.st_mtime_ns, stat.st_size))
    return _digest(tuple(stamps))


@functools.lru_cache(maxsize=16)
def _digest(stamps: tuple[tuple[str, int, int], ...]) -> str:
    # cached per (path, mtime, size): the engine guards every compiled function of its
    # modules with the same fingerprint, read once per process
    digest = hashlib.sha256()
    for path, _mtime, _size in stamps:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def refresh_if_sources_changed(kernel, *modules: ModuleType) -> bool:
    """Drop ``kernel``'s on-disk cache if the sources of ``modules`` (the modules it
    compiles in) changed since it was cached; returns True when it did."""
    cache = getattr(kernel, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:
        return False
    try:
        stamp = Path(str(cache_file._index_path) + ".sources")
        current = _fingerprint(modules)
        recorded = stamp.read_text() if stamp.exists() else None
        if recorded == current:
            return False
        dropped = recorded is not None or len(cache_file._load_index()) > 0
        if dropped:
            cache.flush()  # an empty index: numba compiles afresh on the next call
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(current)
        return dropped
    except OSError:  # a read-only or vanished cache: numba copes on its own
        return False


def announce_compilation(*kernels, stream: TextIO | None = None) -> bool:
    """Print once per process to stderr that kernels are being compiled and cached, if
    any of ``kernels`` needs compilation. Each is a numba dispatcher or a pair
    (dispatcher, arguments of its coming call), see :func:`needs_compilation`. Returns
    True when it printed."""
    global _announced
    calls = [kernel if isinstance(kernel, tuple) else (kernel, None) for kernel in kernels]
    if _announced or not any(needs_compilation(kernel, args) for kernel, args in calls):
        return False
    _announced = True
    where = getattr(getattr(calls[0][0], "_cache", None), "cache_path", None)
    place = f" in {where}" if where else ""
    print(
        "chaosmeas: first run: compiling the simulation kernels (numba), this takes up "
        f"to a minute once; they are cached{place} for the next runs",
        file=sys.stderr if stream is None else stream,
        flush=True,
    )
    return True


__all__ = [
    "COMPILED_ONLY",
    "announce_compilation",
    "needs_compilation",
    "refresh_if_sources_changed",
]
