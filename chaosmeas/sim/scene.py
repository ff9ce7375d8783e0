"""Scene files: a TOML description of one stick-slip experiment, and exactly that.

A scene names the model (the belt-driven "violin" oscillator of eqs. (1)-(8), model A of
eq. (9) or model B of eq. (11) of Popp & Stelter 1990), the friction characteristic
(law I or II of figure 3), the model's parameters, the initial state and, optionally,
what else to simulate. The format, table by table (``*`` = required)::

    model = "A"                  # * "violin" | "A" | "B" | "beam_C" | "plate_D"
    title = "..."                # optional, shown on plots
    [friction]                   # * law = "I": mu0, mu;  law = "II": mu0, mu1, lambda, alpha
    [parameters]                 # * violin, A: v0, FN_over_c, omega0
                                 #   B: v0, FN1_over_c2, FN2_over_c2, kappa, gamma, delta, D, omega2
                                 #   beam_C, plate_D: FN (N), v0 (m/s)
    [excitation]                 # model A only: u0, eta (absent: autonomous, no phase variable)
    [damping]                    # violin, A only: ratio (viscous damping ratio; B has D)
    [initial]                    # * x1, x2 (and x3, x4 for model B); q1, q1_dot, ... (modal)
    [integrator]                 # rtol, atol, event_tol, h_max, max_events_per_time, max_steps,
                                 #   method = "DP54" (default) | "DOP853"
    [simulation]                 # duration, sample_rate, transient, section_phase | section_mass
    [measurement]                # quantity = a state ("x1") or an observable of the model:
                                 #   beam_C: "deflection" at x_m (m from the clamp)
                                 #   plate_D: "deflection" at r_m (m), theta_m (rad)
                                 # then an ordered chain of named effects:
    [[measurement.chain]]        #   effect = "noise": seed, std | relative_std
                                 #   effect = "quantisation": step
                                 #   effect = "drift": rate | amplitude and period
                                 #   effect = "lowpass": cutoff, order
                                 #   effect = "sampling": rate

Nothing is simulated that the scene does not name: no forcing without ``[excitation]``, no
damping without ``[damping]`` (or model B's D), no measurement effect that is not in the
chain. Only numerical settings have defaults (documented in :data:`INTEGRATOR_DEFAULTS` and
:class:`SimulationSettings`). Every refusal is a :class:`~chaosmeas.errors.SceneError` that
names the key and how to fix it; misspelt names get the nearest valid one suggested.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from chaosmeas.errors import InputError, SceneError
from chaosmeas.sim.measurement import EFFECTS, MeasurementChain
from chaosmeas.sim.models.registry import (
    Key,
    any_real,
    did_you_mean,
    model_names,
    model_spec,
    non_negative,
    positive,
)

MODELS = model_names()
FRICTION_LAWS = ("I", "II")


# --------------------------------------------------------------------------------------
# the schema: which keys each table takes, their type and physical range (the models'
# own tables come from chaosmeas.sim.models.registry)
# --------------------------------------------------------------------------------------
_FRICTION: dict[str, dict[str, Key]] = {
    "I": {
        "mu0": non_negative("static friction coefficient"),
        "mu": non_negative("kinetic friction coefficient"),
    },
    "II": {
        "mu0": non_negative("static friction coefficient mu(0)"),
        "mu1": non_negative("kinetic friction coefficient at large slip"),
        # lambda < 0 puts a pole into mu(v_r), alpha < 0 makes friction negative when fast
        "lambda": non_negative("decay rate of the falling characteristic, s/m"),
        "alpha": non_negative("quadratic rise of the characteristic, s^2/m^2"),
    },
}

_INTEGRATOR = {
    "rtol": positive("relative error tolerance per step", required=False),
    "atol": positive("absolute error tolerance per step", required=False),
    "event_tol": positive("time tolerance of located stick/slip transitions", required=False),
    "h_max": positive("largest step", required=False),
    "max_events_per_time": positive("chattering guard: events per unit time", required=False),
    "max_steps": Key("step budget", int, False, lambda v: v > 0, "> 0"),
    # the stiffness guard the "stiff scene" message tells the user to relax
    "stiff_ratio": positive(
        "stiffness guard: slowest period / step size counted as collapsed",
        required=False,
    ),
    "stiff_steps": Key(
        "stiffness guard: collapsed steps in a row", int, False, lambda v: v > 0, "> 0"
    ),
    # chaosmeas.sim.integrator.METHODS (named here: loading a scene compiles nothing)
    "method": Key(
        "Runge-Kutta method",
        str,
        False,
        lambda v: v in ("DP54", "DOP853"),
        '"DP54" (Dormand-Prince 5(4)) or "DOP853" (Dormand-Prince 8(5,3))',
    ),
}

INTEGRATOR_DEFAULTS = "those of chaosmeas.sim.engine.IntegratorOptions"
"""Keys absent from ``[integrator]`` take the engine's documented defaults."""

