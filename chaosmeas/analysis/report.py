"""What a physicist sees of an analysis: the summary lines, the JSON, and a one-page HTML
report built after figure 15 of Popp & Stelter (1990).

The page reads from the answer to the evidence: a verdict card (colour, one sentence why,
the three decisive numbers), the decisive panel (local slopes against r for every m:
section 5 of the paper), the panels of figure 15, then the details (reasons, warnings,
the numbers table, the verdict's evidence table when there is one, the file's instrument
metadata and the pictures behind D2, the Lyapunov exponent and the surrogate test). The
panels are drawn by :mod:`chaosmeas.analysis.figures`; every number is printed by
:mod:`chaosmeas.analysis.format`. The page is self-contained and works offline: images
inline as base64 PNG, no external CSS, no script.

Everything is written atomically: into a temporary sibling folder first, renamed onto
``out_dir`` only when complete, so an interrupted run never leaves a report that looks
finished.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from chaosmeas._files import atomic_write, default_folder_mode
from chaosmeas.analysis import figures
from chaosmeas.analysis.format import (
    duration,
    number,
    percent,
    prose,
    to_resolution,
    unit_label,
    with_uncertainty,
)
from chaosmeas.errors import InputError
from chaosmeas.io import Series

__all__ = [
    "PANELS",
    "card_html",
    "format_summary",
    "notebook_html",
    "numbers_table",
    "summary_dict",
    "surrogates_outcome",
    "write_json",
    "write_report",
]

PANELS = figures.PANELS
_MARKER = ".chaosmeas-report"  # identifies a folder this module may replace
# CSS pixels per inch: a panel is shown at the size matplotlib laid it out for (its tick
# labels at their design size in points), drawn at figures.DPI for sharp screens
_CSS_PX_PER_INCH = 96

COLOURS = {
    "regular": "#2e7d32",
    "chaotic": "#c62828",
    "noise": "#455a64",
    "undetermined": "#b26a00",
}


# ----------------------------------------------------------------------------------------
# JSON


def summary_dict(analysis, series: Series) -> dict:
    """The JSON contract of issue 3 (``analysis.to_dict()``) plus where the data came from.

    The reader's warnings (filled gaps, resampling, a cut-off file) come first in
    ``warnings``: they qualify every number after them.
    """
    data = analysis.to_dict()
    data["warnings"] = _unique([*series.warnings, *data.get("warnings", [])])
    metadata = series.metadata
    data["source"] = _jsonable(
        {
            "path": metadata.get("path"),
            "format": metadata.get("format"),
            "column": metadata.get("column"),
            "channel": metadata.get("channel"),
            "unit": series.unit,
            "rate_source": metadata.get("rate_source"),
            "encoding": metadata.get("encoding"),
            "file_metadata": metadata.get("file_metadata"),
            "detrended": "detrended" in metadata,
            "reader_warnings": list(series.warnings),
        }
    )
    return data


def write_json(data: dict, path: str | os.PathLike) -> Path:
    """Write ``data`` as JSON atomically (temporary file in the same folder + os.replace).

    Non-finite numbers are refused (``allow_nan=False``): the contract says every number
    is finite or null.
    """
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False)
    return atomic_write(path, text + "\n", what="--json")


# ----------------------------------------------------------------------------------------
# the report folder


def write_report(
    analysis, series: Series, out_dir: str | os.PathLike, *, plots: bool = True
) -> Path:
    """Write ``summary.json``, the panels as PNG and a self-contained ``report.html``
    (images embedded) into ``out_dir``, atomically.

    An existing ``out_dir`` is replaced only if it is empty or a previous chaosmeas report;
    any other folder is refused rather than overwritten. If anything fails on the way,
    ``out_dir`` is left exactly as it was and the temporary folder is removed.
    """
    out_dir = Path(out_dir)
    _check_replaceable(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(
            tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent)
        )
    except OSError as exc:
        raise InputError(
            f"cannot write --out {out_dir}: {exc.strerror or exc}; choose a writable folder"
        ) from exc
    os.chmod(staging, default_folder_mode())  # mkdtemp makes it private; a report is not
    try:
        summary = summary_dict(analysis, series)
        write_json(summary, staging / "summary.json")
        images: list[tuple[figures.Panel, bytes]] = []
        if plots:
            for panel, figure in figures.draw(analysis, series):
                images.append((panel, _save_figure(figure, staging / panel.name)))
        page = _html(analysis, series, summary, images)
        (staging / "report.html").write_text(page, encoding="utf-8")
        (staging / _MARKER).write_text("written by chaosmeas.analysis.report\n", encoding="utf-8")
        _swap_into_place(staging, out_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return out_dir


def _check_replaceable(out_dir: Path) -> None:
    if not out_dir.exists():
        return
    if not out_dir.is_dir():
        raise InputError(f"--out {out_dir} exists and is a file; choose a folder name")
    entries = list(out_dir.iterdir())
    if entries and not (out_dir / _MARKER).exists():
        raise InputError(
            f"--out {out_dir} is a folder that holds other files; choose a new or empty "
            "folder (only a previous chaosmeas report is replaced)"
        )


def _swap_into_place(staging: Path, out_dir: Path) -> None:
    """Rename the finished folder onto ``out_dir``; an old report is moved aside first
    (POSIX rename cannot replace a non-empty directory) and removed only afterwards."""
    old = None
    if out_dir.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".old", dir=out_dir.parent))
        os.replace(out_dir, old / out_dir.name)
    try:
        os.replace(staging, out_dir)
    except BaseException:
        if old is not None:
            os.replace(old / out_dir.name, out_dir)
            old.rmdir()
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def figure_png(figure) -> bytes:
    """The figure as PNG bytes at :data:`chaosmeas.analysis.figures.DPI`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=figures.DPI)
    return buffer.getvalue()


