"""Batch analysis of a measurement campaign on Dask: one row per recording (issue 9).

Each file is one Dask task running exactly what ``chaosmeas analyse-file`` runs
(:func:`chaosmeas.analysis.recording.analyse_file`, then
:func:`chaosmeas.analysis.report.summary_dict`; section 5 and figure 15 of Popp & Stelter
1990) and returning the JSON contract flattened into one table row per analysed signal
(:data:`COLUMNS`; ``--column all`` gives a row for every signal of the file). A file that
cannot be read or analysed (an InputError: too short, not a recording) or that trips a bug
becomes a row with ``error`` and ``error_type`` set and the analysis fields null; a worker
that dies on a file (killed, out of memory) is rerun by Dask and, past its retries, also
becomes such a row. The batch is never aborted by one file.

The workers read the files and write the ``--reports`` folders themselves, so on a real
cluster both must be on a file system the workers see; the result table is written by
the client, atomically, once every row is in.
"""

from __future__ import annotations

import json
import os
import time
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path

from chaosmeas.errors import InputError

__all__ = ["COLUMNS", "BatchSettings", "analyse_batch", "analyse_one", "flatten_summary"]

# (column, pyarrow type name): the flattened JSON contract, then provenance and errors
COLUMNS: tuple[tuple[str, str], ...] = (
    ("path", "string"),
    ("signal", "string"),
    ("verdict", "string"),
    ("d2", "float64"),
    ("d2_uncertainty", "float64"),
    ("embedding_dimension", "int64"),
    ("saturated", "bool"),
    ("scaling_region_low", "float64"),
    ("scaling_region_high", "float64"),
    ("delay_samples", "int64"),
    ("delay_seconds", "float64"),
    ("delay_method", "string"),
    ("n_samples", "int64"),
    ("sampling_rate_hz", "float64"),
    ("theiler", "int64"),
    ("surrogates_n", "int64"),
    ("surrogates_rejected_linear_null", "bool"),
    ("surrogates_p_value", "float64"),
    ("line_spectrum", "bool"),
    ("lyapunov", "float64"),
    ("lyapunov_uncertainty", "float64"),
    ("lyapunov_unit", "string"),
    ("reasons", "string"),
    ("warnings", "string"),
    ("n_warnings", "int64"),
    ("summary_json", "string"),
    ("report", "string"),
    ("error", "string"),
    ("error_type", "string"),
    ("seconds", "float64"),
)


@dataclass(frozen=True)
class BatchSettings:
    """How every file is read and analysed (the options of ``analyse-file``)."""

    preset: str | None = None
    max_dim: int = 10
    column: str | None = None  # a name, an index, or "all" (one row per signal)
    rate: float | None = None
    despike: bool = False
    seed: int = 0
    plots: bool = True  # PNG panels in the --reports folders

    def __post_init__(self) -> None:
        from chaosmeas.presets import PRESET_NAMES

        if self.preset is not None and self.preset not in PRESET_NAMES:
            raise InputError(f"--preset {self.preset}: choose one of {', '.join(PRESET_NAMES)}")
        if self.max_dim < 1:
            raise InputError(f"--max-dim must be >= 1, got {self.max_dim}")
        if self.rate is not None and not self.rate > 0:
            raise InputError(f"--rate must be > 0 Hz, got {self.rate}")


def flatten_summary(summary: dict) -> dict:
    """The JSON contract (:func:`chaosmeas.analysis.report.summary_dict`) as one flat row."""
    d2 = summary.get("correlation_dimension") or {}
    delay = summary.get("delay") or {}
    surrogates = summary.get("surrogates") or {}
    lyapunov = summary.get("lyapunov") or {}
    region = d2.get("scaling_region") or (None, None)
    warnings = summary.get("warnings") or []
    return {
        "verdict": summary.get("verdict"),
        "d2": d2.get("value"),
        "d2_uncertainty": d2.get("uncertainty"),
        "embedding_dimension": d2.get("embedding_dimension"),
        "saturated": d2.get("saturated"),
        "scaling_region_low": region[0],
        "scaling_region_high": region[1],
        "delay_samples": delay.get("samples"),
        "delay_seconds": delay.get("seconds"),
        "delay_method": delay.get("method"),
        "n_samples": summary.get("n_samples"),
        "sampling_rate_hz": summary.get("sampling_rate_hz"),
        "theiler": (summary.get("correlation_sums") or {}).get("theiler"),
        "surrogates_n": surrogates.get("n"),
        "surrogates_rejected_linear_null": surrogates.get("rejected_linear_null"),
        "surrogates_p_value": surrogates.get("p_value"),
        "line_spectrum": (summary.get("spectrum") or {}).get("line_spectrum"),
        "lyapunov": lyapunov.get("value"),
        "lyapunov_uncertainty": lyapunov.get("uncertainty"),
        "lyapunov_unit": lyapunov.get("unit"),
        "reasons": "; ".join(summary.get("reasons") or []),
        "warnings": "; ".join(warnings),
        "n_warnings": len(warnings),
        "summary_json": json.dumps(summary, allow_nan=False),
    }


