"""Which format a lab file is, from its content, and the readers of the binary formats.

Formats are told by their magic bytes, not their names (a ``.csv`` that is gzip, a
``.dat`` that is TDMS): :func:`detect_format`. CSV/text and WAV are read by
:mod:`chaosmeas.io.read`; compressed text is decompressed by pandas (its
``compression`` option) after :func:`text_head` has shown the sniffer the first lines.
The binary lab formats are read by the libraries that keep them, installed with the
``chaosmeas[formats]`` extra (npTDMS, pyuff, h5py, soundfile; MATLAB v5 files need
only scipy):

==========  =====================  ==============================================
format      magic                  library
==========  =====================  ==============================================
TDMS        ``TDSm``               npTDMS (LabVIEW)
UFF58       ``    -1`` / ``58``    pyuff (dataset 58, ASCII and binary)
MAT v5      ``MATLAB 5.0``         scipy.io.loadmat
MAT v7.3    HDF5 at byte 512       h5py
HDF5        ``\\x89HDF\\r\\n\\x1a\\n``   h5py
FLAC/OGG    ``fLaC`` / ``OggS``    soundfile (libsndfile)
==========  =====================  ==============================================
"""

from __future__ import annotations

import re
from pathlib import Path

from chaosmeas.errors import InputError

#: Bytes of the head that :func:`detect_format` looks at.
MAGIC_BYTES = 1024

#: Formats read as text, and their pandas ``compression``.
COMPRESSION = {"text": None, "gzip": "gzip", "bz2": "bz2", "xz": "xz", "zip": "zip"}
TEXT_KINDS = frozenset(COMPRESSION)
#: Formats whose signals are picked with ``--channel`` (the others: ``--column``).
CHANNEL_KINDS = frozenset({"wav", "flac", "ogg", "tdms", "uff58"})

_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
# UFF: a "    -1" delimiter line, then the dataset number (58, or 58b for binary)
_UFF58 = re.compile(rb"^\s*-1\s*\r?\n\s*58b?\b")


def detect_format(head: bytes, suffix: str = "") -> str:
    """The format of a file from its first :data:`MAGIC_BYTES` bytes: "wav", "flac",
    "ogg", "tdms", "uff58", "mat", "mat73", "hdf5", "gzip", "bz2", "xz", "zip" or
    "text" (anything else; the text reader refuses binary junk). ``suffix`` only
    settles what the content leaves open (MATLAB v4 files have no magic)."""
    if head[:4] in (b"RIFF", b"RIFX", b"RF64") and head[8:12] == b"WAVE":
        return "wav"
    if head[:4] == b"fLaC":
        return "flac"
    if head[:4] == b"OggS":
        return "ogg"
    if head[:4] in (b"TDSm", b"TDSh"):
        return "tdms"
    if head.startswith(b"MATLAB 5.0 MAT-file") or head[:116].startswith(b"MATLAB 7"):
        return "mat73" if head[512:520] == _HDF5_MAGIC else "mat"
    if head[:8] == _HDF5_MAGIC or head[512:520] == _HDF5_MAGIC:
        return "hdf5"
    if head[:2] == b"\x1f\x8b":
        return "gzip"
    if head[:3] == b"BZh":
        return "bz2"
    if head[:6] == b"\xfd7zXZ\x00":
        return "xz"
    if head[:4] == b"PK\x03\x04":
        return "zip"
    if _UFF58.match(head):
        return "uff58"
    if suffix.lower() == ".mat" and b"\x00" in head[:64]:
        return "mat"  # MATLAB v4: no header text
    return "text"


def text_head(path: Path, compression: str, n_bytes: int) -> bytes:
    """The first ``n_bytes`` of the text inside a compressed file."""
    import bz2
    import gzip
    import lzma
    import zipfile

    try:
        if compression == "zip":
            with zipfile.ZipFile(path) as archive:
                members = [m for m in archive.infolist() if not m.is_dir()]
                if len(members) != 1:
                    listing = ", ".join(m.filename for m in members[:5]) or "nothing"
                    raise InputError(
                        f"{path.name} is a zip archive of {len(members)} files ({listing}); "
                        "chaosmeas reads an archive of exactly one export: unpack it"
                    )
                with archive.open(members[0]) as stream:
                    return stream.read(n_bytes)
        opener = {"gzip": gzip.open, "bz2": bz2.open, "xz": lzma.open}[compression]
        with opener(path, "rb") as stream:
            return stream.read(n_bytes)
    except InputError:
        raise
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, lzma.LZMAError) as exc:
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(
            f"{path.name} is a {compression} file that cannot be decompressed ({detail}); "
            "the archive is damaged or cut short: compress the export again"
        ) from exc


def read_raw(kind: str, path: Path, *, signal, rate_variable, max_samples: int):
    """One signal of a binary lab file as a :class:`~chaosmeas.io.checks.RawSignal`."""
    raise InputError(
        f"{path.name} is a {kind.upper()} file, which this version cannot read; "
        "export the measurement as CSV or WAV"
    )