def _save_figure(figure, path: Path) -> bytes:
    png = figure_png(figure)
    path.write_bytes(png)
    return png


# ----------------------------------------------------------------------------------------
# sentences and numbers shared by the summary, the card and the table


def _unit_of(analysis, series: Series | None) -> str:
    unit = getattr(series, "unit", None) if series is not None else None
    return unit_label(unit if unit is not None else getattr(analysis, "unit", None))


def d2_text(analysis) -> str:
    """D2 as "1.08 ± 0.06", or why there is none."""
    d = analysis.dimension
    if d.value is None:
        return "no plateau of the local slopes"
    return with_uncertainty(d.value, d.uncertainty)


def region_text(analysis, series: Series | None) -> str | None:
    """The scaling region as "r 4.6 to 35.3 µm (a factor 7.7)"; None without one."""
    region = analysis.dimension.scaling_region
    if region is None:
        return None
    lo, hi = region
    return (
        f"r = {number(lo)} to {number(hi)} {_unit_of(analysis, series)} "
        f"(a factor {number(hi / lo, 2)})"
    )


def delay_text(analysis) -> str:
    """The delay in samples and in time when the rate is known: "8 samples = 8 ms"."""
    samples = int(analysis.delay.samples)
    text = f"{samples} sample{'s' if samples != 1 else ''}"
    if analysis.sampling_rate:
        text += f" = {duration(samples / analysis.sampling_rate)}"
    return text


def lines_text(analysis) -> str:
    """The line content: "99.95% of the power in 4 lines at 32, 63.2, 95.2, 127.2 Hz"."""
    spectrum = analysis.spectrum
    frequencies = np.asarray(spectrum.line_frequencies, dtype=float)
    unit = "Hz" if analysis.sampling_rate else "cycles/sample"
    if frequencies.size == 0:
        return "no narrow spectral line (a continuous spectrum)"
    resolution = float(getattr(spectrum, "resolution", float("nan")))
    shown = ", ".join(to_resolution(f, resolution) for f in sorted(frequencies[:10]))
    more = f" (the {10} strongest of {frequencies.size})" if frequencies.size > 10 else ""
    n = frequencies.size
    return (
        f"{percent(spectrum.line_fraction)} of the power in {n} line{'s' if n != 1 else ''} "
        f"at {shown} {unit}{more}"
    )


