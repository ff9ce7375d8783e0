"""The verdict: regular, chaotic, noise or undetermined, with the reasons in sentences.

Order of the evidence, after section 5 of Popp & Stelter (1990) and Theiler et al. (1992):

1. The paper's criterion. Local slopes that keep growing with the embedding dimension m
   mean noise (C(r) ~ r^m); a plateau shared by the top dimensions means an attractor.
2. Regular motion: a line spectrum (periodic or quasi-periodic), or a plateau at D2 = 1
   within its uncertainty (a closed orbit). D2 = 2 alone does not make a torus: Lorenz
   (2.05) and Rössler (2.0) sit there too, so a two-dimensional plateau counts as regular
   only together with a line spectrum.
3. Chaos: a plateau at a non-integer D2 is not enough, because linearly correlated noise
   can fake one; the linear-Gaussian null hypothesis must also be rejected by IAAFT
   surrogates at 95 % or better. The width of the plateau is not part of this decision:
   a region spanning less than a factor 4 in r says D2 is poorly *constrained* (issue 3:
   a warning), not that the attractor is absent. Observational noise narrows the region
   from below (measured on the synthetic set at 5-10 % noise: factors 2.1-3.8 for Hénon,
   Lorenz, Rössler, Mackey-Glass) while the prediction error of the data still lies 13-37
   surrogate standard deviations below that of every IAAFT surrogate; the region search
   itself never reports less than a factor ``ScalingRegion.min_span`` (2).
4. Noise without the paper's clear growth: slopes that have not stopped growing with m
   (growth at least ``unsaturated_growth`` per dimension, no plateau) but grow more slowly
   than white noise's do, as for narrow-band linear noise (phase-randomised Rössler or
   Mackey-Glass: ~0.45 per dimension, because a narrow spectral peak makes the process
   locally a noisy two-dimensional oscillation). Two independent pieces of evidence then
   agree: no attractor in the correlation sums, and a predictability no better than that
   of linear Gaussian surrogates (not rejected, not even marginally: p > ``noise_p_value``,
   on at least ``noise_min_samples`` samples, where a low-dimensional attractor stands
   13 or more surrogate standard deviations apart even with 10 % observational noise).
   When a plateau and a non-rejection conflict, the verdict is ``undetermined``: a plateau
   is the paper's evidence for determinism, and a surrogate test that cannot reject may
   lack power, so neither wins.
5. Everything else (too short a record, no scaling region and nothing to say it is
   noise, a dimension beyond the Eckmann-Ruelle bound, surrogates that cannot reject a
   plateau) is ``undetermined``: no guess.
"""

from __future__ import annotations

from dataclasses import dataclass

from chaosmeas.analysis.dimension import DimensionEstimate, eckmann_ruelle_bound
from chaosmeas.analysis.spectrum import Spectrum
from chaosmeas.analysis.surrogates import SurrogateTest

__all__ = ["LABELS", "Verdict", "VerdictRules", "decide", "needs_surrogates"]

LABELS = ("regular", "chaotic", "noise", "undetermined")


@dataclass(frozen=True)
class Verdict:
    label: str
    reasons: tuple[str, ...]

    def __post_init__(self):
        if self.label not in LABELS:
            raise ValueError(f"verdict label must be one of {LABELS}, got {self.label!r}")


@dataclass(frozen=True)
class VerdictRules:
    """Thresholds of :func:`decide`.

    ``noise_growth``: slope increase per added dimension above which the slopes "keep
    growing" like noise's on their own (white noise: ~0.8, AR(1) phi = 0.95: ~0.7, a
    saturated plateau: < 0.05). ``unsaturated_growth``: the growth above which slopes
    have not stopped growing (the ``max_growth`` of the scaling-region search); between
    it and ``noise_growth`` only the surrogate test can say noise (rule 4 of the module
    docstring), which needs ``p_value > noise_p_value`` on at least ``noise_min_samples``
    samples. ``integer_tolerance``: least distance from an integer accepted as "integer
    D2" when the estimate's own uncertainty is smaller. ``min_region_factor``: a scaling
    region narrower than this (r_hi / r_lo) leaves D2 poorly constrained; the reasons say
    so, the label does not change. ``min_samples``: records shorter than this are
    undetermined whatever the numbers say.
    """

    noise_growth: float = 0.5
    unsaturated_growth: float = 0.1
    noise_p_value: float = 0.1
    noise_min_samples: int = 2000
    integer_tolerance: float = 0.1
    min_region_factor: float = 4.0
    min_samples: int = 1000


def _is_integer(value: float, uncertainty: float, integer: int, rules: VerdictRules) -> bool:
    return abs(value - integer) <= max(2.0 * uncertainty, rules.integer_tolerance)


def needs_surrogates(
    dimension: DimensionEstimate, spectrum: Spectrum | None, rules: VerdictRules | None = None
) -> bool:
    """Whether the surrogate test can change the verdict of :func:`decide`: never for a line
    spectrum (regular) or for slopes that grow like noise's on their own; otherwise for a
    plateau (chaos needs the rejection) and for slopes that still grow without one (noise
    needs the non-rejection)."""
    rules = VerdictRules() if rules is None else rules
    if spectrum is not None and spectrum.is_line_spectrum:
        return False
    if dimension.value is not None:
        return True
    growth = dimension.growth_per_dimension
    return growth is not None and rules.unsaturated_growth <= growth < rules.noise_growth


