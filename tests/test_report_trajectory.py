"""A simulated run shows itself in Jupyter (chaosmeas.sim.display): a summary table with
units and a thumbnail of the time history and the phase plane."""

from __future__ import annotations

import base64
import dataclasses
import re

import numpy as np
import pytest

from chaosmeas.sim.display import state_unit, summary_rows, thumbnail_png, trajectory_html
from chaosmeas.sim.engine import simulate
from chaosmeas.sim.scene import load_scene


@pytest.fixture(scope="module")
def run():
    scene = load_scene("model_a")
    return simulate(scene.build_model(), scene.y0, 60.0, sample_rate=20.0)


def test_summary_rows_describe_the_run_with_units(run):
    rows = dict(summary_rows(run))
    assert rows["samples"] == f"{run.t.size} of {len(run.state_names)} states"
    assert rows["time span"].endswith("(dimensionless, ω₀t)")
    assert rows["events (stick, slip, reversal)"] == str(run.n_events)
    for k, name in enumerate(run.state_names):
        low, high = re.match(r"(\S+) to (\S+) ", rows[f"{name} range"]).groups()
        assert float(low) == pytest.approx(run.y[:, k].min(), rel=1e-2, abs=1e-3)
        assert float(high) == pytest.approx(run.y[:, k].max(), rel=1e-2, abs=1e-3)
        assert rows[f"{name} range"].endswith(state_unit(name))
    assert state_unit("x1") == "m" and state_unit("x2") == "m/s"


def test_repr_html_holds_the_table_and_a_decodable_thumbnail(run):
    fragment = trajectory_html(run)
    assert run._repr_html_() == fragment  # what Jupyter shows for a Trajectory
    assert fragment.count("<tr>") == len(summary_rows(run))
    (data,) = re.findall(r'src="data:image/png;base64,([^"]+)"', fragment)
    png = base64.b64decode(data)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png == thumbnail_png(run)
    assert "+-" not in fragment and "None" not in fragment


def test_nothing_to_draw_gives_no_thumbnail(run):
    empty = dataclasses.replace(run, t=np.zeros(0), y=np.zeros((0, run.y.shape[1])))
    assert thumbnail_png(empty) is None
    assert "<img" not in trajectory_html(empty)
