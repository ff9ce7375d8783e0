"""Long records read in bounded blocks (issue 12 item 3): the blockwise WAV reader and the
blockwise checks give the same numbers as the whole-array computations they replace."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import wavfile

from chaosmeas.io import DEFAULT_MAX_SAMPLES, checks, read_series
from chaosmeas.io import read as read_module
from chaosmeas.io.checks import RawSignal


def _raw(values: np.ndarray) -> RawSignal:
    return RawSignal(values=values, time=None, name="x", position="sample", first_position=0)


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks of 64 bytes, so a few thousand samples take many blocks."""
    monkeypatch.setattr(read_module, "READ_BLOCK_BYTES", 64)


@pytest.mark.parametrize(
    ("dtype", "scale", "offset"),
    [(np.int16, 2.0**-15, 0.0), (np.int32, 2.0**-31, 0.0), (np.uint8, 1 / 128, -128.0),
     (np.float32, 1.0, 0.0)],
)  # fmt: skip
def test_blockwise_wav_equals_the_whole_conversion(tmp_path, small_blocks, dtype, scale, offset):
    rng = np.random.default_rng(3)
    n = 5003  # not a multiple of the block
    if np.dtype(dtype).kind == "f":
        frames = rng.uniform(-1, 1, (n, 3)).astype(dtype)
    else:
        info = np.iinfo(dtype)
        frames = rng.integers(info.min, info.max, (n, 3), endpoint=True).astype(dtype)
    path = tmp_path / "three.wav"
    wavfile.write(path, 8000, frames)
    for channel in range(3):
        series = read_series(path, channel=channel)
        expected = (frames[:, channel].astype(np.float64) + offset) * scale
        np.testing.assert_array_equal(series.values, expected)
        assert series.values.dtype == np.float64 and len(series) == n


def test_max_samples_cuts_blockwise_and_says_so(tmp_path, small_blocks):
    frames = (1000 * np.sin(np.arange(3000) * 0.05)).astype(np.int16)
    path = tmp_path / "long.wav"
    wavfile.write(path, 8000, frames)
    series = read_series(path, max_samples=1001)
    np.testing.assert_array_equal(series.values, frames[:1001] / 32768.0)
    assert any("holds 3000 samples" in w and "first 1001" in w for w in series.warnings)


def test_default_cap_allows_1e8_samples():
    assert DEFAULT_MAX_SAMPLES >= 100_000_000


