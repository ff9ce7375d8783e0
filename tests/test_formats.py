"""The lab formats of issue 17 behind ``read_series``: each file written by the library
that keeps the format, read back (samples, rate, unit, metadata equal), found by its
content whatever its name, cut short (read as far as it goes, both sizes named), and a
missing library named with the extra to install."""

from __future__ import annotations

import shutil
import sys

import numpy as np
import pytest

from chaosmeas.errors import InputError
from chaosmeas.io import read_series
from chaosmeas.io.formats import detect_format

RATE = 2000.0
N = 3000


@pytest.fixture(scope="module")
def signals():
    t = np.arange(N) / RATE
    disp = np.sin(2 * np.pi * 13.0 * t) + 0.3 * np.sin(2 * np.pi * 31.0 * t + 1.0)
    force = 2.0 * np.cos(2 * np.pi * 7.0 * t) + 0.1 * t
    return disp, force


def detected(path) -> str:
    return detect_format(path.read_bytes()[:1024], path.suffix)


# ----------------------------------------------------------------------------------------
# TDMS


def write_tdms(path, disp, force, segments=1):
    nptdms = pytest.importorskip("nptdms")
    props = {"wf_increment": 1 / RATE, "wf_start_offset": 0.0}
    with nptdms.TdmsWriter(path) as writer:
        for k, part in enumerate(np.array_split(np.arange(len(disp)), segments)):
            first = k == 0
            writer.write_segment([
                nptdms.GroupObject("bench", properties={"operator": "PS"} if first else {}),
                nptdms.ChannelObject("bench", "force", force[part],
                                     properties={**props, "unit_string": "N"} if first else {}),
                nptdms.ChannelObject("bench", "disp", disp[part],
                                     properties={**props, "unit_string": "um"} if first else {}),
            ])  # fmt: skip


def test_tdms_round_trip_prefers_the_displacement(tmp_path, signals):
    disp, force = signals
    path = tmp_path / "run.dat"  # not a .tdms name: the content decides
    write_tdms(path, disp, force)
    assert detected(path) == "tdms"
    series = read_series(path)
    np.testing.assert_array_equal(series.values, disp)
    assert series.sampling_rate == RATE and series.unit == "um"
    assert series.metadata["channel"] == "bench/disp"
    assert series.metadata["signals"] == ["bench/force", "bench/disp"]
    assert series.metadata["properties"]["operator"] == "PS"
    assert any("bench/force" in w for w in series.warnings)
    other = read_series(path, channel="force")
    np.testing.assert_array_equal(other.values, force)
    assert other.unit == "N" and other.metadata["choice"] == "asked for by --channel"
    with pytest.raises(InputError, match=r"no signal 'speed'.*bench/disp"):
        read_series(path, channel="speed")


def test_truncated_tdms_reads_what_is_there_and_names_both_sizes(tmp_path, signals):
    disp, force = signals
    path = tmp_path / "cut.tdms"
    write_tdms(path, disp, force, segments=3)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 5000])
    series = read_series(path, channel="bench/disp")
    assert 0 < len(series) < N
    np.testing.assert_array_equal(series.values, disp[: len(series)])
    (warning,) = [w for w in series.warnings if "truncated" in w]
    assert f"promise {len(data)} bytes" in warning and f"holds {len(data) - 5000}" in warning


# ----------------------------------------------------------------------------------------
# UFF dataset 58


def uff_record(pyuff, name, data, unit, func_type=1):
    return pyuff.prepare_58(
        binary=0, id1=name, func_type=func_type, rsp_node=1, rsp_dir=1, ref_node=1,
        ref_dir=1, ord_data_type=4, num_pts=len(data), abscissa_spacing=1,
        abscissa_min=0.0, abscissa_inc=1 / RATE, abscissa_spec_data_type=17,
        ordinate_spec_data_type=1, orddenom_spec_data_type=0, z_axis_spec_data_type=0,
        abscissa_axis_units_lab="s", ordinate_axis_units_lab=unit,
        orddenom_axis_units_lab="", z_axis_axis_units_lab="",
        data=data, x=np.arange(len(data)) / RATE,
    )  # fmt: skip


def write_uff(path, disp, force):
    pyuff = pytest.importorskip("pyuff")
    records = [uff_record(pyuff, "force", force, "N"), uff_record(pyuff, "vib", disp, "um")]
    pyuff.UFF(str(path)).write_sets(records, mode="overwrite")
    return records


