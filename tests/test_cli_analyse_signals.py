"""Several signals in one file (issue 17) and one library entry point for the CLI and the
batch (issue 13): ``analyse_file`` behind ``analyse-file --column all`` and
``scale.batch.analyse_one``, one result per signal, a failing signal reported beside the
others."""

from __future__ import annotations

import json

import numpy as np
import pytest

from chaosmeas.analysis.recording import analyse_file, signal_folders
from chaosmeas.cli import main
from chaosmeas.datasets.reference_systems import henon
from chaosmeas.errors import InputError
from chaosmeas.scale.batch import BatchSettings, analyse_one

N = 2000
RATE = 1000.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    x = henon(N, seed=1)[:, 0]
    t = np.arange(N) / RATE
    force = np.sin(2 * np.pi * 7.3 * t)
    path = tmp_path_factory.mktemp("signals") / "bench.csv"
    path.write_text(
        "time_s,force_N,level_V,displacement_um\n"
        + "".join(f"{a:.4f},{f:.9g},1.5,{b:.17g}\n" for a, f, b in zip(t, force, x))
    )
    return path


@pytest.fixture(scope="module")
def cli_all(recording, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    code = main(["analyse-file", str(recording), "--column", "all", "--preset", "fast",
                 "--json", str(out / "r.json"), "--out", str(out / "rep"), "--no-plots",
                 "--quiet"])  # fmt: skip
    return code, json.loads((out / "r.json").read_text()), out


def test_default_reads_the_displacement_and_names_the_others(recording):
    result = analyse_file(recording, preset="fast").single
    assert result.signal == "displacement_um"
    assert result.series.metadata["choice"] == "a displacement by its unit 'um'"
    assert any("force_N" in w and "level_V" in w for w in result.series.warnings)


def test_column_all_gives_one_result_per_signal_and_the_failure_beside_them(cli_all):
    code, data, out = cli_all
    assert code == 0
    assert data["signals"] == ["force_N", "level_V", "displacement_um"]
    by_signal = {r["signal"]: r for r in data["results"]}
    assert list(by_signal) == data["signals"]
    assert "constant" in by_signal["level_V"]["error"]  # not analysed, and says why
    assert by_signal["displacement_um"]["verdict"] == "chaotic"
    assert by_signal["force_N"]["correlation_dimension"]["value"] is not None
    # one report folder per analysed signal
    assert (out / "rep" / "displacement_um" / "summary.json").is_file()
    assert (out / "rep" / "force_N" / "summary.json").is_file()
    assert not (out / "rep" / "level_V").exists()


def test_library_and_cli_and_batch_give_the_same_numbers(recording, cli_all):
    _, data, _ = cli_all
    cli = {
        r["signal"]: (r.get("correlation_dimension") or {}).get("value") for r in data["results"]
    }
    lib = analyse_file(recording, columns=["force_N", "displacement_um"], preset="fast")
    assert [r.signal for r in lib.results] == ["force_N", "displacement_um"]
    for r in lib.results:
        assert r.analysis.dimension.value == cli[r.signal]
    rows = analyse_one(str(recording), BatchSettings(preset="fast", column="all", plots=False))
    assert [row["signal"] for row in rows] == data["signals"]
    assert [row["d2"] for row in rows] == [cli[s] for s in data["signals"]]
    assert rows[1]["error_type"] == "InputError" and rows[0]["error"] is None


def test_one_named_signal_that_fails_is_an_input_error(recording, capsys):
    with pytest.raises(InputError, match="constant"):
        analyse_file(recording, columns="level_V", preset="fast")
    assert main(["analyse-file", str(recording), "--column", "level_V", "--quiet"]) == 2
    assert "constant" in capsys.readouterr().err


def test_column_and_channel_together_are_refused(recording):
    with pytest.raises(InputError, match="not both"):
        analyse_file(recording, columns="force_N", channel="0")


def test_signal_folders_are_safe_and_distinct():
    assert signal_folders(["group/a b", "group/a_b", "", "x"]) == [
        "group_a_b", "group_a_b-2", "signal", "x",
    ]  # fmt: skip


def test_every_channel_of_a_tdms_file(tmp_path, capsys):
    nptdms = pytest.importorskip("nptdms")
    x = henon(N, seed=2)[:, 0]
    path = tmp_path / "bench.tdms"
    props = {"wf_increment": 1 / RATE}
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([
            nptdms.ChannelObject("run", "a", x, properties={**props, "unit_string": "V"}),
            nptdms.ChannelObject("run", "b", np.sin(0.05 * np.arange(N)),
                                 properties={**props, "unit_string": "V"}),
        ])  # fmt: skip
    out = tmp_path / "r.json"
    # --column all on a file of channels means every channel
    code = main(["analyse-file", str(path), "--column", "all", "--preset", "fast",
                 "--json", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    data = json.loads(out.read_text())
    assert [r["signal"] for r in data["results"]] == ["run/a", "run/b"]
    assert all(r["sampling_rate_hz"] == RATE for r in data["results"])
    assert data["results"][0]["verdict"] == "chaotic"


def test_a_file_that_states_its_kind_is_analysed_as_that_kind(tmp_path):
    x = henon(N, seed=3)[:, 0]
    path = tmp_path / "section.csv"
    path.write_text("# chaosmeas-kind: map\nx\n" + "".join(f"{v!r}\n" for v in x.tolist()))
    result = analyse_file(path, preset="fast").single
    assert result.series.metadata["kind"] == "map"
    assert result.analysis.kind.kind == "map" and result.analysis.kind.source == "file"
    assert result.analysis.delay.samples == 1  # a map is embedded with delay 1
    bad = tmp_path / "bad.csv"
    bad.write_text("# chaosmeas-kind: mystery\nx\n" + "".join(f"{v!r}\n" for v in x.tolist()))
    with pytest.raises(InputError, match=r"'flow'.*'map'"):
        analyse_file(bad, preset="fast")
