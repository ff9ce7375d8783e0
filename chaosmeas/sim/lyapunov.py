"""Lyapunov spectrum of the non-smooth stick-slip models (Benettin et al. 1980, with
saltation matrices: Mueller 1995; Leine & Nijmeijer 2004).

The tangent matrix Q (orthonormal columns) is carried with the variational equations of
:mod:`chaosmeas.sim.variational` inside the engine's step loop (:mod:`chaosmeas.sim.tangent`):

* between events, dQ/dt = J(y(t)) Q with the same Dormand-Prince stages and the same
  step-size control as the state, so the tangent carries the engine's accuracy;
* at a transition Q <- S Q with the saltation matrix S at the located event time;
* then Q R = Q (modified Gram-Schmidt, twice) at every step and event, log R_ii
  accumulated per direction and read at uniform samples (16 per period).

Exponent i is sum(log R_ii) / T. A stick makes S singular; the Gram-Schmidt column that
collapses there (|R_ii| ~ round-off) is dropped and its exponent is reported as minus
infinity, not as a large negative float.

The forcing phase of model A is time, not a state variable: there is no trivial zero
exponent. An autonomous model (model B, the violin model) has one, along the flow: there
the first tangent column is held exactly on f(y) (invariant: S f- = f+), its exponent is
the trivial 0, and ``lambda1`` is the largest of the others (the exponents of the
Poincare map, per unit time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from chaosmeas.errors import InputError
from chaosmeas.sim.engine import IntegratorOptions
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.tangent import state_run, tangent_run

UNIT = "per unit nondimensional time"
# how many points of the running estimate to keep
N_RUNNING = 2000


@dataclass(frozen=True)
class LyapunovSpectrum:
    """Lyapunov exponents of a stick-slip run and the evidence for them.

    ``exponents`` in decreasing order, minus infinity for directions lost in a stick;
    autonomous models list the trivial 0 (flow direction) too. ``lambda1`` is the largest
    finite non-trivial exponent, ``uncertainty`` twice the standard error of its block
    estimates but at least the resolution 1/T of the run (see :func:`uncertainty_of`),
    ``classification`` "periodic" (lambda1 < -uncertainty), "chaotic"
    (lambda1 > +uncertainty) or "quasi-periodic" (|lambda1| <= uncertainty).
    ``running`` holds (t - t_start, running lambda1) rows for a convergence plot.
    """

    exponents: tuple[float, ...]
    lambda1: float
    uncertainty: float
    classification: str
    running: np.ndarray
    block_estimates: np.ndarray
    n_periods: int
    transient: float
    unit: str = UNIT
    notes: tuple[str, ...] = field(default_factory=tuple)
    method: str = "saltation"
    duration: float = 0.0
    final_t: float = math.nan
    final_y: np.ndarray | None = None

    def to_dict(self) -> dict:
        """JSON-safe summary: minus-infinite exponents become null (see ``notes``)."""
        return {
            "exponents": [_json_float(e) for e in self.exponents],
            "lambda1": _json_float(self.lambda1),
            "uncertainty": _json_float(self.uncertainty),
            "unit": self.unit,
            "classification": self.classification,
            "method": self.method,
            "n_periods": int(self.n_periods),
            "transient": float(self.transient),
            "duration": float(self.duration),
            "block_estimates": [_json_float(b) for b in self.block_estimates],
            "notes": list(self.notes),
        }


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def classify(lambda1: float, uncertainty: float) -> str:
    """periodic / quasi-periodic / chaotic from lambda1 and its error."""
    if lambda1 > uncertainty:
        return "chaotic"
    if lambda1 < -uncertainty:
        return "periodic"
    return "quasi-periodic"


def uncertainty_of(blocks: np.ndarray, duration: float) -> float:
    """Error of a finite-time exponent: twice the standard error of the block estimates,
    floored at 1/duration. The floor is the resolution of the run: the log of the tangent
    norm fluctuates by O(1) along any orbit without growing (a quasi-periodic torus drifts
    slowly, so its blocks can agree with each other far better than the total reflects),
    and an exponent worth less than one e-folding over the whole run is not resolved.
    Measured: model A at eta = 0.5 gave lambda1 = 9.4e-6 with a block error of 2.6e-6
    over T = 6283, i.e. 0.06 e-foldings; without the floor it would read "chaotic".
    """
    _, spread = block_statistics(blocks)
    return max(spread, 1.0 / float(duration))


def block_statistics(blocks: np.ndarray) -> tuple[float, float]:
    """Mean of block estimates and twice its standard error (n >= 2 blocks)."""
    blocks = np.asarray(blocks, dtype=np.float64)
    if blocks.size < 2:
        raise InputError("need at least 2 blocks to estimate an uncertainty")
    return float(blocks.mean()), float(2.0 * blocks.std(ddof=1) / math.sqrt(blocks.size))


# ---------------------------------------------------------------------------------------
# Python driver


def _period(model: StickSlipModel) -> float:
    """Forcing period 2 pi / eta; for autonomous models the natural period 2 pi."""
    return 2.0 * math.pi / model.eta if model.forced else 2.0 * math.pi


def lyapunov_spectrum(
    model: StickSlipModel,
    y0,
    *,
    periods: float,
    transient_periods: float,
    options: IntegratorOptions | None = None,
    n_blocks: int = 10,
    samples_per_period: int = 16,
    t0: float = 0.0,
    tangent_error: bool = False,
) -> LyapunovSpectrum:
    """Full Lyapunov spectrum of ``model`` from y0 (saltation-matrix Benettin method).

    ``periods`` and ``transient_periods`` count forcing periods 2 pi/eta (model A) or, for
    autonomous models, natural periods 2 pi of the model time. The trajectory after the
    transient is split into ``n_blocks`` equal blocks; the block estimates of lambda1
    give its uncertainty (twice the standard error) and the classification. ``t0`` is the
    start time (the forcing phase is eta t0). ``tangent_error``: the tangent columns
    enter the step-size control too (:func:`chaosmeas.sim.tangent.tangent_run`).
    """
    if not (periods > 0 and math.isfinite(periods)):
        raise InputError(f"periods = {periods!r}: give a positive number of periods")
    if not (transient_periods >= 0 and math.isfinite(transient_periods)):
        raise InputError(f"transient periods = {transient_periods!r}: must be >= 0")
    if n_blocks < 2:
        raise InputError(f"n_blocks = {n_blocks}: need at least 2 blocks for an uncertainty")
    period = _period(model)
    transient = transient_periods * period
    options = options or IntegratorOptions()
    y = np.asarray(y0, dtype=np.float64)
    t_start = float(t0)
    if transient > 0:
        # the engine's warm-up from the tangent driver (state_run): one kernel to compile
        warm = state_run(model, y, t_start + transient, t0=t_start, options=options)
        y, t_start = warm.final_y, warm.final_t
    duration = periods * period
    t_end = t_start + duration
    # the uniform samples of the engine's recorder, t_start + i / rate, after t_start
    rate = samples_per_period / period
    n_samples = math.floor(duration * rate * (1 + 1e-12)) + 1
    s_t = t_start + np.arange(1, n_samples + 1) / rate
    s_t = s_t[s_t <= t_end]
    if s_t.size < n_blocks + 1:
        raise InputError(
            f"periods = {periods!r}: too short for {n_blocks} blocks of the running "
            f"estimate ({samples_per_period} samples per period); raise periods"
        )
    autonomous = not model.forced
    run = tangent_run(
        model, y, t_end, s_t, t0=t_start, options=options, tangent_error=tangent_error
    )
    sums, k_out = run.log_r, run.n_directions
    elapsed = s_t - t_start
    total = elapsed[-1]
    k_final = int(k_out[-1])
    finite = sums[-1, :k_final] / total
    exponents = list(finite) + [-math.inf] * (model.n_state - k_final)
    notes = []
    if k_final < model.n_state:
        notes.append(
            f"{model.n_state - k_final} exponent(s) minus infinity (null in JSON): a stick "
            "collapses the velocity direction onto the constraint (singular saltation matrix)"
        )
    first = 1 if autonomous else 0
    if autonomous:
        notes.append(
            "autonomous model: exponent 0 along the flow is trivial and excluded from lambda1"
        )
    if k_final <= first:
        lambda1 = -math.inf
        blocks = np.full(n_blocks, -math.inf)
        uncertainty = 0.0
        classification = "periodic"
        running = np.column_stack([elapsed, np.full(elapsed.size, -math.inf)])
        notes.append("every direction collapsed: the motion is attracted in finite time")
    else:
        # the column for lambda1 may have been renumbered by a collapse early on; the
        # running estimate and the blocks use the final numbering (exact after the last
        # collapse, which for the paper's models happens at the first stick)
        last_change = (
            int(np.flatnonzero(k_out != k_final)[-1]) + 1 if np.any(k_out != k_final) else 0
        )
        col = sums[:, first]
        edges = np.linspace(elapsed[last_change], total, n_blocks + 1)
        idx = np.searchsorted(elapsed, edges)
        idx = np.clip(idx, last_change, elapsed.size - 1)
        blocks = np.diff(col[idx]) / np.diff(elapsed[idx])
        if not np.all(np.isfinite(blocks)) or np.any(np.diff(idx) == 0):
            raise InputError(
                "run too short for the requested blocks: raise periods or lower n_blocks"
            )
        lambda1 = float(finite[first])
        uncertainty = uncertainty_of(blocks, total)
        classification = classify(lambda1, uncertainty)
        stride = max(1, elapsed.size // N_RUNNING)
        running = np.column_stack([elapsed[::stride], col[::stride] / elapsed[::stride]])
    return LyapunovSpectrum(
        exponents=tuple(float(e) for e in exponents),
        lambda1=lambda1,
        uncertainty=float(uncertainty),
        classification=classification,
        running=running,
        block_estimates=np.asarray(blocks),
        n_periods=round(periods),
        transient=float(transient),
        notes=tuple(notes),
        duration=float(total),
        final_t=float(run.final_t),
        final_y=run.final_y.copy(),
    )


__all__ = [
    "UNIT",
    "LyapunovSpectrum",
    "block_statistics",
    "classify",
    "lyapunov_spectrum",
    "uncertainty_of",
]
