"""Maps and batch analysis on Dask (issue 9), on a LocalCluster of 2 worker processes.

What could go wrong when a computation is split into tasks, shipped to other processes,
retried and written piece by piece: points lost, duplicated, shuffled between grid cells,
computed with other settings than asked, or one bad file aborting a batch. The map tests
compare with the same map computed serially, point by point, in this process.
"""

from __future__ import annotations

import os
import signal
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from chaosmeas.cli import main
from chaosmeas.datasets.reference_systems import henon
from chaosmeas.errors import InputError
from chaosmeas.scale import dask_client
from chaosmeas.scale.maps import (
    MapSettings,
    compute_map,
    map_point,
    parse_axis,
    read_manifest,
    read_map,
    serial_map,
)
from chaosmeas.sim.scene import load_scene

# a tiny map of model A (12 points, eta around figure 8's range): short transients keep it
# cheap; the bookkeeping is under test here, the physics in test_sim_lyapunov/test_sweep
X_AXIS, Y_AXIS = "eta=1.6:2.4:4", "u0=0.3:0.7:3"
SETTINGS = MapSettings(
    transient=20, section_points=12, max_period=4, lyapunov_periods=12, n_blocks=3, chunk_size=5
)
PHYSICS = ["point", "ix", "iy", "eta", "u0", "period", "lambda1", "lambda1_uncertainty",
           "classification", "scene", "error"]  # fmt: skip


def _warm() -> int:
    """Load the compiled engine on a worker (numba cache), so timing-sensitive tests do
    not measure compilation."""
    map_point(load_scene("model_a"), SETTINGS)
    return os.getpid()


@pytest.fixture(scope="module")
def client():
    with dask_client(n_workers=2) as c:
        c.run(_warm)
        yield c


@pytest.fixture(scope="module")
def scene():
    return load_scene("model_a")


@pytest.fixture(scope="module")
def axes(scene):
    return parse_axis(X_AXIS, scene), parse_axis(Y_AXIS, scene)


@pytest.fixture(scope="module")
def serial(scene, axes):
    return serial_map(scene, *axes, SETTINGS)


def test_dask_map_equals_the_serial_map_and_resumes(client, scene, axes, serial, tmp_path):
    x, y = axes
    out = tmp_path / "map.parquet"
    run = compute_map(scene, x, y, SETTINGS, out, client, progress=False)
    # 12 points in chunks of 5: 3 chunks, the last one short
    assert (run.n_points, run.n_chunks, run.computed, run.skipped) == (12, 3, 3, 0)
    table = read_map(out)
    np.testing.assert_array_equal(table["point"], np.arange(12))
    # each cell holds its own parameters (x fastest), not a neighbour's
    np.testing.assert_allclose(table["eta"], np.tile(np.linspace(1.6, 2.4, 4), 3))
    np.testing.assert_allclose(table["u0"], np.repeat(np.linspace(0.3, 0.7, 3), 4))
    pd.testing.assert_frame_equal(table[PHYSICS], serial[PHYSICS])
    # the map is not degenerate: more than one verdict and more than one period occur
    assert table["classification"].nunique() > 1 and table["period"].nunique() > 1

    # resume: a lost part file is recomputed, the others are not touched
    parts = sorted(out.glob("part-*.parquet"))
    kept = {p.name: p.stat().st_mtime_ns for p in parts[1:]}
    parts[0].unlink()
    rerun = compute_map(scene, x, y, SETTINGS, out, client, progress=False)
    assert (rerun.computed, rerun.skipped, rerun.points_computed) == (1, 2, 5)
    assert {p.name: p.stat().st_mtime_ns for p in parts[1:]} == kept
    pd.testing.assert_frame_equal(read_map(out)[PHYSICS], serial[PHYSICS])
    assert not list(out.glob(".*.tmp"))

    # the same folder with other settings is another map: refused, not mixed
    other = replace(SETTINGS, transient=21.0)
    with pytest.raises(InputError, match=r"different map.*settings"):
        compute_map(scene, x, y, other, out, client, progress=False)
    assert read_manifest(out)["settings"]["transient"] == 20.0


def test_killed_worker_still_gives_every_point_exactly_once(client, scene, axes, serial, tmp_path):
    x, y = axes
    settings = replace(SETTINGS, chunk_size=1)
    killed = []
    # the pids up front and the tasks read before the kill: a point takes ~3 ms, less than
    # a client.run round trip, so a worker looked up at the callback is often idle by then
    pids = client.run(os.getpid)

    def kill_a_busy_worker(chunk, n_written):
        if killed:
            return
        busy = {w: keys for w, keys in client.processing().items() if keys}
        assert busy, "no chunk in flight when the worker was to be killed"
        worker, keys = next(iter(busy.items()))
        os.kill(pids[worker], signal.SIGKILL)
        killed.append((pids[worker], keys))

    out = tmp_path / "map.parquet"
    run = compute_map(scene, x, y, settings, out, client, progress=False,
                      on_chunk=kill_a_busy_worker)  # fmt: skip
    assert killed and killed[0][1], "the killed worker had no task in flight"
    assert run.computed == 12 and len(list(out.glob("part-*.parquet"))) == 12
    table = read_map(out)
    assert table["point"].tolist() == list(range(12))  # present, exactly once
    pd.testing.assert_frame_equal(table[PHYSICS], serial[PHYSICS])


