"""Modal surrogates of the paper's continuous systems: cantilever beam C and plate D.

Popp & Stelter (1990), section 5 and figures 7c/7d, 14, 15: a steel cantilever beam (C)
and a thin plate fixed at its centre (D), each rubbed by a moving belt at one point, their
deflection z(t) measured by a laser interferometer near the contact. The paper gives no
dimensions, so the defaults below are plausible laboratory values (stated with units).

Both structures are truncated to their first n modes with mass-normalised shapes phi_i,
so that in modal coordinates q_i (units kg^1/2 m) the equations are those of
:class:`~chaosmeas.sim.models.paper.StickSlipModel` with

    M = I,  K = diag(omega_i^2),  C = diag(2 zeta_i omega_i),  G = [phi_1(x_c) ... phi_n(x_c)],

time in seconds, the contact velocity w = G p in m/s (``velocity_scale`` = 1) and the
normal force F_N in newtons. While slipping, the belt's friction F_R(v_r) (law II) enters
every mode through phi_i(x_c); while sticking, the single constraint G p = v0 holds across
all modes and its reaction is the engine's Lagrange multiplier, bounded by mu0 F_N (eq. 4).
Nothing here special-cases stick: the engine treats a beam like model B's masses.

Coordinates are shifted by the sliding equilibrium (``friction_offset``): z = 0 is the
static deflection under the friction mu(v0) F_N, as in the paper's eqs. (9)/(11).

What the interferometer sees is not a state but the deflection z at the measurement point:
both structures offer it as the observable ``"deflection"`` (metres) at a position the
scene names (:data:`OBSERVABLES`, :func:`observable`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from chaosmeas.errors import InputError
from chaosmeas.sim.measurement import Observable
from chaosmeas.sim.models.friction import PAPER_LAW_II, FrictionLaw
from chaosmeas.sim.models.paper import StickSlipModel

__all__ = [
    "BEAM_BETA_L",
    "OBSERVABLES",
    "Plate",
    "PlateMode",
    "SteelBeam",
    "beam_c",
    "beam_deflection",
    "beam_of",
    "cantilever_beta_l",
    "cantilever_mode_shape",
    "observable",
    "plate_d",
    "plate_deflection",
    "plate_modes",
    "plate_of",
]

#: beta_n L of the first three cantilever modes, roots of cos(bL) cosh(bL) = -1 (textbook)
BEAM_BETA_L = (1.87510407, 4.69409113, 7.85475744)

# beyond this many modes the hyperbolic terms exceed 1e10 and shapes lose digits
_MAX_BEAM_MODES = 8


# ---------------------------------------------------------------------------------------
# Euler-Bernoulli cantilever


def cantilever_beta_l(n_modes: int) -> np.ndarray:
    """The first ``n_modes`` roots beta_n L of cos(bL) cosh(bL) = -1 (clamped-free beam).

    Written as cos(b) + 1/cosh(b) = 0, which is bounded, and bracketed by one root in
    each interval [(n-1) pi, n pi] (Meirovitch, Elements of Vibration Analysis, sec. 7.5).
    """
    if int(n_modes) != n_modes or not 1 <= n_modes <= _MAX_BEAM_MODES:
        raise InputError(f"number of beam modes must be 1..{_MAX_BEAM_MODES}, got {n_modes!r}")

    def frequency_equation(b: float) -> float:
        return math.cos(b) + 1.0 / math.cosh(b)

    return np.array(
        [
            optimize.brentq(frequency_equation, (n - 1) * math.pi + 1e-9, n * math.pi, xtol=1e-15)
            for n in range(1, int(n_modes) + 1)
        ]
    )


def cantilever_mode_shape(beta_l: float, xi: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Shape W(xi) of a clamped (xi = 0) - free (xi = 1) beam, xi = x/L, normalised to
    int_0^1 W^2 dxi = 1 (so |W(1)| = 2); ``derivative`` d^k W / d xi^k for k = 0..2.

    W = cosh(b xi) - cos(b xi) - sigma (sinh(b xi) - sin(b xi)),
    sigma = (cosh b + cos b)/(sinh b + sin b). cosh - sigma sinh cancels for large b xi,
    so it is evaluated as ((1 - sigma) e^{b xi} + (1 + sigma) e^{-b xi})/2 with 1 - sigma
    from its own cancellation-free expression.
    """
    b = float(beta_l)
    xi = np.asarray(xi, dtype=np.float64)
    denominator = math.sinh(b) + math.sin(b)
    sigma = (math.cosh(b) + math.cos(b)) / denominator
    one_minus_sigma = (math.sin(b) - math.cos(b) - math.exp(-b)) / denominator
    grow, decay = np.exp(b * xi), np.exp(-b * xi)
    c, s = np.cos(b * xi), np.sin(b * xi)
    # d^k/dxi^k of e^{+-b xi} is (+-b)^k e^{+-b xi}; of (-cos + sigma sin) cycles with k
    if derivative == 0:
        hyperbolic = 0.5 * (one_minus_sigma * grow + (1.0 + sigma) * decay)
        trigonometric = -c + sigma * s
    elif derivative == 1:
        hyperbolic = 0.5 * b * (one_minus_sigma * grow - (1.0 + sigma) * decay)
        trigonometric = b * (s + sigma * c)
    elif derivative == 2:
        hyperbolic = 0.5 * b * b * (one_minus_sigma * grow + (1.0 + sigma) * decay)
        trigonometric = b * b * (c - sigma * s)
    else:
        raise InputError(f"mode-shape derivative must be 0, 1 or 2, got {derivative!r}")
    return hyperbolic + trigonometric


