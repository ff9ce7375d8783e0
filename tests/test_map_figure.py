"""map.png reads as a map of motions (issue 14): one labelled colour per period, distinct
colours for chaos and quasi-periodic motion; progress bars silent off a terminal."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
from matplotlib import colors

from chaosmeas.scale.maps import MOTION_COLOURS, map_figure, motion_of
from chaosmeas.scale.progress import progress_bar


def _table() -> pd.DataFrame:
    cells = [(1, -0.2, "periodic"), (2, -0.05, "periodic"), (0, 0.03, "chaotic"),
             (0, 0.0, "quasi-periodic"), (0, -0.01, "periodic"), (3, -0.1, "periodic")]  # fmt: skip
    rows = []
    for k, (p, lam, verdict) in enumerate(cells * 2):
        ix, iy = k % 4, k // 4
        rows.append({"ix": ix, "iy": iy, "eta": 1.5 + 0.1 * ix, "u0": 0.2 * iy, "period": p,
                     "lambda1": lam, "classification": verdict})  # fmt: skip
    return pd.DataFrame(rows)


def test_motion_of_a_cell():
    assert motion_of(2, "periodic") == "p = 2"
    assert motion_of(0, "chaotic") == "chaotic"
    assert motion_of(None, "quasi-periodic") == "quasi-periodic"
    assert motion_of(0, "periodic") == "no period found"
    assert motion_of(float("nan"), "unresolved") == "no period found"
    assert motion_of(1, "error") == "error"


def test_map_legend_names_every_motion_in_its_own_colour():
    figure = map_figure(_table(), "eta", "u0", title="test")
    motion_axes = figure.axes[0]
    legend = motion_axes.get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == ["p = 1", "p = 2", "p = 3", "chaotic", "quasi-periodic", "no period found"]
    faces = [colors.to_hex(h.get_facecolor()) for h in legend.legend_handles]
    assert len(set(faces)) == len(faces)
    assert faces[3] == colors.to_hex(MOTION_COLOURS["chaotic"])
    # the image shows those colours, cell by cell (row 0: p = 1, p = 2, chaotic, torus)
    image = motion_axes.get_images()[0]
    rgba = image.to_rgba(image.get_array())
    assert colors.to_hex(rgba[0, 2]) == faces[3]
    assert colors.to_hex(rgba[0, 3]) == faces[4]
    # lambda1: a weakly positive cell saturates red even beside a strongly negative one
    lam_image = figure.axes[1].get_images()[0]
    red = lam_image.to_rgba(np.array([[0.03]]))[0, 0]
    assert red[0] > 0.35 and red[2] < 0.2
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    assert buffer.getvalue()[:4] == b"\x89PNG"


def test_progress_bar_is_silent_off_a_terminal(capsys):
    bar = progress_bar(3, "map", "chunk")
    for _ in range(3):
        bar.update(1)
    bar.close()
    assert capsys.readouterr().err == ""
    assert progress_bar(3, "map", "chunk", enabled=False).disable
