"""What kind of record a series is: samples of a flow, or the points of a map or section.

A vibrometer samples a *flow*: consecutive samples are close, the autocorrelation falls
smoothly from 1. Poincaré-section values, stroboscopic samples (one per forcing period,
figs. 8-9 of Popp & Stelter 1990), event sections (the state at each stick -> slip,
fig. 11) and iterated maps are a record kind of their own: consecutive points jump across
the attractor, the natural delay is one sample, and their dimensions read differently
(section 5 of the paper, and Kantz & Schreiber 2004, ch. 6): a periodic orbit of a map is
p points (D2 = 0), a quasi-periodic orbit a closed invariant curve (D2 = 1), a chaotic
set a non-integer D2, while for a flow a limit cycle has D2 = 1 and a torus D2 = 2.

Detection (:func:`detect_kind`) takes the cheapest evidence that tells them apart:

* points that repeat with a period p (:func:`repeating_period`) are a periodic orbit of
  a map (a flow sampled exactly p times per period repeats too, and is regular either
  way);
* a lag-one autocorrelation below ``MAP_ACF`` (0.5) says there is no smooth
  autocorrelation, so no delay longer than one sample can be chosen: a map. Measured
  (N = 3000-10^4): Hénon x -0.3, logistic r = 3.9 -0.5, model B's event section (x1,
  D = 0.04) 0.17; flows sampled as the labelled set records them: Lorenz (dt = 0.02)
  0.99, Rössler (dt = 0.2) 0.98, Mackey-Glass (every 2 time units) 0.93, model A at 10
  samples per tau 0.99, AR(1) 0.9 0.9. White noise (0) reads as a map, which changes
  nothing for its verdict: its slopes grow with m whatever the kind.

A file says what it is without being detected: the simulator writes a comment line
``# chaosmeas-kind: map`` into section CSVs, which the reader puts into
``Series.metadata["kind"]`` (:func:`kind_from_metadata` reads it, and the raw comment
entry in ``Series.metadata["file_metadata"]`` when an older reader left it there).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from chaosmeas.errors import InputError

# the comment-line key by which a file states its kind (``# chaosmeas-kind: map``) and the
# kinds a record can be: one definition, beside the writer that writes the line
from chaosmeas.io.write import KIND_KEY, KINDS

__all__ = [
    "KINDS",
    "KIND_KEY",
    "MAP_ACF",
    "Period",
    "RecordKind",
    "detect_kind",
    "kind_from_metadata",
    "repeating_period",
]

# lag-one autocorrelation below which a record has no smooth autocorrelation (module
# docstring: measured maps <= 0.2, flows as recorded >= 0.9)
MAP_ACF = 0.5
# cluster spread times this must stay below the least distance between the orbit's points
SEPARATION = 10.0
# points per residue class at least: fewer cannot show that the points repeat
MIN_REPEATS = 10
# the period is looked for in the first this many samples (>= 150 repeats of p = 128):
# the search costs ~max_period passes over its input (8 s for 10^6 samples, 0.2 s here)
PERIOD_SEARCH_SAMPLES = 20000


@dataclass(frozen=True)
class Period:
    """Points that repeat: period ``p`` (in samples), the ``spread`` of the points about
    the p orbit points (RMS, data units, in delay vectors of dimension 3), and the least
    ``separation`` between two orbit points (max norm): the orbit is resolved when the
    spread is below a tenth of it."""

    p: int
    spread: float
    separation: float


@dataclass(frozen=True)
class RecordKind:
    """``kind`` ("flow" or "map"), ``source`` ("given", "file" or "detected"), the
    lag-one autocorrelation, the period when the points repeat, and the reason in words."""

    kind: str
    source: str
    lag_one_acf: float
    period: Period | None
    reason: str

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"record kind must be one of {KINDS}, got {self.kind!r}")


def repeating_period(
    x: np.ndarray, max_period: int = 128, separation: float = SEPARATION
) -> Period | None:
    """The smallest p <= ``max_period`` for which the series repeats: the delay vectors
    (x_n, x_n+1, x_n+2), grouped by n mod p, sit in p clusters whose RMS spread about
    their centres is below 1/``separation`` of the least distance between two centres.

    Noise of a few per cent of the orbit's size leaves a periodic orbit resolved; a
    quasi-periodic sequence is not mistaken for one, because over the record each residue
    class drifts along the invariant curve by more than the spacing of the classes (it
    would have to drift less than a tenth of it, i.e. be periodic within the record). A
    fixed point (p = 1) is not reported: it is a constant series plus noise.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"the series must be one-dimensional, got shape {x.shape}")
    vectors = np.column_stack((x[:-2], x[1:-1], x[2:])) if x.size >= 3 else np.empty((0, 3))
    n = vectors.shape[0]
    scale = float(np.std(x))
    for p in range(2, min(int(max_period), n // MIN_REPEATS) + 1):
        # cheap necessary condition first: a repeating series returns close to itself
        # after p steps (the RMS of x_n+p - x_n is about sqrt(2) times the spread)
        if np.sqrt(np.mean((x[p:] - x[:-p]) ** 2)) > 0.5 * scale:
            continue
        usable = (n // p) * p
        groups = vectors[:usable].reshape(-1, p, 3)
        centres = groups.mean(axis=0)
        spread = float(np.sqrt(np.mean(np.sum((groups - centres) ** 2, axis=2))))
        gaps = np.max(np.abs(centres[:, None, :] - centres[None, :, :]), axis=2)
        least = float(np.min(gaps[np.triu_indices(p, 1)]))
        if least > 0 and spread * separation < least:
            return Period(p=p, spread=spread, separation=least)
    return None


def lag_one_autocorrelation(x: np.ndarray) -> float:
    """Sample autocorrelation at lag one (mean removed, biased normalisation)."""
    x = np.asarray(x, dtype=np.float64)
    y = x - x.mean()
    denominator = float(np.dot(y, y))
    return float(np.dot(y[:-1], y[1:]) / denominator) if denominator > 0 else 0.0


def kind_from_metadata(metadata: Mapping | None) -> str | None:
    """The kind a file states (``# chaosmeas-kind: map`` or ``flow``), else None.

    ``metadata`` is a :class:`~chaosmeas.io.read.Series`' metadata: its ``"kind"`` entry,
    else a ``chaosmeas-kind`` (or plain ``kind``) entry of its ``"file_metadata"``.
    Raises InputError for a stated kind that is neither."""
    metadata = metadata or {}
    stated = metadata.get("kind")
    if stated is None:
        for key, value in (metadata.get("file_metadata") or {}).items():
            if str(key).strip().lower() in (KIND_KEY, "kind"):
                stated = value
                break
    if stated is None:
        return None
    kind = str(stated).strip().lower()
    if kind not in KINDS:
        raise InputError(
            f"the file says '# {KIND_KEY}: {stated}'; a record is 'flow' (samples of a "
            "motion) or 'map' (section or map points): correct the comment line"
        )
    return kind


def detect_kind(
    x: np.ndarray, given: str | None = None, *, source: str = "given", max_period: int = 128
) -> RecordKind:
    """The record kind of ``x`` (module docstring): ``given`` ("flow"/"map", from the
    user or, with ``source="file"``, from the file) wins over detection; the period is
    looked for in either case (in the first ``PERIOD_SEARCH_SAMPLES``), since a map's
    period is part of its verdict."""
    if given is not None and given not in KINDS:
        raise InputError(f"--kind must be 'flow' or 'map', got {given!r}")
    x = np.asarray(x, dtype=np.float64)
    acf = lag_one_autocorrelation(x)
    period = repeating_period(x[:PERIOD_SEARCH_SAMPLES], max_period)
    if given is not None:
        said = "as given" if source == "given" else f"as the file says (# {KIND_KEY})"
        return RecordKind(given, source, acf, period, f"a {given} record {said}")
    if period is not None:
        return RecordKind(
            "map", "detected", acf, period,
            f"the points repeat with period {period.p}: the orbit of a map or section",
        )  # fmt: skip
    if acf < MAP_ACF:
        return RecordKind(
            "map", "detected", acf, None,
            f"the lag-one autocorrelation is {acf:.2f} < {MAP_ACF:g}: no smooth "
            "autocorrelation, read as map or section points",
        )  # fmt: skip
    return RecordKind(
        "flow", "detected", acf, None,
        f"the lag-one autocorrelation is {acf:.2f}: samples of a flow",
    )  # fmt: skip
