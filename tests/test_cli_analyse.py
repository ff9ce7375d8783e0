"""``chaosmeas analyse-file``: the real pipeline on small files, the JSON contract of
issue 3, and exit code 2 with one line naming the fix for every bad input of issue 7."""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys

import numpy as np
import pytest
from scipy.io import wavfile

from chaosmeas.cli import main
from chaosmeas.datasets.reference_systems import henon

RATE = 1000.0
# N = 2000 (the "small input") is too short for a stable decision at the default
# max_dim = 10: over seeds 1-3 it gave undetermined / chaotic / regular; N = 5000 gave
# chaotic for all three, so the verdict test uses 5000 and the others 2000 samples
N = 5000
N_SMALL = 2000


@pytest.fixture(scope="module")
def henon_x():
    return henon(N, seed=1)[:, 0]


@pytest.fixture(scope="module")
def files(tmp_path_factory, henon_x):
    folder = tmp_path_factory.mktemp("inputs")
    t = np.arange(N) / RATE
    csv_path = folder / "henon.csv"
    csv_path.write_text(
        "# sample rate: 1000 Hz\ntime_s;x_um\n"
        + "".join(f"{a:.6f};{b:.17g}\n".replace(".", ",") for a, b in zip(t, henon_x))
    )
    wav_path = folder / "henon.wav"
    wavfile.write(wav_path, int(RATE), henon_x / np.abs(henon_x).max())  # 64-bit float
    small_path = folder / "small.wav"
    wavfile.write(small_path, int(RATE), (henon_x[:N_SMALL] / 2).astype(np.float32))
    return {"csv": csv_path, "wav": wav_path, "small": small_path, "folder": folder}