def surrogates_outcome(analysis) -> str:
    """The surrogate test in words; when it was not run, why not ("not run: not needed,
    because ...", after :func:`chaosmeas.analysis.verdict.needs_surrogates`)."""
    test = analysis.surrogates
    if test is not None:
        outcome = "rejected" if test.rejected else "not rejected"
        return (
            f"linear Gaussian null {outcome}: {test.statistic.replace('_', ' ')} of the data "
            f"{number(test.value)} against {number(float(np.min(test.surrogate_values)))} to "
            f"{number(float(np.max(test.surrogate_values)))} for {test.n} {test.kind} "
            f"surrogates (rank {test.rank}, p = {number(test.p_value, 2)})"
        )
    config = getattr(analysis, "config", None)
    if getattr(config, "surrogates", "auto") == "never":
        return "not run: switched off (surrogates = 'never')"
    if analysis.spectrum.is_line_spectrum:
        return (
            "not run: not needed, because the spectrum consists of lines (regular motion, "
            "whatever the test would say)"
        )
    growth = analysis.dimension.growth_per_dimension
    if analysis.dimension.value is None and growth is not None:
        return (
            f"not run: not needed, because the local slopes grow with m by {number(growth, 2)} "
            "per dimension on their own, as noise's do"
        )
    return "not run: not needed for this verdict"


def lyapunov_text(analysis) -> str:
    """λ1 ± uncertainty in its unit with the method, or why none is given."""
    estimate = getattr(analysis, "lyapunov", None)
    if estimate is None:
        return "not computed"
    if estimate.value is None:
        return "not given: the divergence curve has no linear stretch below saturation"
    text = with_uncertainty(estimate.value, estimate.uncertainty, estimate.unit)
    unc = estimate.uncertainty
    if unc is not None and abs(estimate.value) <= 2.0 * unc:
        text += ", consistent with zero"
    text += f" ({estimate.method}"
    if estimate.cross_check is not None:
        text += f"; Kantz {number(estimate.cross_check)} {estimate.unit}"
    text += ")"
    if not estimate.reliable:
        text += ", unreliable"
    return text


def why(analysis, series: Series | None = None) -> str:
    """One sentence: why this verdict."""
    label = analysis.verdict.label
    d = analysis.dimension
    if label == "regular" and analysis.spectrum.is_line_spectrum:
        return f"The spectrum consists of lines ({lines_text(analysis)}): periodic or " + (
            "quasi-periodic motion."
        )
    if label == "regular" and d.value is not None:
        return f"The local slopes form a plateau at D2 = {d2_text(analysis)}: a closed orbit."
    if label == "chaotic":
        return (
            f"The local slopes form a plateau at D2 = {d2_text(analysis)} over "
            f"{region_text(analysis, series)}, and the data are more predictable than "
            "linearly correlated noise: a chaotic attractor."
        )
    if label == "noise" and d.growth_per_dimension is not None:
        return (
            "The local slopes keep growing with the embedding dimension (by "
            f"{number(d.growth_per_dimension, 2)} per dimension) and form no plateau: noise."
        )
    reasons = analysis.verdict.reasons
    first = prose(reasons[0], _unit_of(analysis, series)) if reasons else "no evidence"
    return f"The evidence does not settle it: {first}."


