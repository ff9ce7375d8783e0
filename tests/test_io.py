"""chaosmeas.io: instrument exports and WAV recordings are read exactly, or refused with
a message that names the problem and the fix."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest
from scipy.io import wavfile

from chaosmeas.errors import InputError
from chaosmeas.io import Series, read_csv, read_series, read_wav

RATE = 5000.0
N = 600


@pytest.fixture(scope="module")
def signal():
    t = np.arange(N) / RATE
    # two incommensurate tones: not monotonic, not constant, no trend
    z = np.sin(2 * np.pi * 37.0 * t) + 0.3 * np.sin(2 * np.pi * 91.3 * t)
    return t, z


def write(tmp_path, name, text, encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def rows(t, z, fmt="{:.10g},{:.10g}\n", decimal_comma=False):
    out = "".join(fmt.format(a, b) for a, b in zip(t, z))
    return out.replace(".", ",") if decimal_comma else out


# ---------------------------------------------------------------------------------------
# CSV as instruments export it


@pytest.mark.parametrize(
    ("name", "head", "fmt", "decimal_comma", "time_scale", "unit", "column"),
    [
        ("comma.csv", "# sample rate: 5000 Hz\ntime_s,displacement_um\n", "{:.10g},{:.10g}\n",
         False, 1.0, "um", "displacement_um"),
        ("semicolon.csv", "t [ms];z [nm]\n", "{:.10f};{:.10f}\n", True, 1e3, "nm", "z [nm]"),
        ("tab.txt", "% Polytec export\n% Sampling frequency = 5 kHz\n\nt\tz\n",
         "{:.10g}\t{:.10g}\n", False, 1.0, None, "z"),
        ("spaces.dat", "time (us)   z (mm)\n", "  {:.10g}   {:.10g}\n", False, 1e6, "mm", "z (mm)"),
        ("commented_header.csv", "# t,velocity_mm_s\n", "{:.10g},{:.10g}\n", False, 1.0, "mm/s",
         "velocity_mm_s"),
        ("trailing.csv", "Sample rate;5000\nt;z;\n", "{:.10g};{:.10g};\n", False, 1.0, None, "z"),
    ],
)  # fmt: skip
def test_csv_dialects_recover_signal_rate_and_unit(
    tmp_path, signal, name, head, fmt, decimal_comma, time_scale, unit, column
):
    t, z = signal
    path = write(tmp_path, name, head + rows(t * time_scale, z, fmt, decimal_comma))
    series = read_series(path)
    assert isinstance(series, Series)
    np.testing.assert_allclose(series.values, z, rtol=0, atol=1e-9)
    assert series.sampling_rate == pytest.approx(RATE, rel=1e-9)
    np.testing.assert_allclose(series.time, t, rtol=0, atol=1e-9 / RATE)
    assert series.unit == unit
    assert series.metadata["column"] == column
    assert series.metadata["rate_source"] == "time column"
    assert series.warnings == ()


def test_signal_only_csv_takes_rate_from_metadata_or_option(tmp_path, signal):
    _, z = signal
    path = write(tmp_path, "meta.csv", "# dt: 0.2 ms\n# unit: V\n" + "".join(f"{v}\n" for v in z))
    series = read_series(path)
    assert series.sampling_rate == pytest.approx(RATE)
    assert series.unit == "V"
    assert series.time is None
    bare = write(tmp_path, "bare.csv", "".join(f"{v}\n" for v in z))
    assert read_series(bare).sampling_rate is None
    assert read_series(bare, rate=2000).sampling_rate == 2000.0
    # --rate may override the file's metadata, and says so
    overridden = read_series(path, rate=2000)
    assert overridden.sampling_rate == 2000.0
    assert any("overrides" in w for w in overridden.warnings)


def test_headerless_increasing_first_column_is_time(tmp_path, signal):
    t, z = signal
    path = write(tmp_path, "plain.csv", rows(t, z))
    series = read_series(path)
    np.testing.assert_allclose(series.values, z, atol=1e-9)
    assert series.sampling_rate == pytest.approx(RATE)
    assert any("increases strictly" in w for w in series.warnings)


def test_column_by_name_or_index_and_index_column_skipped(tmp_path, signal):
    t, z = signal
    text = "index,t,z,status,y\n" + "".join(
        f"{i},{a:.10g},{b:.10g},ok,{-2 * b:.10g}\n" for i, (a, b) in enumerate(zip(t, z))
    )
    path = write(tmp_path, "multi.csv", text)
    np.testing.assert_allclose(read_series(path).values, z, atol=1e-9)
    np.testing.assert_allclose(read_series(path, column="y").values, -2 * z, atol=1e-9)
    np.testing.assert_allclose(read_series(path, column=4).values, -2 * z, atol=1e-9)
    np.testing.assert_allclose(read_series(path, column="Y").values, -2 * z, atol=1e-9)


def test_latin1_export_with_micro_sign(tmp_path, signal):
    t, z = signal
    path = write(tmp_path, "latin.csv", "t;z [µm]\n" + rows(t, z, "{:.10g};{:.10g}\n"), "cp1252")
    assert read_series(path).unit == "µm"


def test_bounded_read_states_the_subsample(tmp_path, signal):
    t, z = signal
    path = write(tmp_path, "long.csv", "t,z\n" + rows(t, z))
    series = read_series(path, max_samples=100)
    assert len(series) == 100
    np.testing.assert_allclose(series.values, z[:100], atol=1e-9)
    assert any("only the first 100" in w for w in series.warnings)


# ---------------------------------------------------------------------------------------
# conditioning on request


def test_fill_interpolate_is_linear_and_drop_removes_rows(tmp_path, signal):
    _, z = signal
    broken = z.copy()
    broken[[10, 300, 301]] = np.nan
    broken[200] = np.inf
    text = "# sample rate: 5000 Hz\nz\n" + "".join(f"{v}\n" for v in broken)
    path = write(tmp_path, "gaps.csv", text)
    filled = read_series(path, fill="interpolate")
    expected = z.copy()
    for k in (10, 200):
        expected[k] = 0.5 * (z[k - 1] + z[k + 1])
    expected[300] = z[299] + (z[302] - z[299]) / 3
    expected[301] = z[299] + 2 * (z[302] - z[299]) / 3
    np.testing.assert_allclose(filled.values, expected, atol=1e-12)
    assert any("interpolated 4" in w for w in filled.warnings)
    dropped = read_series(path, fill="drop")
    np.testing.assert_allclose(dropped.values, np.delete(z, [10, 200, 300, 301]), atol=1e-12)


def test_resample_puts_a_gappy_record_on_a_uniform_grid(tmp_path):
    rate = 1000.0
    t = np.arange(400) / rate
    z = 0.5 * t + np.sin(40 * t)  # smooth enough for linear interpolation to be accurate
    keep = np.ones(400, bool)
    keep[[50, 51, 200]] = False
    path = write(tmp_path, "gap.csv", "t,z\n" + rows(t[keep], z[keep]))
    series = read_series(path, resample=True)
    assert series.sampling_rate == pytest.approx(rate, rel=1e-9)
    np.testing.assert_allclose(series.time, t, atol=1e-12)
    # linear interpolation across the widest gap (3 steps) errs by at most h^2 max|z''| / 8
    h = 3 / rate
    np.testing.assert_allclose(series.values, z, atol=h**2 * 40**2 / 8)
    assert any("resampled" in w for w in series.warnings)


def test_detrend_removes_a_line_and_a_trend_is_warned(tmp_path, signal):
    t, z = signal
    drifting = z + 400.0 * t
    path = write(tmp_path, "drift.csv", "t,z\n" + rows(t, drifting))
    assert any("--detrend" in w for w in read_series(path).warnings)
    detrended = read_series(path, detrend=True)
    assert abs(np.polyfit(t, detrended.values, 1)[0]) < 1e-6
    assert detrended.warnings == ()


# ---------------------------------------------------------------------------------------
# WAV


def wav_24bit(path, samples, rate, channels=1):
    data = b"".join(int(s).to_bytes(3, "little", signed=True) for s in np.ravel(samples))
    fmt = struct.pack("<HHIIHH", 1, channels, rate, rate * 3 * channels, 3 * channels, 24)
    body = b"WAVEfmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", len(data))
    path.write_bytes(b"RIFF" + struct.pack("<I", len(body) + len(data)) + body + data)


@pytest.mark.parametrize(
    ("encoding", "bits"),
    [("uint8", 8), ("int16", 16), ("int24", 24), ("int32", 32), ("float32", 32), ("float64", 64)],
)
def test_wav_encodings_scale_to_full_scale(tmp_path, signal, encoding, bits):
    _, z = signal
    x = 0.7 * z / np.abs(z).max()
    path = tmp_path / f"{encoding}.wav"
    full_scale = 2.0 ** (bits - 1)  # PCM full scale: the code of -1.0
    if encoding == "int24":
        wav_24bit(path, np.round(x * full_scale), 8000)
    elif encoding == "uint8":
        wavfile.write(path, 8000, np.round(x * full_scale + 128).astype(np.uint8))
    elif encoding.startswith("int"):
        wavfile.write(path, 8000, np.round(x * full_scale).astype(encoding))
    else:
        wavfile.write(path, 8000, x.astype(encoding))
    series = read_series(path)
    assert series.sampling_rate == 8000.0
    assert series.unit == "full scale"
    # PCM: rounding to the nearest code, half a step; float: the float's own resolution
    tolerance = 0.5 / full_scale if encoding[0] in "ui" else np.finfo(encoding).eps
    np.testing.assert_allclose(series.values, x, rtol=0, atol=tolerance * (1 + 1e-9))
    assert series.metadata["encoding"].endswith(f" {bits}-bit")


def test_wav_channels(tmp_path, signal):
    _, z = signal
    path = tmp_path / "stereo.wav"
    wavfile.write(path, 8000, np.c_[0.5 * z, -0.25 * z].astype(np.float32))
    # several channels: the first is read, and a warning names them all (issue 17)
    first = read_series(path)
    np.testing.assert_allclose(first.values, 0.5 * z, atol=1e-7)
    assert any("2 channels" in w and "--channel" in w for w in first.warnings)
    assert first.metadata["signals"] == ["0", "1"]
    np.testing.assert_allclose(read_series(path, channel=1).values, -0.25 * z, atol=1e-7)
    np.testing.assert_allclose(read_series(path, channel="left").values, 0.5 * z, atol=1e-7)
    with pytest.raises(InputError, match="no channel"):
        read_series(path, channel=2)
    assert read_wav(path, channel=0).metadata["n_channels"] == 2


def test_truncated_data_chunk_keeps_what_is_there(tmp_path, signal):
    _, z = signal
    path = tmp_path / "cut.wav"
    wavfile.write(path, 8000, (0.5 * z * 32767).astype(np.int16))
    path.write_bytes(path.read_bytes()[: 44 + 2 * 100])
    series = read_series(path)
    assert len(series) == 100
    assert any("truncated" in w for w in series.warnings)


# ---------------------------------------------------------------------------------------
# every refusal: an InputError naming the problem and the fix


def refuse(path, keywords, **options):
    with pytest.raises(InputError) as info:
        read_series(path, **options)
    message = str(info.value)
    assert "\n" not in message
    for word in keywords:
        assert word.lower() in message.lower(), message
    return message


def test_refuses_missing_directory_empty(tmp_path):
    refuse(tmp_path / "nope.csv", ["no such file", "path"])
    refuse(tmp_path, ["directory"])
    refuse(write(tmp_path, "empty.csv", ""), ["empty"])
    refuse(write(tmp_path, "blank.csv", "\n \n"), ["no data"])
    refuse(write(tmp_path, "header.csv", "t,z\n"), ["only a header", "data"])
    refuse(write(tmp_path, "comments.csv", "# a\n# b\n"), ["no data"])


def test_refuses_unreadable_file(tmp_path, signal, monkeypatch):
    t, z = signal
    path = write(tmp_path, "locked.csv", "t,z\n" + rows(t, z))
    if os.geteuid() == 0:  # root reads everything: emulate the permission check
        monkeypatch.setattr("chaosmeas.io.read.os.access", lambda *_: False)
    else:
        path.chmod(0)
    refuse(path, ["permission", "chmod"])


def test_refuses_binary_junk(tmp_path):
    rng = np.random.default_rng(7)
    junk = tmp_path / "junk.csv"
    junk.write_bytes(rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
    refuse(junk, ["binary", "export"])
    fake = tmp_path / "fake.wav"
    fake.write_text("t,z\n0,1\n")
    refuse(fake, ["RIFF", "not a WAV"])


def test_refuses_text_columns(tmp_path, signal):
    t, _ = signal
    refuse(write(tmp_path, "text.csv", "t,z\n" + "".join(f"{a},abc\n" for a in t)), ["text", "abc"])
    junk = "t,z\n0,1\n0.0002,2\n0.0004,overload\n" + "".join(f"{a},{a}\n" for a in t[3:])
    message = refuse(write(tmp_path, "junk.csv", junk), ["not numeric", "overload"])
    assert "line 4" in message


def test_absent_column_lists_present_ones(tmp_path, signal):
    t, z = signal
    path = write(tmp_path, "tz.csv", "t,z\n" + rows(t, z))
    refuse(path, ["no column 'zz'", "'t'", "'z'", "--column"], column="zz")
    refuse(path, ["time column", "--column"], column="t")
    refuse(path, ["--channel"], channel=0)


def test_non_finite_values_are_counted_and_located(tmp_path, signal):
    t, z = signal
    bad = z.copy()
    bad[[5, 6]] = np.nan
    bad[40] = np.inf
    message = refuse(
        write(tmp_path, "nan.csv", "t,z\n" + rows(t, bad)), ["2 NaN", "1 Inf", "--fill"]
    )
    assert "lines 7, 8, 42" in message  # 1-based file lines: header is line 1


def test_refuses_constant_signals(tmp_path, signal):
    t, _ = signal
    refuse(write(tmp_path, "zero.csv", "t,z\n" + rows(t, 0 * t)), ["all zero", "sensor"])
    refuse(write(tmp_path, "flat.csv", "t,z\n" + rows(t, 0 * t + 2.5)), ["constant", "sensor"])


def test_refuses_bad_time_stamps(tmp_path, signal):
    t, z = signal
    dup, dec = t.copy(), t.copy()
    dup[100] = dup[99]
    dec[100] = dec[98]
    refuse(write(tmp_path, "dup.csv", "t,z\n" + rows(dup, z)), ["duplicate", "lines 101 and 102"])
    refuse(write(tmp_path, "dec.csv", "t,z\n" + rows(dec, z)), ["decreasing", "sort"])
    jitter = t + np.random.default_rng(0).uniform(-0.3, 0.3, len(t)) / RATE
    refuse(write(tmp_path, "jit.csv", "t,z\n" + rows(jitter, z)), ["irregular", "--resample"])
    gap = np.delete(np.c_[t, z], 300, axis=0)
    refuse(write(tmp_path, "gap.csv", "t,z\n" + rows(*gap.T)), ["irregular", "--resample"])


def test_refuses_conflicting_rates(tmp_path, signal):
    t, z = signal
    path = write(tmp_path, "c.csv", "# sample rate: 4000 Hz\nt,z\n" + rows(t, z))
    refuse(path, ["conflicting", "5000", "4000"])
    refuse(write(tmp_path, "t.csv", "t,z\n" + rows(t, z)), ["conflicting", "--rate"], rate=4000)
    two = "# sample rate: 4000 Hz\n# dt: 0.2 ms\n" + "".join(f"{v}\n" for v in z)
    refuse(write(tmp_path, "m.csv", two), ["two sampling rates", "4000", "5000"])


def test_refuses_bad_wav_files(tmp_path, signal):
    _, z = signal
    good = tmp_path / "good.wav"
    wavfile.write(good, 8000, (0.5 * z * 32767).astype(np.int16))
    raw = good.read_bytes()
    (tmp_path / "hdr.wav").write_bytes(raw[:30])
    refuse(tmp_path / "hdr.wav", ["truncated or corrupt", "re-export"])
    alaw = bytearray(raw)
    alaw[20] = 6  # format tag 6: A-law
    (tmp_path / "alaw.wav").write_bytes(bytes(alaw))
    refuse(tmp_path / "alaw.wav", ["PCM", "re-export"])
    empty = tmp_path / "empty.wav"
    wavfile.write(empty, 8000, np.zeros(0, np.int16))
    refuse(empty, ["zero-length data chunk"])
    refuse(good, ["--column"], column="z")


def test_read_csv_and_read_wav_insist_on_their_format(tmp_path, signal):
    t, z = signal
    path = write(tmp_path, "a.csv", "t,z\n" + rows(t, z))
    with pytest.raises(InputError, match="RIFF"):
        read_wav(path)
    np.testing.assert_allclose(read_csv(path).values, z, atol=1e-9)


def test_bounded_wav_read_is_a_memory_mapped_prefix(tmp_path, signal):
    _, z = signal
    path = tmp_path / "long.wav"
    wavfile.write(path, 8000, (0.5 * z * 32767).astype(np.int16))
    series = read_series(path, max_samples=50)
    np.testing.assert_array_equal(series.values, read_series(path).values[:50])
    assert any("only the first 50" in w for w in series.warnings)


@pytest.mark.parametrize("scale", [1e-9, 1e9])
def test_tiny_and_huge_values_are_read_without_loss(tmp_path, signal, scale):
    t, z = signal
    path = write(tmp_path, "scaled.csv", "t,z\n" + rows(t, scale * z, "{:.17g},{:.17g}\n"))
    np.testing.assert_allclose(read_series(path).values, scale * z, rtol=1e-15)
    offset = write(tmp_path, "offset.csv", "t,z\n" + rows(t, 1e6 + z, "{:.17g},{:.17g}\n"))
    np.testing.assert_allclose(read_series(offset).values - 1e6, z, atol=1e-9)