_SIMULATION = {
    "duration": positive("simulated time after the transient", required=False),
    "sample_rate": positive("uniform samples per unit time", required=False),
    "transient": non_negative("time simulated before anything is recorded", required=False),
    "section_phase": any_real("forcing phase of the Poincare section, rad", required=False),
    "section_mass": Key("mass whose stick->slip transitions form the section", int, False),
}

_MEASUREMENT = {"quantity": Key("observed state variable or observable of the model", str)}


def _observables(model: str) -> dict[str, dict[str, str]]:
    """The observables (other than states) a model offers, with their position keys."""
    from chaosmeas.sim.models.continuous import OBSERVABLES

    return OBSERVABLES.get(model, {})


# Effect keys as written in a scene; each effect's required keys are required here even where
# the Python function has a default, because a scene must say what it measures.
_EFFECT_KEYS: dict[str, dict[str, Key]] = {
    "noise": {
        "seed": Key("random seed", int),
        "std": non_negative("absolute noise standard deviation", required=False),
        "relative_std": non_negative("noise std over the signal's std", required=False),
    },
    "quantisation": {"step": positive("quantisation step (e.g. 7.91e-8 m: HeNe fringe/8)")},
    "drift": {
        "rate": any_real("linear drift per unit time", required=False),
        "amplitude": any_real("sinusoidal drift amplitude", required=False),
        "period": positive("sinusoidal drift period", required=False),
    },
    "lowpass": {
        "cutoff": positive("-3 dB frequency"),
        "order": Key("Butterworth order", int, True, lambda v: v >= 1, ">= 1"),
    },
    "sampling": {"rate": positive("sampling rate")},
}
assert set(_EFFECT_KEYS) == set(EFFECTS)

_TOP_LEVEL = ("model", "title")
_TABLES = (
    "friction",
    "parameters",
    "excitation",
    "damping",
    "initial",
    "integrator",
    "simulation",
    "measurement",
)
# tables whose numeric keys are the scene's physical parameters (what a sweep may vary)
_PHYSICAL_TABLES = ("friction", "parameters", "excitation", "damping", "initial")
# tables a dotted override `table.key` may address
_SETTABLE_TABLES = (*_PHYSICAL_TABLES, "integrator", "simulation")

_DEFAULT_SAMPLE_RATE = 10.0
_DEFAULT_PERIODS = 50