@dataclass(frozen=True)
class SteelBeam:
    """A laboratory steel cantilever (the paper's beam C gives no dimensions; these are ours).

    Defaults: length L = 0.5 m, width 30 mm, thickness 10 mm, E = 210 GPa,
    rho = 7850 kg/m^3 (mass 1.18 kg, first bending mode 33.7 Hz); belt contact at
    x_c = 0.9 L, interferometer spot at x_m = 0.8 L (near the contact, figure 14); modal
    damping ratio 0.5 % in every mode (a bolted steel beam: 0.1-1 %).
    """

    length: float = 0.5
    width: float = 0.03
    thickness: float = 0.01
    youngs_modulus: float = 210e9
    density: float = 7850.0
    contact_position: float = 0.45
    measurement_position: float = 0.40
    damping_ratio: float = 0.005

    def __post_init__(self) -> None:
        for key in ("length", "width", "thickness", "youngs_modulus", "density"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"beam {key} = {value!r}: must be a finite number > 0")
        for key in ("contact_position", "measurement_position"):
            value = getattr(self, key)
            if not 0 < value <= self.length:
                raise InputError(
                    f"beam {key} = {value!r} m: must lie on the beam, 0 < x <= L = "
                    f"{self.length} m (x = 0 is the clamp)"
                )
        if not (math.isfinite(self.damping_ratio) and 0 <= self.damping_ratio < 1):
            raise InputError(f"beam damping ratio {self.damping_ratio!r} must lie in [0, 1)")

    @property
    def mass_per_length(self) -> float:
        """rho A, kg/m."""
        return self.density * self.width * self.thickness

    @property
    def bending_stiffness(self) -> float:
        """E I with I = b h^3 / 12, N m^2."""
        return self.youngs_modulus * self.width * self.thickness**3 / 12.0

    def angular_frequencies(self, n_modes: int) -> np.ndarray:
        """omega_n = (beta_n L)^2 sqrt(E I / (rho A L^4)), rad/s."""
        scale = math.sqrt(self.bending_stiffness / (self.mass_per_length * self.length**4))
        return cantilever_beta_l(n_modes) ** 2 * scale

    def mode_shapes(self, x, n_modes: int) -> np.ndarray:
        """Mass-normalised phi_n(x) = W_n(x/L)/sqrt(rho A L) (int rho A phi_m phi_n dx =
        delta_mn), shape (n_modes, len(x)), units kg^-1/2."""
        xi = np.atleast_1d(np.asarray(x, dtype=np.float64)) / self.length
        norm = 1.0 / math.sqrt(self.mass_per_length * self.length)
        return np.array([norm * cantilever_mode_shape(b, xi) for b in cantilever_beta_l(n_modes)])


