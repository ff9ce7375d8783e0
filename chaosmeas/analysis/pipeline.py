"""The analysis pipeline, a straight line: series -> delay -> correlation sums -> dimension
-> spectrum and surrogates -> verdict (section 5 and fig. 15 of Popp & Stelter 1990).

Each stage is its own module with a small result; this one only wires them together,
validates the input once, times the stages and produces the JSON contract of issue 3.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from chaosmeas.analysis.correlation import (
    CorrelationSum,
    correlation_sum,
    default_radii,
    default_theiler,
)
from chaosmeas.analysis.delay import DelayEstimate, estimate_delay
from chaosmeas.analysis.dimension import DimensionEstimate, ScalingRegion, correlation_dimension
from chaosmeas.analysis.kind import RecordKind, detect_kind
from chaosmeas.analysis.lyapunov import LyapunovEstimate, largest_lyapunov
from chaosmeas.analysis.spectrum import Spectrum, power_spectrum
from chaosmeas.analysis.surrogates import SurrogateTest, surrogate_test
from chaosmeas.analysis.verdict import Verdict, VerdictRules, decide, needs_surrogates
from chaosmeas.errors import InputError

__all__ = ["Analysis", "AnalysisConfig", "analyse", "minimum_samples"]

# at least this many delay vectors outside the Theiler window: below, C(r) at m = M has
# too few pairs for any slope
MIN_VECTORS = 200
# exact pair counts reach at least the radius where C(r) at the top dimension is this large
EXACT_C_FLOOR = 0.01


@dataclass(frozen=True)
class AnalysisConfig:
    """Settings of :func:`analyse`; the defaults reproduce the reference values
    (Hénon 1.22, Lorenz 2.05).

    ``delay``/``theiler``: override the automatic choices (samples). ``n_radii`` log-spaced
    radii from the data's nearest-neighbour scale to its diameter. Pair counts are exact up
    to the radius where a pilot estimate of C at m = ``max_dim`` reaches
    ``region.max_correlation`` (the top of any admissible scaling region) and estimated
    from ``n_reference`` reference points above it; ``n_reference=None`` counts all pairs
    at all radii. ``surrogates``: "auto" runs the test only when it can change the verdict
    (:func:`chaosmeas.analysis.verdict.needs_surrogates`: no line spectrum, and a plateau that could
    be chaos or slopes still growing that could be linear noise), "always" or "never".
    The surrogate test uses at most ``surrogate_max_samples`` samples (the first ones) to
    bound its cost, the correlation sums at most ``max_correlation_samples``.
    """

    max_dim: int = 10
    delay: int | None = None
    theiler: int | None = None
    norm: str = "max"
    n_radii: int = 100
    n_surrogates: int = 19
    seed: int = 0
    surrogates: str = "auto"
    surrogate_statistic: str = "prediction_error"
    surrogate_max_samples: int = 32768
    # the knee of the measured work-precision curve (docs/accuracy_vs_time.md): above
    # ~10^4 samples the D2 error is bias-dominated (Hénon 0.008 at 10^4, 0.006 at 3*10^4;
    # Lorenz 0.022 and 0.024) while exact pair counting costs ~N^2
    max_correlation_samples: int = 20000
    n_reference: int | None = 300
    pilot_references: int = 200
    region: ScalingRegion = field(default_factory=ScalingRegion)
    rules: VerdictRules = field(default_factory=VerdictRules)
    lyapunov: bool = True
    lyapunov_max_samples: int = 20000
    # the record kind (chaosmeas.analysis.kind): "flow", "map", or None to detect it;
    # kind_source says who gave it ("given" by the user, "file" from a '# kind:' line)
    kind: str | None = None
    kind_source: str = "given"


@dataclass(frozen=True)
class Analysis:
    """Everything :func:`analyse` found, stage by stage; :meth:`to_dict` is the JSON."""

    n_samples: int
    sampling_rate: float | None
    config: AnalysisConfig
    delay: DelayEstimate
    correlation: CorrelationSum
    dimension: DimensionEstimate
    spectrum: Spectrum
    surrogates: SurrogateTest | None
    verdict: Verdict
    warnings: tuple[str, ...]
    timings: dict[str, float]
    lyapunov: LyapunovEstimate | None = None
    kind: RecordKind | None = None

    def _repr_html_(self) -> str:  # Jupyter: the verdict card and the decisive panel
        from chaosmeas.analysis.report import notebook_html

        return notebook_html(self)

    def to_dict(self) -> dict:
        """The JSON contract of issue 3 (keys and types), plus extras; every number is
        finite or None, so ``json.dumps(..., allow_nan=False)`` succeeds."""
        d, s, sp, cs = self.dimension, self.surrogates, self.spectrum, self.correlation
        rate = self.sampling_rate
        out = {
            "verdict": self.verdict.label,
            "correlation_dimension": {
                "value": d.value,
                "uncertainty": d.uncertainty,
                "embedding_dimension": d.embedding_dimension,
                "scaling_region": list(d.scaling_region) if d.scaling_region else None,
                "saturated": bool(d.saturated),
                "by_dimension": _floats(d.by_dimension),
                "by_dimension_uncertainty": _floats(d.by_dimension_uncertainty),
                "dimensions": [int(m) for m in d.dimensions],
                "growth_per_dimension": d.growth_per_dimension,
            },
            "delay": {
                "samples": int(self.delay.samples),
                "seconds": self.delay.samples / rate if rate else None,
                "method": self.delay.method,
                "reason": self.delay.reason,
                "acf_zero": self.delay.acf_zero,
                "mi_minimum": self.delay.mi_minimum,
            },
            "n_samples": int(self.n_samples),
            "sampling_rate_hz": rate,
            "surrogates": {
                "n": int(s.n) if s else 0,
                "statistic": s.statistic if s else self.config.surrogate_statistic,
                "rejected_linear_null": bool(s.rejected) if s else None,
                "kind": s.kind if s else None,
                "value": s.value if s else None,
                "surrogate_values": _floats(s.surrogate_values) if s else [],
                "rank": s.rank if s else None,
                "p_value": s.p_value if s else None,
                "significance": s.significance if s else None,
                "n_samples_used": s.n_samples_used if s else None,
            },
            "correlation_sums": {
                "theiler": int(cs.theiler),
                "norm": cs.norm,
                "n_radii": int(cs.radii.size),
                "n_vectors": int(cs.n_vectors),
                "r_min": float(cs.radii[0]),
                "r_max": float(cs.radii[-1]),
                "n_reference": cs.n_reference,
                "subsample_radius": cs.subsample_radius,
            },
            "spectrum": {
                "line_fraction": sp.line_fraction,
                "flatness": sp.flatness,
                "line_spectrum": bool(sp.is_line_spectrum),
                "line_frequencies": _floats(sp.line_frequencies[:10]),
                "frequency_unit": "Hz" if rate else "cycles/sample",
            },
            "lyapunov": _lyapunov_dict(self.lyapunov, rate),
            "kind": _kind_dict(self.kind),
            "period": getattr(self.verdict, "period", None),
            "evidence": [
                {key: getattr(e, key) for key in EVIDENCE_KEYS}
                for e in getattr(self.verdict, "evidence", ())
            ],
            "reasons": list(self.verdict.reasons),
            "warnings": list(self.warnings),
            "timings_s": {k: float(v) for k, v in self.timings.items()},
            "config": _config_dict(self.config),
        }
        return _finite(out)


def _lyapunov_dict(estimate: LyapunovEstimate | None, rate: float | None) -> dict:
    """The ``lyapunov`` entry: ``{"value", "uncertainty", "unit"}`` plus the evidence."""
    if estimate is None:
        return {"value": None, "uncertainty": None, "unit": "1/s" if rate else "1/sample"}
    return estimate.as_dict()


# the columns of the evidence table in the JSON (chaosmeas.analysis.verdict.Evidence)
EVIDENCE_KEYS = ("name", "supports", "strength", "value", "detail")


def _kind_dict(kind: RecordKind | None) -> dict | None:
    """The ``kind`` entry: flow or map, who said so, and why."""
    if kind is None:
        return None
    return {
        "kind": kind.kind,
        "source": kind.source,
        "lag_one_acf": kind.lag_one_acf,
        "period": asdict(kind.period) if kind.period is not None else None,
        "reason": kind.reason,
    }


def _floats(values) -> list:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def _finite(obj):
    """Replace NaN and infinities by None, recursively, and numpy scalars by Python ones."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _config_dict(config: AnalysisConfig) -> dict:
    return asdict(config)