def decisive_numbers(analysis, series: Series | None = None) -> list[tuple[str, str]]:
    """The three numbers of the verdict card: D2, the spectral lines, and the surrogate
    test (or the Lyapunov exponent when the surrogates were not needed)."""
    d = analysis.dimension
    d2 = d2_text(analysis)
    if d.value is not None:
        d2 += f", from m = {d.embedding_dimension}" if d.embedding_dimension else ""
        d2 += f"; {region_text(analysis, series)}"
    elif d.growth_per_dimension is not None:
        d2 += f"; slopes grow by {number(d.growth_per_dimension, 2)} per dimension"
    third: tuple[str, str]
    estimate = getattr(analysis, "lyapunov", None)
    if analysis.surrogates is None and estimate is not None and estimate.value is not None:
        third = ("largest Lyapunov exponent λ1", lyapunov_text(analysis))
    else:
        third = ("surrogate test", surrogates_outcome(analysis))
    return [
        ("correlation dimension D2", d2),
        ("power spectrum", lines_text(analysis)),
        third,
    ]


# ----------------------------------------------------------------------------------------
# the human summary


def format_summary(analysis, series: Series) -> str:
    """A few lines for the terminal: verdict, D2 ± uncertainty, delay, N, time taken."""
    name = Path(str(series.metadata.get("path", "series"))).name
    lines = [f"{name}: {analysis.verdict.label}"]
    d = analysis.dimension
    if d.value is not None:
        text = f"  D2 = {d2_text(analysis)}"
        if d.embedding_dimension is not None:
            text += f" from m = {d.embedding_dimension}"
        text += f" over {region_text(analysis, series)}, "
        lines.append(text + ("saturated" if d.saturated else "not saturated"))
    else:
        lines.append("  D2: no scaling region found")
    lines.append(f"  delay T = {delay_text(analysis)} ({analysis.delay.method})")
    text = f"  N = {analysis.n_samples} samples"
    if analysis.sampling_rate is not None:
        rate = analysis.sampling_rate
        text += f" at {rate:g} Hz ({duration(analysis.n_samples / rate)})"
    lines.append(text)
    lines.append(f"  spectrum: {lines_text(analysis)}")
    lines.append(f"  surrogates: {surrogates_outcome(analysis)}")
    lines.append(f"  largest Lyapunov exponent: {lyapunov_text(analysis)}")
    unit = _unit_of(analysis, series)
    for reason in analysis.verdict.reasons:
        lines.append(f"  - {prose(reason, unit)}")
    for warning in _unique([*series.warnings, *analysis.warnings]):
        lines.append(f"  warning: {prose(warning, unit)}")
    lines.append(f"  time taken {_total_time(analysis):.2f} s (the analysis, reading excluded)")
    return "\n".join(lines)


def _total_time(analysis) -> float:
    return float(sum(float(v) for v in analysis.timings.values()))


# ----------------------------------------------------------------------------------------
# HTML pieces


