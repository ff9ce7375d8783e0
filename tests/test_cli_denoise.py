"""``chaosmeas denoise FILE --out clean.csv``."""

import numpy as np

from chaosmeas.cli import main
from chaosmeas.datasets.reference_systems import add_observational_noise, henon, white_noise


def _write(path, x, rate=None):
    if rate is None:
        np.savetxt(path, x, header="x", comments="", fmt="%.12g")
    else:
        t = np.arange(x.size) / rate
        np.savetxt(path, np.column_stack([t, x]), delimiter=",", header="time,x",
                   comments="", fmt="%.12g")  # fmt: skip


def test_denoise_writes_the_cleaned_series_and_reports_noise(tmp_path, capsys):
    clean = henon(3000, seed=1)[:, 0]
    noisy = add_observational_noise(clean, 0.05, 4)
    src, out = tmp_path / "rec.csv", tmp_path / "clean.csv"
    _write(src, noisy, rate=100.0)
    assert main(["denoise", str(src), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "noise level before" in text and "correction: rms" in text
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (3000, 3)
    np.testing.assert_allclose(table[:, 1], noisy, rtol=1e-8)
    err_before = np.std(table[:, 1] - clean)
    err_after = np.std(table[:, 2] - clean)
    assert err_after < err_before / 2
    before = float(text.split("noise level before:")[1].split()[0])
    after = float(text.split("noise level after:")[1].split()[0])
    assert after < before / 2


def test_denoise_warns_on_noise(tmp_path, capsys):
    src, out = tmp_path / "noise.csv", tmp_path / "clean.csv"
    _write(src, white_noise(1000, seed=1))
    assert main(["denoise", str(src), "--out", str(out), "--method", "simple"]) == 0
    assert "manufacture structure" in capsys.readouterr().err
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape == (1000, 2)


def test_denoise_bad_input_is_exit_2(tmp_path, capsys):
    src = tmp_path / "short.csv"
    _write(src, henon(20, seed=1)[:, 0])
    assert main(["denoise", str(src), "--out", str(tmp_path / "c.csv")]) == 2
    assert "too short" in capsys.readouterr().err
    _write(src, henon(500, seed=1)[:, 0])
    argv = ["denoise", str(src), "--out", str(tmp_path / "c.csv"), "--manifold-dim", "7"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
    assert not (tmp_path / "c.csv").exists()