def beam_c(
    normal_force: float,
    v0: float,
    *,
    n_modes: int = 3,
    beam: SteelBeam | None = None,
    friction: FrictionLaw = PAPER_LAW_II,
) -> StickSlipModel:
    """Beam C of Popp & Stelter (1990), fig. 7c: n-mode Euler-Bernoulli cantilever rubbed
    by a belt of speed ``v0`` (m/s) at x_c with normal force ``normal_force`` F_N (N).

    Figure 15 used F_N = 35 N, v0 = 1.4 cm/s (regular) and F_N = 85 N, v0 = 14.3 cm/s
    (chaotic). The state is [q1, q1', q2, q2', ...] in modal coordinates (module
    docstring); :func:`beam_deflection` turns it into the deflection z(x, t) in metres.
    """
    beam = beam or SteelBeam()
    if not (math.isfinite(normal_force) and normal_force >= 0):
        raise InputError(f"normal force F_N = {normal_force!r} N: must be a number >= 0")
    if not (math.isfinite(v0) and v0 > 0):
        raise InputError(f"belt speed v0 = {v0!r} m/s: must be a number > 0")
    omega = beam.angular_frequencies(n_modes)
    contact_row = beam.mode_shapes([beam.contact_position], n_modes)[:, 0]
    return StickSlipModel(
        name="beam_C",
        mass=np.eye(n_modes),
        damping=np.diag(2.0 * beam.damping_ratio * omega),
        stiffness=np.diag(omega**2),
        contacts=contact_row[None, :],
        normal_load=np.array([float(normal_force)]),
        v0=float(v0),
        velocity_scale=1.0,
        friction=friction,
        friction_offset=True,
        forcing=None,
        eta=None,
        state_names=_modal_state_names(n_modes),
        parameters={
            "FN": float(normal_force),
            "v0": float(v0),
            "n_modes": float(n_modes),
            "length": beam.length,
            "width": beam.width,
            "thickness": beam.thickness,
            "youngs_modulus": beam.youngs_modulus,
            "density": beam.density,
            "x_c": beam.contact_position,
            "x_m": beam.measurement_position,
            "damping_ratio": beam.damping_ratio,
        },
    )


def beam_of(model: StickSlipModel) -> tuple[SteelBeam, int]:
    """The beam (and number of modes) a beam C model was built from (its parameters)."""
    if model.name != "beam_C":
        raise InputError(f"model '{model.name}' is not a beam C model (built by beam_c)")
    p = model.parameters
    beam = SteelBeam(
        length=p["length"],
        width=p["width"],
        thickness=p["thickness"],
        youngs_modulus=p["youngs_modulus"],
        density=p["density"],
        contact_position=p["x_c"],
        measurement_position=p["x_m"],
        damping_ratio=p["damping_ratio"],
    )
    return beam, int(p["n_modes"])


def beam_deflection(model: StickSlipModel, y: np.ndarray, x: float | None = None) -> np.ndarray:
    """Deflection z(x, t) = sum_n phi_n(x) q_n(t) in metres for states y (..., n_state);
    ``x`` defaults to the interferometer spot x_m."""
    beam, n_modes = beam_of(model)
    x = beam.measurement_position if x is None else float(x)
    shapes = beam.mode_shapes([x], n_modes)[:, 0]
    return np.asarray(y, dtype=np.float64)[..., 0::2] @ shapes


def _modal_state_names(n_modes: int) -> tuple[str, ...]:
    return tuple(name for i in range(1, n_modes + 1) for name in (f"q{i}", f"q{i}_dot"))


# ---------------------------------------------------------------------------------------
# thin circular plate clamped at its centre (Kirchhoff theory)


@dataclass(frozen=True)
class Plate:
    """A thin steel disc clamped on a central hub, free at the rim (the paper's plate D).

    Defaults (ours; the paper gives none): outer radius a = 0.15 m, hub (clamp) radius
    b = 0.015 m (b/a = 0.1), thickness h = 2 mm, E = 210 GPa, nu = 0.3, rho = 7850 kg/m^3,
    modal damping ratio 0.5 %; belt on the rim at theta = 0, interferometer at r = 0.9 a on
    the same radius.
    """

    radius: float = 0.15
    hub_radius: float = 0.015
    thickness: float = 0.002
    youngs_modulus: float = 210e9
    poisson_ratio: float = 0.3
    density: float = 7850.0
    measurement_radius: float = 0.135
    damping_ratio: float = 0.005

    def __post_init__(self) -> None:
        for key in ("radius", "hub_radius", "thickness", "youngs_modulus", "density"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"plate {key} = {value!r}: must be a finite number > 0")
        if not self.hub_radius < self.radius:
            raise InputError("plate hub radius must be smaller than the plate radius")
        if not 0.0 <= self.poisson_ratio < 0.5:
            raise InputError(f"Poisson ratio {self.poisson_ratio!r} must lie in [0, 0.5)")
        r_m = self.measurement_radius
        if not (math.isfinite(r_m) and self.hub_radius <= r_m <= self.radius):
            raise InputError(
                f"plate measurement radius r_m = {r_m!r} m must lie between the hub "
                f"({self.hub_radius} m) and the rim ({self.radius} m)"
            )
        if not (math.isfinite(self.damping_ratio) and 0 <= self.damping_ratio < 1):
            raise InputError(f"plate damping ratio {self.damping_ratio!r} must lie in [0, 1)")

    @property
    def flexural_rigidity(self) -> float:
        """D = E h^3 / (12 (1 - nu^2)), N m."""
        return self.youngs_modulus * self.thickness**3 / (12.0 * (1.0 - self.poisson_ratio**2))

    @property
    def mass_per_area(self) -> float:
        """rho h, kg/m^2."""
        return self.density * self.thickness