def numbers_table(analysis, series: Series | None = None) -> list[tuple[str, str]]:
    """(quantity, value with unit) rows of the numbers table."""
    d, cs = analysis.dimension, analysis.correlation
    rate = analysis.sampling_rate
    unit = _unit_of(analysis, series)
    rows: list[tuple[str, str]] = []
    if series is not None:
        metadata = series.metadata
        rows.append(("source", str(metadata.get("path", "in memory"))))
        if metadata.get("column") is not None:
            rows.append(("column", str(metadata["column"])))
        if metadata.get("channel") is not None:
            rows.append(("channel", str(metadata["channel"])))
    rows.append(("unit of the signal", unit))
    text = f"{analysis.n_samples}"
    if rate:
        text += f" ({duration(analysis.n_samples / rate)})"
    rows.append(("samples N", text))
    rate_text = "not stated (times in samples)" if rate is None else f"{rate:g} Hz"
    if series is not None and series.metadata.get("rate_source"):
        rate_text += f" (from the {series.metadata['rate_source']})"
    rows.append(("sampling rate", rate_text))
    d2 = d2_text(analysis)
    if d.embedding_dimension is not None:
        d2 += f", reached from m = {d.embedding_dimension}"
    rows.append(("correlation dimension D2", d2))
    rows.append(("scaling region", region_text(analysis, series) or "none found"))
    rows.append(("saturated with m", "yes" if d.saturated else "no"))
    if d.growth_per_dimension is not None:
        rows.append(("growth of the slopes", f"{number(d.growth_per_dimension, 2)} per dimension"))
    rows.append(("delay T", f"{delay_text(analysis)} ({analysis.delay.method.replace('_', ' ')})"))
    theiler = int(cs.theiler)
    text = f"{theiler} samples" + (f" = {duration(theiler / rate)}" if rate else "")
    rows.append(("Theiler window", text))
    text = f"{int(cs.n_vectors)} delay vectors, {cs.norm} norm, m = 1..{int(cs.dimensions[-1])}"
    if cs.method == "fixed_mass":
        text += (
            f"; up to {cs.n_reference} reference points per radius "
            f"(until {int(cs.support[-1].max())} pairs at most in m = {int(cs.dimensions[-1])})"
        )
        subset = cs.partners is not None and int(cs.partners.min()) < int(cs.n_vectors)
        if subset:
            r_subset = number(cs.radii[cs.partners < cs.n_vectors][0])
            text += (
                f", compared with every vector below r = {r_subset} {unit}, from there on "
                f"with a random subset of at least {int(cs.partners.min())} (m >= 2)"
            )
        else:
            text += ", compared with every vector"
    elif cs.n_reference is not None:
        text += (
            f"; exact up to r = {number(cs.subsample_radius)} {unit}, above from "
            f"{cs.n_reference} reference points"
        )
    rows.append(("correlation sums", text))
    rows.append(("spectral lines", lines_text(analysis)))
    rows.append(("spectral flatness", number(analysis.spectrum.flatness, 2)))
    rows.append(("largest Lyapunov exponent λ1", lyapunov_text(analysis)))
    rows.append(("surrogate test", surrogates_outcome(analysis)))
    kind = getattr(analysis, "kind", None)
    if kind is not None and hasattr(kind, "reason"):
        text = f"{kind.kind} ({kind.source}): {prose(kind.reason, unit)}"
        period = getattr(kind, "period", None)
        if period is not None:
            text += f"; the points repeat with period {period.p}"
        rows.append(("record kind", text))
    rows.extend(_record_rows(analysis, unit, rate))
    rows.extend(_cross_check_rows(analysis))
    rows.extend(_new_fields(analysis))
    rows.append(("time taken", f"{_total_time(analysis):.2f} s (the analysis)"))
    return rows


# the fields of Analysis the table above already shows; any other field (added by a later
# version of the pipeline: noise level, fixed-pairs statistics, effective rate) is shown
# as it is, so the report never hides a number the analysis computed
_SHOWN = {
    "n_samples", "sampling_rate", "config", "delay", "correlation", "dimension", "spectrum",
    "surrogates", "verdict", "warnings", "timings", "lyapunov", "kind", "takens", "entropy",
    "recurrence", "embedding", "stationarity", "parts", "noise", "signal_std",
    "stride", "noise_reduction",
}  # fmt: skip


