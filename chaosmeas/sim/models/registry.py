"""The models by name: what a scene may call, the parameters each takes, how it is built.

One entry per model of Popp & Stelter (1990) that chaosmeas simulates: the belt-driven
oscillator of eqs. (1)-(8) ("violin"), model A (eq. 9), model B (eq. 11) and the modal
surrogates of the continuous beam C and plate D (figure 7c, d). Scenes
(:mod:`chaosmeas.sim.scene`) validate their tables against :class:`ModelSpec`, build
their model through it, and sweeps rebuild a model with one parameter changed through
:func:`replace_parameter`; nothing else dispatches on a model's name.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from chaosmeas.errors import SceneError
from chaosmeas.sim.models.friction import FrictionLaw

__all__ = [
    "DAMPING",
    "EXCITATION",
    "MODELS",
    "Key",
    "ModelSpec",
    "any_real",
    "model_names",
    "model_spec",
    "non_negative",
    "positive",
    "replace_parameter",
]


@dataclass(frozen=True)
class Key:
    """One key of a scene table: its meaning, type, whether it must be given, its range."""

    meaning: str
    kind: type = float
    required: bool = True
    check: Callable[[float], bool] | None = None
    requirement: str = ""


def positive(meaning: str, required: bool = True) -> Key:
    return Key(meaning, float, required, lambda v: v > 0, "> 0")


def non_negative(meaning: str, required: bool = True) -> Key:
    return Key(meaning, float, required, lambda v: v >= 0, ">= 0")


def any_real(meaning: str, required: bool = True) -> Key:
    return Key(meaning, float, required)


EXCITATION = {
    "u0": non_negative("excitation amplitude, m"),
    "eta": positive("frequency ratio Omega/omega0"),
}
"""The ``[excitation]`` table of model A: u0 cos(eta tau) of eq. (9)."""

DAMPING = {"ratio": non_negative("viscous damping ratio d/(2 sqrt(c m))")}
"""The ``[damping]`` table of the single-mass models."""


@dataclass(frozen=True)
class ModelSpec:
    """A model a scene can name.

    ``parameters`` and ``initial`` are the schemas of its ``[parameters]`` and
    ``[initial]`` tables (the state variables, in order); ``state_units`` their units;
    ``takes_excitation`` / ``takes_damping`` whether ``[excitation]`` / ``[damping]``
    apply; ``n_masses`` how many contacts can carry the event section; ``contact`` what a
    contact is called in messages. ``build(tables, friction)`` makes the model from
    validated scene tables, ``rebuild(parameters, friction)`` from a built model's own
    ``parameters`` (what :func:`replace_parameter` changes one of). ``time_label`` and
    ``time_unit`` say what the model's time is (the paper's models run in the phase
    tau = omega t, which has no unit; the modal structures in seconds).
    """

    name: str
    summary: str
    parameters: Mapping[str, Key]
    initial: Mapping[str, Key]
    state_units: Mapping[str, str]
    build: Callable[[Mapping[str, Mapping[str, Any]], FrictionLaw], Any]
    rebuild: Callable[[dict, FrictionLaw], Any]
    takes_excitation: bool = False
    takes_damping: bool = False
    n_masses: int = 1
    contact: str = "mass"
    velocity_scale_key: str | None = None
    structure: bool = False
    extra_parameters: tuple[str, ...] = field(default_factory=tuple)
    time_label: str = r"$\tau = \omega_0 t$ (dimensionless)"
    time_unit: str = "tau = omega0 t (dimensionless; seconds of t for omega0 = 1 rad/s)"

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(self.initial)

    def settable_tables(self) -> dict[str, Mapping[str, Key]]:
        """The physical tables (other than friction) a scene of this model may hold."""
        tables: dict[str, Mapping[str, Key]] = {"parameters": self.parameters}
        if self.takes_excitation:
            tables["excitation"] = EXCITATION
        if self.takes_damping:
            tables["damping"] = DAMPING
        tables["initial"] = self.initial
        return tables

    def stick_velocity(self, parameters: Mapping[str, float]) -> float:
        """The velocity of a stuck contact in state units: v0/omega0 (v0/omega2 for model
        B); for the modal structures the contact point's velocity v0, m/s (not a state)."""
        scale = parameters[self.velocity_scale_key] if self.velocity_scale_key else 1.0
        return parameters["v0"] / scale


