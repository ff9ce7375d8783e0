"""Reference signals: each generator reproduces a property of its system known independently
of this code (the map equations, a tight-tolerance ODE solution, a known limit-cycle
amplitude and period, AR(1) moments, a 1/f spectral slope)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from chaosmeas.datasets import reference_systems as rs
from chaosmeas.errors import InputError


def test_henon_orbit_obeys_the_map_and_stays_on_the_attractor():
    a, b = 1.4, 0.3
    orbit = rs.henon(5000, a, b, seed=3)
    x, y = orbit[:, 0], orbit[:, 1]
    np.testing.assert_allclose(x[1:], 1.0 - a * x[:-1] ** 2 + y[:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[1:], b * x[:-1], rtol=0, atol=1e-12)
    # the attractor's extent (Hénon 1976): |x| < 1.3, and the orbit visits both ends
    assert np.abs(x).max() < 1.3
    assert x.min() < -1.2 and x.max() > 1.2


def test_henon_seeds_give_different_orbits():
    assert not np.allclose(rs.henon(100, seed=1), rs.henon(100, seed=2))
    np.testing.assert_array_equal(rs.henon(100, seed=1), rs.henon(100, seed=1))


def _lorenz_rhs(t, s, sigma=10.0, rho=28.0, beta=8.0 / 3.0):
    return [sigma * (s[1] - s[0]), s[0] * (rho - s[2]) - s[1], s[0] * s[1] - beta * s[2]]


def _rossler_rhs(t, s, a=0.2, b=0.2, c=5.7):
    return [-s[1] - s[2], s[0] + a * s[1], b + s[2] * (s[0] - c)]


@pytest.mark.parametrize(
    ("generator", "rhs", "dt", "start"),
    [
        (rs.lorenz, _lorenz_rhs, 0.01, (1.0, 1.0, 20.0)),
        (rs.rossler, _rossler_rhs, 0.1, (1.0, 1.0, 0.0)),
    ],
)
def test_flows_match_a_tight_tolerance_reference_solution(generator, rhs, dt, start):
    # over 2 time units chaos amplifies errors by < e^2, so RK4 must agree to ~1e-6
    n = round(2.0 / dt)
    ours = generator(n, dt=dt, transient=0)
    t_eval = dt * np.arange(1, n + 1)
    ref = solve_ivp(rhs, (0, t_eval[-1]), start, t_eval=t_eval, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ours, ref.y.T, rtol=0, atol=1e-6 * np.abs(ref.y).max())


def test_lorenz_statistics_of_the_attractor():
    s = rs.lorenz(20000)
    # x -> -x symmetry of the equations: <x> = 0 over many lobe switches; and the mean
    # height of the attractor, <z> = 23.5 (e.g. Sparrow 1982), to within sampling error
    assert abs(s[:, 0].mean()) < 1.0
    assert s[:, 2].mean() == pytest.approx(23.5, abs=0.5)


def test_mackey_glass_sampling_and_step_convergence():
    fine = rs.mackey_glass(200, sample_interval=0.5, transient=0)
    coarse = rs.mackey_glass(100, sample_interval=1.0, transient=0)
    # same integration grid: sampling every second point is exactly the coarse series
    np.testing.assert_array_equal(fine[1::2], coarse)
    half_step = rs.mackey_glass(100, step=0.05, transient=0)
    # before chaos has separated them, step halving changes the solution only slightly
    assert np.max(np.abs(half_step[:50] - coarse[:50])) < 1e-4
    long = rs.mackey_glass(3000)
    assert 0.2 < long.min() and long.max() < 1.5  # the attractor of tau = 17


def test_mackey_glass_refuses_a_step_that_does_not_divide_tau():
    with pytest.raises(InputError, match="divide"):
        rs.mackey_glass(10, tau=17.05, step=0.1)


def test_van_der_pol_limit_cycle_amplitude_and_period():
    dt = 0.01
    x = rs.noisy_limit_cycle(20000, dt=dt, noise=0.0)
    # mu = 1: amplitude 2.0086, period 6.6633 (e.g. Strogatz, Nonlinear Dynamics, sec. 7.6)
    assert x.max() == pytest.approx(2.0086, abs=2e-3)
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    frac = -x[up] / (x[up + 1] - x[up])
    crossings = (up + frac) * dt
    assert np.mean(np.diff(crossings)) == pytest.approx(6.6633, abs=2e-3)


def test_observational_noise_has_the_requested_fraction_of_the_spread():
    x = rs.lorenz(10000)[:, 0]
    y = rs.add_observational_noise(x, 0.05, 7)
    assert np.std(y - x) == pytest.approx(0.05 * np.std(x), rel=0.03)
    assert np.array_equal(x, rs.lorenz(10000)[:, 0])  # input untouched


def test_ar1_moments():
    phi, n = 0.95, 100_000
    x = rs.ar1(n, phi, seed=5)
    assert np.var(x) == pytest.approx(1.0 / (1.0 - phi**2), rel=0.1)
    r1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert r1 == pytest.approx(phi, abs=0.01)


def test_ar1_refuses_a_non_stationary_coefficient():
    with pytest.raises(InputError, match="stationary"):
        rs.ar1(100, 1.0)


def test_pink_noise_has_a_one_over_f_spectrum():
    x = rs.pink_noise(2**16, seed=2)
    f = np.fft.rfftfreq(x.size)[1:]
    p = np.abs(np.fft.rfft(x))[1:] ** 2
    slope = np.polyfit(np.log(f), np.log(p), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.05)
    assert np.std(x) == pytest.approx(1.0)


def test_white_noise_is_uncorrelated():
    x = rs.white_noise(50_000, seed=1)
    assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 4 / np.sqrt(x.size)