def run(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def csv_result(files, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    code = main(
        ["analyse-file", str(files["csv"]), "--json", str(out / "r.json"), "--out",
         str(out / "report"), "--quiet"]
    )  # fmt: skip
    return code, json.loads((out / "r.json").read_text()), out


def test_henon_csv_is_chaotic_and_json_keeps_the_contract(csv_result):
    code, data, out = csv_result
    assert code == 0
    assert data["verdict"] == "chaotic", data["reasons"]
    dimension = data["correlation_dimension"]
    assert set(dimension) >= {"value", "uncertainty", "embedding_dimension", "scaling_region",
                              "saturated"}  # fmt: skip
    assert isinstance(dimension["value"], float) and isinstance(dimension["uncertainty"], float)
    assert isinstance(dimension["embedding_dimension"], int)
    lo, hi = dimension["scaling_region"]
    assert 0 < lo < hi
    assert isinstance(dimension["saturated"], bool)
    assert dimension["value"] == pytest.approx(1.22, abs=0.15)  # N = 2000: a loose band
    delay = data["delay"]
    assert isinstance(delay["samples"], int) and isinstance(delay["method"], str)
    assert delay["seconds"] == pytest.approx(delay["samples"] / RATE)
    assert data["n_samples"] == N and isinstance(data["n_samples"], int)
    assert data["sampling_rate_hz"] == pytest.approx(RATE)
    surrogates = data["surrogates"]
    assert isinstance(surrogates["n"], int) and isinstance(surrogates["statistic"], str)
    assert surrogates["rejected_linear_null"] is True
    assert all(isinstance(r, str) for r in data["reasons"]) and data["reasons"]
    assert all(isinstance(w, str) for w in data["warnings"])
    assert all(isinstance(v, float) and v >= 0 for v in data["timings_s"].values())
    # --out wrote the same document
    assert json.loads((out / "report" / "summary.json").read_text()) == data


def test_wav_of_the_same_series_gives_the_same_answer(files, csv_result, capsys):
    _, from_csv, _ = csv_result
    path = files["folder"] / "wav.json"
    code, out, _ = run(["analyse-file", str(files["wav"]), "--json", str(path)], capsys)
    assert code == 0
    data = json.loads(path.read_text())
    # a constant factor (full-scale normalisation) changes no dimension: radii follow the data
    assert data["verdict"] == from_csv["verdict"]
    assert data["delay"]["samples"] == from_csv["delay"]["samples"]
    assert data["correlation_dimension"]["value"] == pytest.approx(
        from_csv["correlation_dimension"]["value"], rel=1e-6
    )
    assert out.splitlines()[0] == "henon.wav: chaotic"
    assert "D2 = " in out and f"N = {N} samples at 1000 Hz" in out


def test_options_reach_the_analysis(files, tmp_path, capsys):
    path = tmp_path / "r.json"
    argv = ["analyse-file", str(files["small"]), "--delay", "2", "--max-dim", "5", "--theiler",
            "7", "--norm", "euclidean", "--json", str(path), "--quiet"]  # fmt: skip
    code, out, _ = run(argv, capsys)
    assert code == 0 and out == ""
    data = json.loads(path.read_text())
    assert data["delay"]["samples"] == 2
    assert data["delay"]["seconds"] == pytest.approx(2 / RATE)
    assert data["correlation_dimension"]["dimensions"] == [1, 2, 3, 4, 5]
    assert data["correlation_sums"]["theiler"] == 7
    assert data["correlation_sums"]["norm"] == "euclidean"


def test_internal_error_is_exit_1_with_one_line(files, capsys, monkeypatch):
    def broken(*_args, **_kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("chaosmeas.analysis.pipeline.analyse", broken)
    code, _, err = run(["analyse-file", str(files["csv"]), "--quiet"], capsys)
    assert code == 1
    assert err.count("\n") == 1 and "internal error" in err and "Traceback" not in err


def test_failed_analysis_leaves_previous_outputs_untouched(files, tmp_path, capsys):
    json_path = tmp_path / "r.json"
    json_path.write_text('{"old": true}')
    bad = tmp_path / "flat.csv"
    bad.write_text("z\n" + "1.0\n" * 100)
    code, _, _ = run(["analyse-file", str(bad), "--json", str(json_path), "--out",
                      str(tmp_path / "rep")], capsys)  # fmt: skip
    assert code == 2
    assert json_path.read_text() == '{"old": true}'
    assert not (tmp_path / "rep").exists()


# ---------------------------------------------------------------------------------------
# bad input: exit 2, one line on stderr naming the problem and the fix


def wav_24bit(path, samples):
    data = b"".join(int(s).to_bytes(3, "little", signed=True) for s in samples)
    fmt = struct.pack("<HHIIHH", 1, 1, 1000, 3000, 3, 24)
    body = b"WAVEfmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", len(data))
    path.write_bytes(b"RIFF" + struct.pack("<I", len(body) + len(data)) + body + data)


def table(t, z) -> str:
    return "t,z\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(t, z))


def make_bad(kind, folder, x):
    t = np.arange(len(x)) / RATE
    path = folder / f"{kind}.csv"
    if kind == "missing":
        return folder / "does_not_exist.csv"
    if kind == "directory":
        return folder
    if kind == "empty":
        path.write_text("")
    elif kind == "header_only":
        path.write_text("t,z\n")
    elif kind == "binary":
        path.write_bytes(bytes(range(256)) * 20)
    elif kind == "text_column":
        path.write_text("t,z\n" + "".join(f"{a:.17g},high\n" for a in t))
    elif kind in ("absent_column", "few_samples"):
        path.write_text(table(t, x))
    elif kind == "nan":
        y = x.copy()
        y[[3, 50]] = np.nan
        path.write_text(table(t, y))
    elif kind == "constant":
        path.write_text(table(t, 0 * x))
    elif kind == "short":
        path.write_text(table(t[:40], x[:40]))
    elif kind == "duplicate_time":
        tt = t.copy()
        tt[10] = tt[9]
        path.write_text(table(tt, x))
    elif kind == "decreasing_time":
        tt = t.copy()
        tt[10] = tt[8]
        path.write_text(table(tt, x))
    elif kind == "irregular":
        path.write_text(table(np.delete(t, 100), np.delete(x, 100)))
    elif kind == "conflicting_rates":
        path.write_text("# sample rate: 2000 Hz\n" + table(t, x))
    else:
        path = folder / f"{kind}.wav"
        if kind == "stereo":
            wavfile.write(path, 1000, np.c_[x, -x].astype(np.float32))
        elif kind == "truncated_header":
            wavfile.write(path, 1000, x.astype(np.float32))
            path.write_bytes(path.read_bytes()[:30])
        elif kind == "zero_length":
            wavfile.write(path, 1000, np.zeros(0, np.int16))
        elif kind == "wav_constant_24bit":
            wav_24bit(path, [0] * 500)
        else:  # pragma: no cover
            raise AssertionError(kind)
    return path


BAD_INPUTS = [
    # (kind, extra arguments, words the one-line message must contain)
    ("missing", [], ["no such file"]),
    ("directory", [], ["directory"]),
    ("empty", [], ["empty"]),
    ("header_only", [], ["only a header"]),
    ("binary", [], ["binary", "export"]),
    ("text_column", [], ["text", "high"]),
    ("absent_column", ["--column", "zz"], ["no column", "present", "'z'"]),
    ("nan", [], ["2 NaN", "--fill"]),
    ("constant", [], ["all zero"]),
    ("short", ["--max-dim", "10"], ["needs at least", "--max-dim"]),
    ("duplicate_time", [], ["duplicate", "remove"]),
    ("decreasing_time", [], ["decreasing", "sort"]),
    ("irregular", [], ["irregular", "--resample"]),
    ("conflicting_rates", [], ["conflicting", "1000", "2000"]),
    ("truncated_header", [], ["truncated or corrupt"]),
    ("zero_length", [], ["zero-length"]),
    ("wav_constant_24bit", [], ["all zero"]),
]


@pytest.mark.parametrize(("kind", "extra", "words"), BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_exits_2_with_one_line(kind, extra, words, tmp_path, henon_x, capsys):
    path = make_bad(kind, tmp_path, henon_x[:500])
    out_dir = tmp_path / "report_out"
    code, out, err = run(["analyse-file", str(path), *extra, "--out", str(out_dir)], capsys)
    assert code == 2
    assert err.count("\n") == 1, err
    assert err.startswith("chaosmeas analyse-file: error: ")
    for word in words:
        assert word.lower() in err.lower(), err
    assert "Traceback" not in err and out == ""
    assert not out_dir.exists()


def test_unreadable_file(tmp_path, henon_x, capsys, monkeypatch):
    path = make_bad("absent_column", tmp_path, henon_x[:500])
    if os.geteuid() == 0:  # root reads everything: emulate the permission check
        monkeypatch.setattr("chaosmeas.io.read.os.access", lambda *_: False)
    else:
        path.chmod(0)
    code, _, err = run(["analyse-file", str(path)], capsys)
    assert code == 2 and err.count("\n") == 1 and "permission" in err


def test_fill_and_resample_opt_in(tmp_path, henon_x, capsys):
    for kind, option in (("nan", ["--fill", "interpolate"]), ("irregular", ["--resample"])):
        path = make_bad(kind, tmp_path, henon_x[:N_SMALL])
        code, out, _ = run(["analyse-file", str(path), *option, "--max-dim", "4", "--json",
                            str(tmp_path / f"{kind}.json")], capsys)  # fmt: skip
        assert code == 0
        warnings = json.loads((tmp_path / f"{kind}.json").read_text())["warnings"]
        assert any(("interpolated" if kind == "nan" else "resampled") in w for w in warnings)
        assert "warning:" in out


# ---------------------------------------------------------------------------------------
# the installed entry point


def test_entry_point_exit_codes(tmp_path, files):
    assert shutil.which("chaosmeas"), "the console script is not installed (pip install -e .)"
    missing = subprocess.run(
        ["chaosmeas", "analyse-file", str(tmp_path / "nope.wav")], capture_output=True, text=True
    )
    assert missing.returncode == 2
    assert missing.stderr.count("\n") == 1 and "Traceback" not in missing.stderr
    done = subprocess.run(
        ["chaosmeas", "analyse-file", str(files["small"]), "--max-dim", "4", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr


def test_progress_bar_only_on_a_terminal(files, capsys, monkeypatch):
    argv = ["analyse-file", str(files["small"]), "--max-dim", "4"]
    code, _, err = run(argv, capsys)
    assert code == 0 and err == ""  # not a TTY: no bar
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    code, _, err = run(argv, capsys)
    assert code == 0
    assert "correlation" in err and "100%" in err  # the bar names the stages it runs
    code, out, err = run([*argv, "--quiet"], capsys)
    assert code == 0 and out == "" and err == ""


def test_kind_and_stationarity_options_reach_the_analysis(files, tmp_path, capsys):
    # the Hénon x record as the map it is, stated on the command line; stationarity skipped
    path = tmp_path / "k.json"
    argv = ["analyse-file", str(files["small"]), "--kind", "map", "--no-stationarity",
            "--json", str(path), "--quiet"]  # fmt: skip
    code, _, _ = run(argv, capsys)
    assert code == 0
    data = json.loads(path.read_text())
    assert data["kind"]["kind"] == "map" and data["kind"]["source"] == "given"
    assert data["delay"]["samples"] == 1
    assert data["stationarity"] == {"tested": False, "reason": "not run"}