@dataclass(frozen=True)
class PlateMode:
    """One bending mode W = R(r) cos(n theta) of the hub-clamped, free-rim plate.

    ``frequency_parameter`` is lambda^2 = omega a^2 sqrt(rho h / D) (Leissa 1969);
    ``coefficients`` (A, B, C, D) of R = A J_n(k r) + B Y_n(k r) + C I_n(k r) + D K_n(k r),
    k = lambda / a, scaled so that int rho h W^2 dA = 1 (units kg^-1/2).
    """

    n: int
    s: int
    frequency_parameter: float
    coefficients: tuple[float, float, float, float]
    angular_frequency: float

    def radial(self, plate: Plate, r, derivative: int = 0) -> np.ndarray:
        """R(r) or its first/second/third radial derivative."""
        k = math.sqrt(self.frequency_parameter) / plate.radius
        return _radial(self.n, k, np.asarray(r, dtype=np.float64), self.coefficients, derivative)


def _bessel_terms(n: int, x: np.ndarray, derivative: int) -> np.ndarray:
    """d^j/dx^j of J_n, Y_n, I_n, K_n at x, stacked (4, ...)."""
    return np.stack(
        [
            special.jvp(n, x, derivative),
            special.yvp(n, x, derivative),
            special.ivp(n, x, derivative),
            special.kvp(n, x, derivative),
        ]
    )


def _radial(n, k, r, coefficients, derivative):
    terms = _bessel_terms(n, k * r, derivative) * k**derivative
    return np.tensordot(np.asarray(coefficients), terms, axes=1)


def _boundary_rows(n: int, lam: float, plate: Plate) -> np.ndarray:
    """Rows: W(b) = 0, W'(b) = 0 (clamped hub); M_r(a) = 0, V_r(a) = 0 (free rim).

    With W = R cos(n theta) (Leissa 1969, sec. 2.3; Timoshenko & Woinowsky-Krieger):
      M_r ~ R'' + nu (R'/r - n^2 R / r^2),
      V_r ~ (nabla^2 R)' - (1 - nu) n^2 (R' - R/r) / r^2,
    and nabla^2 of the J, Y parts is -k^2 times them, of the I, K parts +k^2.
    Columns are the coefficients (A, B, C, D) of J_n, Y_n, I_n, K_n.
    """
    a, b, nu = plate.radius, plate.hub_radius, plate.poisson_ratio
    k = np.asarray(lam, dtype=np.float64) / a
    w_b = _bessel_terms(n, k * b, 0)
    dw_b = _bessel_terms(n, k * b, 1) * k
    w_a = _bessel_terms(n, k * a, 0)
    d1 = _bessel_terms(n, k * a, 1) * k
    d2 = _bessel_terms(n, k * a, 2) * k**2
    sign = np.array([-1.0, -1.0, 1.0, 1.0]).reshape((4,) + (1,) * k.ndim)
    moment = d2 + nu * (d1 / a - n * n * w_a / a**2)
    shear = sign * k**2 * d1 - (1.0 - nu) * n * n * (d1 - w_a / a) / a**2
    # (..., row, column) for any shape of lam
    return np.moveaxis(np.array([w_b, dw_b, moment * a**2, shear * a**3]), (0, 1), (-2, -1))


def _boundary_matrix(n: int, lam: float, plate: Plate) -> tuple[np.ndarray, np.ndarray]:
    """The boundary rows with columns scaled to unit maximum (I_n and K_n span many decades
    across the plate, which would make the determinant meaningless), and the scales."""
    rows = _boundary_rows(n, lam, plate)
    scale = np.max(np.abs(rows), axis=-2, keepdims=True)
    return rows / scale, scale[..., 0, :]


