"""Bifurcation sweeps and period detection (figures 8 and 11-13 of Popp & Stelter 1990)."""

import numpy as np
import pytest

from chaosmeas.sim.engine import simulate
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_a, model_b
from chaosmeas.sim.period import detect_period
from chaosmeas.sim.sweep import bifurcation, section_points


def test_detect_period_finds_the_smallest_period_and_rejects_aperiodic_points():
    rng = np.random.default_rng(1)
    cycle = rng.normal(size=(3, 2))
    points = np.tile(cycle, (20, 1)) + rng.normal(scale=1e-9, size=(60, 2))
    assert detect_period(points) == 3
    assert detect_period(np.tile(cycle[:1], (10, 1))) == 1
    # the logistic map at r = 4 is chaotic: no period however loose the max_period
    x = np.empty(300)
    x[0] = 0.3
    for i in range(299):
        x[i + 1] = 4 * x[i] * (1 - x[i])
    assert detect_period(x[:, None], max_period=50) is None
    # too few points to confirm a period 3
    assert detect_period(np.tile(cycle, (1, 1))) is None


def _runs(periods, value):
    """Lengths of the runs of consecutive grid points whose period equals ``value``."""
    runs, length = [], 0
    for p in periods:
        if p == value:
            length += 1
        elif length:
            runs.append(length)
            length = 0
    if length:
        runs.append(length)
    return runs


def test_model_a_eta_sweep_has_mode_locked_windows_and_aperiodic_bands():
    """Figure 8: bands without a period are separated by windows of p-periodic motion.
    The grid was chosen from a 126-value exploration over 0.5 <= eta <= 3 (see the
    benchmark results); assert only the qualitative claim."""
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    values = np.round(np.arange(1.36, 2.505, 0.03), 4)
    result = bifurcation(model, "eta", values, [0.0, 1.0], 300, 100, progress=False)
    periods = result.periods
    windows = {p for p in set(periods.tolist()) if p >= 2 and max(_runs(periods, p)) >= 2}
    assert len(windows) >= 3, dict(zip(values, periods))
    assert max(_runs(periods, 0)) >= 2
    # every recorded point stays below belt speed and has the parameter in column 0
    assert result.points[:, 2].max() <= 1.0 + 1e-9
    assert set(np.unique(result.points[:, 0])) <= set(values)
    # the centre of the widest aperiodic band stays aperiodic with a ten times longer
    # transient and fills a set (band edges may turn out long-periodic: field notes)
    zero = np.concatenate([[0], (periods == 0).astype(int), [0]])
    starts, ends = np.flatnonzero(np.diff(zero) == 1), np.flatnonzero(np.diff(zero) == -1)
    widest = np.argmax(ends - starts)
    band = values[(starts[widest] + ends[widest] - 1) // 2]
    long_run = section_points(model_a(1.0, 10.0, 1.0, PAPER_LAW_II, 0.5, band), [0, 1], 3000, 100)
    assert detect_period(long_run) is None
    assert np.unique(np.round(long_run[:, 0], 6)).size > 50


def test_threads_give_the_same_points_as_a_serial_sweep():
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    values = [1.5, 2.05, 2.3, 2.95]
    serial = bifurcation(model, "eta", values, [0, 1], 20, 10, n_jobs=1, progress=False)
    threads = bifurcation(model, "eta", values, [0, 1], 20, 10, n_jobs=2, progress=False)
    np.testing.assert_array_equal(serial.points, threads.points)


def test_model_b_period_one_well_above_critical_band():
    """Figure 11: only p = 1 solutions for D > 0.07 (event section: mass 2 breaking away).

    Not asserted: the paper's p = 1, 2, 4 cascade for 0.06 >= D >= 0.04. Here the p = 1
    orbit persists down to D ~ 0.054 and loses stability there (section spread after 4000
    crossings: 2.6e-8 at D = 0.0540, 3.8e-5 at 0.0538, 1.4e-2 at 0.0537, 4.4 at 0.0536);
    apparent p = 2 at 300 transient crossings (D = 0.0575) was an unconverged transient."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    high = bifurcation(model, "D", [0.12, 0.15, 0.2], [0, 1, 0, 1], 300, 20, progress=False)
    assert high.periods.tolist() == [1, 1, 1]


@pytest.mark.parametrize("D", [1.1, 1.5])
def test_model_b_beyond_critical_damping_only_mass_2_sticks(D):
    """Figure 13: for D > 1 mass 1 remains in pure slip while mass 2 still sticks."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, D, 1.0, PAPER_LAW_II)
    run = simulate(model, [0.0, 1.0, 0.0, 1.0], 1500.0)
    late = run.events.t > 500.0
    sticks = run.events.mode_to == 0
    assert not np.any(sticks & late & (run.events.contact == 0))
    assert np.count_nonzero(sticks & late & (run.events.contact == 1)) > 20
