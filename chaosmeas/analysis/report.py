"""The evidence behind a verdict: summary JSON, the panels of figure 15, a one-page HTML.

Figure 15 of Popp & Stelter (1990) shows, for a measured signal: (a) the phase plane,
(b) the frequency spectrum, (c) the autocorrelation function, (d) the first two
coordinates of the pseudo-state space z(t) vs z(t+T), (e) the correlation integrals
log C(r) vs log r for m = 1..M. The report draws those panels, plus the time history,
the local slopes d log C / d log r with the scaling region shaded, and D2 against m: the
plots a reader needs to judge whether the slope has a plateau or keeps growing with m.

Everything is written atomically: into a temporary sibling folder first, renamed onto
``out_dir`` only when complete, so an interrupted run never leaves a report that looks
finished. Matplotlib is used through its object API on the Agg canvas: no pyplot state,
no display needed.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from chaosmeas.errors import InputError
from chaosmeas.io import Series

# (file name, caption) of every panel, in the order of the report
PANELS = (
    ("time_history.png", "Time history z(t)"),
    ("phase_plane.png", "Phase plane: z against its derivative (fig. 15a)"),
    ("spectrum.png", "Power spectrum (fig. 15b)"),
    ("autocorrelation.png", "Autocorrelation with the chosen delay T (fig. 15c)"),
    ("pseudo_state.png", "Pseudo-state space z(t) vs z(t+T) (fig. 15d)"),
    ("correlation_integral.png", "Correlation integrals log C(r) vs log r, m = 1..M (fig. 15e)"),
    ("local_slopes.png", "Local slopes d log C / d log r, scaling region shaded"),
    ("dimension_vs_m.png", "Correlation exponent against embedding dimension m"),
)

_MARKER = ".chaosmeas-report"  # identifies a folder this module may replace
_PLOT_POINTS = 20_000  # the line plots show at most this many samples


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
    path = Path(path)
    if path.is_dir():
        raise InputError(f"--json {path} is a directory; give a file name such as result.json")
    parent = path.parent
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False)
    try:
        parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise InputError(
            f"cannot write --json {path}: {exc.strerror or exc}; choose a writable place"
        ) from exc
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text + "\n")
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


# ----------------------------------------------------------------------------------------
# the report folder


def write_report(
    analysis, series: Series, out_dir: str | os.PathLike, *, plots: bool = True
) -> Path:
    """Write ``summary.json``, the figure-15 panels as PNG and a self-contained
    ``report.html`` (images embedded) into ``out_dir``, atomically.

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
    os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes it private; a report is not
    try:
        summary = summary_dict(analysis, series)
        write_json(summary, staging / "summary.json")
        images: list[tuple[str, str, bytes]] = []
        if plots:
            for name, caption in PANELS:
                figure = _PANEL_FUNCTIONS[name](analysis, series)
                images.append((name, caption, _save_figure(figure, staging / name)))
        (staging / "report.html").write_text(_html(summary, images), encoding="utf-8")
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


def _save_figure(figure, path: Path) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=100)
    return path.read_bytes()


# ----------------------------------------------------------------------------------------
# the human summary