def _surrogate_summary(s: SurrogateTest) -> str:
    return (
        f"{s.statistic} = {s.value:.3g} against {s.surrogate_values.min():.3g} .. "
        f"{s.surrogate_values.max():.3g} for {s.n} {s.kind} surrogates (rank {s.rank}, "
        f"p = {s.p_value:.2f})"
    )


def decide(
    dimension: DimensionEstimate,
    surrogate_test: SurrogateTest | None,
    spectrum: Spectrum | None,
    n_samples: int,
    rules: VerdictRules | None = None,
) -> Verdict:
    """Combine the dimension estimate, the surrogate test and the spectrum into a verdict
    (see the module docstring for the order of the evidence)."""
    rules = VerdictRules() if rules is None else rules
    reasons: list[str] = []
    growth = dimension.growth_per_dimension
    lines = spectrum is not None and spectrum.is_line_spectrum
    if spectrum is not None:
        n_lines = spectrum.line_frequencies.size
        lines_text = {0: "no narrow spectral line", 1: "1 narrow spectral line"}.get(
            n_lines, f"{n_lines} narrow spectral lines"
        )
        reasons.append(
            f"{spectrum.line_fraction:.1%} of the power lies in {lines_text} "
            f"(a line spectrum needs {spectrum.threshold:.0%})"
        )

    if n_samples < rules.min_samples:
        reasons.insert(
            0,
            f"only {n_samples} samples: at least {rules.min_samples} are needed before a "
            "correlation dimension says anything",
        )
        return Verdict("undetermined", tuple(reasons))

    if dimension.value is None:
        if growth is not None and growth >= rules.noise_growth:
            top = dimension.by_dimension[-1]
            reasons.insert(
                0,
                f"the local slopes keep growing with the embedding dimension (by {growth:.2f} "
                f"per dimension, reaching {top:.1f} at m = {dimension.dimensions[-1]}) and show "
                "no plateau: C(r) ~ r^m as for noise",
            )
            return Verdict("noise", tuple(reasons))
        if lines:
            reasons.insert(0, "no scaling region, but the spectrum consists of lines")
            return Verdict("regular", tuple(reasons))
        s = surrogate_test
        if (
            growth is not None
            and growth >= rules.unsaturated_growth
            and s is not None
            and not s.rejected
            and s.p_value > rules.noise_p_value
            and s.n_samples_used >= rules.noise_min_samples
        ):
            reasons.insert(
                0,
                f"the local slopes have not stopped growing with the embedding dimension (by "
                f"{growth:.2f} per dimension) and show no plateau: no attractor",
            )
            reasons.append(
                f"the data are no more predictable than linear Gaussian surrogates: "
                f"{_surrogate_summary(s)}, on {s.n_samples_used} samples: linearly "
                "correlated noise"
            )
            return Verdict("noise", tuple(reasons))
        reasons.insert(
            0,
            "no scaling region was found and the slopes do not grow like those of noise"
            + (f" ({growth:.2f} per dimension)" if growth is not None else ""),
        )
        if s is not None:
            reasons.append(
                "the surrogate test does not settle it: " + _surrogate_summary(s)
                + f" on {s.n_samples_used} samples"
            )  # fmt: skip
        return Verdict("undetermined", tuple(reasons))

    value, unc = dimension.value, dimension.uncertainty or 0.0
    r_lo, r_hi = dimension.scaling_region
    factor = r_hi / r_lo
    reasons.insert(
        0,
        f"the local slopes of the top embedding dimensions form a plateau at D2 = {value:.2f} "
        f"+- {unc:.2f} over r = {r_lo:.3g} .. {r_hi:.3g} (a factor {factor:.1f}), reached "
        f"from m = {dimension.embedding_dimension}: a deterministic attractor",
    )
    if lines:
        reasons.insert(1, "the spectrum consists of lines: periodic or quasi-periodic motion")
        return Verdict("regular", tuple(reasons))
    if _is_integer(value, unc, 1, rules):
        reasons.insert(1, f"D2 = {value:.2f} is 1 within its uncertainty: a closed orbit")
        return Verdict("regular", tuple(reasons))

    bound = eckmann_ruelle_bound(n_samples)
    if value > bound:
        reasons.append(
            f"D2 = {value:.2f} exceeds 2 log10 N = {bound:.2f} (Eckmann-Ruelle): the record "
            "is too short to support it"
        )
        return Verdict("undetermined", tuple(reasons))
    if factor < rules.min_region_factor:
        # a warning, not an abstention (module docstring, rule 3)
        reasons.append(
            f"the scaling region spans only a factor {factor:.1f} < {rules.min_region_factor:g}"
            " in r: the value of D2 is poorly constrained"
        )
    if surrogate_test is None:
        reasons.append("no surrogate test was run, so linearly correlated noise is not excluded")
        return Verdict("undetermined", tuple(reasons))

    s = surrogate_test
    extreme = _surrogate_summary(s)
    if s.rejected:
        reasons.append(
            f"the linear-Gaussian null hypothesis is rejected at {s.significance:.0%}: {extreme}"
        )
        if _is_integer(value, unc, 2, rules):
            reasons.append(
                f"D2 = {value:.2f} is close to 2, but without a line spectrum that is no torus"
            )
        return Verdict("chaotic", tuple(reasons))
    reasons.append(
        f"the data are indistinguishable from linearly correlated noise: {extreme}; the "
        "plateau may be an artefact of linear correlations, or the test lacks power: the "
        "evidence conflicts"
    )
    return Verdict("undetermined", tuple(reasons))
