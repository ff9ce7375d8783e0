"""Named accuracy/time presets for the analysis and the simulator (issue 6).

Each preset is a point on a measured work-precision curve
(``benchmarks/work_precision_analysis.py`` and ``benchmarks/work_precision_sim.py``,
written up in ``docs/accuracy_vs_time.md``): ``default`` sits at the knee of the curve,
``fast`` and ``accurate`` on either side. The expected errors and costs quoted below are
the measured ones (CPU seconds on the benchmark machine; see the doc for the tables).

Analysis (``chaosmeas analyse-file --preset``), errors |D2 - reference| for the Hénon map
(1.22) and the Lorenz flow (2.05), mean of 2 seeds:

* ``fast``: at most 10^4 samples, 50 radii, fixed-mass correlation sums with 1000 pairs
  per radius (TISEAN d2's default) and at least 300 reference points, 19 surrogates; the
  rank test can only reach p = 0.05.
* ``default`` (= the pipeline's own defaults): every delay vector of the record is a
  partner (at large radii a random subset in m >= 2), reference points are added until
  5000 pairs per radius (at least 1000), 100 radii, 19 surrogates. Hénon, N = 2*10^4,
  four seeds: D2 within 0.005 of the all-pairs value (1000 pairs and 300 reference
  points: within 0.03).
* ``accurate``: exact all-pairs counts (O(N^2)) on the first 3*10^4 samples, 200 radii, 99
  surrogates (p down to 0.01): the oracle the fixed-mass sums are checked against.

Simulation (``chaosmeas simulate/bifurcation --preset``): the event-driven engine's error
in the Poincaré points of model A over 100 forcing periods (locked orbits eta = 1.5, 2.3;
not-locked eta = 2.1625 in brackets) and CPU time per 100 periods:

* ``fast``: rtol 1e-6 -- 3e-6..5e-6 (2e-4), ~0.004 s, 4x cheaper than default.
* ``default``: rtol 1e-10 (the engine's own default) -- 2e-10..4e-10 (3e-8), ~0.015 s.
  Tighter tolerances reach the reference's floor (~5e-11) at rtol 1e-11..1e-12.
* ``accurate``: rtol 1e-12 -- 3e-11..7e-11, at the floor (4e-10), ~0.04 s, 3x dearer.

In the chaotic model B (D = 0.04) no tolerance gives *the* trajectory: rtol 1e-6 / 1e-10 /
1e-12 follow the reference for 42 / 76 / 91 event-section crossings, then separate.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

from chaosmeas.errors import InputError

__all__ = [
    "ANALYSIS_PRESETS",
    "PRESET_NAMES",
    "SIMULATION_PRESETS",
    "Preset",
    "analysis_config",
    "help_text",
    "integrator_options",
]

PRESET_NAMES = ("fast", "default", "accurate")


@dataclass(frozen=True)
class Preset:
    """Named settings with the error and cost they were measured to give.

    ``settings`` are keyword values of :class:`~chaosmeas.analysis.AnalysisConfig` or
    :class:`~chaosmeas.sim.engine.IntegratorOptions`; ``max_samples`` (analysis only) caps
    the samples read from a file. ``expected`` is the one-line summary shown in ``--help``.
    """

    name: str
    settings: Mapping[str, Any]
    expected: str
    max_samples: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))


ANALYSIS_PRESETS: Mapping[str, Preset] = MappingProxyType(
    {
        "fast": Preset(
            "fast",
            {
                "n_radii": 50,
                "pairs_per_radius": 1000,
                "min_references": 300,
                "n_surrogates": 19,
                "max_correlation_samples": None,
            },
            "first 10^4 samples, 50 radii, 1000 pairs per radius (TISEAN d2's default), 19 "
            "surrogates: D2 within ~0.03",
            max_samples=10_000,
        ),
        "default": Preset(
            "default",
            {
                "n_radii": 100,
                "pairs_per_radius": 5000,
                "min_references": 1000,
                "n_surrogates": 19,
                "max_correlation_samples": None,
            },
            "the pipeline's defaults (every sample a partner, 5000 pairs per radius, 100 "
            "radii, 19 surrogates): D2 within ~0.01 of the all-pairs value",
            max_samples=None,
        ),
        "accurate": Preset(
            "accurate",
            {
                "n_radii": 200,
                "pairs_per_radius": None,
                "n_surrogates": 99,
                "max_correlation_samples": 30_000,
            },
            "exact all-pairs counts on the first 3*10^4 samples (O(N^2)), 200 radii, 99 "
            "surrogates: p down to 0.01, tens of CPU s",
            max_samples=None,
        ),
    }
)

SIMULATION_PRESETS: Mapping[str, Preset] = MappingProxyType(
    {
        "fast": Preset(
            "fast",
            {"rtol": 1e-6, "atol": 1e-8, "event_tol": 1e-10},
            "rtol 1e-6: section points within ~5e-6 (locked orbits), 4x faster than default",
        ),
        "default": Preset(
            "default",
            {"rtol": 1e-10, "atol": 1e-12, "event_tol": 1e-12},
            "rtol 1e-10: within ~4e-10, ~0.015 CPU s per 100 forcing periods",
        ),
        "accurate": Preset(
            "accurate",
            {"rtol": 1e-12, "atol": 1e-14, "event_tol": 1e-13},
            "rtol 1e-12: within ~7e-11 (the reference floor), 3x slower than default",
        ),
    }
)


def _lookup(presets: Mapping[str, Preset], name: str, what: str) -> Preset:
    try:
        return presets[name]
    except KeyError:
        raise InputError(
            f"unknown {what} preset {name!r}: choose one of {', '.join(presets)}"
        ) from None


def analysis_config(name: str, base=None):
    """``base`` (an :class:`~chaosmeas.analysis.AnalysisConfig`, default: a fresh one)
    with the named preset's settings applied."""
    from chaosmeas.analysis import AnalysisConfig

    preset = _lookup(ANALYSIS_PRESETS, name, "analysis")
    return replace(base if base is not None else AnalysisConfig(), **preset.settings)


def integrator_options(name: str, base=None):
    """``base`` (an :class:`~chaosmeas.sim.engine.IntegratorOptions`, default: a fresh one)
    with the named preset's tolerances applied; the guards of ``base`` are kept."""
    from chaosmeas.sim.engine import IntegratorOptions

    preset = _lookup(SIMULATION_PRESETS, name, "simulation")
    return replace(base if base is not None else IntegratorOptions(), **preset.settings)


def help_text(presets: Mapping[str, Preset]) -> str:
    """One line per preset for ``--help``."""
    return "; ".join(f"{p.name}: {p.expected}" for p in presets.values())
