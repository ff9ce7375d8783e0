"""What the simulator's commands leave on disk and say in --help (issues 13 and 14): the
usual file permissions, shortest round-trip numbers, units and the kind of every CSV, the
swept parameter's name, and one meaning of --transient."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pandas as pd
import pytest

from chaosmeas.cli import build_parser, main
from chaosmeas.cli.simulate import TRANSIENT_HELP
from chaosmeas.io import read_series
from chaosmeas.io.write import csv_text, wav_bytes


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    yield 0o640
    os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _run(argv, capsys) -> str:
    assert main(argv) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def test_every_output_gets_0666_minus_the_umask(tmp_path, capsys, umask_027):
    files = {name: tmp_path / name for name in ("run.csv", "run.png", "b.csv", "b.png", "l.json")}
    _run(["simulate", "model_a", "--duration", "20", "--rate", "5", "--out",
          str(files["run.csv"]), "--plot", str(files["run.png"])], capsys)  # fmt: skip
    _run(["bifurcation", "model_a", "--param", "eta", "--values", "2.1", "--transient", "2",
          "--points", "3", "--out", str(files["b.csv"]), "--plot", str(files["b.png"])],
         capsys)  # fmt: skip
    _run(["lyapunov", "model_a", "--periods", "20", "--transient", "5", "--blocks", "2",
          "--json", str(files["l.json"])], capsys)  # fmt: skip
    for path in files.values():
        assert _mode(path) == umask_027, path.name
    assert json.loads(files["l.json"].read_text())["warm_up"]["unit"] == "forcing periods"
    assert not [p.name for p in tmp_path.iterdir() if p.name not in files]  # no temporaries


def test_csv_numbers_round_trip_in_the_shortest_form():
    values = np.array([[0.1, 1 / 3, 1e-300, -2.5e17]])
    text = csv_text(["a", "b", "c", "d"], values, kind="flow")
    row = text.splitlines()[-1]
    assert row == "0.1,0.3333333333333333,1e-300,-2.5e+17"
    assert [float(v) for v in row.split(",")] == values[0].tolist()
    assert text.splitlines()[0] == "# chaosmeas-kind: flow"
    assert not csv_text(["a"], np.zeros((1, 1))).startswith("#")  # a table, not a record
    with pytest.raises(Exception, match="kind"):
        csv_text(["a"], np.zeros((1, 1)), kind="samples")


@pytest.mark.parametrize("stated", ["flow", "map"])
def test_the_kind_a_file_states_is_the_kind_the_analysis_reads(tmp_path, stated):
    from chaosmeas.analysis.kind import kind_from_metadata
    from chaosmeas.io import read_series

    path = tmp_path / "record.csv"
    values = np.sin(0.37 * np.arange(400.0))
    path.write_text(csv_text(["n", "x1"], np.c_[np.arange(400.0), values], kind=stated))
    series = read_series(path)
    assert kind_from_metadata(series.metadata) == stated


def test_simulate_csv_has_units_kind_and_short_numbers(tmp_path, capsys):
    out = tmp_path / "run.csv"
    _run(["simulate", "model_a", "--duration", "10", "--rate", "10", "--out", str(out)], capsys)
    lines = out.read_text().splitlines()
    assert lines[0] == "# chaosmeas-kind: flow"
    units = next(line for line in lines if line.startswith("# units:"))
    assert "dimensionless" in units and "x1 in m" in units and "x2 in m/s" in units
    assert "0.1," in out.read_text() and "0.10000000000000001" not in out.read_text()
    from chaosmeas.analysis.kind import kind_from_metadata

    assert kind_from_metadata(read_series(out).metadata) == "flow"


def test_bifurcation_csv_is_a_map_named_after_its_parameter(tmp_path, capsys):
    out = tmp_path / "b.csv"
    _run(["bifurcation", "model_b", "--param", "D", "--values", "0.1", "--transient", "2",
          "--points", "3", "--out", str(out)], capsys)  # fmt: skip
    lines = out.read_text().splitlines()
    assert lines[0] == "# chaosmeas-kind: map"
    assert "# transient: 2 section crossings" in lines
    assert any(line.startswith("# parameter: D (damping measure") for line in lines)
    table = pd.read_csv(out, comment="#")
    assert list(table.columns) == ["D", "x1", "x2", "x3", "x4"]
    from chaosmeas.analysis.kind import kind_from_metadata

    assert kind_from_metadata(read_series(out, column="x1").metadata) == "map"


def test_wav_is_16_bit_at_90_percent_and_refuses_a_fractional_rate():
    import io

    from scipy.io import wavfile

    x = np.sin(np.linspace(0, 20, 1000)) + 3.0
    rate, pcm = wavfile.read(io.BytesIO(wav_bytes(x, 1000)))
    assert rate == 1000 and pcm.dtype == np.int16
    assert np.max(np.abs(pcm)) == round(0.9 * 32767)
    with pytest.raises(Exception, match="whole number"):
        wav_bytes(x, 1000.5)


def _help(command: str) -> str:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return " ".join(sub.choices[command].format_help().split())


@pytest.mark.parametrize("command", ["simulate", "bifurcation", "lyapunov", "map"])
def test_transient_means_one_thing_in_every_help(command):
    assert " ".join(TRANSIENT_HELP.split()) in _help(command)


def test_simulate_help_gives_units_and_defaults():
    text = _help("simulate")
    assert "dimensionless" in text and "seconds for beam_C/plate_D" in text
    assert "else 10" in text and "100 pi" in text


def test_time_axis_of_the_paper_models_has_no_unit():
    from chaosmeas.sim.scene import load_scene

    assert "/ s" not in load_scene("model_a").spec.time_label
    assert "dimensionless" in load_scene("model_b").spec.time_label
    assert load_scene("beam_c_regular").spec.time_label == "$t$ / s"