@dataclass(frozen=True)
class SimulationSettings:
    """What to simulate and record, in the models' time tau = omega0 t (omega2 t for B).

    For the paper's omega0 = omega2 = 1 rad/s, tau is in seconds. Defaults (numerical
    settings only): ``duration`` = 50 natural periods (tau = 2 pi each), ``sample_rate`` =
    10 per unit of tau (about 63 per natural period), ``transient`` = 0 (a time, discarded
    before anything is recorded), Poincare section at forcing phase 0 for forced models,
    event section at the last mass (stick -> slip transitions) for autonomous ones.
    """

    duration: float
    sample_rate: float
    transient: float = 0.0
    section_phase: float | None = None
    section_mass: int | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene: everything needed to build and run one simulation.

    ``tables`` holds the validated values per table (floats, with friction's ``law``);
    ``raw`` the parsed TOML as read, from which :meth:`with_overrides` rebuilds.
    """

    model_name: str
    title: str | None
    tables: Mapping[str, Mapping[str, Any]]
    initial: tuple[float, ...]
    integrator: Mapping[str, float | str]
    simulation: SimulationSettings
    measurement: MeasurementChain | None
    source: str | None
    raw: Mapping[str, Any]

    # ---- what the scene switches on ------------------------------------------------
    @property
    def is_forced(self) -> bool:
        """True when the scene has an ``[excitation]`` table (harmonic forcing, eq. 9)."""
        return "excitation" in self.tables

    @property
    def spec(self):
        """The model's :class:`~chaosmeas.sim.models.registry.ModelSpec`."""
        return model_spec(self.model_name)

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.spec.state_names

    @property
    def state_units(self) -> tuple[str, ...]:
        """Units of the state variables, in order (m, m/s for the paper's models)."""
        units = self.spec.state_units
        return tuple(units[name] for name in self.state_names)

    @property
    def section(self):
        """The scene's :class:`~chaosmeas.sim.protocols.Section`: forcing phase
        ``section_phase`` of a forced scene, stick -> slip of ``section_mass`` otherwise."""
        from chaosmeas.sim.protocols import Section

        if self.is_forced:
            return Section(phase=self.simulation.section_phase)
        return Section(contact=self.simulation.section_mass - 1)

    @property
    def y0(self) -> np.ndarray:
        return np.array(self.initial, dtype=float)

    @property
    def parameters(self) -> dict[str, float]:
        """The model parameters, the excitation and the damping ratio, flat by key."""
        flat: dict[str, float] = {}
        for table in ("parameters", "excitation", "damping"):
            flat.update(self.tables.get(table, {}))
        return flat

    @property
    def stick_velocity(self) -> float:
        """The stick line x2 = v0/omega0 (v0/omega2 for model B) in state units."""
        return self.spec.stick_velocity(self.tables["parameters"])

    # ---- building the physics --------------------------------------------------------
    def build_friction(self):
        """The friction characteristic of figure 3 named by ``[friction]``."""
        from chaosmeas.sim.models import friction

        f = self.tables["friction"]
        if f["law"] == "I":
            return friction.LawI(mu0=f["mu0"], mu=f["mu"])
        return friction.LawII(mu0=f["mu0"], mu1=f["mu1"], lam=f["lambda"], alpha=f["alpha"])

    def build_model(self):
        """The :class:`~chaosmeas.sim.models.paper.StickSlipModel` this scene describes,
        built by its registry entry."""
        return self.spec.build(self.tables, self.build_friction())

    def observable(self, model=None):
        """The :class:`~chaosmeas.sim.measurement.Observable` the ``[measurement]`` names,
        resolved by the model (``build_model()`` unless given): a state variable, or an
        observable the model offers such as beam C's deflection at x_m (metres)."""
        from chaosmeas.sim.measurement import state_variable

        if self.measurement is None:
            raise SceneError(f"{self._where()}: the scene has no [measurement]; add one")
        model = self.build_model() if model is None else model
        chain = self.measurement
        if chain.quantity in model.state_names:
            return state_variable(model.state_names, chain.quantity)
        from chaosmeas.sim.models.continuous import observable

        return observable(model, chain.quantity, chain.position)

    def integrator_options(self):
        """:class:`~chaosmeas.sim.engine.IntegratorOptions`: the scene's keys, else defaults."""
        from chaosmeas.sim.engine import IntegratorOptions

        return IntegratorOptions(**self.integrator)

    # ---- parameters by name ----------------------------------------------------------
    def param_names(self) -> tuple[str, ...]:
        """Dotted names (``excitation.eta``) of every physical parameter the scene sets."""
        return tuple(
            f"{table}.{key}"
            for table in _PHYSICAL_TABLES
            for key, value in self.tables.get(table, {}).items()
            if key != "law" and isinstance(value, float)
        )

    def resolve(self, name: str) -> str:
        """The dotted ``table.key`` a name refers to (bare names must be unique)."""
        return _resolve(self, name)

    def meaning(self, name: str) -> str:
        """What a parameter is, with its unit ("frequency ratio Omega/omega0")."""
        table, key = self.resolve(name).split(".")
        return _settable_schemas(self)[table][key].meaning

    def value(self, name: str) -> float:
        """The current value of a parameter given by bare or dotted name."""
        table, key = self.resolve(name).split(".")
        try:
            return self.tables[table][key]
        except KeyError:
            raise SceneError(f"{self._where()}: {table}.{key} is not set in this scene") from None

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scene:
        """A new scene with values replaced, validated exactly like the file was.

        Keys are bare names (``eta``; must be unique across the scene's tables) or dotted
        ``table.key`` names (``excitation.u0``; may add a key the model accepts).
        """
        raw = copy.deepcopy(dict(self.raw))
        for name, value in overrides.items():
            table, key = self.resolve(name).split(".")
            raw.setdefault(table, {})[key] = value
        return scene_from_dict(raw, source=self.source)

    def _where(self) -> str:
        return Path(self.source).name if self.source else "scene"


# --------------------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------------------
def bundled_scenes() -> tuple[str, ...]:
    """Names of the example scenes shipped in ``chaosmeas/scenes``."""
    folder = resources.files("chaosmeas") / "scenes"
    return tuple(
        sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))
    )