def minimum_samples(max_dim: int, delay: int = 1, theiler: int | None = None) -> int:
    """Shortest record :func:`analyse` accepts for this embedding: (M-1)T + W + 200 vectors."""
    theiler = default_theiler(delay) if theiler is None else theiler
    return (max_dim - 1) * delay + theiler + 1 + MIN_VECTORS


def _validate(values, sampling_rate, config: AnalysisConfig) -> tuple[np.ndarray, float | None]:
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"the signal must be one-dimensional, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.count_nonzero(~np.isfinite(x)))
        raise InputError(
            f"the signal contains {bad} NaN or infinite samples; remove or interpolate them"
        )
    if int(config.max_dim) != config.max_dim or config.max_dim < 2:
        raise InputError(f"max_dim must be an integer >= 2, got {config.max_dim!r}")
    need = minimum_samples(config.max_dim, 1, config.theiler)
    if x.size < need:
        raise InputError(
            f"the signal has {x.size} samples; m up to {config.max_dim} needs at least {need} "
            f"(more with a delay above 1): use a longer record or a smaller --max-dim"
        )
    if np.ptp(x) == 0.0:
        raise InputError("the signal is constant: there is nothing to analyse")
    if sampling_rate is not None and not (math.isfinite(sampling_rate) and sampling_rate > 0):
        raise InputError(f"sampling rate must be a positive number, got {sampling_rate!r}")
    if config.surrogates not in ("auto", "always", "never"):
        raise InputError(
            f"surrogates must be 'auto', 'always' or 'never', got {config.surrogates!r}"
        )
    return x, None if sampling_rate is None else float(sampling_rate)