# ---- the discrete models of the paper --------------------------------------------------
_SINGLE_MASS = {
    "v0": positive("belt speed, m/s (the belt moves towards +x)"),
    "FN_over_c": non_negative("normal force over spring stiffness F_N/c, m"),
    "omega0": positive("natural angular frequency sqrt(c/m), rad/s"),
}
_SINGLE_MASS_STATE = {"x1": any_real("initial displacement"), "x2": any_real("initial velocity")}
_MASS_UNITS = {"x1": "m", "x2": "m/s", "x3": "m", "x4": "m/s"}


def _build_violin(tables, law):
    from chaosmeas.sim.models.paper import violin_model

    p = tables["parameters"]
    ratio = tables.get("damping", {}).get("ratio")
    return violin_model(p["v0"], p["FN_over_c"], p["omega0"], law, damping_ratio=ratio)


def _build_a(tables, law):
    from chaosmeas.sim.models.paper import model_a

    p = tables["parameters"]
    excitation = tables.get("excitation", {})
    return model_a(
        p["v0"], p["FN_over_c"], p["omega0"], law, u0=excitation.get("u0"),
        eta=excitation.get("eta"), damping_ratio=tables.get("damping", {}).get("ratio"),
    )  # fmt: skip


_B_PARAMETERS = {
    "v0": positive("belt speed, m/s (the belt moves towards +x)"),
    "FN1_over_c2": non_negative("normal force on mass 1 over c2, m"),
    "FN2_over_c2": non_negative("normal force on mass 2 over c2, m"),
    "kappa": non_negative("stiffness ratio c1/c2"),
    "gamma": positive("mass ratio m1/m2"),
    "delta": non_negative("damping ratio d1/d2"),
    "D": non_negative("damping measure d2/(2 sqrt(c2 m2))"),
    "omega2": positive("natural angular frequency sqrt(c2/m2), rad/s"),
}


def _build_b(tables, law):
    from chaosmeas.sim.models.paper import model_b

    return model_b(friction=law, **{k: tables["parameters"][k] for k in _B_PARAMETERS})


def _rebuild_violin(parameters, law):
    from chaosmeas.sim.models.paper import violin_model

    return violin_model(friction=law, **parameters)


def _rebuild_a(parameters, law):
    from chaosmeas.sim.models.paper import model_a

    return model_a(friction=law, **parameters)


def _rebuild_b(parameters, law):
    from chaosmeas.sim.models.paper import model_b

    return model_b(friction=law, **parameters)


# ---- the modal structures --------------------------------------------------------------
_STRUCTURE_PARAMETERS = {
    "FN": non_negative("normal force of the belt on the structure, N"),
    "v0": positive("belt speed, m/s"),
}


def _modal_state(n_modes: int) -> dict[str, Key]:
    return {
        name: any_real(f"initial modal {'velocity' if name.endswith('_dot') else 'coordinate'}")
        for i in range(1, n_modes + 1)
        for name in (f"q{i}", f"q{i}_dot")
    }


def _modal_units(n_modes: int) -> dict[str, str]:
    # modal coordinates of mass-normalised shapes carry kg^1/2 m (continuous.py)
    return {
        name: "kg^1/2 m/s" if name.endswith("_dot") else "kg^1/2 m"
        for i in range(1, n_modes + 1)
        for name in (f"q{i}", f"q{i}_dot")
    }


def _build_beam(tables, law):
    from chaosmeas.sim.models.continuous import beam_c

    p = tables["parameters"]
    return beam_c(p["FN"], p["v0"], n_modes=3, friction=law)


def _rebuild_beam(parameters, law):
    from chaosmeas.sim.models.continuous import beam_c, beam_of

    geometry = _Built("beam_C", parameters)
    beam, n_modes = beam_of(geometry)
    return beam_c(parameters["FN"], parameters["v0"], n_modes=n_modes, beam=beam, friction=law)


def _build_plate(tables, law):
    from chaosmeas.sim.models.continuous import plate_d

    p = tables["parameters"]
    return plate_d(p["FN"], p["v0"], n_modes=4, friction=law)


def _rebuild_plate(parameters, law):
    from chaosmeas.sim.models.continuous import plate_d, plate_of

    plate, n_modes = plate_of(_Built("plate_D", parameters))
    return plate_d(parameters["FN"], parameters["v0"], n_modes=n_modes, plate=plate, friction=law)


@dataclass(frozen=True)
class _Built:
    """The two attributes ``beam_of``/``plate_of`` read from a model."""

    name: str
    parameters: Mapping[str, float]