def _determinant(n: int, lam, plate: Plate):
    return np.linalg.det(_boundary_matrix(n, lam, plate)[0])


@functools.lru_cache(maxsize=16)
def plate_modes(
    plate: Plate, n_max: int = 3, s_max: int = 1, lam_max: float = 8.0
) -> tuple[PlateMode, ...]:
    """Modes (n <= n_max nodal diameters, s <= s_max nodal circles) of the plate, sorted by
    frequency, their lambda found as sign changes of the boundary determinant on a fine
    grid of lambda = sqrt(lambda^2) <= lam_max, refined by Brent's method."""
    modes = []
    grid = np.linspace(0.3, lam_max, 1500)
    for n in range(n_max + 1):
        values = _determinant(n, grid, plate)
        s = 0
        for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
            lam = optimize.brentq(
                lambda x, n=n: float(_determinant(n, x, plate)), grid[i], grid[i + 1], xtol=1e-14
            )
            # a sign change through a pole of Y_n/K_n scaling is not a root
            if abs(_determinant(n, lam, plate)) > 1e-6:
                continue
            modes.append(_plate_mode(plate, n, s, lam))
            s += 1
            if s > s_max:
                break
    return tuple(sorted(modes, key=lambda m: m.frequency_parameter))


def _plate_mode(plate: Plate, n: int, s: int, lam: float) -> PlateMode:
    matrix, column_scale = _boundary_matrix(n, lam, plate)
    # the null vector of the (column-scaled) boundary matrix
    _, _, vh = np.linalg.svd(matrix)
    coefficients = vh[-1] / column_scale
    k = lam / plate.radius
    r = np.linspace(plate.hub_radius, plate.radius, 4001)
    radial = _radial(n, k, r, coefficients, 0)
    angular = 2.0 * math.pi if n == 0 else math.pi
    norm = math.sqrt(plate.mass_per_area * angular * _simpson(radial**2 * r, r))
    coefficients = coefficients / norm
    # sign convention: positive deflection at the rim
    if _radial(n, k, np.array(plate.radius), coefficients, 0) < 0:
        coefficients = -coefficients
    omega = lam**2 / plate.radius**2 * math.sqrt(plate.flexural_rigidity / plate.mass_per_area)
    return PlateMode(n, s, lam**2, tuple(float(c) for c in coefficients), omega)


def _simpson(f: np.ndarray, x: np.ndarray) -> float:
    from scipy.integrate import simpson

    return float(simpson(f, x=x))


def plate_d(
    normal_force: float,
    v0: float,
    *,
    n_modes: int = 4,
    plate: Plate | None = None,
    friction: FrictionLaw = PAPER_LAW_II,
) -> StickSlipModel:
    """Plate D of Popp & Stelter (1990), fig. 7d: the ``n_modes`` lowest bending modes
    W = R(r) cos(n theta) of a thin disc clamped on a central hub, the belt (speed v0, m/s,
    normal force F_N, N) acting transversely at the rim point theta = 0.

    Mode shapes and frequency parameters come from Kirchhoff plate theory with Bessel
    functions (Leissa 1969, NASA SP-160, sec. 2.3, annular plate clamped inside and free
    outside), solved here numerically for the chosen hub ratio b/a. Only cos(n theta) modes
    are kept: the sin(n theta) partners vanish at the contact and are never excited.
    """
    plate = plate or Plate()
    if not (math.isfinite(normal_force) and normal_force >= 0):
        raise InputError(f"normal force F_N = {normal_force!r} N: must be a number >= 0")
    if not (math.isfinite(v0) and v0 > 0):
        raise InputError(f"belt speed v0 = {v0!r} m/s: must be a number > 0")
    if int(n_modes) != n_modes or not 1 <= n_modes <= 6:
        raise InputError(f"number of plate modes must be 1..6, got {n_modes!r}")
    modes = plate_modes(plate)[: int(n_modes)]
    omega = np.array([m.angular_frequency for m in modes])
    contact_row = np.array([float(m.radial(plate, plate.radius)) for m in modes])
    parameters = {
        "FN": float(normal_force),
        "v0": float(v0),
        "n_modes": float(n_modes),
        "radius": plate.radius,
        "hub_radius": plate.hub_radius,
        "thickness": plate.thickness,
        "youngs_modulus": plate.youngs_modulus,
        "poisson_ratio": plate.poisson_ratio,
        "density": plate.density,
        "r_m": plate.measurement_radius,
        "damping_ratio": plate.damping_ratio,
    }
    return StickSlipModel(
        name="plate_D",
        mass=np.eye(len(modes)),
        damping=np.diag(2.0 * plate.damping_ratio * omega),
        stiffness=np.diag(omega**2),
        contacts=contact_row[None, :],
        normal_load=np.array([float(normal_force)]),
        v0=float(v0),
        velocity_scale=1.0,
        friction=friction,
        friction_offset=True,
        forcing=None,
        eta=None,
        state_names=_modal_state_names(len(modes)),
        parameters=parameters,
    )


