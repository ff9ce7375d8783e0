"""The ``sections`` part of the labelled set (``data_synthetic/sections/``): map records.

Poincaré-section values of the stick-slip models, the records a user of the simulator
makes every day (figs. 8, 9 and 11 of Popp & Stelter 1990), analysed as a record kind of
their own (:mod:`chaosmeas.analysis.kind`):

* model A (eq. 9), stroboscopic section at forcing phase 0 (one point per forcing
  period): the 2:1 mode-locked orbit (p = 2), the weakly forced quasi-periodic candidate,
  and the paper's "chaotic" eta = 2.1625, which settles onto a stable period-58 orbit
  (docs/reproduction.md, fig. 9);
* model B (eq. 11), event section at each stick -> slip of mass 2: D = 0.05 (p = 5) and
  D = 0.04 (chaotic, lambda1 = +0.021 per unit tau). D = 0.1 (p = 1) is left out: its
  section is a fixed point, a constant up to round-off (1e-11), which the reader rightly
  flags as spikes and the analysis as a constant signal; a fixed point needs no analysis.

The models, their parameters and their transients are those of the flow part
(:func:`chaosmeas.datasets.synth.generators`), and so are the labels: earned by
:func:`chaosmeas.datasets.synth.earn_label` from the dynamics (a period <= 50 on the
section -> regular; else lambda1 above its uncertainty, two standard errors -> chaotic;
else regular), never by the analysis. The recorded coordinate is x1, the displacement of
mass 1, at ``N_POINTS`` section points after the transient. Each file is a CSV whose
comment lines say what it is (``# chaosmeas-kind: map`` makes ``analyse-file`` read it
as a map without being told) and ``manifest.csv`` lists labels and evidence. Files are
pure functions of the generator: no noise, no seed.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from chaosmeas._files import atomic_write
from chaosmeas.analysis.kind import repeating_period
from chaosmeas.analysis.pipeline import AnalysisConfig, analyse
from chaosmeas.datasets import synth
from chaosmeas.errors import InputError
from chaosmeas.io.write import csv_text
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.sweep import section_points

__all__ = [
    "GENERATORS",
    "MANIFEST_COLUMNS",
    "N_POINTS",
    "SectionRow",
    "SectionVerdict",
    "build_sections",
    "csv_bytes",
    "file_name",
    "read_manifest",
    "section_series",
    "section_verdicts",
]

# the generators of the flow part whose sections form this part
GENERATORS = (
    "model_a_locked",
    "model_a_torus",
    "model_a_2.1625",
    "model_b_D0.05",
    "model_b_D0.04",
)
N_POINTS = 3000
# periods of section points are looked for up to this (the period-58 orbit of model A)
MAX_PERIOD = 128
COORDINATE = "x1"
# pinned as synth._OPTIONS: data_synthetic/sections/ reproduces whatever the default is
OPTIONS = IntegratorOptions(rtol=1e-9, atol=1e-12, method="DP54")

MANIFEST_COLUMNS = (
    "file",
    "label",
    "generator",
    "section",
    "coordinate",
    "n_points",
    "period",
    "points_period",
    "lambda1",
    "lambda1_error",
    "lambda1_unit",
    "evidence",
)


def section_series(generator: synth.Generator, n_points: int = N_POINTS) -> np.ndarray:
    """x1 at ``n_points`` section points after the generator's transient: stroboscopic
    at forcing phase 0 for a forced model (the transient in whole forcing periods), the
    event section of the last contact for an autonomous one (the transient in model
    time, then the crossings)."""
    model = generator.model()
    column = model.state_names.index(COORDINATE)
    if model.forced:
        periods = math.ceil(generator.transient * model.eta / (2.0 * math.pi))
        points = section_points(model, generator.y0, periods, n_points, options=OPTIONS)
    else:
        warm = simulate(model, generator.y0, generator.transient, options=OPTIONS, log_events=False)
        points = section_points(
            model, warm.final_y, 0, n_points, options=OPTIONS,
            max_time=warm.final_t + 1000.0 * 2.0 * math.pi * n_points,
        )  # fmt: skip
    return np.asarray(points[:, column], dtype=np.float64)


def file_name(name: str) -> str:
    return f"{name}_section.csv"


def csv_bytes(values: np.ndarray, header: dict) -> bytes:
    """The section file: ``# chaosmeas-kind: map``, ``# key: value`` lines, then ``n,x1``
    (the section index and the value in the shortest round-trip form), written by the one
    CSV writer, :func:`chaosmeas.io.write.csv_text`."""
    rows = [(i, float(v)) for i, v in enumerate(np.asarray(values, dtype=float))]
    return csv_text(["n", COORDINATE], rows, header, kind="map").encode()


@dataclass(frozen=True)
class SectionRow:
    """One line of the sections' manifest.csv: ``period`` is the label's (<= 50, on the
    full state, :func:`chaosmeas.datasets.synth.earn_label`), ``points_period`` the one
    the recorded points show (:func:`chaosmeas.analysis.kind.repeating_period`, <= 128)."""

    file: str
    label: str
    generator: str
    section: str
    coordinate: str
    n_points: int
    period: int | None
    points_period: int | None
    lambda1: float | None
    lambda1_error: float | None
    lambda1_unit: str
    evidence: str

    def as_row(self) -> list[str]:
        return [synth.manifest_cell(getattr(self, key)) for key in MANIFEST_COLUMNS]


def build_sections(
    out: str | os.PathLike = "data_synthetic/sections",
    *,
    n_points: int = N_POINTS,
    only: tuple[str, ...] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[SectionRow]:
    """Simulate, label and write every section file and ``manifest.csv`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    generators = synth.generators()
    rows = []
    for name in GENERATORS:
        if only is not None and name not in only:
            continue
        generator = generators[name]
        if progress is not None:
            progress(file_name(name))
        values = section_series(generator, n_points)
        evidence = synth.earn_label(generator)
        forced = generator.model().forced
        section = "stroboscopic, forcing phase 0" if forced else "stick -> slip of mass 2"
        found = repeating_period(values, MAX_PERIOD)
        header = {
            "instrument": "chaosmeas synthetic section (simulated)",
            "generator": f"{name}: {generator.description}",
            "section": section,
            "transient": f"{generator.transient:g} tau",
            "label": evidence.label,
        }
        atomic_write(out / file_name(name), csv_bytes(values, header))
        rows.append(
            SectionRow(
                file=file_name(name),
                label=evidence.label,
                generator=f"{name}: {generator.description}",
                section=section,
                coordinate=COORDINATE,
                n_points=int(values.size),
                period=evidence.period,
                points_period=None if found is None else found.p,
                lambda1=evidence.lambda1,
                lambda1_error=evidence.lambda1_error,
                lambda1_unit=evidence.lambda1_unit,
                evidence=evidence.text,
            )
        )
    manifest = out / "manifest.csv"
    if only is not None and manifest.exists():
        kept = [r for r in read_manifest(manifest) if r["file"] not in {x.file for x in rows}]
        rows = [_typed(r) for r in kept] + rows
        order = {file_name(n): i for i, n in enumerate(GENERATORS)}
        rows.sort(key=lambda r: order.get(r.file, len(order)))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(MANIFEST_COLUMNS)
    for row in rows:
        writer.writerow(row.as_row())
    atomic_write(manifest, buffer.getvalue().encode())
    return rows


def _typed(row: dict[str, str]) -> SectionRow:
    def number(text, kind):
        return None if text == "" else kind(text)

    return SectionRow(
        **{
            **row,
            "n_points": int(row["n_points"]),
            "period": number(row["period"], int),
            "points_period": number(row["points_period"], int),
            "lambda1": number(row["lambda1"], float),
            "lambda1_error": number(row["lambda1_error"], float),
        }
    )


def read_manifest(path: str | os.PathLike) -> list[dict[str, str]]:
    """The rows of the sections' manifest.csv as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


# ---------------------------------------------------------------------------------------
# the verdict of each swept value's section points (``bifurcation --analyse``)

# section values that vary by less than this fraction of their magnitude are one point
FIXED_POINT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class SectionVerdict:
    """The verdict on one swept value's section points: ``label`` (regular, chaotic,
    noise, undetermined), the ``period`` of repeating points (1 for a fixed point), D2
    and lambda1 (per section point) where estimated, and the deciding ``reason``."""

    parameter: float
    n_points: int
    label: str
    period: int | None
    d2: float | None
    lambda1: float | None
    reason: str


def section_verdicts(
    values_by_param: Mapping[float, np.ndarray], config: AnalysisConfig | None = None
) -> list[SectionVerdict]:
    """Analyse each swept value's section points as a map record (issue 18).

    ``values_by_param`` maps a parameter value to its section values (one coordinate,
    in order). Each series goes through :func:`chaosmeas.analysis.pipeline.analyse` with
    ``kind="map"`` (``config`` otherwise as given). A series that does not vary (within
    ``FIXED_POINT_TOLERANCE`` of its magnitude) is a fixed point: regular, period 1. A
    series the analysis refuses (too few points for the embedding) is ``undetermined``
    with the refusal as its reason, so one short sweep value does not stop the table.
    """
    base = AnalysisConfig() if config is None else config
    config = replace(base, kind="map", kind_source="given")
    out = []
    for parameter, values in values_by_param.items():
        x = np.asarray(values, dtype=np.float64).ravel()
        x = x[np.isfinite(x)]
        scale = float(np.max(np.abs(x))) if x.size else 0.0
        if x.size and np.ptp(x) <= FIXED_POINT_TOLERANCE * max(scale, 1e-300):
            reason = f"every section point is the same ({x[0]:.6g}): a fixed point, period 1"
            out.append(SectionVerdict(float(parameter), x.size, "regular", 1, 0.0, None, reason))
            continue
        try:
            analysis = analyse(x, None, config)
        except InputError as error:
            reason = f"not analysed: {error}"
            out.append(
                SectionVerdict(float(parameter), x.size, "undetermined", None, None, None, reason)
            )
            continue
        verdict = analysis.verdict
        lyapunov = analysis.lyapunov
        out.append(
            SectionVerdict(
                parameter=float(parameter),
                n_points=int(x.size),
                label=verdict.label,
                period=verdict.period,
                d2=0.0 if verdict.period is not None else analysis.dimension.value,
                lambda1=None if lyapunov is None else lyapunov.value,
                reason=verdict.reasons[0] if verdict.reasons else "",
            )
        )
    return out