def format_summary(analysis, series: Series) -> str:
    """A few lines for the terminal: verdict, D2 +- uncertainty, delay, N, time taken."""
    data = analysis.to_dict()
    name = Path(str(series.metadata.get("path", "series"))).name
    lines = [f"{name}: {data['verdict']}"]
    dimension = data["correlation_dimension"]
    if dimension["value"] is not None:
        text = f"  D2 = {dimension['value']:.3g}"
        if dimension["uncertainty"] is not None:
            text += f" +- {dimension['uncertainty']:.2g}"
        details = []
        if dimension["embedding_dimension"] is not None:
            details.append(f"from m = {dimension['embedding_dimension']}")
        if dimension["scaling_region"] is not None:
            lo, hi = dimension["scaling_region"]
            details.append(f"r in [{lo:.3g}, {hi:.3g}]")
        details.append("saturated" if dimension["saturated"] else "not saturated")
        lines.append(text + f" ({', '.join(details)})")
    else:
        lines.append("  D2: no scaling region found")
    delay = data["delay"]
    text = f"  delay T = {delay['samples']} sample{'s' if delay['samples'] != 1 else ''}"
    if delay.get("seconds") is not None:
        text += f" = {_seconds(delay['seconds'])}"
    lines.append(f"{text} ({delay['method']})")
    text = f"  N = {data['n_samples']} samples"
    if data.get("sampling_rate_hz") is not None:
        rate = data["sampling_rate_hz"]
        text += f" at {rate:g} Hz ({_seconds(data['n_samples'] / rate)})"
    lines.append(text)
    surrogates = data.get("surrogates") or {}
    if surrogates.get("n"):
        outcome = {True: "linear null rejected", False: "linear null not rejected"}.get(
            surrogates.get("rejected_linear_null"), "not decided"
        )
        lines.append(f"  surrogates: {surrogates['n']} on {surrogates['statistic']}, {outcome}")
    lyapunov = data.get("lyapunov") or {}
    if lyapunov.get("value") is not None:
        text = f"  largest Lyapunov exponent {lyapunov['value']:.3g}"
        if lyapunov.get("uncertainty") is not None:
            text += f" +- {lyapunov['uncertainty']:.2g}"
        text += f" {lyapunov['unit']}"
        if not lyapunov.get("reliable", True):
            text += " (unreliable)"
        lines.append(text)
    elif "lyapunov" in data:
        lines.append("  largest Lyapunov exponent: no linear divergence region (not given)")
    for reason in data.get("reasons", []):
        lines.append(f"  - {reason}")
    for warning in _unique([*series.warnings, *data.get("warnings", [])]):
        lines.append(f"  warning: {warning}")
    total = sum(float(v) for v in data.get("timings_s", {}).values())
    lines.append(f"  time taken {total:.2f} s")
    return "\n".join(lines)


def _seconds(value: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
        if abs(value) >= scale or unit == "us":
            return f"{value / scale:.4g} {unit}"
    raise AssertionError  # pragma: no cover


# ----------------------------------------------------------------------------------------
# panels: each takes (analysis, series) and returns a matplotlib Figure


def _figure(width: float = 6.0, height: float = 4.0):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), layout="constrained")
    return figure, figure.add_subplot()


def _time_axis(series: Series) -> tuple[np.ndarray, str]:
    n = len(series)
    if series.time is not None:
        return series.time, "t [s]"
    if series.sampling_rate is not None:
        return np.arange(n) / series.sampling_rate, "t [s]"
    return np.arange(n, dtype=np.float64), "sample"


def _signal_label(series: Series) -> str:
    return f"z [{series.unit}]" if series.unit else "z"


