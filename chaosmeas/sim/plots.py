"""The plots a physicist expects of a stick-slip run (Popp & Stelter 1990, figures 3-13).

Time history, phase plane with the stick line x2 = v0/omega0 (figures 3, 4, 8), Poincare
section (figure 9) and bifurcation diagram (figures 8, 11). Every function returns a
:class:`matplotlib.figure.Figure` built without pyplot (no global state, no window, the
Agg canvas), so callers save it with ``fig.savefig(path)``.

Axes carry the paper's symbols and units: time is the non-dimensional tau = omega0 t
(omega2 t for model B), equal to seconds for the paper's omega0 = 1 rad/s; displacements in
m and velocities in m/s in that same convention (the paper's x2(0) = 1.0 m/s).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

_STATE_LABELS = {
    "x1": r"$x_1$ / m",
    "x2": r"$x_2$ / m s$^{-1}$",
    "x3": r"$x_3$ / m",
    "x4": r"$x_4$ / m s$^{-1}$",
}

PARAMETER_LABELS = {
    "eta": r"$\eta = \Omega/\omega_0$",
    "u0": r"$u_0$ / m",
    "D": r"$D$",
    "kappa": r"$\kappa = c_1/c_2$",
    "gamma": r"$\gamma = m_1/m_2$",
    "delta": r"$\delta = d_1/d_2$",
    "v0": r"$v_0$ / m s$^{-1}$",
    "FN_over_c": r"$F_N/c$ / m",
    "FN1_over_c2": r"$F_{N1}/c_2$ / m",
    "FN2_over_c2": r"$F_{N2}/c_2$ / m",
    "omega0": r"$\omega_0$ / rad s$^{-1}$",
    "omega2": r"$\omega_2$ / rad s$^{-1}$",
    "mu0": r"$\mu_0$",
    "mu": r"$\mu$",
    "mu1": r"$\mu_1$",
    "lambda": r"$\lambda$ / s m$^{-1}$",
    "alpha": r"$\alpha$ / s$^2$ m$^{-2}$",
    "ratio": r"damping ratio $\zeta$",
}

TIME_LABEL = r"$\tau = \omega_0 t$ (dimensionless)"
"""The time axis of the paper's models: tau is a phase, it has no unit (a model's own
label, e.g. tau = omega2 t for model B or t / s for the structures, is passed in)."""


def state_label(name: str) -> str:
    """Axis label of a state variable (the paper's symbol and unit)."""
    return _STATE_LABELS.get(name, name)


def parameter_label(name: str) -> str:
    """Axis label of a scene parameter, bare (``eta``) or dotted (``excitation.eta``)."""
    key = name.rsplit(".", 1)[-1]
    return PARAMETER_LABELS.get(key, key)


def _masses(state_names: Sequence[str]) -> list[tuple[int, int]]:
    """(displacement, velocity) column pairs, one per mass: (x1, x2), (x3, x4)."""
    return [(i, i + 1) for i in range(0, len(state_names), 2)]


def _draw_time_history(fig, t, y, state_names, *, title=None, measured=None, time_label=None):
    y = np.asarray(y)
    names = list(state_names)
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, column, name in zip(axes, range(len(names)), names):
        ax.plot(t, y[:, column], lw=0.8, color="C0", label="simulated")
        ax.set_ylabel(state_label(name))
        if measured is not None and measured[2] == name:
            ax.plot(measured[0], measured[1], ".", ms=1.5, color="C3", label="measured")
            ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel(time_label or TIME_LABEL)
    if title:
        fig.suptitle(title)


def plot_phase_plane(
    y: np.ndarray,
    state_names: Sequence[str],
    stick_velocity: float,
    *,
    title: str | None = None,
) -> Figure:
    """Displacement against velocity per mass with the stick line x2 = v0/omega0 (fig. 4).

    ``stick_velocity`` is v0/omega0 (v0/omega2 for model B), the velocity at v_r = 0.
    Every stick phase runs along the stick line; for model A the whole orbit lies below it
    (the paper's "bounded by the line x' = v0/omega0").
    """
    fig = Figure(figsize=(5.0 * len(state_names) / 2, 4.4), layout="constrained")
    _draw_phase_plane(fig, y, state_names, stick_velocity, title=title)
    return fig


def _draw_phase_plane(fig, y, state_names, stick_velocity, *, title=None):
    y = np.asarray(y)
    pairs = _masses(state_names)
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    for ax, (q, p) in zip(axes, pairs):
        ax.plot(y[:, q], y[:, p], lw=0.7, color="C0")
        ax.axhline(
            stick_velocity,
            color="C3",
            ls="--",
            lw=1.0,
            label=r"stick line $v_r = 0$",
        )
        ax.set_xlabel(state_label(state_names[q]))
        ax.set_ylabel(state_label(state_names[p]))
        if len(pairs) > 1:
            ax.set_title(f"mass {q // 2 + 1}")
        ax.legend(loc="lower right", fontsize="small")
    if title:
        fig.suptitle(title)


def plot_poincare_section(
    section_y: np.ndarray,
    state_names: Sequence[str],
    *,
    title: str | None = None,
    section: str = "",
) -> Figure:
    """Section points (x1, x2) per mass as small dots (figure 9's Poincare sections).

    ``section`` describes where it was taken, e.g. ``"eta tau = pi/4"`` or ``"stick->slip
    of mass 2"``, and is printed on the axes.
    """
    fig = Figure(figsize=(5.0 * len(state_names) / 2, 4.4), layout="constrained")
    _draw_poincare_section(fig, section_y, state_names, title=title, section=section)
    return fig


def _draw_poincare_section(fig, section_y, state_names, *, title=None, section=""):
    points = np.asarray(section_y).reshape(-1, len(state_names))
    pairs = _masses(state_names)
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    for ax, (q, p) in zip(axes, pairs):
        ax.plot(points[:, q], points[:, p], ".", ms=2.0, color="k")
        ax.set_xlabel(state_label(state_names[q]))
        ax.set_ylabel(state_label(state_names[p]))
        if len(pairs) > 1:
            ax.set_title(f"mass {q // 2 + 1}")
    heading = f"Poincaré section: {section}" if section else "Poincaré section"
    fig.suptitle(f"{title}\n{heading}" if title else heading, fontsize="medium")


def plot_bifurcation(
    param: np.ndarray,
    points: np.ndarray,
    state_names: Sequence[str],
    param_name: str,
    *,
    title: str | None = None,
    lambda1: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> Figure:
    """Section displacements against the swept parameter, one small dot per point.

    ``param`` holds the parameter value of each row of ``points`` (shape (N, n_state)),
    as in the bifurcation CSV. One panel per mass (x1, and x3 for model B: figure 11).
    ``lambda1`` = (values, lambda1, uncertainty) adds lambda1 against the parameter
    underneath, the standard figure of the non-smooth literature (e.g. Leine & Nijmeijer
    2004).
    """
    param = np.asarray(param, dtype=float)
    points = np.asarray(points, dtype=float).reshape(param.size, len(state_names))
    pairs = _masses(state_names)
    rows = len(pairs) + (lambda1 is not None)
    height = (3.4 if lambda1 is None else 2.8) * rows + 0.4
    fig = Figure(figsize=(8.0, height), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax, (q, _) in zip(axes, pairs):
        # rasterised: a sweep has 10^4-10^5 dots and a vector file of them is unusable
        ax.plot(param, points[:, q], ".", ms=1.0, color="k", alpha=0.6, rasterized=True)
        ax.set_ylabel(state_label(state_names[q]) + " (section)")
    if lambda1 is not None:
        values, lam, err = (np.asarray(a, dtype=float) for a in lambda1)
        ax = axes[-1]
        finite = np.isfinite(lam)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.errorbar(values[finite], lam[finite], yerr=err[finite], fmt=".-", ms=3, lw=0.8,
                    color="C3")  # fmt: skip
        ax.set_ylabel(r"$\lambda_1$ (per unit time)")
    axes[-1].set_xlabel(parameter_label(param_name))
    if title:
        fig.suptitle(title)
    return fig


def plot_run(
    t: np.ndarray,
    y: np.ndarray,
    state_names: Sequence[str],
    stick_velocity: float,
    *,
    section_y: np.ndarray | None = None,
    section: str = "",
    title: str | None = None,
    measured: tuple[np.ndarray, np.ndarray, str] | None = None,
    time_label: str | None = None,
) -> Figure:
    """One page of a run: time history on top, phase plane and Poincare section below.

    ``measured`` is (t, x, quantity) of a measurement chain's output, drawn as dots over
    the state it observes so drift, noise and quantisation are visible against the truth.
    ``time_label`` labels the time axis (default :data:`TIME_LABEL`).
    """
    fig = Figure(figsize=(10.0, 1.6 * len(state_names) + 4.6), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.6 * len(state_names), 4.4])
    _draw_time_history(top, t, y, state_names, measured=measured, time_label=time_label)
    has_section = section_y is not None and np.asarray(section_y).size > 0
    if has_section:
        left, right = bottom.subfigures(1, 2)
        _draw_phase_plane(left, y, state_names, stick_velocity)
        _draw_poincare_section(right, section_y, state_names, section=section)
    else:
        _draw_phase_plane(bottom, y, state_names, stick_velocity)
    if title:
        fig.suptitle(title)
    return fig