def binary_uff(ascii_path, values_by_record) -> bytes:
    """The same records as UFF58b: pyuff 2.5.8 reads binary records but its writer
    writes broken files, so the header lines come from pyuff's ASCII file and the
    values are packed here (little-endian float64, the 58b header's byte order 1)."""
    lines = ascii_path.read_text().split("\n")
    out = b""
    for k, values in enumerate(values_by_record):
        start = [i for i, line in enumerate(lines) if line.strip() == "58"][k]
        header = "\n".join(lines[start + 1 : start + 12]) + "\n"
        fields = (1, 2, 11, values.nbytes, 0, 0, 0, 0)
        widths = (6, 6, 12, 12, 6, 6, 12, 12)
        out += (
            "    -1\n    58b" + "".join(f"{v:{w}d}" for v, w in zip(fields, widths)) + "\n"
        ).encode()
        out += header.encode() + values.astype("<f8").tobytes() + b"\n    -1\n"
    return out


@pytest.mark.parametrize("binary", [False, True])
def test_uff58_round_trip_ascii_and_binary(tmp_path, signals, binary):
    disp, force = signals
    path = tmp_path / "export.uff"
    write_uff(path, disp, force)
    if binary:
        path.write_bytes(binary_uff(path, [force, disp]))
    assert detected(path) == "uff58"
    series = read_series(path)
    assert series.metadata["channel"] == "vib" and series.unit == "um"
    assert series.metadata["format"] == ("uff58b" if binary else "uff58")
    assert series.sampling_rate == pytest.approx(RATE, rel=1e-5)  # %13.5e in the header
    assert len(series) == N  # not "1501 samples of something"
    tolerance = 0 if binary else 1e-11
    np.testing.assert_allclose(series.values, disp, rtol=0, atol=tolerance)
    np.testing.assert_allclose(read_series(path, channel="0").values, force, atol=1e-10)