def _plot_time_history(analysis, series: Series):
    figure, ax = _figure(8.0, 3.0)
    t, label = _time_axis(series)
    step = max(1, len(series) // _PLOT_POINTS)
    ax.plot(t[::step], series.values[::step], lw=0.6)
    ax.set(xlabel=label, ylabel=_signal_label(series))
    if step > 1:
        ax.set_title(f"every {step}th sample shown", fontsize=8)
    return figure


def _derivative(series: Series) -> tuple[np.ndarray, str]:
    # central differences: the phase plane of fig. 15a, from the sampled signal
    spacing = 1.0 / series.sampling_rate if series.sampling_rate else 1.0
    unit = "/s" if series.sampling_rate else "/sample"
    return np.gradient(series.values, spacing), f"dz/dt [{series.unit or 'z'}{unit}]"


def _plot_phase_plane(analysis, series: Series):
    figure, ax = _figure(5.0, 4.5)
    derivative, label = _derivative(series)
    step = max(1, len(series) // _PLOT_POINTS)
    ax.plot(series.values[::step], derivative[::step], lw=0.4)
    ax.set(xlabel=_signal_label(series), ylabel=label)
    return figure


def _spectrum(analysis, series: Series) -> tuple[np.ndarray, np.ndarray, str]:
    spectrum = getattr(analysis, "spectrum", None)
    frequencies = getattr(spectrum, "frequencies", None)
    power = getattr(spectrum, "power", None)
    if frequencies is not None and power is not None and len(frequencies) == len(power):
        frequencies, power = np.asarray(frequencies), np.asarray(power)
    else:
        from scipy.signal import welch

        fs = series.sampling_rate or 1.0
        frequencies, power = welch(series.values, fs=fs, nperseg=min(len(series), 4096))
    unit = "Hz" if series.sampling_rate else "1/sample"
    return frequencies, power, unit


def _plot_spectrum(analysis, series: Series):
    figure, ax = _figure()
    frequencies, power, unit = _spectrum(analysis, series)
    keep = (frequencies > 0) & (power > 0)
    ax.semilogy(frequencies[keep], power[keep], lw=0.7)
    ax.set(xlabel=f"f [{unit}]", ylabel="power spectral density")
    return figure


def _lag_scale(series: Series) -> tuple[float, str]:
    if series.sampling_rate:
        return 1.0 / series.sampling_rate, "lag [s]"
    return 1.0, "lag [samples]"


def _plot_autocorrelation(analysis, series: Series):
    figure, ax = _figure()
    delay = analysis.delay
    scale, label = _lag_scale(series)
    acf = np.asarray(delay.acf)
    lags = np.arange(acf.size) * scale
    ax.plot(lags, acf, lw=0.8)
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.axvline(delay.samples * scale, color="C3", lw=1.0, label=f"T = {delay.samples} samples")
    zero = getattr(delay, "acf_zero", None)
    if zero is not None and math.isfinite(zero) and abs(zero - delay.samples) > 0.5:
        ax.axvline(zero * scale, color="C2", lw=0.8, ls="--", label="first zero of the ACF")
    ax.set(xlabel=label, ylabel="autocorrelation")
    ax.legend(fontsize=8)
    return figure


def _plot_pseudo_state(analysis, series: Series):
    figure, ax = _figure(5.0, 4.5)
    delay = int(analysis.delay.samples)
    x = series.values
    step = max(1, (len(x) - delay) // _PLOT_POINTS)
    ax.plot(x[:-delay:step] if delay else x[::step], x[delay::step], ".", ms=1.0)
    ax.set(xlabel="z(t)", ylabel=f"z(t + T), T = {delay} samples")
    return figure


def _plot_correlation_integral(analysis, series: Series):
    figure, ax = _figure()
    correlation = analysis.correlation
    c = np.asarray(correlation.C)
    radii = np.asarray(correlation.radii)
    for m, row in zip(correlation.dimensions, c):
        keep = row > 0  # C(r) = 0 has no logarithm: those radii are not drawn
        ax.plot(np.log10(radii[keep]), np.log10(row[keep]), lw=0.8, label=f"m = {int(m)}")
    _shade_region(ax, analysis.dimension.scaling_region, np.log10)
    ax.set(xlabel="log10 r", ylabel="log10 C(r)")
    ax.legend(fontsize=6, ncols=2)
    return figure


def _shade_region(ax, region, transform) -> None:
    if region is not None:
        lo, hi = region
        ax.axvspan(transform(lo), transform(hi), color="C1", alpha=0.15, label="scaling region")


def _plot_local_slopes(analysis, series: Series):
    figure, ax = _figure()
    dimension = analysis.dimension
    log10_r = np.asarray(dimension.log_r) / np.log(10.0)  # dimension.py uses natural logs
    slopes = np.asarray(dimension.local_slopes)
    for m, row in zip(dimension.dimensions, slopes):
        ax.plot(log10_r, row, lw=0.8, label=f"m = {int(m)}")
    _shade_region(ax, dimension.scaling_region, np.log10)
    if dimension.value is not None:
        ax.axhline(dimension.value, color="k", lw=0.8, ls="--", label=f"D2 = {dimension.value:.3g}")
    ax.set(xlabel="log10 r", ylabel="d log C / d log r")
    if slopes.size:
        top = float(np.nanmax(slopes)) if np.isfinite(slopes).any() else 1.0
        ax.set_ylim(0.0, max(1.0, min(top, 2.0 * max(dimension.dimensions))) * 1.05)
    ax.legend(fontsize=6, ncols=2)
    return figure


def _plot_dimension_vs_m(analysis, series: Series):
    figure, ax = _figure(5.0, 4.0)
    dimension = analysis.dimension
    m = np.asarray(dimension.dimensions)
    values = np.asarray(dimension.by_dimension, dtype=np.float64)
    errors = np.asarray(dimension.by_dimension_uncertainty, dtype=np.float64)
    if values.size == m.size:
        ax.errorbar(m, values, yerr=errors if errors.size == m.size else None, fmt="o-", ms=4)
    ax.plot(m, m, color="0.6", lw=0.8, ls=":", label="noise: slope = m")
    if dimension.value is not None:
        ax.axhline(dimension.value, color="k", lw=0.8, ls="--", label=f"D2 = {dimension.value:.3g}")
    ax.set(xlabel="embedding dimension m", ylabel="correlation exponent")
    ax.legend(fontsize=8)
    return figure


_PANEL_FUNCTIONS = {
    "time_history.png": _plot_time_history,
    "phase_plane.png": _plot_phase_plane,
    "spectrum.png": _plot_spectrum,
    "autocorrelation.png": _plot_autocorrelation,
    "pseudo_state.png": _plot_pseudo_state,
    "correlation_integral.png": _plot_correlation_integral,
    "local_slopes.png": _plot_local_slopes,
    "dimension_vs_m.png": _plot_dimension_vs_m,
}


# ----------------------------------------------------------------------------------------
# HTML


def _html(summary: dict, images: list[tuple[str, str, bytes]]) -> str:
    e = html.escape
    dimension = summary["correlation_dimension"]
    delay = summary["delay"]
    surrogates = summary.get("surrogates") or {}
    d2 = "none found"
    if dimension["value"] is not None:
        d2 = f"{dimension['value']:.3g}"
        if dimension["uncertainty"] is not None:
            d2 += f" &plusmn; {dimension['uncertainty']:.2g}"
    rows = [
        ("source", e(str(summary["source"].get("path")))),
        ("samples", f"{summary['n_samples']}"),
        ("sampling rate", _rate(summary["sampling_rate_hz"])),
        ("correlation dimension D2", d2),
        ("embedding dimension", e(str(dimension["embedding_dimension"]))),
        ("scaling region r", e(_region(dimension["scaling_region"]))),
        ("saturated", "yes" if dimension["saturated"] else "no"),
        ("delay T", e(f"{delay['samples']} samples ({delay['method']})")),
        ("surrogates", e(f"{surrogates.get('n')} on {surrogates.get('statistic')}: "
                         f"linear null rejected = {surrogates.get('rejected_linear_null')}")),
        ("time taken", e(f"{sum(summary.get('timings_s', {}).values()):.2f} s")),
    ]  # fmt: skip
    table = "\n".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows)
    reasons = "".join(f"<li>{e(r)}</li>" for r in summary.get("reasons", [])) or "<li>none</li>"
    warnings = "".join(f"<li>{e(w)}</li>" for w in summary.get("warnings", [])) or "<li>none</li>"
    figures = "\n".join(
        f'<figure><img alt="{e(caption)}" src="data:image/png;base64,'
        f'{base64.b64encode(png).decode("ascii")}"><figcaption>{e(caption)}</figcaption></figure>'
        for _, caption, png in images
    )
    verdict = e(summary["verdict"])
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>chaosmeas: {verdict}</title>
<style>
body {{ font-family: sans-serif; max-width: 70em; margin: 2em auto; color: #222; }}
.verdict {{ font-size: 2em; font-weight: bold; }}
table {{ border-collapse: collapse; }} th, td {{ text-align: left; padding: 0.2em 1em; }}
figure {{ display: inline-block; margin: 0.5em; vertical-align: top; }}
img {{ max-width: 34em; }} figcaption {{ font-size: 0.85em; }}
</style></head><body>
<h1>Regular, chaotic or noise?</h1>
<p class="verdict">verdict: {verdict}</p>
<h2>Reasons</h2><ul>{reasons}</ul>
<h2>Warnings</h2><ul>{warnings}</ul>
<h2>Numbers</h2><table>{table}</table>
<h2>Evidence (after figure 15 of Popp &amp; Stelter 1990)</h2>
{figures}
</body></html>
"""


def _rate(rate) -> str:
    return "not stated" if rate is None else f"{rate:g} Hz"


def _region(region) -> str:
    if region is None:
        return "none"
    return f"{region[0]:.3g} to {region[1]:.3g}"


# ----------------------------------------------------------------------------------------
# helpers


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
