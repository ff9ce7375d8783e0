"""The one warm-up protocol (chaosmeas.sim.protocols): what a transient counts, and
Lyapunov blocks of whole orbits on a periodic orbit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chaosmeas.errors import InputError
from chaosmeas.sim import protocols
from chaosmeas.sim.scene import load_scene


def test_forced_transient_drops_whole_forcing_periods():
    scene = load_scene("model_a")
    model = scene.build_model()
    long = protocols.section_run(model, scene.y0, 0, 6, section=scene.section)
    short = protocols.section_run(model, scene.y0, 4, 2, section=scene.section)
    assert np.allclose(short.points, long.points[4:], rtol=0, atol=1e-9)
    period = protocols.period_length(model)
    assert np.allclose(np.diff(long.times), period, rtol=1e-12)
    assert protocols.transient_unit(model) == "forcing periods"


def test_autonomous_transient_drops_section_crossings():
    scene = load_scene("model_b")
    model = scene.build_model()
    long = protocols.section_run(model, scene.y0, 0, 5, section=scene.section)
    short = protocols.section_run(model, scene.y0, 3, 2, section=scene.section)
    assert np.allclose(short.points, long.points[3:], rtol=0, atol=1e-9)
    assert protocols.transient_unit(model) == "section crossings"
    t, _ = protocols.warm_up(model, scene.y0, 3, section=scene.section)
    assert t == pytest.approx(long.times[2], rel=1e-12)
    with pytest.raises(InputError, match="transient"):
        protocols.section_run(model, scene.y0, -1, 2)


def test_whole_orbit_blocks_remove_the_phase_of_a_periodic_orbit():
    """S(t) = lambda t + a sin(2 pi t / orbit): blocks of whole orbits give lambda exactly,
    equal blocks that cut the orbit do not."""
    orbit, lam = 2.0 * 2 * math.pi / 1.7, -0.18
    t = np.arange(1, 16 * 300 + 1) * (2 * math.pi / 1.7 / 16)
    summed = lam * t + 0.3 * np.sin(2 * math.pi * t / orbit)
    running = np.column_stack([t, summed / t])
    blocks, k = protocols.whole_orbit_blocks(running, orbit, 10)
    assert k == 14
    assert np.allclose(blocks, lam, rtol=0, atol=1e-12)
    cut = np.diff(summed[np.linspace(0, t.size - 1, 11).astype(int)])
    assert np.ptp(cut) > 1e-3
    assert protocols.whole_orbit_blocks(running[:40], orbit, 10) is None


def test_lyapunov_of_a_period_2_orbit_uses_whole_orbits():
    scene = load_scene("model_a").with_overrides({"excitation.eta": 1.7})
    spectrum = protocols.lyapunov_after(
        scene.build_model(), scene.y0, 200, 100, section=scene.section, n_blocks=5
    )
    assert any("p = 2" in note for note in spectrum.notes)
    assert spectrum.classification == "periodic"
    assert np.ptp(spectrum.block_estimates) < 1e-3 * abs(spectrum.lambda1)