def load_scene(path_or_name: str | Path) -> Scene:
    """Read a scene from a TOML file, or a bundled example by name (``"model_a"``)."""
    path = Path(path_or_name)
    if not path.exists():
        name = path.name[: -len(".toml")] if path.name.endswith(".toml") else path.name
        if str(path_or_name) in (name, f"{name}.toml") and name in bundled_scenes():
            bundled = resources.files("chaosmeas") / "scenes" / f"{name}.toml"
            return loads_scene(bundled.read_text(encoding="utf-8"), source=f"{name}.toml")
        raise SceneError(
            f"scene {str(path_or_name)!r} is neither a file nor a bundled scene"
            + did_you_mean(name, bundled_scenes())
            + f" (bundled: {', '.join(bundled_scenes())})"
        )
    if path.is_dir():
        raise SceneError(f"scene {str(path)!r} is a directory; give a .toml file")
    try:
        text = path.read_text(encoding="utf-8")
    except PermissionError:
        raise SceneError(f"scene {str(path)!r} is not readable; check its permissions") from None
    except UnicodeDecodeError:
        raise SceneError(f"scene {str(path)!r} is not UTF-8 text; save it as TOML") from None
    return loads_scene(text, source=str(path))


def loads_scene(text: str, source: str | None = None) -> Scene:
    """Parse and validate a scene from TOML text."""
    where = Path(source).name if source else "scene"
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: not valid TOML ({exc}); fix the syntax") from None
    return scene_from_dict(raw, source=source)