def _record_rows(analysis, unit: str, rate: float | None) -> list[tuple[str, str]]:
    """Noise level, thinning, Cao's E2, stationarity and noise reduction, in words."""
    rows = []
    noise, std = getattr(analysis, "noise", None), getattr(analysis, "signal_std", None)
    if noise is not None:
        if noise.sigma is not None:
            text = f"{with_uncertainty(noise.sigma, noise.uncertainty, unit)}"
            if std:
                text += f" ({percent(noise.sigma / std)} of the signal's standard deviation)"
            rows.append(("noise level", text + "; the slopes grow with m below it"))
        elif noise.resolved is not None:
            rows.append((
                "noise level",
                f"below the smallest radius resolved, r = {number(noise.resolved)} {unit}",
            ))  # fmt: skip
    stride = int(getattr(analysis, "stride", 1) or 1)
    if stride > 1:
        text = f"one sample in {stride} (the record is oversampled for its delay)"
        if rate:
            text += f", an effective rate of {number(rate / stride)} Hz"
        rows.append(("delay vectors from", text))
    cao = getattr(analysis, "embedding", None)
    if cao is not None and getattr(cao, "e2_deviation", None) is not None:
        rows.append((
            "Cao's E1 / E2",
            f"embedding dimension {cao.embedding_dimension or 'not reached'}; max |1 - E2| = "
            f"{number(cao.e2_deviation, 2)} (near 0 for noise)",
        ))  # fmt: skip
    test = getattr(analysis, "stationarity", None)
    if test is not None and test.p_value is not None:
        state = "non-stationary" if test.flagged else "no sign of non-stationarity"
        rows.append((
            "stationarity",
            f"{state}: p = {number(test.p_value, 2)} over {test.n_segments} segments "
            "(cross-prediction errors, Schreiber 1997)",
        ))  # fmt: skip
    reduction = getattr(analysis, "noise_reduction", None)
    if reduction is not None:
        rows.append((
            "noise reduction",
            f"{reduction.method}: noise level {number(reduction.noise_before, 2)} before, "
            f"{number(reduction.noise_after, 2)} after; correction rms "
            f"{number(reduction.correction_rms)} {unit}",
        ))  # fmt: skip
    return rows


def _cross_check_rows(analysis) -> list[tuple[str, str]]:
    """Takens-Theiler D2, K2 and the RQA measures, beside the slope fit (issue 15)."""
    rows = []
    takens = getattr(analysis, "takens", None)
    if takens is not None and takens.value is not None:
        rows.append((
            "D2, Takens-Theiler (maximum likelihood)",
            with_uncertainty(takens.value, takens.uncertainty) + ", same scaling region",
        ))  # fmt: skip
    k2 = getattr(analysis, "entropy", None)
    if k2 is not None and k2.value is not None:
        rows.append(("K2 entropy", with_uncertainty(k2.value, k2.uncertainty, k2.unit)))
    rqa = getattr(analysis, "recurrence", None)
    if rqa is not None:
        rows.append((
            "recurrence quantification",
            f"DET {number(rqa.determinism, 2)}, LAM {number(rqa.laminarity, 2)}, mean diagonal "
            f"line {number(rqa.mean_diagonal_line, 2)} at {percent(rqa.recurrence_rate)} "
            "recurrence rate (the recurrence panel's window)",
        ))  # fmt: skip
    return rows


def _new_fields(analysis) -> list[tuple[str, str]]:
    if not dataclasses.is_dataclass(analysis):
        return []
    rows = []
    for field in dataclasses.fields(analysis):
        if field.name in _SHOWN:
            continue
        value = getattr(analysis, field.name, None)
        label = field.name.replace("_", " ")
        if dataclasses.is_dataclass(value):
            parts = [
                f"{f.name.replace('_', ' ')} {_plain(getattr(value, f.name))}"
                for f in dataclasses.fields(value)
                if _is_scalar(getattr(value, f.name))
            ]
            if parts:
                rows.append((label, "; ".join(parts)))
        elif _is_scalar(value):
            rows.append((label, _plain(value)))
    return rows


def _is_scalar(value) -> bool:
    return value is None or isinstance(value, (str, bool, int, float, np.integer, np.floating))


def _plain(value, unit: str | None = None) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return _not_onto_an_integer(float(value))
    return prose(str(value), unit)


def _not_onto_an_integer(value: float) -> str:
    """Three significant digits, more when three would round a value that is not an
    integer onto one (a line fraction 0.99957 is "0.9996", not "1")."""
    text = number(value)
    for digits in range(4, 10):
        if value == round(value) or float(text) != round(value):
            break
        text = number(value, digits)
    return text


