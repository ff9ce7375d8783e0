"""``chaosmeas simulate`` and ``chaosmeas bifurcation`` end to end (chaosmeas.cli.simulate)."""

import numpy as np
import pandas as pd
import pytest
from scipy.io import wavfile

from chaosmeas.cli import main


def _table(path):
    """A CSV of chaosmeas: ``# key: value`` comment lines, then a header and the rows."""
    return pd.read_csv(path, comment="#")


def _run(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_simulate_model_a_csv_respects_the_stick_line(tmp_path, capsys):
    out = tmp_path / "run.csv"
    code, text, _ = _run(
        ["simulate", "model_a", "--duration", "60", "--rate", "10", "--out", str(out)], capsys
    )
    assert code == 0
    run = _table(out)
    assert list(run.columns) == ["t", "x1", "x2"]
    assert len(run) == 601
    assert np.allclose(np.diff(run["t"]), 0.1, rtol=0, atol=1e-9)
    # figure 8/9: "all phase-plane plots are bounded by the line x' = v0/omega0"
    assert run["x2"].max() <= 1.0 + 1e-9
    # it does reach the line: the motion sticks
    assert run["x2"].max() == pytest.approx(1.0, abs=1e-9)
    assert "stuck" in text and "section" in text


def test_set_reaches_the_model_law_one_circle(tmp_path, capsys):
    """--set mu=0.3 on figure 3c: Delta = (mu0 - mu) F_N/c = 1 m, v0/omega0 = 1 m.

    On the law-I limit cycle (figure 4, shifted coordinates) the block sticks along
    x2 = v0/omega0 from x1 = -Delta to +Delta, then slips on a circle about the
    equilibrium through (Delta, v0/omega0) (eq. 6): |x1| <= R = sqrt(Delta^2 + 1) with
    both extremes reached. With the file's mu = 0.23 (Delta = 1.7) both would differ.
    """
    out = tmp_path / "run.csv"
    argv = ["simulate", "fig3c_law1_violin", "--set", "mu=0.3", "--duration", "40"]
    code, _, _ = _run([*argv, "--rate", "200", "--out", str(out)], capsys)
    assert code == 0
    run = _table(out)
    radius = np.sqrt(2.0)
    # samples every 5 ms miss the exact extreme by at most R (1 - cos(omega dt / 2))
    assert run["x1"].max() == pytest.approx(radius, abs=1e-5)
    assert run["x1"].min() == pytest.approx(-radius, abs=1e-5)
    stuck = run[np.abs(run["x2"] - 1.0) < 1e-12]
    assert stuck["x1"].max() == pytest.approx(1.0, abs=0.005 + 1e-9)
    assert stuck["x1"].min() == pytest.approx(-1.0, abs=0.005 + 1e-9)
    assert stuck["x1"].abs().max() <= 1.0 + 1e-9


def test_simulate_model_b_has_four_columns(tmp_path, capsys):
    out = tmp_path / "b.csv"
    code, _, _ = _run(
        ["simulate", "model_b", "--duration", "30", "--rate", "5", "--out", str(out)], capsys
    )
    assert code == 0
    run = _table(out)
    assert list(run.columns) == ["t", "x1", "x2", "x3", "x4"]
    assert len(run) == 151
    # both masses ride on the belt at most at belt speed while stuck; the fast slip back
    # is below it (model B starts stuck at v0/omega2 = 1)
    assert run[["x2", "x4"]].to_numpy().max() <= 1.0 + 1e-9


def test_wav_is_the_displacement_as_16_bit_pcm(tmp_path, capsys):
    """One WAV format for every command (chaosmeas.io.write): int16, mean removed, peak
    at 90 % of full scale, so the samples are x1 to within half a count."""
    csv, wav = tmp_path / "run.csv", tmp_path / "run.wav"
    base = ["simulate", "model_a", "--duration", "50", "--rate", "20"]
    assert _run([*base, "--out", str(csv)], capsys)[0] == 0
    code, text, _ = _run([*base, "--out", str(wav)], capsys)
    assert code == 0
    rate, audio = wavfile.read(wav)
    assert rate == 20 and audio.dtype == np.int16
    x1 = _table(csv)["x1"].to_numpy()
    assert audio.size == x1.size
    assert np.max(np.abs(audio)) == round(0.9 * 32767)
    expected = (x1 - x1.mean()) / np.max(np.abs(x1 - x1.mean())) * 0.9 * 32767
    assert np.max(np.abs(audio - expected)) <= 0.5 + 1e-9
    assert "no [measurement]" in text


def test_wav_of_a_measured_scene_uses_the_chain_rate(tmp_path, capsys):
    wav = tmp_path / "m.wav"
    argv = ["simulate", "model_a_interferometer", "--duration", "60", "--out", str(wav)]
    code, text, _ = _run(argv, capsys)
    assert code == 0
    rate, audio = wavfile.read(wav)
    # the chain samples at 20 per unit time after a 100 per unit time simulation
    assert rate == 20
    assert audio.size == pytest.approx(60 * 20 + 1, abs=1)
    assert "drift, lowpass, sampling, noise, quantisation" in text


def test_plot_is_a_png(tmp_path, capsys):
    png = tmp_path / "run.png"
    argv = ["simulate", "model_b", "--duration", "20", "--plot", str(png)]
    assert _run(argv, capsys)[0] == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bifurcation_model_a_rows_and_bound(tmp_path, capsys):
    out, png = tmp_path / "points.csv", tmp_path / "bif.png"
    argv = ["bifurcation", "model_a", "--param", "eta", "--values", "2.05:2.15:3"]
    argv += ["--transient", "20", "--points", "12", "--out", str(out), "--plot", str(png)]
    code, text, _ = _run(argv, capsys)
    assert code == 0
    points = _table(out)
    assert list(points.columns) == ["eta", "x1", "x2"]
    assert len(points) == 3 * 12
    assert np.allclose(sorted(set(points["eta"])), [2.05, 2.10, 2.15])
    assert points["x2"].max() <= 1.0 + 1e-9
    assert png.stat().st_size > 0
    assert "3 values" in text


def test_bifurcation_model_a_matches_simulate_sections(tmp_path, capsys):
    """A sweep point is the stroboscopic state at eta t = 2 pi m after the transient: the
    same state a plain run reaches at that time (both located by the same engine)."""
    out = tmp_path / "points.csv"
    argv = ["bifurcation", "model_a", "--param", "excitation.eta", "--values", "2.1"]
    code, _, _ = _run([*argv, "--transient", "3", "--points", "2", "--out", str(out)], capsys)
    assert code == 0
    first = _table(out).iloc[0]
    period = 2 * np.pi / 2.1
    run = tmp_path / "run.csv"
    # sample exactly at t = 3 periods (the rate puts a grid point there)
    argv = ["simulate", "model_a", "--duration", f"{3 * period!r}", "--rate", f"{1 / period!r}"]
    assert _run([*argv, "--out", str(run)], capsys)[0] == 0
    last = _table(run).iloc[-1]
    assert last["t"] == pytest.approx(3 * period, rel=1e-12)
    assert last["x1"] == pytest.approx(first["x1"], abs=1e-8)
    assert last["x2"] == pytest.approx(first["x2"], abs=1e-8)


def test_bifurcation_model_b_over_damping(tmp_path, capsys):
    out = tmp_path / "points.csv"
    argv = ["bifurcation", "model_b", "--param", "D", "--values", "0.1,1.5"]
    code, _, _ = _run([*argv, "--transient", "5", "--points", "6", "--out", str(out)], capsys)
    assert code == 0
    points = _table(out)
    assert list(points.columns) == ["D", "x1", "x2", "x3", "x4"]
    assert len(points) == 12
    # the event section is mass 2's breakaway: there mass 2 is exactly at belt speed
    assert np.allclose(points["x4"], 1.0, atol=1e-9)


@pytest.mark.parametrize(
    ("scene", "param", "value"), [("model_a", "eta", "2.1"), ("model_b", "D", "0.1")]
)
def test_transient_counts_periods_or_crossings(scene, param, value, tmp_path, capsys):
    """--transient P drops the first P section points: forcing periods of a forced scene,
    stick -> slip crossings of an autonomous one; the points after it are unchanged."""
    tables = []
    for transient, points in (("0", 8), ("3", 5)):
        out = tmp_path / f"p{transient}.csv"
        argv = ["bifurcation", scene, "--param", param, "--values", value, "--out", str(out)]
        argv += ["--transient", transient, "--points", str(points)]
        assert _run(argv, capsys)[0] == 0
        tables.append(_table(out).to_numpy())
    assert np.allclose(tables[1], tables[0][3:], rtol=0, atol=1e-9)


# ---- refusals: exit code 2 and one line naming the problem -----------------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "modela"], "did you mean 'model_a'"),
        (["simulate", "model_a", "--set", "etta=2.0"], "did you mean 'eta'"),
        (["simulate", "model_a", "--set", "eta"], "NAME=VALUE"),
        (["simulate", "model_a", "--set", "eta=-1"], "excitation.eta"),
        (["simulate", "model_a", "--out", "run.txt"], ".csv or .wav"),
        (["simulate", "model_a", "--plot", "run.pdf"], ".png"),
        (["simulate", "model_a", "--rate", "-3"], "--rate must be a positive"),
        (["simulate", "model_a", "--rate", "2.5", "--out", "r.wav"], "whole number"),
        (["bifurcation", "model_a", "--param", "D", "--values", "1:2:3", "--out", "p.csv"],
         "no parameter 'D'"),
        (["bifurcation", "model_a", "--param", "eta", "--values", "2:x", "--out", "p.csv"],
         "A:B:N"),
        (["bifurcation", "model_a", "--param", "eta", "--values", "2:3:0", "--out", "p.csv"],
         "positive integer"),
        (["bifurcation", "model_a", "--param", "eta", "--values", "0:1:3", "--out", "p.csv"],
         "excitation.eta = 0.0"),
        (["bifurcation", "model_a", "--param", "rtol", "--values", "1e-8", "--out", "p.csv",
          "--set", "rtol=1e-9"], "numerical setting"),
    ],
)  # fmt: skip
def test_bad_options_exit_2_with_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(argv, capsys)
    assert code == 2
    assert err.count("\n") == 1 and message in err
    # nothing half-written
    assert not any(tmp_path.iterdir())