@pytest.mark.parametrize("binary", [False, True])
def test_truncated_uff58_record_names_both_sizes(tmp_path, signals, binary):
    disp, force = signals
    path = tmp_path / "cut.uff"
    write_uff(path, disp, force)
    if binary:
        path.write_bytes(binary_uff(path, [force, disp]))
    text = path.read_bytes()
    path.write_bytes(text[: len(text) - len(text) // 4 - 3])  # mid-value
    series = read_series(path, channel="vib")
    assert 0 < len(series) < N
    np.testing.assert_allclose(series.values, disp[: len(series)], atol=1e-11)
    (warning,) = [w for w in series.warnings if "truncated" in w]
    assert f"promises {N} samples" in warning and f"holds {len(series)}" in warning


def test_uff58_spectrum_is_refused(tmp_path, signals):
    pyuff = pytest.importorskip("pyuff")
    path = tmp_path / "frf.uff"
    record = uff_record(pyuff, "H11", signals[0], "um/N", func_type=4)
    pyuff.UFF(str(path)).write_sets([record], mode="overwrite")
    with pytest.raises(InputError, match="not a time response"):
        read_series(path)


# ----------------------------------------------------------------------------------------
# MATLAB and HDF5


def test_mat_v5_variable_and_rate_variable(tmp_path, signals):
    from scipy.io import savemat

    disp, force = signals
    path = tmp_path / "run.mat"
    savemat(path, {"force_N": force, "disp_um": disp, "Fs": RATE, "note": "bench 3"})
    assert detected(path) == "mat"
    series = read_series(path)
    np.testing.assert_array_equal(series.values, disp)
    assert series.sampling_rate == RATE and series.metadata["rate_source"] == "variable 'Fs'"
    assert series.metadata["variable"] == "disp_um" and series.unit is None
    step = tmp_path / "step.mat"
    savemat(step, {"x": force, "dt": 1 / RATE})
    other = read_series(step, rate_variable="dt")
    np.testing.assert_array_equal(other.values, force)
    assert other.sampling_rate == pytest.approx(RATE)
    with pytest.raises(InputError, match="no scalar variable or attribute 'fs'"):
        read_series(step, rate_variable="fs")


def test_mat_with_a_time_vector_uses_it(tmp_path, signals):
    from scipy.io import savemat

    disp, _ = signals
    path = tmp_path / "t.mat"
    savemat(path, {"t": np.arange(N) / RATE, "z": disp})
    series = read_series(path)
    assert (
        series.sampling_rate == pytest.approx(RATE)
        and series.metadata["rate_source"] == "time column"
    )


def test_mat_v73_through_h5py(tmp_path, signals):
    h5py = pytest.importorskip("h5py")
    disp, _ = signals
    path = tmp_path / "v73.mat"
    # a v7.3 file: a 512-byte MATLAB header, then HDF5 (userblock), vectors as 1 x N
    with h5py.File(path, "w", userblock_size=512) as handle:
        handle.create_dataset("z", data=disp[np.newaxis, :])
        handle.create_dataset("fs", data=np.array([[RATE]]))
    with open(path, "r+b") as handle:
        handle.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 .")
    assert detected(path) == "mat73"
    series = read_series(path)
    np.testing.assert_array_equal(series.values, disp)
    assert series.sampling_rate == RATE


def test_hdf5_dataset_path_rate_and_unit_attributes(tmp_path, signals):
    h5py = pytest.importorskip("h5py")
    disp, force = signals
    path = tmp_path / "campaign.h5"
    with h5py.File(path, "w") as handle:
        group = handle.create_group("run1")
        group.attrs["sampling_rate"] = RATE
        group.create_dataset("force", data=force).attrs["unit"] = "N"
        group.create_dataset("velocity", data=disp).attrs["unit"] = "mm/s"
    assert detected(path) == "hdf5"
    series = read_series(path)
    assert series.metadata["dataset"] == "run1/velocity" and series.unit == "mm/s"
    np.testing.assert_array_equal(series.values, disp)
    assert series.sampling_rate == RATE
    assert series.metadata["rate_source"] == "attribute 'sampling_rate'"
    np.testing.assert_array_equal(read_series(path, column="run1/force").values, force)


# ----------------------------------------------------------------------------------------
# FLAC / OGG


def test_flac_round_trip_and_channels(tmp_path, signals):
    soundfile = pytest.importorskip("soundfile")
    disp, force = signals
    data = np.c_[disp, force] / 4
    path = tmp_path / "rec.flac"
    soundfile.write(path, data, int(RATE), subtype="PCM_24")
    assert detected(path) == "flac"
    series = read_series(path, channel="right")
    np.testing.assert_allclose(series.values, data[:, 1], atol=2.0**-23)
    assert series.sampling_rate == RATE and series.unit == "full scale"
    assert series.metadata["n_channels"] == 2


def test_truncated_flac_reads_what_is_there(tmp_path):
    soundfile = pytest.importorskip("soundfile")
    n = 30_000  # FLAC is decoded in blocks of 4096 frames: the blocks before the cut
    values = np.sin(0.05 * np.arange(n)) / 4
    path = tmp_path / "cut.flac"
    soundfile.write(path, values, int(RATE), subtype="PCM_16")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    series = read_series(path)
    assert 4096 <= len(series) < n // 2 + 4096
    np.testing.assert_allclose(series.values, values[: len(series)], atol=2.0**-15)
    (warning,) = [w for w in series.warnings if "truncated" in w]
    assert f"promises {n} samples" in warning and f"{len(series)} could be decoded" in warning


# ----------------------------------------------------------------------------------------
# compressed text, missing libraries


@pytest.mark.parametrize("suffix", ["gz", "bz2", "xz", "zip"])
def test_compressed_csv(tmp_path, signals, suffix):
    import pandas as pd

    disp, _ = signals
    path = tmp_path / f"run.csv.{suffix}"
    table = pd.DataFrame({"time_s": np.arange(N) / RATE, "z_um": disp})
    table.to_csv(path, index=False, float_format="%.17g")
    named_csv = tmp_path / "looks_plain.csv"
    shutil.copy(path, named_csv)
    for p in (path, named_csv):
        series = read_series(p)
        np.testing.assert_array_equal(series.values, disp)
        assert series.sampling_rate == pytest.approx(RATE) and series.unit == "um"


def test_missing_library_names_the_extra(tmp_path, signals, monkeypatch):
    pytest.importorskip("nptdms")
    path = tmp_path / "x.tdms"
    write_tdms(path, *signals)
    monkeypatch.setitem(sys.modules, "nptdms", None)  # import nptdms -> ImportError
    with pytest.raises(InputError, match=r"npTDMS.*chaosmeas\[formats\]"):
        read_series(path)


def test_bounded_read_of_a_long_dataset_states_its_length(tmp_path, signals):
    h5py = pytest.importorskip("h5py")
    disp, _ = signals
    path = tmp_path / "long.h5"
    with h5py.File(path, "w") as handle:
        handle.create_dataset("z", data=disp[np.newaxis, :]).attrs["fs"] = RATE
    series = read_series(path, max_samples=500)
    np.testing.assert_array_equal(series.values, disp[:500])
    assert any(f"holds {N} samples: only the first 500" in w for w in series.warnings)
    tdms = tmp_path / "long.tdms"
    write_tdms(tdms, disp, disp[::-1])
    assert any(
        f"holds {N} samples: only the first 500" in w
        for w in read_series(tdms, channel="disp", max_samples=500).warnings
    )
