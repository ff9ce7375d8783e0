"""``AnalysisConfig(denoise=...)``: noise reduction before the analysis (issue 15)."""

import json

import pytest

from chaosmeas.analysis.pipeline import AnalysisConfig, analyse
from chaosmeas.datasets.reference_systems import add_observational_noise, henon, white_noise
from chaosmeas.errors import InputError


def test_denoised_henon_analysis_reports_the_reduction():
    noisy = add_observational_noise(henon(3000, seed=1)[:, 0], 0.05, 11)
    plain = analyse(noisy, config=AnalysisConfig(max_dim=6, surrogates="never"))
    cleaned = analyse(
        noisy, config=AnalysisConfig(max_dim=6, surrogates="never", denoise="projective")
    )
    assert plain.noise_reduction is None and plain.to_dict()["noise_reduction"] is None
    entry = cleaned.to_dict()["noise_reduction"]
    assert entry["method"] == "projective" and not entry["suspect"]
    assert entry["noise_level_after"] < entry["noise_level_before"] / 3
    json.dumps(cleaned.to_dict(), allow_nan=False)
    # the plateau reaches down to smaller radii once the noise is gone
    assert cleaned.dimension.scaling_region[0] < plain.dimension.scaling_region[0]
    assert cleaned.dimension.value == pytest.approx(1.22, abs=0.1)
    assert "denoise" in cleaned.timings


def test_denoised_white_noise_is_not_made_chaotic():
    x = white_noise(1500, seed=4)
    result = analyse(x, config=AnalysisConfig(max_dim=6, surrogates="always", denoise="projective"))
    assert result.noise_reduction.suspect
    assert result.surrogates.statistic == "prediction_error_after_denoising"
    assert not result.surrogates.rejected
    assert result.verdict.label != "chaotic"
    assert any("manufacture structure" in w for w in result.warnings)


def test_unknown_denoise_method_is_refused():
    with pytest.raises(InputError, match="denoise must be one of"):
        analyse(henon(2000, seed=1)[:, 0], config=AnalysisConfig(denoise="median"))


def test_the_recurrence_picture_shows_the_record_its_rqa_measured():
    # with --denoise the RQA is computed on the cleaned record: the picture must draw that
    # record (its recurrence rate at the RQA's radius is the RQA's), not the raw one
    from chaosmeas.analysis import figures
    from chaosmeas.analysis.recurrence import recurrence_quantification
    from chaosmeas.io import Series

    noisy = add_observational_noise(henon(3000, seed=1)[:, 0], 0.05, 11)
    result = analyse(
        noisy, config=AnalysisConfig(max_dim=6, surrogates="never", denoise="projective")
    )
    window, m, delay, _ = figures.recurrence_window(result, Series(noisy))
    rqa = result.recurrence
    drawn = recurrence_quantification(window, m, delay, radius=rqa.radius)
    assert drawn.recurrence_rate == pytest.approx(rqa.recurrence_rate, rel=1e-9)
    raw = recurrence_quantification(noisy[: window.size], m, delay, radius=rqa.radius)
    # (the raw record, which the picture drew before, gives another rate at that radius)
    assert raw.recurrence_rate != pytest.approx(rqa.recurrence_rate, rel=1e-3)