def test_bad_scene_file_exits_2_naming_the_key(tmp_path, capsys, model_a_toml, edit):
    scene = tmp_path / "bad.toml"
    scene.write_text(edit(model_a_toml, "eta = 2.1", "etta = 2.1"))
    code, _, err = _run(["simulate", str(scene)], capsys)
    assert code == 2
    assert "bad.toml" in err and "'etta'" in err and "did you mean 'eta'" in err


# ---- beam C measured like an interferometer (issue 4, measurement chain) ----------------
def test_beam_scene_writes_a_vibrometer_recording(tmp_path, capsys):
    """The scene's chain ends in fringe counting at fs = 1 kHz: the CSV reads without
    options as micrometres at 1 kHz, every value a whole number of 632.8 nm / 8 steps."""
    from chaosmeas.io import read_series
    from chaosmeas.sim.scene import load_scene

    out = tmp_path / "run.csv"
    code, text, _ = _run(
        ["simulate", "beam_c_regular", "--duration", "1", "--out", str(out)], capsys
    )
    assert code == 0
    lines = out.read_text().splitlines()
    assert next(line for line in lines if not line.startswith("#")) == "time_s,displacement_um"
    series = read_series(out)
    sampling = [e for e in load_scene("beam_c_regular").measurement.effects if e.name == "sampling"]
    assert series.sampling_rate == pytest.approx(sampling[-1].rate, rel=1e-9)
    assert series.unit == "um"
    steps = series.values / (0.6328 / 8)
    assert np.max(np.abs(steps - np.round(steps))) < 1e-6
    # not trivially on the grid: the beam moves through many fringes
    assert np.ptp(np.round(steps)) > 100
    assert "deflection" in text


