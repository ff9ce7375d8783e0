"""Friction characteristics mu(v_r) of Popp & Stelter (1990), figure 3.

The friction force on the block is eq. (2),

    F_R(v_r) = -mu(v_r) F_N sgn(v_r),        v_r = x' - v0,

an *applied* force while slipping (v_r != 0). At v_r = 0 the block sticks and F_R is a
*reaction* force bounded by the static law (4), |F_R| <= mu0 F_N; its value then follows
from the equations of motion, not from mu, so :func:`friction_force` refuses v_r = 0.

Two laws, as swappable values:

* :class:`LawI`  (figure 3a): static mu0, constant kinetic mu for v_r != 0.
* :class:`LawII` (figure 3b): mu(v_r) = (mu0 - mu1)/(1 + lam |v_r|) + mu1 + alpha v_r^2.

For the compiled engine every law is reduced to an integer ``code`` and a fixed-length
float64 ``params`` array, evaluated by :func:`mu_slip` (its derivative :func:`dmu_slip`, and
:func:`mu_slip_bounds`, bounds of both derivatives over a range of speeds, with which
the engine bounds a stuck contact's reaction along a step). Inside a slip mode of
direction s = sgn(v_r) the engine evaluates mu on the *analytic continuation* of that
branch, with the speed s*v_r allowed to become slightly negative: integrator stages
that overshoot v_r = 0 by round-off then see a smooth vector field instead of the kink of
|v_r|, which keeps the dense output accurate up to the event.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from chaosmeas.errors import SceneError
from chaosmeas.sim.compiled import COMPILED_ONLY

LAW_I_CODE = 1
LAW_II_CODE = 2


def _check_nonnegative(**values: float) -> None:
    for key, value in values.items():
        if not np.isfinite(value) or value < 0.0:
            raise SceneError(
                f"friction key '{key}' = {value!r}: must be a finite number >= 0; "
                "fix it in the scene's [friction] table"
            )


@dataclass(frozen=True)
class LawI:
    """Coulomb's two-parameter law (fig. 3a): mu0 at v_r = 0, mu for v_r != 0 (mu <= mu0)."""

    mu0: float
    mu: float

    def __post_init__(self) -> None:
        _check_nonnegative(mu0=self.mu0, mu=self.mu)
        if self.mu > self.mu0:
            raise SceneError(
                f"friction key 'mu' = {self.mu} exceeds 'mu0' = {self.mu0}: the static "
                "coefficient must be at least the kinetic one; lower 'mu' or raise 'mu0'"
            )

    @property
    def code(self) -> int:
        return LAW_I_CODE

    @property
    def params(self) -> np.ndarray:
        return np.array([self.mu0, self.mu, 0.0, 0.0], dtype=np.float64)


@dataclass(frozen=True)
class LawII:
    """Falling characteristic of fig. 3b: (mu0 - mu1)/(1 + lam|v_r|) + mu1 + alpha v_r^2.

    ``lam`` is the paper's lambda (s/m; the scene key is ``lambda``), ``alpha`` in s^2/m^2.
    The law is continuous at v_r = 0 (mu -> mu0), so mu1 <= mu0 is the only ordering needed.
    """

    mu0: float
    mu1: float
    lam: float
    alpha: float

    def __post_init__(self) -> None:
        _check_nonnegative(mu0=self.mu0, mu1=self.mu1, **{"lambda": self.lam}, alpha=self.alpha)
        if self.mu1 > self.mu0:
            raise SceneError(
                f"friction key 'mu1' = {self.mu1} exceeds 'mu0' = {self.mu0}: the static "
                "coefficient must be at least the kinetic level; lower 'mu1' or raise 'mu0'"
            )

    @property
    def code(self) -> int:
        return LAW_II_CODE

    @property
    def params(self) -> np.ndarray:
        return np.array([self.mu0, self.mu1, self.lam, self.alpha], dtype=np.float64)


FrictionLaw = LawI | LawII

