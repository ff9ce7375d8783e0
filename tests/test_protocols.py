"""The one warm-up protocol (chaosmeas.sim.protocols): what a transient counts, and
Lyapunov blocks of whole orbits on a periodic orbit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chaosmeas.errors import InputError
from chaosmeas.sim import engine, protocols
from chaosmeas.sim.scene import load_scene
from chaosmeas.sim.tangent import state_run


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


def _same_warm_up(model, scene, transient):
    """The warm-up on the engine and on the tangent driver (state_run), asserted the same
    bit for bit; returns its (t, y)."""
    warm = [
        protocols.warm_up(model, scene.y0, transient, section=scene.section, simulator=run)
        for run in (engine.simulate, state_run)
    ]
    assert warm[0][0] == warm[1][0]
    np.testing.assert_array_equal(warm[0][1], warm[1][1])
    return warm[0]


@pytest.mark.parametrize(("eta", "period"), [(0.8, 1), (1.7, 2), (2.1, 8), (1.2, None)])
def test_the_probe_on_the_tangent_driver_is_the_engines(eta, period):
    """lyapunov_after warms up and probes the section on the tangent driver (state_run):
    the same warm-up state and section points bit for bit, so the same period (1, 2, 8
    and none found here)."""
    scene = load_scene("model_a").with_overrides({"excitation.eta": eta})
    model = scene.build_model()
    t, y = _same_warm_up(model, scene, 300)
    probes = [
        protocols.section_period(
            model, y, 0.0, 48, max_period=16, section=scene.section, t0=t, simulator=simulator
        )
        for simulator in (engine.simulate, state_run)
    ]
    np.testing.assert_array_equal(probes[1].points, probes[0].points)
    np.testing.assert_array_equal(probes[1].times, probes[0].times)
    assert probes[0].points.shape == (48, 2)
    assert probes[1].period == probes[0].period == period


def test_the_autonomous_warm_up_on_the_tangent_driver_is_the_engines():
    scene = load_scene("model_b")
    model = scene.build_model()
    _same_warm_up(model, scene, 40)


@pytest.mark.parametrize("method", ["DP54", "DOP853"])
@pytest.mark.parametrize("name", ["model_a", "model_b"])
def test_a_lyapunov_run_does_not_run_the_engines_kernel(name, method, monkeypatch):
    """Warm-up, exponents and section probe all run on the tangent driver: a first
    ``chaosmeas lyapunov`` compiles that one kernel (issue 16)."""
    from chaosmeas.sim.engine import IntegratorOptions

    scene = load_scene(name)

    def engine_kernel(*args):
        raise AssertionError("the engine's kernel ran")

    monkeypatch.setattr(engine, "integrate", engine_kernel)
    spectrum = protocols.lyapunov_after(
        scene.build_model(), scene.y0, 30, 40, section=scene.section,
        options=IntegratorOptions(method=method), n_blocks=4,
    )  # fmt: skip
    assert math.isfinite(spectrum.lambda1)