def test_beam_scene_without_measurement_records_the_bare_states(tmp_path, capsys):
    """No [measurement], no effect: the CSV holds the engine's states, and the deflection
    computed from them is the smooth modal sum, off the fringe grid."""
    from importlib import resources

    from chaosmeas.sim.engine import simulate
    from chaosmeas.sim.models.continuous import beam_deflection
    from chaosmeas.sim.scene import loads_scene

    text = (resources.files("chaosmeas") / "scenes" / "beam_c_regular.toml").read_text()
    bare = text[: text.index("[measurement]")]
    path = tmp_path / "bare.toml"
    path.write_text(bare)
    out = tmp_path / "run.csv"
    argv = ["simulate", str(path), "--duration", "0.2", "--rate", "2000", "--out", str(out)]
    assert _run(argv, capsys)[0] == 0
    run = _table(out)
    scene = loads_scene(bare)
    assert scene.measurement is None
    assert list(run.columns) == ["t", *scene.state_names]
    model = scene.build_model()
    reference = simulate(
        model, scene.y0, 20.2, options=scene.integrator_options(), sample_rate=2000.0,
        event_section_contact=0,
    )  # fmt: skip
    keep = reference.t >= 20.0 - 1e-12
    np.testing.assert_array_equal(run[list(scene.state_names)].to_numpy(), reference.y[keep])
    z = beam_deflection(model, run[list(scene.state_names)].to_numpy())
    steps = z / (632.8e-9 / 8)
    assert np.max(np.abs(steps - np.round(steps))) > 0.1