MODELS: dict[str, ModelSpec] = {
    spec.name: spec
    for spec in (
        ModelSpec(
            name="violin",
            summary="belt-driven spring-mass oscillator, eqs. (1)-(8), autonomous",
            parameters=_SINGLE_MASS,
            initial=_SINGLE_MASS_STATE,
            state_units=_MASS_UNITS,
            build=_build_violin,
            rebuild=_rebuild_violin,
            takes_damping=True,
            velocity_scale_key="omega0",
            extra_parameters=("damping_ratio",),
        ),
        ModelSpec(
            name="A",
            summary="model A, eq. (9): the oscillator harmonically excited (or not)",
            parameters=_SINGLE_MASS,
            initial=_SINGLE_MASS_STATE,
            state_units=_MASS_UNITS,
            build=_build_a,
            rebuild=_rebuild_a,
            takes_excitation=True,
            takes_damping=True,
            velocity_scale_key="omega0",
            extra_parameters=("damping_ratio", "u0", "eta"),
        ),
        ModelSpec(
            name="B",
            summary="model B, eq. (11): two masses on one belt",
            parameters=_B_PARAMETERS,
            initial={
                "x1": any_real("initial displacement of mass 1"),
                "x2": any_real("initial velocity of mass 1"),
                "x3": any_real("initial displacement of mass 2"),
                "x4": any_real("initial velocity of mass 2"),
            },
            state_units=_MASS_UNITS,
            build=_build_b,
            rebuild=_rebuild_b,
            n_masses=2,
            velocity_scale_key="omega2",
            time_label=r"$\tau = \omega_2 t$ (dimensionless)",
            time_unit="tau = omega2 t (dimensionless; seconds of t for omega2 = 1 rad/s)",
        ),
        ModelSpec(
            name="beam_C",
            summary="beam C, figure 7c: three-mode cantilever rubbed by the belt",
            parameters=_STRUCTURE_PARAMETERS,
            initial=_modal_state(3),
            state_units=_modal_units(3),
            build=_build_beam,
            rebuild=_rebuild_beam,
            contact="contact point",
            structure=True,
            time_label="$t$ / s",
            time_unit="s",
        ),
        ModelSpec(
            name="plate_D",
            summary="plate D, figure 7d: four-mode annular plate rubbed at the rim",
            parameters=_STRUCTURE_PARAMETERS,
            initial=_modal_state(4),
            state_units=_modal_units(4),
            build=_build_plate,
            rebuild=_rebuild_plate,
            contact="contact point",
            structure=True,
            time_label="$t$ / s",
            time_unit="s",
        ),
    )
}


def model_names() -> tuple[str, ...]:
    """The names a scene's ``model =`` takes, in the paper's order."""
    return tuple(MODELS)


def model_spec(name: str, where: str = "scene") -> ModelSpec:
    """The :class:`ModelSpec` called ``name``, or a SceneError suggesting the nearest."""
    if isinstance(name, str) and name in MODELS:
        return MODELS[name]
    match = difflib.get_close_matches(str(name), list(MODELS), n=1, cutoff=0.6)
    lowered = {m.lower(): m for m in MODELS}
    hint = match[0] if match else lowered.get(str(name).lower())
    choices = ", ".join(f'"{m}"' for m in MODELS)
    raise SceneError(
        f"{where}: model = {name!r} is not a model"
        + (f"; did you mean {hint!r}?" if hint else "")
        + f" (choose {choices})"
    )


_FRICTION_KEYS = {"mu0": "mu0", "mu": "mu", "mu1": "mu1", "lambda": "lam", "lam": "lam"}
_FRICTION_KEYS["alpha"] = "alpha"


def replace_parameter(model, name: str, value: float):
    """The same model with one parameter (or friction key) changed: rebuilt through its
    registry entry, so every model of :data:`MODELS` can be swept. Friction keys: mu0, mu
    (law I), mu1, lambda, alpha (law II)."""
    spec = model_spec(model.name, where=f"model '{model.name}'")
    friction = model.friction
    parameters = dict(model.parameters)
    if name in _FRICTION_KEYS:
        attribute = _FRICTION_KEYS[name]
        if not hasattr(friction, attribute):
            raise SceneError(
                f"parameter '{name}' does not belong to friction law {type(friction).__name__}"
            )
        values = {key: getattr(friction, key) for key in friction.__dataclass_fields__}
        values[attribute] = float(value)
        friction = type(friction)(**values)
    elif name in parameters or name in spec.extra_parameters:
        parameters[name] = float(value)
    else:
        raise SceneError(
            f"unknown parameter '{name}' for model {model.name}; "
            f"choose one of {sorted([*parameters, *_FRICTION_KEYS])}"
        )
    return spec.rebuild(parameters, friction)