def plate_of(model: StickSlipModel) -> tuple[Plate, int]:
    """The plate (and number of modes) a plate D model was built from (its parameters)."""
    if model.name != "plate_D":
        raise InputError(f"model '{model.name}' is not a plate D model (built by plate_d)")
    p = model.parameters
    plate = Plate(
        radius=p["radius"],
        hub_radius=p["hub_radius"],
        thickness=p["thickness"],
        youngs_modulus=p["youngs_modulus"],
        poisson_ratio=p["poisson_ratio"],
        density=p["density"],
        measurement_radius=p["r_m"],
        damping_ratio=p["damping_ratio"],
    )
    return plate, int(p["n_modes"])


def plate_deflection(
    model: StickSlipModel, y: np.ndarray, r: float | None = None, theta: float = 0.0
) -> np.ndarray:
    """Deflection z(r, theta, t) in metres for states y (..., n_state); r defaults to the
    interferometer radius."""
    plate, n_modes = plate_of(model)
    r = plate.measurement_radius if r is None else float(r)
    modes = plate_modes(plate)[:n_modes]
    shapes = np.array([float(m.radial(plate, r)) * math.cos(m.n * theta) for m in modes])
    return np.asarray(y, dtype=np.float64)[..., 0::2] @ shapes


# ---------------------------------------------------------------------------------------
# what an interferometer measures on them


OBSERVABLES: dict[str, dict[str, dict[str, str]]] = {
    "beam_C": {"deflection": {"x_m": "distance of the measurement spot from the clamp, m"}},
    "plate_D": {
        "deflection": {
            "r_m": "radius of the measurement spot, m",
            "theta_m": "angle of the measurement spot from the belt contact, rad",
        }
    },
}
"""Model name -> observable name -> the position keys it needs, with their meaning."""


def observable(model: StickSlipModel, name: str, position: Mapping[str, float]) -> Observable:
    """The observable ``name`` of a beam C / plate D model at ``position`` (keys as in
    :data:`OBSERVABLES`): the deflection z in metres, :func:`beam_deflection` at x = x_m or
    :func:`plate_deflection` at (r_m, theta_m). A position off the structure is refused."""
    offered = OBSERVABLES.get(model.name, {})
    if name not in offered:
        raise InputError(
            f"model '{model.name}' offers no observable {name!r}"
            + (f" (it offers {', '.join(offered)})" if offered else "")
            + "; measure a state variable or one of the offered observables"
        )
    keys = tuple(offered[name])
    if set(position) != set(keys):
        raise InputError(
            f"the {name} of model '{model.name}' is taken at {', '.join(keys)}; "
            f"got {', '.join(position) or 'no position'}"
        )
    if model.name == "beam_C":
        x_m = float(position["x_m"])
        beam, _ = beam_of(model)
        # the spot must lie on the beam: the beam's own check, with its message
        dataclasses.replace(beam, measurement_position=x_m)
        return Observable(name, "m", functools.partial(_beam_deflection_at, model, x_m))
    r_m, theta_m = float(position["r_m"]), float(position["theta_m"])
    plate, _ = plate_of(model)
    # the spot must lie on the plate: the plate's own check, with its message
    dataclasses.replace(plate, measurement_radius=r_m)
    if not math.isfinite(theta_m):
        raise InputError(f"plate measurement angle theta_m = {theta_m!r} rad must be finite")
    return Observable(name, "m", functools.partial(_plate_deflection_at, model, r_m, theta_m))


# module-level functions, not lambdas, so an observable pickles into worker processes
def _beam_deflection_at(model: StickSlipModel, x: float, y: np.ndarray) -> np.ndarray:
    return beam_deflection(model, y, x)


def _plate_deflection_at(
    model: StickSlipModel, r: float, theta: float, y: np.ndarray
) -> np.ndarray:
    return plate_deflection(model, y, r, theta)
