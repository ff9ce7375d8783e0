"""lambda1 of model A from the paper's breakaway map (eq. 19).

Popp & Stelter (1990, section 4) reduce model A with friction law I to a map of the
breakaway phase: after every stick the state is fixed by the forcing phase alone, so the
largest Lyapunov exponent is the time average of log |d phi_{n+1} / d phi_n|
(:func:`chaosmeas.sim.breakaway_map.eq19_exponent`). :func:`eq19_spectrum` puts that
number into the same :class:`~chaosmeas.sim.lyapunov.LyapunovSpectrum` as the saltation
method (blocks, uncertainty and verdict by :func:`~chaosmeas.sim.lyapunov.uncertainty_of`
and :func:`~chaosmeas.sim.lyapunov.classify`), so ``chaosmeas lyapunov --method eq19``
reports it the same way.
"""

from __future__ import annotations

import math

import numpy as np

from chaosmeas.sim.breakaway_map import eq19_exponent
from chaosmeas.sim.lyapunov import LyapunovSpectrum, classify, uncertainty_of
from chaosmeas.sim.models.paper import StickSlipModel

__all__ = ["eq19_spectrum"]


def eq19_spectrum(
    model: StickSlipModel, periods: float, transient: float, n_blocks: int
) -> LyapunovSpectrum:
    """:class:`LyapunovSpectrum` from eq. (19): ``transient`` and ``periods`` forcing
    periods, ``n_blocks`` blocks of map iterates for the uncertainty, the same verdict rule
    as the saltation method."""
    period = 2.0 * math.pi / model.eta
    # one breakaway per cycle; a cycle lasts at least pi, so this covers the periods asked
    n_iter = max(n_blocks * 4, math.ceil(periods * period / math.pi))
    n_warm = math.ceil(transient * period / math.pi)
    result = eq19_exponent(model, n_iterations=n_iter, transient_iterations=n_warm)
    times = result.times - result.times[0]
    keep = times <= periods * period
    times = times[keep]
    logs = np.cumsum(np.concatenate([[0.0], result.log_slopes]))[: times.size]
    edges = np.searchsorted(times, np.linspace(0.0, times[-1], n_blocks + 1))
    edges = np.clip(edges, 0, times.size - 1)
    blocks = np.diff(logs[edges]) / np.diff(times[edges])
    lambda1 = float(logs[-1] / times[-1])
    uncertainty = uncertainty_of(blocks, times[-1])
    stride = max(1, times.size // 2000)
    return LyapunovSpectrum(
        exponents=(lambda1, -math.inf),
        lambda1=lambda1,
        uncertainty=uncertainty,
        classification=classify(lambda1, uncertainty),
        running=np.column_stack([times[1::stride], logs[1::stride] / times[1::stride]]),
        block_estimates=blocks,
        n_periods=round(periods),
        transient=transient * period,
        notes=(
            "eq. (19) map of Popp & Stelter (1990): forcing neglected during slip",
            "exponent 2 minus infinity (null in JSON): the stick collapses the velocity",
        ),
        method="eq19",
        duration=float(times[-1]),
    )