def test_progress_reports_the_read(tmp_path, small_blocks):
    path = tmp_path / "p.wav"
    wavfile.write(path, 8000, (1000 * np.sin(np.arange(2000) * 0.05)).astype(np.int16))
    calls: list[tuple[str, float]] = []
    read_series(path, progress=lambda stage, fraction: calls.append((stage, fraction)))
    assert {stage for stage, _ in calls} == {"read"}
    fractions = [f for _, f in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert fractions == sorted(fractions) and len(fractions) > 10


def test_has_non_finite_finds_one_nan_in_any_chunk(monkeypatch):
    monkeypatch.setattr(checks, "_CHUNK", 7)
    values = np.linspace(0, 1, 100)
    assert not checks.has_non_finite(values)
    assert not checks.has_non_finite(np.arange(100, dtype=np.int16))
    for i in (0, 6, 7, 99):
        bad = values.copy()
        bad[i] = np.inf if i % 2 else np.nan
        assert checks.has_non_finite(bad)


@pytest.mark.parametrize("in_place", [False, True])
def test_remove_trend_equals_polyfit(monkeypatch, in_place):
    monkeypatch.setattr(checks, "_CHUNK", 13)
    rng = np.random.default_rng(0)
    values = 3.0 - 0.02 * np.arange(500) + rng.normal(size=500)
    slope, intercept = np.polyfit(np.arange(500.0), values, 1)
    expected = values - (slope * np.arange(500) + intercept)
    given = values.copy()
    detrended, line = checks.remove_trend(_raw(given), given, in_place=in_place)
    np.testing.assert_allclose(detrended, expected, atol=1e-10)
    assert line["slope_per_sample"] == pytest.approx(slope, rel=1e-10)
    assert line["intercept"] == pytest.approx(intercept, rel=1e-10)
    assert (detrended is given) == in_place
    if not in_place:
        np.testing.assert_array_equal(given, values)


def test_replace_spikes_interpolates_between_good_neighbours():
    values = np.arange(20, dtype=np.float64) ** 2
    spikes = checks.Spikes(np.array([0, 5, 6, 19]), np.zeros(4), 1.0)
    out = checks.replace_spikes(values, spikes)
    good = np.setdiff1d(np.arange(20), spikes.indices)
    expected = values.copy()
    expected[spikes.indices] = np.interp(spikes.indices, good, values[good])
    np.testing.assert_allclose(out, expected)
    assert values[5] == 25.0  # a copy unless in_place
    assert checks.replace_spikes(values, spikes, in_place=True) is values
    np.testing.assert_allclose(values, expected)


def test_trend_fraction_chunked_equals_r_squared(monkeypatch):
    monkeypatch.setattr(checks, "_CHUNK", 17)
    rng = np.random.default_rng(1)
    values = 1e3 + 0.01 * np.arange(1000) + rng.normal(size=1000)  # a large offset
    r = np.corrcoef(np.arange(1000), values)[0, 1]
    assert checks.linear_trend_fraction(values) == pytest.approx(r * r, rel=1e-9)


def test_analyse_file_reports_the_read_before_the_analysis(tmp_path):
    from chaosmeas.analysis.recording import analyse_file

    path = tmp_path / "sine.wav"
    t = np.arange(4000)
    wavfile.write(path, 8000, (20000 * np.sin(2 * np.pi * t / 40.0)).astype(np.int16))
    stages: list[str] = []
    analyse_file(path, preset="fast", progress=lambda stage, fraction: stages.append(stage))
    assert stages[0] == "read" and stages.count("read") >= 2
    later = [s for s in stages[stages.index("read") :] if s != "read"]
    assert later and "read" not in stages[stages.index(later[0]) :]


def test_flac_channel_decoded_alone_equals_the_whole_decode(tmp_path):
    soundfile = pytest.importorskip("soundfile")
    rng = np.random.default_rng(5)
    frames = rng.integers(-30000, 30000, (10_000, 2)).astype(np.int16)
    path = tmp_path / "two.flac"
    soundfile.write(path, frames, 8000, subtype="PCM_16")
    whole, _ = soundfile.read(path, dtype="float64", always_2d=True)
    right = read_series(path, channel="right")
    np.testing.assert_array_equal(right.values, whole[:, 1])
    cut = read_series(path, channel=0, max_samples=5001)
    np.testing.assert_array_equal(cut.values, whole[:5001, 0])
    assert any("holds 10000 samples" in w for w in cut.warnings)


def test_listing_every_channel_reads_a_prefix_only(tmp_path, monkeypatch):
    from chaosmeas.analysis import recording

    t = np.arange(20_000)
    frames = np.stack([np.sin(2 * np.pi * t / 40.0), np.sin(2 * np.pi * t / 57.0)], axis=1)
    path = tmp_path / "stereo.wav"
    wavfile.write(path, 8000, (20000 * frames).astype(np.int16))
    caps: list[int] = []

    def counting_read(*args, **kwargs):
        caps.append(kwargs["max_samples"])
        return read_series(*args, **kwargs)

    monkeypatch.setattr(recording, "read_series", counting_read)
    result = recording.analyse_file(path, channel="all", preset="fast")
    assert caps == [recording.LISTING_SAMPLES, 10_000, 10_000]
    assert [r.signal for r in result.results] == ["0", "1"]
    assert all(len(r.series) == 10_000 for r in result.results)