def _empty_row(path: str) -> dict:
    return {name: None for name, _ in COLUMNS} | {"path": path}


def analyse_one(path: str, settings: BatchSettings, report_dir: str | None = None) -> list[dict]:
    """Read and analyse one file: one row per analysed signal (one for most files);
    never raises (a failure is the row's ``error``)."""
    start = time.perf_counter()
    rows: list[dict] = []
    try:
        from chaosmeas.analysis import pipeline
        from chaosmeas.analysis.recording import ReadOptions, analyse_file, signal_folders
        from chaosmeas.analysis.report import write_report

        recording = analyse_file(
            path,
            columns=settings.column,
            options=ReadOptions(rate=settings.rate, despike=settings.despike),
            config=pipeline.AnalysisConfig(max_dim=settings.max_dim, seed=settings.seed),
            preset=settings.preset,
        )
        several = len(recording.results) > 1
        folders = signal_folders([r.signal for r in recording.results])
        for result, name in zip(recording.results, folders):
            row = _empty_row(str(path)) | {"signal": result.signal}
            if result.analysis is None:
                row.update(error=result.error, error_type="InputError")
            else:
                row.update(flatten_summary(result.summary()))
                if report_dir is not None:
                    folder = Path(report_dir) / name if several else Path(report_dir)
                    row["report"] = str(
                        write_report(result.analysis, result.series, folder, plots=settings.plots)
                    )
            rows.append(row)
    except Exception as exc:  # the contract: every file gets a row
        row = _empty_row(str(path))
        row["error"] = " ".join(str(exc).split()) or repr(exc)
        row["error_type"] = type(exc).__name__
        if os.environ.get("CHAOSMEAS_DEBUG"):
            row["error"] += "\n" + traceback.format_exc()
        rows = [row]
    seconds = (time.perf_counter() - start) / len(rows)
    for row in rows:
        row["seconds"] = seconds
    return rows


def report_folders(paths: list[str], reports: str | os.PathLike) -> list[str]:
    """One report folder per file, named after the file (numbered when names repeat)."""
    seen: dict[str, int] = {}
    folders = []
    for path in paths:
        stem = Path(path).stem or "recording"
        seen[stem] = seen.get(stem, 0) + 1
        name = stem if seen[stem] == 1 else f"{stem}-{seen[stem]}"
        folders.append(str(Path(reports) / name))
    return folders


def _schema():
    import pyarrow as pa

    types = {
        "string": pa.string(),
        "float64": pa.float64(),
        "int64": pa.int64(),
        "bool": pa.bool_(),
    }
    return pa.schema([(name, types[kind]) for name, kind in COLUMNS])


def rows_table(rows: list[dict]):
    """The rows as a pyarrow Table with the fixed schema (all-null columns keep types)."""
    import pyarrow as pa

    return pa.Table.from_pylist(rows, schema=_schema())


def analyse_batch(
    paths,
    client,
    settings: BatchSettings | None = None,
    *,
    out: str | os.PathLike | None = None,
    reports: str | os.PathLike | None = None,
    progress: bool = True,
):
    """Analyse every file on the Dask ``client``; a DataFrame with one row per path (per
    signal with ``column="all"``), in the order given. ``out`` (Parquet) is written
    atomically when all rows are in."""
    from distributed import as_completed

    from chaosmeas.scale.progress import progress_bar

    settings = settings or BatchSettings()
    paths = [str(p) for p in paths]
    if not paths:
        raise InputError("no files to analyse: give one or more PATHS")
    folders = report_folders(paths, reports) if reports is not None else [None] * len(paths)
    token = uuid.uuid4().hex[:8]
    futures = [
        client.submit(analyse_one, p, settings, f, key=f"analyse-file-{token}-{i}")
        for i, (p, f) in enumerate(zip(paths, folders))
    ]
    # one bar rule for every command: drawn on a terminal, silent in a log or a pipe
    bar = progress_bar(len(futures), "analyse-batch", "file", enabled=progress)
    for _ in as_completed(futures):
        bar.update(1)
    bar.close()
    rows = []
    for path, future in zip(paths, futures):
        try:
            rows.extend(future.result())
        except Exception as exc:  # a worker that died on this file
            row = _empty_row(path)
            row["error"] = f"the worker running this file died ({exc}); try it alone"
            row["error_type"] = type(exc).__name__
            rows.append(row)
    table = rows_table(rows)
    if out is not None:
        _write_table(Path(out), table)
    return table.to_pandas()


def _write_table(path: Path, table) -> None:
    import pyarrow.parquet as pq

    from chaosmeas._files import atomic_open

    if path.is_dir():
        raise InputError(f"--out {path} is a folder; give a file name such as results.parquet")
    with atomic_open(path, "wb", what="--out") as stream:
        pq.write_table(table, stream)
