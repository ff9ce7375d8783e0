"""How a simulated run shows itself in Jupyter: a small summary table and a thumbnail.

:func:`trajectory_html` is the ``_repr_html_`` of :class:`chaosmeas.sim.engine.Trajectory`
(the engine calls it lazily, so matplotlib is imported only when a notebook displays a
run). The thumbnail is the time history of the first state and the phase plane of the
first two (figures 3, 4 and 8 of Popp & Stelter 1990). Time is the paper's non-dimensional
tau = omega0 t; displacements in m and velocities in m/s in the paper's convention
(omega0 = 1 rad/s), modal and other states in the model's units.
"""

from __future__ import annotations

import base64
import html
import io

import numpy as np

from chaosmeas.analysis.format import number

__all__ = ["THUMBNAIL_SIZE", "state_unit", "summary_rows", "thumbnail_png", "trajectory_html"]

THUMBNAIL_SIZE = (7.0, 2.4)  # inches, shown at 96 CSS px per inch
_DPI = 100
_POINTS = 20_000  # the thumbnail draws at most this many samples

_UNITS = {"x1": "m", "x2": "m/s", "x3": "m", "x4": "m/s"}


def state_unit(name: str) -> str:
    """The unit of a state variable: x1, x3 in m, x2, x4 in m/s (the paper's convention);
    any other state (modal coordinates) in "model units"."""
    return _UNITS.get(name, "model units")


def summary_rows(trajectory) -> list[tuple[str, str]]:
    """(quantity, value with unit) rows describing a run."""
    t = np.asarray(trajectory.t, dtype=float)
    y = np.asarray(trajectory.y, dtype=float)
    rows = []
    if t.size:
        rows.append(("time span", f"τ = {number(t[0])} to {number(t[-1])} (dimensionless, ω₀t)"))
    rows.append(("samples", f"{t.size} of {len(trajectory.state_names)} states"))
    steps = f"{int(trajectory.n_steps)} accepted, {int(trajectory.n_rejected)} rejected"
    rows.append(("integration steps", steps))
    rows.append(("events (stick, slip, reversal)", str(int(trajectory.n_events))))
    kind = str(getattr(trajectory, "section_kind", "") or "none")
    points = int(np.asarray(trajectory.section_t).size)
    if kind == "none":
        rows.append(("section points", "none recorded"))
    else:
        rows.append((f"{kind} section points", str(points)))
    if y.ndim == 2 and y.shape[0]:
        for k, name in enumerate(trajectory.state_names):
            column = y[:, k]
            rows.append(
                (f"{name} range", f"{number(column.min())} to {number(column.max())} "
                                  f"{state_unit(name)}")
            )  # fmt: skip
    message = getattr(trajectory, "message", "")
    if message:
        rows.append(("status", str(message)))
    return rows


def thumbnail_png(trajectory) -> bytes | None:
    """Time history of the first state and phase plane of the first two, as PNG; None
    when there is nothing to draw."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = np.asarray(trajectory.t, dtype=float)
    y = np.asarray(trajectory.y, dtype=float)
    if t.size < 2 or y.ndim != 2 or y.shape[1] < 1:
        return None
    names = trajectory.state_names
    step = max(1, t.size // _POINTS)
    figure = Figure(figsize=THUMBNAIL_SIZE, dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    history, plane = figure.subplots(1, 2, width_ratios=(1.6, 1.0))
    history.plot(t[::step], y[::step, 0], lw=0.6)
    history.set(xlabel="τ = ω₀t (dimensionless)", ylabel=f"{names[0]} [{state_unit(names[0])}]")
    if y.shape[1] >= 2:
        plane.plot(y[::step, 0], y[::step, 1], lw=0.4)
        plane.set(xlabel=f"{names[0]} [{state_unit(names[0])}]",
                  ylabel=f"{names[1]} [{state_unit(names[1])}]")  # fmt: skip
    else:
        plane.set_axis_off()
    for ax in (history, plane):
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=_DPI)
    return buffer.getvalue()


def trajectory_html(trajectory) -> str:
    """The summary table and the thumbnail as an HTML fragment (``_repr_html_``)."""
    e = html.escape
    table = "".join(
        f"<tr><th style='text-align:left'>{e(name)}</th><td style='text-align:left'>{e(value)}"
        "</td></tr>"
        for name, value in summary_rows(trajectory)
    )
    parts = [f'<table class="chaosmeas-trajectory">{table}</table>']
    png = thumbnail_png(trajectory)
    if png is not None:
        width, height = (round(side * 96) for side in THUMBNAIL_SIZE)
        data = base64.b64encode(png).decode("ascii")
        parts.append(
            f'<img alt="time history and phase plane" width="{width}" height="{height}" '
            f'style="max-width:100%;height:auto" src="data:image/png;base64,{data}">'
        )
    return '<div class="chaosmeas">' + "".join(parts) + "</div>"
