"""The paper's stick-slip models as linear structures with friction contacts.

Every discrete model of Popp & Stelter (1990) -- and the modal surrogates of beams and
plates -- is a linear mechanical structure touched by the belt at k contact points:

    M p' = -K q - C p + G^T (F_R(v_r) - F_off) + f cos(eta t),    q' = p,
    w = G p (contact velocities, state units),   v_r = velocity_scale * w - v0  (m/s),

with F_R = -mu(v_r) F_N sgn(v_r) of eq. (2) per contact (F_N = ``normal_load``, which is
F_N/c in the non-dimensional models). The state is interleaved, [q0, p0, q1, p1, ...], so
for models A and B its columns are the paper's x1, x2 (, x3, x4).

Sign convention (the paper's sign trap)
---------------------------------------
The printed eqs. (9) and (11) carry the friction term as [F_R(-v0) - F_R(v_r)]/c. With
that sign the falling characteristic acts as positive damping and nothing self-excites,
which contradicts eqs. (1)-(2) and the paper's own figures. Writing eq. (1),
m x'' + c x = F_R(v_r), in coordinates shifted by the sliding equilibrium x_s, where
c x_s = F_R(-v0) = +mu(v0) F_N, gives the form used here:

    model A:  x2' = -x1 + [F_R(v_r) - F_R(-v0)]/c + u0 cos(eta tau),  v_r = omega0 x2 - v0
    model B:  gamma x2' = -(1+kappa) x1 - 2D(1+delta) x2 + x3 + 2D x4 + [F_R(v_r1) - F_R(-v0)]/c2
              x4'       =  x1 + 2D x2 - x3 - 2D x4 + [F_R(v_r2) - F_R(-v0)]/c2

so that x = 0, x' = 0 (block at rest, belt sliding under it at v_r = -v0) is the sliding
equilibrium, unstable wherever d mu/d v_r > 0 at v_r = -v0 (negative damping).
``F_off`` is F_R(-v0) per contact when ``friction_offset`` is set, else zero.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from chaosmeas.errors import SceneError
from chaosmeas.sim.models.friction import FrictionLaw, LawI, LawII, friction_force

MAX_CONTACTS = 8


@dataclass(frozen=True, eq=False)
class StickSlipModel:
    """A linear structure with k friction contacts on one belt (see module docstring)."""

    name: str
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    contacts: np.ndarray
    normal_load: np.ndarray
    v0: float
    velocity_scale: float
    friction: FrictionLaw
    friction_offset: bool
    forcing: np.ndarray | None
    eta: float | None
    state_names: tuple[str, ...]
    parameters: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.mass.shape[0]
        for key, matrix in (
            ("mass", self.mass),
            ("damping", self.damping),
            ("stiffness", self.stiffness),
        ):
            if matrix.shape != (n, n) or not np.all(np.isfinite(matrix)):
                raise SceneError(f"model '{self.name}': {key} must be a finite {n}x{n} matrix")
        k = self.contacts.shape[0]
        if self.contacts.shape != (k, n) or k == 0 or k > MAX_CONTACTS:
            raise SceneError(
                f"model '{self.name}': contacts must have shape (k, {n}) with 1 <= k <= "
                f"{MAX_CONTACTS}"
            )
        if np.linalg.matrix_rank(self.contacts) < k:
            raise SceneError(f"model '{self.name}': contact rows must be linearly independent")
        if self.normal_load.shape != (k,) or np.any(self.normal_load < 0):
            raise SceneError(f"model '{self.name}': normal loads must be k values >= 0")
        if self.velocity_scale <= 0 or not np.isfinite(self.velocity_scale):
            raise SceneError(f"model '{self.name}': velocity scale (omega) must be > 0")
        if self.friction_offset and self.v0 == 0.0:
            raise SceneError(
                "parameter 'v0' = 0: the shifted coordinates need a sliding belt; set v0 != 0"
            )
        if (self.forcing is None) != (self.eta is None):
            raise SceneError(f"model '{self.name}': give both forcing amplitude and eta, or none")
        if self.eta is not None and not (np.isfinite(self.eta) and self.eta > 0):
            raise SceneError(f"excitation key 'eta' = {self.eta}: must be a number > 0")
        if len(self.state_names) != 2 * n:
            raise SceneError(f"model '{self.name}': need {2 * n} state names")
        # a private copy (plain dict so that models pickle into worker processes)
        object.__setattr__(self, "parameters", dict(self.parameters))

    @property
    def n_dof(self) -> int:
        return self.mass.shape[0]

    @property
    def n_contacts(self) -> int:
        return self.contacts.shape[0]

    @property
    def n_state(self) -> int:
        return 2 * self.mass.shape[0]

    @property
    def forced(self) -> bool:
        return self.forcing is not None

    @property
    def belt_velocity(self) -> float:
        """Belt speed in state units, w_belt = v0 / velocity_scale (x2 at stick)."""
        return self.v0 / self.velocity_scale

    @property
    def friction_offset_force(self) -> np.ndarray:
        """F_off per contact: F_R(-v0) in the shifted coordinates of eqs. (9)/(11), else 0."""
        if not self.friction_offset:
            return np.zeros(self.n_contacts)
        return np.array(
            [friction_force(self.friction, -self.v0, load) for load in self.normal_load]
        )

    @property
    def static_bound(self) -> np.ndarray:
        """mu0 F_N per contact: the largest reaction friction a stuck contact holds (eq. 4)."""
        return self.friction.params[0] * self.normal_load


def _positive(key: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise SceneError(f"parameter '{key}' = {value}: must be a finite number > 0")
    return value


def _nonnegative(key: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0:
        raise SceneError(f"parameter '{key}' = {value}: must be a finite number >= 0")
    return value


def _finite(key: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value):
        raise SceneError(f"parameter '{key}' = {value}: must be a finite number")
    return value


def violin_model(
    v0: float,
    FN_over_c: float,
    omega0: float,
    friction: FrictionLaw,
    damping_ratio: float | None = None,
) -> StickSlipModel:
    """Belt-driven spring-mass model of eqs. (1)-(8) (figure 2c), autonomous.

    Non-dimensional time tau = omega0 t and shifted coordinate x1 = x - x_s as in model A;
    x2 = dx1/dtau, so stick is x2 = v0/omega0. ``damping_ratio`` zeta adds 2 zeta x2.
    """
    return _single_mass("violin", v0, FN_over_c, omega0, friction, None, None, damping_ratio)


def model_a(
    v0: float,
    FN_over_c: float,
    omega0: float,
    friction: FrictionLaw,
    u0: float | None = None,
    eta: float | None = None,
    damping_ratio: float | None = None,
) -> StickSlipModel:
    """Model A, eq. (9) with the sign of eqs. (1)-(2): harmonically excited oscillator.

    ``u0``/``eta`` None gives the autonomous system (no forcing term, no phase variable).
    """
    if (u0 is None) != (eta is None):
        raise SceneError("excitation needs both 'u0' and 'eta' (or neither)")
    return _single_mass("A", v0, FN_over_c, omega0, friction, u0, eta, damping_ratio)


def _single_mass(name, v0, FN_over_c, omega0, friction, u0, eta, damping_ratio):
    v0 = _finite("v0", v0)
    load = _nonnegative("FN_over_c", FN_over_c)
    omega0 = _positive("omega0", omega0)
    zeta = 0.0 if damping_ratio is None else _nonnegative("damping_ratio", damping_ratio)
    parameters = {"v0": v0, "FN_over_c": load, "omega0": omega0}
    if damping_ratio is not None:
        parameters["damping_ratio"] = zeta
    forcing = None
    if u0 is not None:
        forcing = np.array([_finite("u0", u0)])
        eta = _positive("eta", eta)
        parameters.update(u0=float(u0), eta=eta)
    return StickSlipModel(
        name=name,
        mass=np.eye(1),
        damping=np.array([[2.0 * zeta]]),
        stiffness=np.eye(1),
        contacts=np.eye(1),
        normal_load=np.array([load]),
        v0=v0,
        velocity_scale=omega0,
        friction=friction,
        friction_offset=True,
        forcing=forcing,
        eta=eta,
        state_names=("x1", "x2"),
        parameters=parameters,
    )


def model_b(
    v0: float,
    FN1_over_c2: float,
    FN2_over_c2: float,
    kappa: float,
    gamma: float,
    delta: float,
    D: float,
    omega2: float,
    friction: FrictionLaw,
) -> StickSlipModel:
    """Model B, eq. (11) with the sign of eqs. (1)-(2): two masses on one belt (fig. 7b).

    gamma = m1/m2, kappa = c1/c2, delta = d1/d2, D = d2/(2 sqrt(c2 m2)), tau = omega2 t.
    """
    v0 = _finite("v0", v0)
    load1 = _nonnegative("FN1_over_c2", FN1_over_c2)
    load2 = _nonnegative("FN2_over_c2", FN2_over_c2)
    kappa = _nonnegative("kappa", kappa)
    gamma = _positive("gamma", gamma)
    delta = _nonnegative("delta", delta)
    D = _nonnegative("D", D)
    omega2 = _positive("omega2", omega2)
    stiffness = np.array([[1.0 + kappa, -1.0], [-1.0, 1.0]])
    damping = 2.0 * D * np.array([[1.0 + delta, -1.0], [-1.0, 1.0]])
    return StickSlipModel(
        name="B",
        mass=np.diag([gamma, 1.0]),
        damping=damping,
        stiffness=stiffness,
        contacts=np.eye(2),
        normal_load=np.array([load1, load2]),
        v0=v0,
        velocity_scale=omega2,
        friction=friction,
        friction_offset=True,
        forcing=None,
        eta=None,
        state_names=("x1", "x2", "x3", "x4"),
        parameters={
            "v0": v0,
            "FN1_over_c2": load1,
            "FN2_over_c2": load2,
            "kappa": kappa,
            "gamma": gamma,
            "delta": delta,
            "D": D,
            "omega2": omega2,
        },
    )


__all__ = [
    "LawI",
    "LawII",
    "StickSlipModel",
    "model_a",
    "model_b",
    "violin_model",
]