def scene_from_dict(raw: Mapping[str, Any], source: str | None = None) -> Scene:
    """Validate a parsed scene (the dict ``tomllib`` returns) and build a :class:`Scene`."""
    where = Path(source).name if source else "scene"
    raw = copy.deepcopy(dict(raw))

    for key in raw:
        if key not in _TOP_LEVEL and key not in _TABLES:
            _unknown(where, key, (*_TOP_LEVEL, *_TABLES), "at the top level")
    if "model" not in raw:
        choices = ", ".join(f'"{m}"' for m in MODELS)
        raise SceneError(f'{where}: missing key "model"; add model = one of {choices}')
    model = raw["model"]
    spec = model_spec(model, where)
    title = raw.get("title")
    if title is not None and not isinstance(title, str):
        raise SceneError(f"{where}: title must be a string")
    for table in _TABLES:
        if table in raw and not isinstance(raw[table], dict):
            raise SceneError(f"{where}: {table} must be a table; write it as [{table}]")

    # tables the model does not have, with the reason
    if "excitation" in raw and not spec.takes_excitation:
        raise SceneError(
            f"{where}: model {model!r} has no [excitation]; the harmonically excited "
            'oscillator is model = "A" (remove the table or change the model)'
        )
    if "damping" in raw and not spec.takes_damping:
        raise SceneError(
            f"{where}: model {model} has no [damping] table; model B's damping is the "
            "parameter D (with delta) in [parameters], beam_C/plate_D have modal damping"
        )
    for table in ("friction", "parameters", "initial"):
        if table not in raw:
            raise SceneError(f"{where}: missing table [{table}]; {_table_hint(model, table)}")

    tables: dict[str, dict[str, Any]] = {}
    tables["friction"] = _friction(where, raw["friction"])
    schemas = spec.settable_tables()
    for table in ("parameters", "excitation", "damping", "initial"):
        if table in raw:
            tables[table] = _table(where, table, raw[table], schemas[table])
    integrator = _table(where, "integrator", raw.get("integrator", {}), _INTEGRATOR)
    simulation = _simulation(where, model, tables, raw.get("simulation", {}))
    measurement = None
    if "measurement" in raw:
        measurement = _measurement(where, model, raw["measurement"], simulation.sample_rate)

    return Scene(
        model_name=model,
        title=title,
        tables=tables,
        initial=tuple(tables["initial"][k] for k in spec.state_names),
        integrator=integrator,
        simulation=simulation,
        measurement=measurement,
        source=source,
        raw=raw,
    )


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"NAME=VALUE"`` (the CLI's ``--set``) -> (name, value), VALUE read as a TOML value."""
    name, sep, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name or not value:
        raise InputError(f"--set expects NAME=VALUE (e.g. eta=2.2), got {text!r}")
    try:
        return name, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        # a bare word such as law=II is a string
        return name, value


# --------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------
def _unknown(where: str, key: str, valid, place: str) -> None:
    raise SceneError(
        f"{where}: unknown key {key!r} {place}"
        + did_you_mean(key, valid)
        + f" (valid: {', '.join(valid)})"
    )


def _table_hint(model: str, table: str) -> str:
    if table == "friction":
        return 'add law = "I" with mu0, mu or law = "II" with mu0, mu1, lambda, alpha'
    schema = model_spec(model).settable_tables()[table]
    return f"model {model} needs {', '.join(schema)}"


def _number(where: str, label: str, value: Any, spec: Key) -> Any:
    if spec.kind is str:
        if not isinstance(value, str):
            raise SceneError(f"{where}: {label} must be a string, got {value!r}")
        if spec.check is not None and not spec.check(value):
            raise SceneError(
                f"{where}: {label} = {value!r} is unknown: the {spec.meaning} must be "
                f"{spec.requirement}; fix it in the scene"
            )
        return value
    # bool is an int in Python but never a number in a scene
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(
            f"{where}: {label} must be a number ({spec.meaning}), got {value!r}; "
            f"write e.g. {label.split('.')[-1]} = 1.0"
        )
    if not math.isfinite(value):
        raise SceneError(f"{where}: {label} = {value} is not finite; give a finite value")
    if spec.kind is int:
        if float(value) != int(value):
            raise SceneError(f"{where}: {label} must be an integer ({spec.meaning}), got {value}")
        value = int(value)
    else:
        value = float(value)
    if spec.check is not None and not spec.check(value):
        raise SceneError(
            f"{where}: {label} = {value} is impossible: the {spec.meaning} must be "
            f"{spec.requirement}; fix it in the scene"
        )
    return value


def _table(
    where: str, table: str, given: Mapping[str, Any], schema: Mapping[str, Key]
) -> dict[str, Any]:
    for key in given:
        if key not in schema:
            _unknown(where, key, tuple(schema), f"in [{table}]")
    missing = [k for k, spec in schema.items() if spec.required and k not in given]
    if missing:
        raise SceneError(
            f"{where}: missing key {missing[0]!r} in [{table}] "
            f"({schema[missing[0]].meaning}); add {missing[0]} = <value>"
        )
    return {k: _number(where, f"{table}.{k}", v, schema[k]) for k, v in given.items()}


def _friction(where: str, given: Mapping[str, Any]) -> dict[str, Any]:
    if "law" not in given:
        raise SceneError(f'{where}: missing key "law" in [friction]; add law = "I" or "II"')
    law = given["law"]
    if law not in FRICTION_LAWS:
        raise SceneError(
            f"{where}: friction.law = {law!r} is not a friction law"
            + did_you_mean(law, FRICTION_LAWS)
            + ' (law "I": static/kinetic, law "II": falling characteristic of figure 3b)'
        )
    rest = {k: v for k, v in given.items() if k != "law"}
    values = _table(where, "friction", rest, _FRICTION[law])
    kinetic = "mu" if law == "I" else "mu1"
    if values["mu0"] < values[kinetic]:
        raise SceneError(
            f"{where}: friction.mu0 = {values['mu0']} is below the kinetic level "
            f"friction.{kinetic} = {values[kinetic]}; static friction must be at least the "
            "kinetic friction"
        )
    return {"law": law, **values}


def _simulation(
    where: str, model: str, tables: Mapping[str, Mapping[str, Any]], given: Mapping[str, Any]
) -> SimulationSettings:
    values = _table(where, "simulation", given, _SIMULATION)
    forced = "excitation" in tables
    if "section_phase" in values and not forced:
        raise SceneError(
            f"{where}: simulation.section_phase needs a forcing phase but the scene has no "
            "[excitation]; autonomous scenes take section_mass instead"
        )
    n_masses = model_spec(model).n_masses
    if "section_mass" in values:
        if forced:
            raise SceneError(
                f"{where}: simulation.section_mass is for autonomous scenes; a forced scene "
                "is sectioned stroboscopically at section_phase"
            )
        if not 1 <= values["section_mass"] <= n_masses:
            raise SceneError(
                f"{where}: simulation.section_mass = {values['section_mass']} but model "
                f"{model} has mass{'es 1 and 2' if n_masses == 2 else ' 1 only'}"
            )
    # the models run in the non-dimensional time tau = omega0 t (omega2 t for model B), in
    # which the natural period is 2 pi whatever omega0 is
    natural_period = 2.0 * math.pi
    return SimulationSettings(
        duration=values.get("duration", _DEFAULT_PERIODS * natural_period),
        sample_rate=values.get("sample_rate", _DEFAULT_SAMPLE_RATE),
        transient=values.get("transient", 0.0),
        section_phase=values.get("section_phase", 0.0 if forced else None),
        section_mass=values.get("section_mass", None if forced else n_masses),
    )


def _measurement(
    where: str, model: str, given: Mapping[str, Any], sample_rate: float
) -> MeasurementChain:
    rest = {k: v for k, v in given.items() if k != "chain"}
    if "quantity" not in rest:
        raise SceneError(
            f"{where}: missing key 'quantity' in [measurement] "
            f"({_MEASUREMENT['quantity'].meaning}); add quantity = <name>"
        )
    quantity = _number(where, "measurement.quantity", rest["quantity"], _MEASUREMENT["quantity"])
    observables = _observables(model)
    measurable = (*model_spec(model).state_names, *observables)
    if quantity not in measurable:
        raise SceneError(
            f"{where}: measurement.quantity = {quantity!r} is neither a state nor an "
            f"observable of model {model}"
            + did_you_mean(quantity, measurable)
            + f" (measurable: {', '.join(measurable)})"
        )
    # an observable is taken at a position the scene names (metres, radians); a state is not
    where_keys = {
        key: Key(meaning, float) for key, meaning in observables.get(quantity, {}).items()
    }
    values = _table(where, "measurement", rest, {**_MEASUREMENT, **where_keys})
    position = {k: v for k, v in values.items() if k != "quantity"}
    chain = given.get("chain", [])
    if not isinstance(chain, list) or not all(isinstance(e, dict) for e in chain):
        raise SceneError(
            f"{where}: measurement.chain must be a list of tables; write each effect as "
            '[[measurement.chain]] with effect = "noise" (or quantisation, drift, ...)'
        )
    effects = []
    rate = sample_rate  # the rate each effect sees, so filters can be checked up front
    for i, entry in enumerate(chain, start=1):
        label = f"measurement.chain[{i}]"
        if "effect" not in entry:
            raise SceneError(
                f"{where}: {label} has no effect name; add effect = one of "
                f"{', '.join(_EFFECT_KEYS)}"
            )
        name = entry["effect"]
        if name not in _EFFECT_KEYS:
            raise SceneError(
                f"{where}: {label}: unknown effect {name!r}"
                + did_you_mean(name, _EFFECT_KEYS)
                + f" (effects: {', '.join(_EFFECT_KEYS)})"
            )
        params = {k: v for k, v in entry.items() if k != "effect"}
        params = _table(where, f"{label} ({name})", params, _EFFECT_KEYS[name])
        if name == "lowpass" and not params["cutoff"] < rate / 2:
            raise SceneError(
                f"{where}: {label}: lowpass cutoff {params['cutoff']} must be below the "
                f"Nyquist frequency {rate / 2:.6g} of the signal it filters; lower it or "
                "raise simulation.sample_rate"
            )
        if name == "sampling":
            if params["rate"] > rate:
                raise SceneError(
                    f"{where}: {label}: sampling rate {params['rate']} exceeds the rate "
                    f"{rate:.6g} of the signal it samples; raise simulation.sample_rate"
                )
            rate = params["rate"]
        try:
            effects.append(EFFECTS[name](**params))
        except InputError as exc:
            raise SceneError(f"{where}: {label} ({name}): {exc}") from None
        except TypeError:
            raise SceneError(
                f"{where}: {label} ({name}) is incomplete; it takes {', '.join(_EFFECT_KEYS[name])}"
            ) from None
    return MeasurementChain(quantity=quantity, effects=tuple(effects), position=position)


def _resolve(scene: Scene, name: str) -> str:
    where = scene._where()
    model = scene.model_name
    schemas = _settable_schemas(scene)
    if "." in name:
        table, _, key = name.partition(".")
        if table not in schemas:
            _unknown(where, table, tuple(schemas), f"as a table of model {model} (in {name!r})")
        if key not in schemas[table]:
            _unknown(where, key, tuple(schemas[table]), f"in [{table}] of model {model}")
        return f"{table}.{key}"
    present = [t for t in _SETTABLE_TABLES if name in scene.raw.get(t, {}) and name != "law"]
    if len(present) == 1:
        return f"{present[0]}.{name}"
    if len(present) > 1:
        options = ", ".join(f"{t}.{name}" for t in present)
        raise SceneError(f"{where}: {name!r} is ambiguous; write one of {options}")
    accepted = [t for t, keys in schemas.items() if name in keys]
    if len(accepted) == 1:
        # a key the model takes but this scene does not set (e.g. damping.ratio): adding it
        # is validated like the file, so an incomplete table is still refused
        return f"{accepted[0]}.{name}"
    every = sorted({k for keys in schemas.values() for k in keys})
    raise SceneError(
        f"{where}: model {model} has no parameter {name!r}"
        + did_you_mean(name, every)
        + f" (parameters: {', '.join(scene.param_names())})"
    )


def _settable_schemas(scene: Scene) -> dict[str, Mapping[str, Key]]:
    return {
        "friction": _FRICTION[scene.tables["friction"]["law"]],
        **scene.spec.settable_tables(),
        "integrator": _INTEGRATOR,
        "simulation": _SIMULATION,
    }