#: Paper's law II for the discrete models A and B (section 3).
PAPER_LAW_II = LawII(mu0=0.4, mu1=0.1, lam=1.42, alpha=0.01)
#: Figure 3c (law I) and figure 3d (law II) of the violin model.
FIG3C_LAW_I = LawI(mu0=0.4, mu=0.23)
FIG3D_LAW_II = LawII(mu0=0.4, mu1=0.1, lam=99.4, alpha=0.7)


@njit(**COMPILED_ONLY)
def mu_slip(code, params, speed):
    """mu on a slip branch as a function of speed = sgn(v_r) v_r (may dip below 0)."""
    if code == LAW_I_CODE:
        return params[1]
    return (params[0] - params[1]) / (1.0 + params[2] * speed) + params[1] + params[3] * speed**2


@njit(**COMPILED_ONLY)
def dmu_slip(code, params, speed):
    """d mu / d speed on a slip branch (speed = sgn(v_r) v_r)."""
    if code == LAW_I_CODE:
        return 0.0
    denominator = 1.0 + params[2] * speed
    return -(params[0] - params[1]) * params[2] / denominator**2 + 2.0 * params[3] * speed


@njit(cache=True, error_model="numpy")
def mu_slip_bounds(code, params, lo, hi):
    """Bounds (M1, M2) of |d mu / d speed| and |d^2 mu / d speed^2| on a slip branch for
    every speed in [lo, hi] (inf if law II's continuation has its pole 1 + lambda speed =
    0 at or above lo). Law II: mu' = -(mu0 - mu1) lambda / (1 + lambda speed)^2 + 2 alpha
    speed, mu'' = 2 (mu0 - mu1) lambda^2 / (1 + lambda speed)^3 + 2 alpha, each term
    largest in magnitude at an end of the interval."""
    if code == LAW_I_CODE:
        return 0.0, 0.0
    drop, lam, alpha = params[0] - params[1], params[2], params[3]
    denominator = 1.0 + lam * lo
    if denominator <= 0.0:
        return np.inf, np.inf
    reach = max(abs(lo), abs(hi))
    m1 = drop * lam / denominator**2 + 2.0 * alpha * reach
    m2 = 2.0 * drop * lam * lam / denominator**3 + 2.0 * alpha
    return m1, m2


def friction_coefficient(law: FrictionLaw, v_r: float | np.ndarray) -> float | np.ndarray:
    """mu(v_r) of figure 3 (mu0 where v_r == 0); accepts scalars or arrays.

    Evaluated by numpy with the Python body of the compiled :func:`mu_slip`: the same
    formula, and no kernel to load (or compile on a first run) for a value the model
    builder and the plots need once."""
    v = np.asarray(v_r, dtype=np.float64)
    slip = np.broadcast_to(mu_slip.py_func(law.code, law.params, np.abs(v)), v.shape)
    out = np.where(v == 0.0, law.params[0], slip)
    return float(out) if out.ndim == 0 else out


def friction_derivative(law: FrictionLaw, v_r: float | np.ndarray) -> float | np.ndarray:
    """d mu / d v_r for v_r != 0 (nan at v_r == 0, where mu is not differentiable); the
    law is even in v_r, so the sign of v_r enters (numpy, as :func:`friction_coefficient`)."""
    v = np.asarray(v_r, dtype=np.float64)
    slope = np.broadcast_to(dmu_slip.py_func(law.code, law.params, np.abs(v)), v.shape)
    out = np.where(v == 0.0, np.nan, np.sign(v) * slope)
    return float(out) if out.ndim == 0 else out


def friction_force(
    law: FrictionLaw, v_r: float | np.ndarray, normal_force: float
) -> float | np.ndarray:
    """Applied friction force F_R = -mu(v_r) F_N sgn(v_r) of eq. (2) while slipping.

    At v_r == 0 the friction is a reaction force fixed by the equations of motion (eq. 3),
    not by the law, so the value there is nan.
    """
    v = np.asarray(v_r, dtype=np.float64)
    force = -np.asarray(friction_coefficient(law, v)) * normal_force * np.sign(v)
    force = np.where(v == 0.0, np.nan, force)
    return float(force) if force.ndim == 0 else force