def evidence_rows(analysis, series: Series | None = None) -> list[tuple[str, str, str, str, str]]:
    """(name, supports, strength, value, detail) of ``analysis.verdict.evidence``, when the
    verdict carries an evidence table; [] otherwise."""
    evidence = getattr(analysis.verdict, "evidence", None) or ()
    unit = _unit_of(analysis, series)
    return [
        tuple(_plain(getattr(item, key, None), unit) for key in
              ("name", "supports", "strength", "value", "detail"))
        for item in evidence
    ]  # fmt: skip


def _img(png: bytes, alt: str) -> str:
    width, height = _png_size(png)
    scale = _CSS_PX_PER_INCH / figures.DPI
    data = base64.b64encode(png).decode("ascii")
    return (
        f'<img alt="{html.escape(alt)}" width="{round(width * scale)}" '
        f'height="{round(height * scale)}" src="data:image/png;base64,{data}">'
    )


def _png_size(png: bytes) -> tuple[int, int]:
    # IHDR: width and height are the big-endian words at bytes 16-24 of every PNG
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


def _figure_html(panel: figures.Panel, png: bytes) -> str:
    e = html.escape
    return (
        f'<figure id="{e(panel.name.removesuffix(".png"))}">{_img(png, panel.caption)}'
        f"<figcaption>{e(panel.caption)}</figcaption></figure>"
    )


def card_html(analysis, series: Series | None = None) -> str:
    """The verdict card: the label in its colour, one sentence why, the decisive numbers."""
    e = html.escape
    label = analysis.verdict.label
    numbers = "".join(
        f"<div><dt>{e(name)}</dt><dd>{e(value)}</dd></div>"
        for name, value in decisive_numbers(analysis, series)
    )
    return (
        f'<section class="card" id="verdict" style="border-color:{COLOURS.get(label, "#444")}">'
        f'<p class="label" style="background:{COLOURS.get(label, "#444")}">{e(label)}</p>'
        f'<p class="why">{e(why(analysis, series))}</p><dl class="decisive">{numbers}</dl>'
        "</section>"
    )


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 1em auto;
       padding: 0 16px; color: #222; line-height: 1.4; }
h1 { font-size: 1.4em; margin: 0.3em 0; } h2 { margin-top: 1.6em; }
.card { border: 3px solid; border-radius: 8px; padding: 0.8em 1em; margin: 1em 0; }
.card .label { display: inline-block; color: #fff; font-size: 1.8em; font-weight: bold;
               margin: 0; padding: 0.1em 0.6em; border-radius: 6px; }
.card .why { font-size: 1.15em; margin: 0.6em 0; }
.decisive { display: grid; grid-template-columns: repeat(auto-fit, minmax(min(240px, 100%), 1fr));
            gap: 0.8em; margin: 0; }
