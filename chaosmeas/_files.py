"""Writing output files: one atomic write for every file chaosmeas produces.

A file is written under a temporary name in its own folder and renamed into place, so a
reader never sees half a file and an interrupted run leaves the old file intact. The
temporary file of :func:`tempfile.mkstemp` is private (mode 0600); the result gets the
permissions any other program's output would get (0666 minus the umask).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from chaosmeas.errors import InputError


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def default_file_mode() -> int:
    """Mode of a newly created ordinary file: 0666 minus the umask."""
    return 0o666 & ~current_umask()


def default_folder_mode() -> int:
    """Mode of a newly created folder: 0777 minus the umask."""
    return 0o777 & ~current_umask()


@contextmanager
def atomic_open(
    path: str | os.PathLike, mode: str = "w", *, what: str = "output", **open_args
) -> Iterator[IO]:
    """Open a temporary file beside ``path`` and move it onto ``path`` when the block ends.

    ``what`` names the option or output in the error a user sees ("--out", "--json").
    On an exception inside the block the temporary file is removed and ``path`` is left
    as it was. Folders on the way are created.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder; give a file name")
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(
            f"cannot write {what} {path}: {exc.strerror or exc}; choose a writable place"
        ) from exc
    if "b" not in mode:
        open_args.setdefault("encoding", "utf-8")
        open_args.setdefault("newline", "")
    try:
        with os.fdopen(handle, mode, **open_args) as stream:
            yield stream
        os.chmod(temporary, default_file_mode())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def atomic_write(
    path: str | os.PathLike,
    content: str | bytes | Callable[[IO], object],
    *,
    what: str = "output",
) -> Path:
    """Write ``content`` (text, bytes, or a function that writes to an open stream) to
    ``path`` atomically, with the usual permissions. Returns the path."""
    if callable(content):
        mode = "wb"  # a writer function gets a binary stream (numpy, scipy.io.wavfile)
        with atomic_open(path, mode, what=what) as stream:
            content(stream)
    else:
        mode = "wb" if isinstance(content, bytes) else "w"
        with atomic_open(path, mode, what=what) as stream:
            stream.write(content)
    return Path(path)
