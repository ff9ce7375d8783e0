"""Text exports as they come (issue 17): byte-order marks, a Latin-1 fallback, thousands
separators, date-time columns, the simulator's ``chaosmeas-kind`` line, and isolated
spikes and dropouts found before anything else. Hypothesis properties for the new text
paths: what was written is what is read."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from chaosmeas.cli import main
from chaosmeas.errors import InputError
from chaosmeas.io import read_series

N = 400
SETTINGS = settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def signal(amplitude: float, offset: float, n: int = N) -> np.ndarray:
    k = np.arange(n)
    return offset + amplitude * (np.sin(0.21 * k) + 0.4 * np.sin(0.057 * k + 1.0))


ENCODINGS = {
    "utf-8": lambda text: text.encode("utf-8"),
    "utf-8-sig": lambda text: text.encode("utf-8-sig"),
    "utf-16-le": lambda text: b"\xff\xfe" + text.encode("utf-16-le"),
    "utf-16-be": lambda text: b"\xfe\xff" + text.encode("utf-16-be"),
}


@SETTINGS
@given(
    encoding=st.sampled_from(sorted(ENCODINGS)),
    delimiter=st.sampled_from([",", ";", "\t"]),
    newline=st.sampled_from(["\n", "\r\n"]),
    amplitude=st.floats(1e-3, 1e3),
    offset=st.floats(-1e3, 1e3),
)
def test_bom_encodings_round_trip(tmp_path, encoding, delimiter, newline, amplitude, offset):
    z = signal(amplitude, offset)
    text = f"# sample rate: 500 Hz{newline}z [µm]{newline}" + "".join(
        f"{float(v)!r}{newline}" for v in z
    )
    path = tmp_path / f"export_{encoding}.txt"
    path.write_bytes(ENCODINGS[encoding](text.replace("\n", delimiter + "\n", 0)))
    series = read_series(path)
    np.testing.assert_array_equal(series.values, z)
    assert series.unit == "µm" and series.sampling_rate == 500.0
    assert series.warnings == () or all("drifts" in w for w in series.warnings)


def test_latin1_export_is_read_with_a_warning(tmp_path):
    z = signal(2.0, 0.0)
    path = tmp_path / "latin.csv"
    path.write_bytes(("t;z [µm]\n" + "".join(
        f"{k / 100:.2f};{v:.9f}\n" for k, v in enumerate(z))).encode("latin-1"))  # fmt: skip
    series = read_series(path)
    assert series.unit == "µm"
    assert any("not UTF-8" in w and "Windows-1252" in w for w in series.warnings)


@SETTINGS
@given(
    amplitude=st.floats(1e3, 1e7),
    offset=st.floats(-1e7, 1e7),
    style=st.sampled_from([(";", ".", ","), ("\t", ".", ","), (";", ",", ".")]),
)
def test_unambiguous_thousands_separators(tmp_path, amplitude, offset, style):
    delimiter, decimal, thousands = style
    z = np.round(signal(amplitude, offset), 3)

    def grouped(v: float) -> str:
        text = f"{v:,.3f}"  # "1,004.393"
        if decimal == ",":
            text = text.replace(",", "_").replace(".", ",").replace("_", ".")
        return text

    path = tmp_path / "grouped.csv"
    path.write_text(
        f"time_s{delimiter}z_um\n"
        + "".join(
            f"{k / 1000:.3f}".replace(".", decimal) + f"{delimiter}{grouped(v)}\n"
            for k, v in enumerate(z)
        )
    )
    series = read_series(path)
    np.testing.assert_allclose(series.values, z, rtol=1e-12, atol=1e-9)
    assert series.metadata["thousands"] == thousands
    assert series.sampling_rate == pytest.approx(1000.0)


def test_a_lone_comma_in_a_decimal_comma_file_stays_a_decimal_mark(tmp_path):
    path = tmp_path / "comma.csv"
    path.write_text("z\n" + "".join(f"{v:.3f}\n".replace(".", ",") for v in signal(1.0, 1.0)))
    series = read_series(path, rate=100)
    np.testing.assert_allclose(series.values, np.round(signal(1.0, 1.0), 3), atol=1e-12)


@SETTINGS
@given(
    step_ms=st.integers(1, 2000),
    start=st.datetimes(dt.datetime(1990, 1, 1), dt.datetime(2060, 1, 1)).map(
        lambda t: t.replace(microsecond=0)
    ),
    style=st.sampled_from(["iso", "iso-z", "iso-space", "dotted"]),
)
def test_date_time_column_gives_rate_and_start(tmp_path, step_ms, start, style):
    z = signal(1.0, 0.0)
    stamps = [start + dt.timedelta(milliseconds=step_ms * k) for k in range(N)]
    form = {
        "iso": lambda t: t.isoformat(timespec="milliseconds"),
        "iso-z": lambda t: t.isoformat(timespec="milliseconds") + "Z",
        "iso-space": lambda t: t.isoformat(sep=" ", timespec="milliseconds"),
        "dotted": lambda t: t.strftime("%d.%m.%Y %H:%M:%S.%f")[:-3],
    }[style]
    path = tmp_path / "stamped.csv"
    path.write_text(
        "timestamp;z\n" + "".join(f"{form(t)};{float(v)!r}\n" for t, v in zip(stamps, z))
    )
    series = read_series(path)
    assert series.sampling_rate == pytest.approx(1000.0 / step_ms, rel=1e-9)
    assert series.metadata["rate_source"] == "time column"
    assert series.metadata["start_time"] == form(stamps[0])
    np.testing.assert_array_equal(series.values, z)


def test_irregular_date_times_are_refused_like_a_numeric_time_column(tmp_path):
    start = dt.datetime(2024, 3, 1, 12)
    seconds = np.arange(N) * 0.01
    seconds[200:] += 0.05  # five samples lost
    path = tmp_path / "gap.csv"
    path.write_text("time,z\n" + "".join(
        f"{(start + dt.timedelta(seconds=float(s))).isoformat()},{float(v)!r}\n"
        for s, v in zip(seconds, signal(1.0, 0.0))))  # fmt: skip
    with pytest.raises(InputError, match="irregular sampling"):
        read_series(path)
    assert read_series(path, resample=True).sampling_rate == pytest.approx(100.0)


def test_simulator_kind_line_reaches_the_metadata(tmp_path):
    path = tmp_path / "section.csv"
    path.write_text("# chaosmeas-kind: map\nx\n" + "".join(f"{float(v)!r}\n" for v in signal(1, 0)))
    assert read_series(path).metadata["kind"] == "map"
    plain = tmp_path / "plain.csv"
    plain.write_text("x\n" + "".join(f"{float(v)!r}\n" for v in signal(1, 0)))
    assert "kind" not in read_series(plain).metadata


# ----------------------------------------------------------------------------------------
# spikes and dropouts


def spiky(tmp_path, values, name="spiky.csv"):
    path = tmp_path / name
    path.write_text("z_um\n" + "".join(f"{float(v)!r}\n" for v in values))
    return path


def test_isolated_spikes_are_counted_located_and_warned(tmp_path):
    z = signal(1.0, 0.0, 2000)
    z[[300, 900, 1500]] += 400 * np.ptp(z)
    series = read_series(spiky(tmp_path, z), rate=1000)
    spikes = series.metadata["spikes"]
    assert spikes["count"] == 3 and spikes["positions"] == [302, 902, 1502]  # file lines
    assert spikes["replaced"] is False
    assert any("3 isolated spikes" in w and "distort D2" in w for w in series.warnings)
    fixed = read_series(spiky(tmp_path, z), rate=1000, despike=True)
    clean = signal(1.0, 0.0, 2000)
    assert np.max(np.abs(fixed.values - clean)) < 0.05 * np.ptp(clean)
    assert any("--despike replaced 3" in w for w in fixed.warnings)


def test_a_clean_signal_has_no_spikes(tmp_path):
    series = read_series(spiky(tmp_path, signal(1.0, 0.0, 2000)), rate=1000)
    assert "spikes" not in series.metadata


def test_dropout_1e300_is_exit_2_without_despike_and_analysed_with_it(tmp_path, capsys):
    z = np.sin(2 * np.pi * 7.3 * np.arange(2000) / 1000)
    z[700] = 1e300
    path = spiky(tmp_path, z, "dropout.csv")
    argv = ["analyse-file", str(path), "--rate", "1000", "--preset", "fast", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "dropout" in err and "--despike" in err and err.count("\n") == 1
    assert "Warning" not in err  # no raw numpy/Python warning on the terminal
    out = tmp_path / "r.json"
    assert main([*argv, "--despike", "--json", str(out)]) == 0
    captured = capsys.readouterr()
    assert "Warning" not in captured.err
    import json

    summary = json.loads(out.read_text())
    assert summary["verdict"] == "regular"
    assert any("--despike replaced 1" in w for w in summary["warnings"])


def test_a_text_column_beside_the_signal_is_named_not_dropped_silently(tmp_path):
    path = tmp_path / "status.csv"
    path.write_text("t,status,z\n" + "".join(
        f"{k / 100},ok,{float(v)!r}\n" for k, v in enumerate(signal(1, 0))))  # fmt: skip
    series = read_series(path)
    np.testing.assert_array_equal(series.values, signal(1, 0))
    assert any("'status' ('ok' at line 2)" in w for w in series.warnings)
