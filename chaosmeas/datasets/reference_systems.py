"""Reference signals with known character, for tests, benchmarks and the synthetic data set.

Deterministic chaos (Hénon map, Lorenz, Rössler, Mackey–Glass), regular motion (a noisy
limit cycle of the van der Pol oscillator) and stochastic processes (white, AR(1) and 1/f
noise). Flows are integrated with a fixed-step classical Runge–Kutta scheme (several
sub-steps per sample) so that a series is reproducible bit for bit and cheap to make.

Every random thing takes a ``seed`` (or a ``numpy.random.Generator``). For the chaotic
systems a seed perturbs the initial condition, so different seeds give different
trajectories on the same attractor; ``seed=None`` uses the textbook initial condition.

Literature values of the correlation dimension D2 these systems should reproduce:
Hénon (a=1.4, b=0.3) 1.22 (Grassberger & Procaccia 1983), Lorenz (10, 28, 8/3) 2.05,
Rössler (0.2, 0.2, 5.7) about 2.0, Mackey–Glass tau=17 about 2.1.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from chaosmeas.errors import InputError

__all__ = [
    "add_observational_noise",
    "ar1",
    "henon",
    "lorenz",
    "mackey_glass",
    "noisy_limit_cycle",
    "pink_noise",
    "rossler",
    "white_noise",
]


def _check_length(n: int, transient: int = 0) -> None:
    if int(n) != n or n < 1:
        raise InputError(f"series length n must be a positive integer, got {n!r}")
    if int(transient) != transient or transient < 0:
        raise InputError(f"transient must be a non-negative integer, got {transient!r}")


def _perturbed(initial: tuple[float, ...], seed, scale: float) -> np.ndarray:
    """Textbook initial condition, or a seed-dependent perturbation of it."""
    x0 = np.asarray(initial, dtype=np.float64)
    if seed is None:
        return x0
    rng = np.random.default_rng(seed)
    return x0 + scale * rng.uniform(-1.0, 1.0, size=x0.shape)


# ---------------------------------------------------------------------------------------
# maps


@njit(cache=True)
def _henon_orbit(n, a, b, x, y, transient):
    out = np.empty((n, 2))
    for i in range(transient + n):
        x, y = 1.0 - a * x * x + y, b * x
        if i >= transient:
            out[i - transient, 0] = x
            out[i - transient, 1] = y
    return out


def henon(
    n: int,
    a: float = 1.4,
    b: float = 0.3,
    *,
    transient: int = 1000,
    seed: int | None = None,
) -> np.ndarray:
    """Orbit of the Hénon map x' = 1 - a x^2 + y, y' = b x (Hénon 1976), shape (n, 2).

    Column 0 is the usual observable x. D2 = 1.22 for the classical a = 1.4, b = 0.3.
    """
    _check_length(n, transient)
    x0, y0 = _perturbed((0.1, 0.0), seed, 0.05)
    orbit = _henon_orbit(int(n), float(a), float(b), x0, y0, int(transient))
    if not np.all(np.isfinite(orbit)):
        raise InputError(
            f"the Hénon orbit for a={a}, b={b} escaped to infinity; "
            "use parameters with a bounded attractor (e.g. a=1.4, b=0.3)"
        )
    return orbit


# ---------------------------------------------------------------------------------------
# flows: classical RK4 with `substeps` steps per sample, one compiled loop per system


@njit(cache=True)
def _lorenz_rhs(s, sigma, rho, beta, out):
    out[0] = sigma * (s[1] - s[0])
    out[1] = s[0] * (rho - s[2]) - s[1]
    out[2] = s[0] * s[1] - beta * s[2]


@njit(cache=True)
def _rossler_rhs(s, a, b, c, out):
    out[0] = -s[1] - s[2]
    out[1] = s[0] + a * s[1]
    out[2] = b + s[2] * (s[0] - c)


@njit(cache=True)
def _vanderpol_rhs(s, mu, unused1, unused2, out):
    out[0] = s[1]
    out[1] = mu * (1.0 - s[0] * s[0]) * s[1] - s[0]


@njit(cache=True)
def _integrate_rk4(system, state, p1, p2, p3, dt, substeps, n, transient):
    """Sample a 3-parameter autonomous flow every dt with RK4 (system: 0 Lorenz,
    1 Rössler, 2 van der Pol). One loop serves all so there is one thing to verify."""
    d = state.shape[0]
    h = dt / substeps
    k1 = np.empty(d)
    k2 = np.empty(d)
    k3 = np.empty(d)
    k4 = np.empty(d)
    tmp = np.empty(d)
    s = state.copy()
    out = np.empty((n, d))
    for i in range(transient + n):
        for _ in range(substeps):
            for stage in range(4):
                if stage == 0:
                    tmp[:] = s
                    kk = k1
                elif stage == 1:
                    for j in range(d):
                        tmp[j] = s[j] + 0.5 * h * k1[j]
                    kk = k2
                elif stage == 2:
                    for j in range(d):
                        tmp[j] = s[j] + 0.5 * h * k2[j]
                    kk = k3
                else:
                    for j in range(d):
                        tmp[j] = s[j] + h * k3[j]
                    kk = k4
                if system == 0:
                    _lorenz_rhs(tmp, p1, p2, p3, kk)
                elif system == 1:
                    _rossler_rhs(tmp, p1, p2, p3, kk)
                else:
                    _vanderpol_rhs(tmp, p1, p2, p3, kk)
            for j in range(d):
                s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if i >= transient:
            out[i - transient, :] = s
    return out


def _flow(system, initial, params, n, dt, substeps, transient, seed, scale):
    _check_length(n, transient)
    if not dt > 0:
        raise InputError(f"sampling interval dt must be positive, got {dt!r}")
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps must be a positive integer, got {substeps!r}")
    s0 = _perturbed(initial, seed, scale)
    p = [float(v) for v in params] + [0.0] * (3 - len(params))
    return _integrate_rk4(
        system, s0, p[0], p[1], p[2], float(dt), int(substeps), int(n), int(transient)
    )


def lorenz(
    n: int,
    dt: float = 0.01,
    sigma: float = 10.0,
    rho: float = 28.0,
    beta: float = 8.0 / 3.0,
    *,
    substeps: int = 4,
    transient: int = 5000,
    seed: int | None = None,
) -> np.ndarray:
    """Lorenz (1963) flow sampled every ``dt`` time units, shape (n, 3) = (x, y, z).

    RK4 with step dt/substeps (2.5e-3 by default: local error ~1e-10, far below the
    attractor's own divergence over a sampling interval). D2 = 2.05 for the classical
    parameters (Grassberger & Procaccia 1983).
    """
    return _flow(0, (1.0, 1.0, 20.0), (sigma, rho, beta), n, dt, substeps, transient, seed, 1.0)


def rossler(
    n: int,
    dt: float = 0.1,
    a: float = 0.2,
    b: float = 0.2,
    c: float = 5.7,
    *,
    substeps: int = 10,
    transient: int = 2000,
    seed: int | None = None,
) -> np.ndarray:
    """Rössler (1976) flow sampled every ``dt`` time units, shape (n, 3) = (x, y, z)."""
    return _flow(1, (1.0, 1.0, 0.0), (a, b, c), n, dt, substeps, transient, seed, 0.5)


@njit(cache=True)
def _mackey_glass_series(n, tau_steps, steps_per_sample, h, beta, gamma, power, x0, transient):
    # Ring buffer of the last tau_steps values on the integration grid; the delayed term
    # at half steps is the mean of its two neighbours (linear interpolation), which keeps
    # RK4's order for the smooth solutions of this equation.
    hist = np.full(tau_steps + 1, x0)
    head = tau_steps  # index of x(t); x(t - tau) sits at head + 1 (mod length)
    length = tau_steps + 1
    x = x0
    out = np.empty(n)
    total = (transient + n) * steps_per_sample
    for k in range(total):
        xd0 = hist[(head + 1) % length]
        xd1 = hist[(head + 2) % length]
        xdh = 0.5 * (xd0 + xd1)
        f0 = beta * xd0 / (1.0 + xd0**power)
        fh = beta * xdh / (1.0 + xdh**power)
        f1 = beta * xd1 / (1.0 + xd1**power)
        k1 = f0 - gamma * x
        k2 = fh - gamma * (x + 0.5 * h * k1)
        k3 = fh - gamma * (x + 0.5 * h * k2)
        k4 = f1 - gamma * (x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        head = (head + 1) % length
        hist[head] = x
        i = (k + 1) // steps_per_sample - 1 - transient
        if (k + 1) % steps_per_sample == 0 and i >= 0:
            out[i] = x
    return out


def mackey_glass(
    n: int,
    tau: float = 17.0,
    sample_interval: float = 1.0,
    beta: float = 0.2,
    gamma: float = 0.1,
    power: float = 10.0,
    *,
    step: float = 0.1,
    transient: int = 1000,
    seed: int | None = None,
) -> np.ndarray:
    """Mackey & Glass (1977) delay equation dx/dt = beta x(t-tau)/(1+x(t-tau)^p) - gamma x,
    sampled every ``sample_interval``; shape (n,). tau = 17 gives a chaotic attractor with
    D2 about 2.1 (Grassberger & Procaccia 1983).

    ``step`` must divide both tau and the sampling interval: the delayed value then falls
    on the integration grid and needs no interpolation at the step ends.
    """
    _check_length(n, transient)
    tau_steps = round(tau / step)
    per_sample = round(sample_interval / step)
    if (
        tau_steps < 1
        or per_sample < 1
        or not (
            np.isclose(tau_steps * step, tau) and np.isclose(per_sample * step, sample_interval)
        )
    ):
        raise InputError(
            f"step={step} must divide tau={tau} and sample_interval={sample_interval}; "
            "choose e.g. step=0.1 with tau and sample_interval multiples of it"
        )
    x0 = float(_perturbed((1.2,), seed, 0.1)[0])
    return _mackey_glass_series(
        int(n), tau_steps, per_sample, float(step), beta, gamma, power, x0, int(transient)
    )


# ---------------------------------------------------------------------------------------
# regular motion


def noisy_limit_cycle(
    n: int,
    dt: float = 0.2,
    mu: float = 1.0,
    noise: float = 0.05,
    *,
    transient: int = 500,
    seed: int | None = 0,
) -> np.ndarray:
    """Displacement of the van der Pol oscillator x'' - mu (1 - x^2) x' + x = 0 on its
    limit cycle (period 6.66 for mu = 1, i.e. ~33 samples at dt = 0.2), plus Gaussian
    observational noise of ``noise`` times the signal's standard deviation; shape (n,).

    A periodic, non-sinusoidal signal (odd harmonics): the textbook *regular* case, D2 = 1.
    """
    orbit = _flow(2, (2.0, 0.0), (mu,), n, dt, 10, transient, None, 0.0)
    return add_observational_noise(orbit[:, 0], noise, np.random.default_rng(seed))


# ---------------------------------------------------------------------------------------
# stochastic processes


def white_noise(n: int, *, seed: int | None = 0) -> np.ndarray:
    """Independent standard Gaussian samples; shape (n,). Infinite-dimensional: C(r) ~ r^m."""
    _check_length(n)
    return np.random.default_rng(seed).standard_normal(int(n))


@njit(cache=True)
def _ar1_recursion(innovations, phi, x0):
    out = np.empty_like(innovations)
    x = x0
    for i in range(innovations.shape[0]):
        x = phi * x + innovations[i]
        out[i] = x
    return out


def ar1(n: int, phi: float = 0.95, *, seed: int | None = 0) -> np.ndarray:
    """Stationary Gaussian AR(1) process x_t = phi x_{t-1} + e_t with unit-variance
    innovations; shape (n,). Linearly correlated noise: smooth enough to fake a plateau
    of the local slopes, which is why the verdict also runs a surrogate test.
    """
    _check_length(n)
    if not -1.0 < phi < 1.0:
        raise InputError(f"AR(1) coefficient phi must lie in (-1, 1) to be stationary, got {phi}")
    rng = np.random.default_rng(seed)
    # start in the stationary distribution so no transient is needed
    x0 = rng.standard_normal() / np.sqrt(1.0 - phi * phi)
    return _ar1_recursion(rng.standard_normal(int(n)), float(phi), x0)


def pink_noise(n: int, exponent: float = 1.0, *, seed: int | None = 0) -> np.ndarray:
    """Gaussian noise with power spectral density ~ 1/f^exponent (1/f noise for 1), made by
    shaping white Gaussian Fourier coefficients; zero mean, unit standard deviation, shape (n,).
    """
    _check_length(n)
    rng = np.random.default_rng(seed)
    n = int(n)
    freqs = np.fft.rfftfreq(n)
    amplitude = np.zeros_like(freqs)
    amplitude[1:] = freqs[1:] ** (-exponent / 2.0)
    coefficients = amplitude * (
        rng.standard_normal(freqs.size) + 1j * rng.standard_normal(freqs.size)
    )
    x = np.fft.irfft(coefficients, n)
    return (x - x.mean()) / x.std()


def add_observational_noise(
    x: np.ndarray, fraction: float, rng: np.random.Generator | int | None = None
) -> np.ndarray:
    """x plus Gaussian measurement noise whose standard deviation is ``fraction`` times that
    of x (fraction = 0.05 is "5 % noise"). Returns a new array; x is not modified."""
    x = np.asarray(x, dtype=np.float64)
    if not fraction >= 0:
        raise InputError(f"noise fraction must be >= 0, got {fraction!r}")
    rng = np.random.default_rng(rng)
    return x + fraction * x.std() * rng.standard_normal(x.shape)