def analyse(
    values,
    sampling_rate: float | None = None,
    config: AnalysisConfig | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> Analysis:
    """Analyse one measured series: is it regular, chaotic or noise?

    ``progress``, if given, is called as ``progress(stage, fraction)`` with stages "delay",
    "correlation", "dimension", "lyapunov", "surrogates", "verdict" and fraction in
    [0, 1] of the whole analysis (the correlation sums dominate it). The record kind
    (``config.kind``, else :func:`chaosmeas.analysis.kind.detect_kind`) sets the delay of
    a map to one sample and how the verdict reads D2; every stage's result, the exponent
    included, is a row of the verdict's evidence table.
    """
    config = AnalysisConfig() if config is None else config
    x, rate = _validate(values, sampling_rate, config)
    report = progress or (lambda stage, fraction: None)
    timings: dict[str, float] = {}
    warnings: list[str] = []

    def tick(stage, start):
        timings[stage] = time.perf_counter() - start

    # 0. record kind: a map's or section's points are embedded with delay 1 (consecutive
    # points are one iteration apart; FIELD_NOTES: the MI minimum wrecks Henon)
    record_kind = detect_kind(x, config.kind, source=config.kind_source)

    # 1. delay
    start = time.perf_counter()
    report("delay", 0.0)
    user_delay = config.delay
    if user_delay is None and record_kind.kind == "map":
        user_delay = 1
    delay = estimate_delay(x, user_delay=user_delay)
    warnings.extend(delay.warnings)
    tau = int(delay.samples)
    theiler = default_theiler(tau) if config.theiler is None else int(config.theiler)
    need = minimum_samples(config.max_dim, tau, theiler)
    if x.size < need:
        raise InputError(
            f"the signal has {x.size} samples; with delay {tau}, Theiler window {theiler} and m "
            f"up to {config.max_dim} at least {need} are needed: use a longer record, a "
            "smaller --max-dim or a shorter --delay"
        )
    tick("delay", start)

    # 2.-3. embedding and correlation sums
    start = time.perf_counter()
    report("correlation", 0.02)
    # exact pair counting is O(N^2): a record longer than the cap contributes its first
    # max_correlation_samples samples (a contiguous stretch keeps the Theiler window and the
    # time order meaningful)
    record = x[: config.max_correlation_samples]
    if record.size < x.size:
        warnings.append(
            f"the correlation sums used the first {record.size} of {x.size} samples "
            "(exact pair counting costs N^2; --preset accurate uses them all)"
        )
    cs = _correlation_sums(
        record, tau, theiler, config, lambda f: report("correlation", 0.02 + 0.78 * f)
    )
    if cs.n_reference is not None:
        warnings.append(
            f"pair counts above r = {cs.subsample_radius:.4g} (above the scaling region) "
            f"are estimated from {cs.n_reference} random reference points; below they are "
            "exact, and only exact counts were searched for the scaling region"
        )
    tick("correlation", start)

    # 4. dimension
    start = time.perf_counter()
    report("dimension", 0.82)
    dimension = correlation_dimension(
        cs, region=config.region, n_samples=record.size,
        min_region_factor=config.rules.min_region_factor,
    )  # fmt: skip
    warnings.extend(dimension.warnings)
    tick("dimension", start)

    # spectrum (cheap: part of the evidence for "regular")
    start = time.perf_counter()
    spectrum = power_spectrum(x, rate)
    timings["spectrum"] = time.perf_counter() - start

    # 5a. largest Lyapunov exponent (Rosenstein 1993, Kantz 1994): evidence for the
    # verdict, in the embedding where the slopes saturated (the same m and T as D2); not
    # of points that repeat: their neighbours are the same orbit points (verdict.py)
    start = time.perf_counter()
    report("lyapunov", 0.84)
    lyapunov = None
    if config.lyapunov and record_kind.period is None:
        m_lyap = dimension.embedding_dimension or min(config.max_dim, 5)
        m_lyap = int(max(2, m_lyap))
        lyapunov = largest_lyapunov(
            record[: config.lyapunov_max_samples], dimension=m_lyap, delay=tau,
            sampling_rate=rate,
        )  # fmt: skip
        warnings.extend(f"Lyapunov exponent: {w}" for w in lyapunov.warnings)
    tick("lyapunov", start)

    # 5b. surrogates, when they can change the verdict
    start = time.perf_counter()
    report("surrogates", 0.9)
    run = config.surrogates == "always" or (
        config.surrogates == "auto"
        and needs_surrogates(
            dimension, spectrum, config.rules, lyapunov=lyapunov, period=record_kind.period
        )
    )
    test = None
    if run:
        segment = x[: config.surrogate_max_samples]
        if segment.size < x.size:
            warnings.append(f"the surrogate test used the first {segment.size} of {x.size} samples")
        d2 = dimension.value if dimension.value is not None else 2.0
        m_pred = int(min(config.max_dim, max(2, math.ceil(d2) + 1)))
        test = surrogate_test(
            segment,
            config.surrogate_statistic,
            n_surrogates=config.n_surrogates,
            seed=config.seed,
            delay=tau,
            dimension=m_pred,
        )
    tick("surrogates", start)

    # 5c. verdict
    start = time.perf_counter()
    report("verdict", 0.99)
    verdict = decide(
        dimension, test, spectrum, record.size, config.rules,
        lyapunov=lyapunov, kind=record_kind.kind, period=record_kind.period,
    )  # fmt: skip
    tick("verdict", start)
    report("verdict", 1.0)
    return Analysis(
        n_samples=int(x.size),
        sampling_rate=rate,
        config=config,
        delay=delay,
        correlation=cs,
        dimension=dimension,
        spectrum=spectrum,
        surrogates=test,
        verdict=verdict,
        warnings=tuple(warnings),
        timings=timings,
        lyapunov=lyapunov,
        kind=record_kind,
    )


def _correlation_sums(x, tau, theiler, config: AnalysisConfig, progress) -> CorrelationSum:
    """Exact counts up to just above the scaling region, reference-point estimates above.

    A pilot from ``pilot_references`` reference points (cost ~ pilot * N * M, small next to
    the all-pair sums) estimates C_m(r) at every radius and runs the scaling-region search
    on it. Exact counting then goes two slope windows of radii beyond the centre of the
    pilot region's top window, and at least to where C at the top dimension reaches
    ``EXACT_C_FLOOR`` (the scales where noise shows its growth with m), but never beyond
    C = ``region.max_correlation``, above which no region is searched. Cutting there saves
    most of the work, because the kernel drops a pair as soon as its distance exceeds
    the largest exact radius. :func:`correlation_dimension` searches only exact counts.
    """
    dims = range(1, config.max_dim + 1)
    radii = default_radii(
        x, config.n_radii, dimension=config.max_dim, delay=tau, theiler=theiler,
        norm=config.norm, seed=config.seed,
    )  # fmt: skip
    n_vectors = x.size - (config.max_dim - 1) * tau

    def exact(radii_used):
        return correlation_sum(
            x, dims, tau, radii=radii_used, theiler=theiler, norm=config.norm,
            seed=config.seed, progress=progress,
        )  # fmt: skip

    if config.n_reference is None or config.n_reference >= n_vectors:
        return exact(radii)
    pilot = correlation_sum(
        x, dims, tau, radii=radii, theiler=theiler, norm=config.norm,
        n_reference=min(config.pilot_references, n_vectors - 1),
        subsample_radius=radii[0] * 0.5, seed=config.seed,
    )  # fmt: skip
    top_c = pilot.C[-1]
    ceiling = np.nonzero(top_c >= config.region.max_correlation)[0]
    ceiling = int(ceiling[0]) if ceiling.size else radii.size - 1
    floor = np.nonzero(top_c >= EXACT_C_FLOOR)[0]
    cut = int(floor[0]) if floor.size else radii.size - 1
    # the pilot is all estimate: let the region search look at all of it
    guess = correlation_dimension(
        replace(pilot, n_reference=None, subsample_radius=None), region=config.region
    )
    if guess.scaling_region is not None:
        # the top window's centre, plus a window of radii: room for the pilot's scatter
        top_centre = int(np.searchsorted(radii, guess.scaling_region[1] * (1 - 1e-9)))
        cut = max(cut, top_centre + 2 * config.region.window)
    # one radius of margin above the ceiling: the pilot's C is an estimate
    cut = min(cut, ceiling + 1)
    if cut >= radii.size - 1:
        return exact(radii)
    return correlation_sum(
        x, dims, tau, radii=radii, theiler=theiler, norm=config.norm,
        n_reference=int(config.n_reference), subsample_radius=float(radii[cut]),
        seed=config.seed, progress=progress,
    )  # fmt: skip