def test_cli_map_passes_its_settings_and_writes_the_plot(client, serial, tmp_path, capsys):
    out, png = tmp_path / "m.parquet", tmp_path / "m.png"
    s = SETTINGS
    code = main([
        "map", "model_a", "--x", X_AXIS, "--y", Y_AXIS, "--scheduler",
        client.scheduler.address, "--out", str(out), "--plot", str(png), "--no-progress",
        "--transient", str(s.transient), "--points", str(s.section_points), "--max-period",
        str(s.max_period), "--periods", str(s.lyapunov_periods), "--blocks", str(s.n_blocks),
        "--chunk", "7",
    ])  # fmt: skip
    assert code == 0
    pd.testing.assert_frame_equal(read_map(out)[PHYSICS], serial[PHYSICS])
    assert png.stat().st_size > 1000
    assert "12 points in 2 chunks" in capsys.readouterr().out


def test_period_only_map_makes_no_lyapunov_claim(scene, axes, serial):
    x, _ = axes
    y = parse_axis("u0=0.7:0.7:1", scene)
    settings = replace(SETTINGS, quantities=("period",))
    table = serial_map(scene, x, y, settings)
    both = serial[serial["iy"] == 2].reset_index(drop=True)
    np.testing.assert_array_equal(table["period"], both["period"])  # same protocol
    assert table["lambda1"].isna().all()
    expected = np.where(both["period"] > 0, "periodic", "unresolved")
    np.testing.assert_array_equal(table["classification"], expected)


@pytest.mark.parametrize(
    "text, words",
    [("eta=0.5:3", "START:STOP:N"), ("eta=-1:2:4", None), ("x1=0:1:3", "not a model"),
     ("etta=1:2:3", "did you mean 'eta'")],
)  # fmt: skip
def test_bad_axes_are_refused_before_anything_runs(scene, text, words, tmp_path):
    other = parse_axis("u0=0.1:0.2:2", scene)
    with pytest.raises(InputError, match=words) as info:
        x = parse_axis(text, scene)
        compute_map(scene, x, other, SETTINGS, tmp_path / "m", client=None)
    assert not (tmp_path / "m").exists()
    assert str(info.value)


# --------------------------------------------------------------------------------------
# batch analysis
# --------------------------------------------------------------------------------------
def test_batch_with_two_corrupt_files_returns_a_row_for_every_file(client, tmp_path, capsys):
    rate = 1000.0
    x = henon(5000, seed=1)[:, 0]
    good = tmp_path / "henon.csv"
    good.write_text("# sample rate: 1000 Hz\nx\n" + "".join(f"{v:.17g}\n" for v in x))
    t = np.arange(5000) / rate
    sine = tmp_path / "sine.csv"
    sine.write_text("# sample rate: 1000 Hz\nx\n" + "".join(
        f"{v:.17g}\n" for v in np.sin(2 * np.pi * 7.3 * t)))  # fmt: skip
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes(b"\x00\xff not a recording \x13\x37" * 50)
    truncated = tmp_path / "cut.wav"
    truncated.write_bytes(b"RIFF\x24\x08\x00\x00WAVEfmt \x10\x00")
    paths = [good, garbage, sine, truncated]
    out = tmp_path / "results.parquet"
    code = main(["analyse-batch", *map(str, paths), "--scheduler", client.scheduler.address,
                 "--out", str(out), "--preset", "fast"])  # fmt: skip
    assert code == 0
    table = pd.read_parquet(out)
    assert table["path"].tolist() == [str(p) for p in paths]  # every file, in order
    failed = table["error"].notna().tolist()
    assert failed == [False, True, False, True]
    assert table.loc[[1, 3], "error_type"].tolist() == ["InputError", "InputError"]
    assert table.loc[[1, 3], "verdict"].isna().all()
    # the good rows carry the analysis: Hénon's D2 = 1.22, a sine is regular
    henon_row, sine_row = table.loc[0], table.loc[2]
    assert henon_row["verdict"] == "chaotic"
    assert abs(henon_row["d2"] - 1.22) < 3 * max(henon_row["d2_uncertainty"], 0.03)
    assert sine_row["verdict"] == "regular"
    assert henon_row["n_samples"] == 5000 and henon_row["sampling_rate_hz"] == rate
    captured = capsys.readouterr()
    assert "2 failed" in captured.out
    # the progress bar is on by default and silent off a terminal (no bar in a log)
    assert "%|" not in captured.err and "analyse-batch:" not in captured.err
    assert "Completed" not in captured.out  # Dask's text bar, which printed 89 lines