.decisive dt { font-size: 0.85em; color: #555; } .decisive dd { margin: 0; font-weight: 600; }
.grid { display: grid; gap: 16px; align-items: start;
        grid-template-columns: repeat(auto-fill, minmax(min(576px, 100%), 1fr)); }
.single figure { margin-bottom: 1em; }
figure { margin: 0; } figcaption { font-size: 0.9em; color: #444; }
img { display: block; max-width: 100%; height: auto; }
table { border-collapse: collapse; max-width: 100%; }
th, td { text-align: left; padding: 0.25em 0.8em; border-bottom: 1px solid #ddd;
         vertical-align: top; overflow-wrap: anywhere; }
th { font-weight: 600; white-space: nowrap; }
"""


def notebook_html(analysis, series: Series | None = None) -> str:
    """The verdict card and the decisive panel as an HTML fragment (``_repr_html_`` of
    :class:`chaosmeas.analysis.Analysis` in Jupyter)."""
    parts = [f"<style>{_CSS_NOTEBOOK}</style>", card_html(analysis, series)]
    for panel, figure in figures.draw(analysis, series, ("decisive",)):
        parts.append(_figure_html(panel, figure_png(figure)))
    return '<div class="chaosmeas">' + "".join(parts) + "</div>"


_CSS_NOTEBOOK = (
    ".chaosmeas .card { border: 3px solid; border-radius: 8px; padding: 0.6em 1em; }"
    ".chaosmeas .label { display: inline-block; color: #fff; font-size: 1.5em; "
    "font-weight: bold; margin: 0; padding: 0.1em 0.5em; border-radius: 6px; }"
    ".chaosmeas dl { display: flex; flex-wrap: wrap; gap: 1.5em; }"
    ".chaosmeas dd { margin: 0; font-weight: 600; } .chaosmeas img { max-width: 100%; }"
)


def _table(rows, header=None, id_=None) -> str:
    e = html.escape
    head = ""
    if header:
        head = "<tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>"
    body = "".join(
        "<tr>" + f"<th>{e(row[0])}</th>" + "".join(f"<td>{e(c)}</td>" for c in row[1:]) + "</tr>"
        for row in rows
    )
    attribute = f' id="{id_}"' if id_ else ""
    return f"<table{attribute}>{head}{body}</table>"


def _list(items, unit: str) -> str:
    items = list(items)
    if not items:
        return "<p>none</p>"
    return "<ul>" + "".join(f"<li>{html.escape(prose(i, unit))}</li>" for i in items) + "</ul>"


def _html(analysis, series: Series, summary: dict, images) -> str:
    e = html.escape
    by_section: dict[str, list[str]] = {}
    for panel, png in images:
        by_section.setdefault(panel.section, []).append(_figure_html(panel, png))
    label = analysis.verdict.label
    name = Path(str(series.metadata.get("path", "series"))).name
    parts = [
        f"<h1>Regular, chaotic or noise? {e(name)}</h1>",
        card_html(analysis, series),
    ]
    if by_section.get("decisive"):
        parts.append("<h2>The decisive picture (section 5 of Popp &amp; Stelter 1990)</h2>")
        parts.append('<div class="single">' + "".join(by_section["decisive"]) + "</div>")
    if by_section.get("figure 15"):
        parts.append("<h2>The evidence of figure 15 (Popp &amp; Stelter 1990)</h2>")
        parts.append('<div class="grid">' + "".join(by_section["figure 15"]) + "</div>")
    parts.append("<h2>Details</h2>")
    unit = _unit_of(analysis, series)
    parts.append("<h3>Reasons</h3>" + _list(analysis.verdict.reasons, unit))
    parts.append("<h3>Warnings</h3>" + _list(summary.get("warnings", []), unit))
    parts.append("<h3>Numbers</h3>" + _table(numbers_table(analysis, series), id_="numbers"))
    evidence = evidence_rows(analysis, series)
    if evidence:
        header = ("evidence", "supports", "strength", "value", "detail")
        parts.append("<h3>Evidence table</h3>" + _table(evidence, header, id_="evidence"))
    file_metadata = series.metadata.get("file_metadata") or {}
    if file_metadata:
        rows = [(str(k), str(v)) for k, v in file_metadata.items()]
        parts.append("<h3>The file's metadata</h3>" + _table(rows, id_="metadata"))
    if by_section.get("details"):
        parts.append('<div class="grid">' + "".join(by_section["details"]) + "</div>")
    body = "\n".join(parts)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>chaosmeas: {e(label)} ({e(name)})</title>
<style>{_CSS}</style></head><body>
{body}
</body></html>
"""


# ----------------------------------------------------------------------------------------
# helpers


def _unique(items) -> list[str]:
    seen: dict[str, None] = {}
    for item in items:
        seen.setdefault(str(item), None)
    return list(seen)


def _jsonable(value):
    """numpy scalars and arrays to Python; non-finite floats to None (the contract)."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)
