"""The labelled synthetic data set ``data_synthetic/`` (issue 4): chaos, regular motion, noise.

The paper's measured beam and plate data (Popp & Stelter 1990, section 5) cannot be
shipped, so the set holds faithful surrogates with labels in {regular, chaotic, noise}:

* the stick-slip models A (eq. 9) and B (eq. 11) at mode-locked, quasi-periodic and
  (only where the largest Lyapunov exponent is positive) chaotic settings;
* the modal surrogates of beam C (the two settings of figure 15) and plate D
  (:mod:`chaosmeas.sim.models.continuous`), "measured like an interferometer" by the chain their
  scenes name in ``[measurement]``: deflection at x_m, slow drift, anti-alias low-pass,
  sampling at fs, white sensor noise (here at the file's noise level), HeNe fringe
  quantisation (632.8 nm / 8); exported as a vibrometer CSV and, for some, as WAV;
* reference systems with known D2 (Hénon, Lorenz, Rössler, Mackey-Glass tau = 17);
* noise controls: white, AR(1) with phi = 0.9 and 0.99, 1/f noise, and phase-randomised
  and IAAFT surrogates of the chaotic references (linear stochastic processes with the
  spectrum, and for IAAFT also the distribution, of a chaotic series);

each deterministic series at 0, 1, 5 and 10 % observational noise (white noise of that
fraction of the signal's standard deviation).

Labels are earned. A model series is labelled from its own dynamics: a period found on
the Poincaré/event section -> regular; otherwise the largest Lyapunov exponent decides
(chaotic when lambda1 > its uncertainty; else regular, quasi-periodic). The exponent of a
forced model comes from :func:`chaosmeas.sim.lyapunov.lyapunov_spectrum` (saltation
matrices), that of an autonomous one from the divergence of two nearby trajectories
renormalised every interval (Benettin et al. 1980), which needs no derivative of the
non-smooth vector field. Both state one uncertainty, the convention of the whole package:
twice the standard error of block estimates (:func:`chaosmeas.sim.lyapunov.block_statistics`,
floored at 1/duration by :func:`~chaosmeas.sim.lyapunov.uncertainty_of`), and lambda1 is
"chaotic" only above it (:func:`chaosmeas.sim.lyapunov.classify`). Reference systems are
chaotic by their literature exponents (stated in the manifest); noise controls are noise by
construction. Nothing is labelled by what the analysis says.

The models' parameter sets are the bundled scenes' (``model_a``, ``model_b``, ``beam_c_*``,
``plate_d_rim``): a generator changes only what it is named after (u0 and eta, or D).

Every file regenerates byte for byte from (name, seed): :func:`generate` is a pure function
of them, and numbers are written with fixed formatting.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from chaosmeas._files import atomic_write
from chaosmeas.analysis import surrogates
from chaosmeas.datasets import reference_systems as refs
from chaosmeas.errors import InputError
from chaosmeas.io.write import wav_bytes
from chaosmeas.sim import protocols
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.lyapunov import block_statistics, classify, uncertainty_of
from chaosmeas.sim.measurement import (
    Drift,
    LowPass,
    MeasurementChain,
    Observable,
    Quantisation,
    Sampling,
    WhiteNoise,
)
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.period import detect_period

LABELS = ("regular", "chaotic", "noise")
NOISE_LEVELS = (0.0, 0.01, 0.05, 0.10)
SIZES = {"small": 5000, "full": 20000}

MANIFEST_COLUMNS = (
    "file",
    "label",
    "generator",
    "parameters",
    "seed",
    "noise_level",
    "n_samples",
    "sampling_rate_hz",
    "period",
    "lambda1",
    "lambda1_error",
    "lambda1_unit",
    "evidence",
)


# ---------------------------------------------------------------------------------------
# the generators: name -> (values, sampling rate, unit, model or None)


@dataclass(frozen=True)
class Generator:
    """One source of series. ``kind`` is "model", "structure", "reference" or "control";
    ``make(n, seed)`` returns (values, sampling rate in Hz, unit). Models and structures
    also give ``model()`` and ``y0`` for the label evidence."""

    name: str
    kind: str
    description: str
    parameters: dict
    make: Callable[[int, int], tuple[np.ndarray, float, str]]
    model: Callable[[], StickSlipModel] | None = None
    y0: tuple[float, ...] = ()
    transient: float = 0.0
    reference_label: str | None = None
    reference_evidence: str = ""
    noise_levels: tuple[float, ...] = NOISE_LEVELS
    formats: tuple[str, ...] = ("csv",)
    lyapunov_interval: float = 0.0


# samples per unit of tau (omega0 = omega2 = 1 rad/s: per second). A laboratory records
# long enough to hold many periods of the slowest motion, and so does the set: model A's
# slowest motion is a few forcing periods (2 pi / eta ~ 3-5 tau), so 10 samples per tau
# (500 tau per small record, > 60 periods of its p = 2 orbit) suffice; model B's p-periodic
# orbits last p event-section intervals of ~15 tau (p = 5 at D = 0.05: 73 tau, a line
# spacing of 0.0136 cycles/tau), so it is sampled at 2 per tau: 2500 tau per record, > 30
# such periods, and its fastest strong line (0.12 cycles/tau) still 16 samples per cycle.
_MODEL_A_SAMPLE_RATE = 10.0
_MODEL_B_SAMPLE_RATE = 2.0
# the method is pinned, not the engine's default: the committed files of data_synthetic/
# were made with DP5(4) and must come out bit for bit the same whatever the default is
_OPTIONS = IntegratorOptions(rtol=1e-9, atol=1e-12, method="DP54")


def _model_series(model_factory, y0, transient, quantity, rate):
    def make(n: int, seed: int) -> tuple[np.ndarray, float, str]:
        model = model_factory()
        # one sample more than needed: the grid's last point may fall just past t_end
        duration = n / rate
        run = simulate(
            model,
            y0,
            transient + duration,
            t0=0.0,
            options=_OPTIONS,
            sample_rate=rate,
            log_events=False,
        )
        keep = run.t >= transient - 1e-9
        x = run.y[keep][:n, model.state_names.index(quantity)]
        return x, rate, "m"

    return make


def _paper_scene(scene_name: str, overrides: dict[str, float]):
    """A bundled scene of the paper's parameter set with ``overrides`` (the one place the
    sets are written down is chaosmeas/scenes/*.toml)."""
    from chaosmeas.sim.scene import load_scene

    return load_scene(scene_name).with_overrides(overrides)


def _friction_text(law) -> str:
    return "law II mu0={:g} mu1={:g} lambda={:g} alpha={:g}".format(*law.params)


def _model_a_generator(name, description, u0, eta):
    scene = _paper_scene("model_a", {"excitation.u0": u0, "excitation.eta": eta})
    model = scene.build_model()
    p = scene.tables["parameters"]
    transient = 2.0 * math.pi / eta * 2000
    parameters = {
        "model": "A",
        "v0_m_s": p["v0"],
        "FN_over_c_m": p["FN_over_c"],
        "omega0_rad_s": p["omega0"],
        "u0_m": u0,
        "eta": eta,
    }
    return _paper_model_generator(
        name, description, scene, model, parameters, transient, _MODEL_A_SAMPLE_RATE, eta
    )


def _model_b_generator(name, description, D):
    scene = _paper_scene("model_b", {"parameters.D": D})
    model = scene.build_model()
    p = scene.tables["parameters"]

    # model B's orbits contract slowly (lambda1 ~ -2e-4 per tau at D = 0.05): after 3000 tau
    # the section points of D = 0.05 still split a period-5 orbit into "period 10" at a
    # tolerance of 1e-6; after 20000 tau they repeat with period 5 to 1e-7
    transient = 20000.0
    parameters = {
        "model": "B",
        "v0_m_s": p["v0"],
        "FN1_over_c2_m": p["FN1_over_c2"],
        "FN2_over_c2_m": p["FN2_over_c2"],
        "kappa": p["kappa"],
        "gamma": p["gamma"],
        "delta": p["delta"],
        "D": D,
        "omega2_rad_s": p["omega2"],
    }
    return _paper_model_generator(
        name, description, scene, model, parameters, transient, _MODEL_B_SAMPLE_RATE, 1.0
    )


def _paper_model_generator(name, description, scene, model, parameters, transient, rate, eta):
    """Model A or B observed at x1 from the scene's initial state, after ``transient`` tau,
    sampled ``rate`` times per tau; Lyapunov blocks of one forcing period 2 pi / eta (the
    autonomous model B: eta = 1, one natural period 2 pi)."""
    y0 = tuple(scene.y0)
    return Generator(
        name=name,
        kind="model",
        description=description,
        parameters={
            **parameters,
            "friction": _friction_text(model.friction),
            "observed": "x1",
            "transient_tau": round(transient, 3),
            "sample_rate_per_tau": rate,
        },
        make=_model_series(lambda: model, y0, transient, "x1", rate),
        model=lambda: model,
        y0=y0,
        transient=transient,
        lyapunov_interval=2.0 * math.pi / eta,
    )


# ---- beam and plate scenes, "measured like an interferometer"


@dataclass(frozen=True)
class StructureScene:
    """A bundled beam C / plate D scene (chaosmeas/scenes/beam_c_*.toml, plate_d_*.toml)
    and the interferometer its ``[measurement]`` names: the quantity (deflection at the
    measurement spot, m) and the chain (drift, anti-alias low-pass, sampling at fs, white
    sensor noise, HeNe fringe quantisation), the one source of both."""

    name: str
    model: StickSlipModel
    y0: np.ndarray
    transient: float
    simulation_rate: float
    chain: MeasurementChain
    observable: Observable

    @property
    def sampling_rate(self) -> float:
        """The recorder's fs, Hz: the rate of the chain's last sampling effect."""
        rates = [e.rate for e in self.chain.effects if isinstance(e, Sampling)]
        if not rates:
            raise InputError(
                f"scene {self.name}: its [measurement] chain has no sampling effect; a "
                'recording needs one ([[measurement.chain]] effect = "sampling")'
            )
        return rates[-1]


def load_structure_scene(name: str) -> StructureScene:
    """A bundled beam/plate scene read by :func:`chaosmeas.sim.scene.load_scene`."""
    from chaosmeas.sim.scene import load_scene

    scene = load_scene(name)
    if scene.measurement is None:
        raise InputError(f"scene {name} has no [measurement]: it names no interferometer")
    model = scene.build_model()
    return StructureScene(
        name=name,
        model=model,
        y0=scene.y0,
        transient=scene.simulation.transient,
        simulation_rate=scene.simulation.sample_rate,
        chain=scene.measurement,
        observable=scene.observable(model),
    )


@functools.lru_cache(maxsize=4)
def _simulated_states(scene_name: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """States after the transient at the simulation rate, time counted from its end
    (shared by the files of one scene at every noise level: the motion is the same, only
    the sensor differs)."""
    scene = load_structure_scene(scene_name)
    duration = (n + 2) / scene.sampling_rate
    run = simulate(
        scene.model,
        scene.y0,
        scene.transient + duration,
        options=_OPTIONS,
        sample_rate=scene.simulation_rate,
        log_events=False,
    )
    keep = run.t >= scene.transient - 1e-12
    t = run.t[keep] - run.t[keep][0]
    y = run.y[keep]
    t.setflags(write=False)
    y.setflags(write=False)
    return t, y


def file_chain(
    chain: MeasurementChain, noise_level: float, seed: int, *, ideal: bool = False
) -> MeasurementChain:
    """The scene's chain as one file of the set records it: its white noise at the file's
    ``noise_level`` (relative to the signal's std) and ``seed``, none at level 0; ``ideal``
    keeps only the low-pass and the sampling (the noise-free reference signal)."""
    effects = []
    for effect in chain.effects:
        if ideal and not isinstance(effect, LowPass | Sampling):
            continue
        if isinstance(effect, WhiteNoise):
            if noise_level > 0:
                effects.append(WhiteNoise(seed=seed, relative_std=noise_level))
            continue
        effects.append(effect)
    if noise_level > 0 and not ideal and not any(isinstance(e, WhiteNoise) for e in effects):
        raise InputError(
            "the scene's measurement chain has no noise effect to set the noise level of; "
            'add [[measurement.chain]] effect = "noise"'
        )
    return replace(chain, effects=tuple(effects))


def measure_structure(
    scene: StructureScene, n: int, noise_level: float, seed: int, *, ideal: bool = False
) -> np.ndarray:
    """n samples of the measured deflection in micrometres through the scene's chain
    (:func:`file_chain`: the scene's effects in its order, the file's noise)."""
    t, y = _simulated_states(scene.name, n)
    chain = file_chain(scene.chain, noise_level, seed, ideal=ideal)
    measured = chain.measure(t, y, scene.model.state_names, observable=scene.observable)
    if measured.x.size < n:
        raise InputError(f"scene {scene.name}: simulated too short for {n} samples")
    return measured.x[:n] * 1e6


# manifest keys of the chain's effects (noise is the file's own column)
def _chain_parameters(chain: MeasurementChain) -> dict:
    parameters: dict = {}
    for effect in chain.effects:
        if isinstance(effect, Drift) and effect.rate is not None:
            parameters["drift_m_s"] = effect.rate
        elif isinstance(effect, Drift):
            parameters["drift_amplitude_m"] = effect.amplitude
            parameters["drift_period_s"] = effect.period
        elif isinstance(effect, LowPass):
            parameters["lowpass_hz"] = effect.cutoff
            parameters["lowpass_order"] = effect.order
        elif isinstance(effect, Sampling):
            parameters["fs_hz"] = effect.rate
        elif isinstance(effect, Quantisation):
            parameters["quantisation_m"] = effect.step
    return parameters


def _structure_generator(scene_name: str, description: str) -> Generator:
    scene = load_structure_scene(scene_name)
    rate = scene.sampling_rate

    def make(n: int, seed: int, level: float = 0.0):
        return measure_structure(scene, n, level, seed), rate, "um"

    m = scene.model
    parameters = {
        "model": m.name,
        **{k: v for k, v in m.parameters.items()},
        "friction": _friction_text(m.friction),
        "transient_s": scene.transient,
        "simulation_rate_hz": scene.simulation_rate,
        **_chain_parameters(scene.chain),
        "scene": f"chaosmeas/scenes/{scene_name}.toml",
    }
    return Generator(
        name=scene_name,
        kind="structure",
        description=description,
        parameters=parameters,
        make=make,
        model=lambda: scene.model,
        y0=tuple(scene.y0),
        transient=scene.transient,
        formats=("csv", "wav"),
        lyapunov_interval=0.05,
    )


# ---- references and controls


def _series_generator(
    kind, name, description, series, rate, parameters, label, evidence, **options
):
    """A generator of ``series(n, seed)`` in arbitrary units whose label is known a priori."""

    def make(n: int, seed: int):
        return series(n, seed), rate, "arb"

    return Generator(
        name=name,
        kind=kind,
        description=description,
        parameters=parameters,
        make=make,
        reference_label=label,
        reference_evidence=evidence,
        **options,
    )


def _reference(name, description, evidence, series, rate, parameters):
    return _series_generator(
        "reference", name, description, series, rate, parameters, "chaotic", evidence
    )


def _control(name, description, series, parameters, rate=1.0):
    return _series_generator(
        "control",
        name,
        description,
        series,
        rate,
        parameters,
        "noise",
        "stochastic by construction",
        noise_levels=(0.0,),
    )


def _henon(n, seed):
    return refs.henon(n, seed=seed)[:, 0]


def _lorenz(n, seed):
    # dt = 0.02: about 35 samples per lobe revolution, so N = 5000 spans ~140 revolutions
    return refs.lorenz(n, dt=0.02, seed=seed)[:, 0]


def _rossler(n, seed):
    return refs.rossler(n, dt=0.2, seed=seed)[:, 0]


def _mackey_glass(n, seed):
    return refs.mackey_glass(n, tau=17.0, sample_interval=2.0, seed=seed)


def _surrogate_of(series, kind):
    def make(n, seed):
        x = series(n, seed)
        rng = np.random.default_rng([seed, 7])
        return surrogates.phase_randomised(x, rng) if kind == "ft" else surrogates.iaaft(x, rng)

    return make


def generators() -> dict[str, Generator]:
    """Every generator of the set, by name (the file-name stem before the noise suffix)."""
    gens = [
        _model_a_generator(
            "model_a_locked", "model A, 2:1 mode-locked stick-slip (p = 2)", u0=0.5, eta=1.7
        ),
        _model_a_generator(
            "model_a_torus", "model A, weak forcing: quasi-periodic candidate", u0=0.1, eta=1.3
        ),
        _model_a_generator(
            "model_a_2.1625", "model A at the paper's chaotic eta = 2.1625", u0=0.5, eta=2.1625
        ),
        _model_b_generator("model_b_D0.1", "model B, D = 0.1 (figure 11, p = 1 side)", D=0.1),
        _model_b_generator("model_b_D0.05", "model B, D = 0.05 (the paper's p = 9)", D=0.05),
        _model_b_generator("model_b_D0.04", "model B, D = 0.04 (chaotic band)", D=0.04),
        _structure_generator("beam_c_regular", "beam C, F_N = 35 N, v0 = 1.4 cm/s (fig. 15 R)"),
        _structure_generator(
            "beam_c_fig15c_regular",
            "beam C at fig. 15 C's F_N = 85 N, v0 = 14.3 cm/s (chaos measured; regular here)",
        ),
        _structure_generator("plate_d_rim", "plate D, belt at the rim"),
        _reference(
            "henon",
            "Hénon map a = 1.4, b = 0.3, x",
            "literature: lambda1 = 0.42 per iteration, D2 = 1.22 (Grassberger & Procaccia 1983)",
            _henon,
            1.0,
            {"a": 1.4, "b": 0.3, "observed": "x", "transient": 1000},
        ),
        _reference(
            "lorenz",
            "Lorenz 1963 flow, x",
            "literature: lambda1 = 0.906 per unit time, D2 = 2.05",
            _lorenz,
            50.0,
            {"sigma": 10.0, "rho": 28.0, "beta": 8 / 3, "dt": 0.02, "observed": "x"},
        ),
        _reference(
            "rossler",
            "Rössler flow a = b = 0.2, c = 5.7, x",
            "literature: lambda1 = 0.071 per unit time, D2 about 2.0",
            _rossler,
            5.0,
            {"a": 0.2, "b": 0.2, "c": 5.7, "dt": 0.2, "observed": "x"},
        ),
        _reference(
            "mackey_glass",
            "Mackey-Glass delay equation tau = 17",
            "literature: lambda1 = 0.0086 per unit time (Farmer 1982), D2 about 2.1",
            _mackey_glass,
            0.5,
            {"tau": 17.0, "beta": 0.2, "gamma": 0.1, "power": 10.0, "sample_interval": 2.0},
        ),
        _control("white", "Gaussian white noise", lambda n, s: refs.white_noise(n, seed=s), {}),
        _control("ar1_0.9", "AR(1) phi = 0.9", lambda n, s: refs.ar1(n, 0.9, seed=s), {"phi": 0.9}),
        _control(
            "ar1_0.99", "AR(1) phi = 0.99", lambda n, s: refs.ar1(n, 0.99, seed=s), {"phi": 0.99}
        ),
        _control(
            "pink", "1/f noise", lambda n, s: refs.pink_noise(n, 1.0, seed=s), {"exponent": 1.0}
        ),
    ]
    for base, series, rate in (
        ("henon", _henon, 1.0),
        ("lorenz", _lorenz, 50.0),
        ("rossler", _rossler, 5.0),
        ("mackey_glass", _mackey_glass, 0.5),
    ):
        for kind, text in (("ft", "phase-randomised"), ("iaaft", "IAAFT")):
            gens.append(
                _control(
                    f"{base}_{kind}",
                    f"{text} surrogate of the {base} series",
                    _surrogate_of(series, kind),
                    {"source": base, "surrogate": kind},
                    rate,
                )
            )
    return {g.name: g for g in gens}


# ---------------------------------------------------------------------------------------
# files


def file_name(generator: Generator, noise_level: float, fmt: str = "csv") -> str:
    return f"{generator.name}_noise{round(100 * noise_level):02d}.{fmt}"


def file_seed(seed: int, name: str, noise_level: float) -> int:
    """A per-file seed derived from the set's seed and the file's identity (stable across
    runs and platforms: no Python ``hash``)."""
    text = f"{name}:{round(1000 * noise_level)}"
    return (seed * 1_000_003 + sum((i + 1) * ord(c) for i, c in enumerate(text))) % 2**31


def series_for(generator: Generator, n: int, noise_level: float, seed: int) -> tuple:
    """(values, sampling rate, unit) of one file: the generator's series plus observational
    noise (structures take theirs inside the measurement chain)."""
    if generator.kind == "structure":
        return generator.make(n, seed, noise_level)
    values, rate, unit = generator.make(n, seed)
    if noise_level > 0:
        values = refs.add_observational_noise(values, noise_level, np.random.default_rng(seed))
    return values, rate, unit


def csv_bytes(values: np.ndarray, rate: float, unit: str, header: dict) -> bytes:
    """A vibrometer-style export: ``# key: value`` metadata lines, then ``time_s,<signal>``.

    Compact fixed formatting (7 significant digits) keeps the set small and byte-stable.
    """
    column = {"um": "displacement_um", "m": "displacement_m"}.get(unit, "value")
    out = io.StringIO()
    for key, value in header.items():
        out.write(f"# {key}: {value}\n")
    out.write(f"# sample rate: {rate:g} Hz\n")
    out.write(f"time_s,{column}\n")
    t = np.arange(values.size) / rate
    for ti, xi in zip(t, values):
        out.write(f"{ti:.6f},{xi:.7g}\n")
    return out.getvalue().encode()


def generate(name: str, noise_level: float, *, seed: int = 0, size: str = "small", fmt="csv"):
    """The bytes of one file of the set (pure function of its arguments)."""
    gens = generators()
    if name not in gens:
        raise InputError(f"unknown generator {name!r}; choose one of {', '.join(gens)}")
    if size not in SIZES:
        raise InputError(f"size must be one of {', '.join(SIZES)}, got {size!r}")
    generator = gens[name]
    fseed = file_seed(seed, name, noise_level)
    values, rate, unit = series_for(generator, SIZES[size], noise_level, fseed)
    if fmt == "wav":
        return wav_bytes(values, rate)
    header = {
        "instrument": "chaosmeas synthetic surrogate"
        if generator.kind != "structure"
        else "HeNe laser interferometer (simulated), 632.8 nm / 8 counting",
        "generator": name,
        "noise level": f"{noise_level:g}",
        "seed": fseed,
    }
    return csv_bytes(values, rate, unit, header)


# ---------------------------------------------------------------------------------------
# evidence for the labels


@dataclass(frozen=True)
class Evidence:
    """What a label rests on: the period found and the largest Lyapunov exponent."""

    label: str
    period: int | None
    lambda1: float | None
    lambda1_error: float | None
    lambda1_unit: str
    text: str


def section_period(
    model: StickSlipModel, y0, transient: float, n_points: int = 200
) -> tuple[int | None, np.ndarray]:
    """(period, final state) of the Poincaré (forced) or event (autonomous) section after
    a transient of ``transient`` model time, with a tolerance of 1e-6 of the orbit's size
    (see :mod:`chaosmeas.sim.period`).

    The section points come from :func:`chaosmeas.sim.protocols.section_run`; the
    transient, a model time here as in a scene's ``[simulation]``, becomes whole forcing
    periods of a forced model (rounded up) and, for an autonomous one, a warm-up of that
    much time before the crossings are counted.
    """
    t0, start, dropped = 0.0, np.asarray(y0, dtype=np.float64), 0.0
    if model.forced:
        dropped = math.ceil(transient / protocols.period_length(model))
    elif transient > 0:
        first = simulate(model, start, transient, options=_OPTIONS, log_events=False)
        t0, start = first.final_t, first.final_y
    run = protocols.section_run(model, start, dropped, n_points, options=_OPTIONS, t0=t0)
    points = run.points
    scale = float(np.max(np.abs(points))) if points.size else 1.0
    found = detect_period(points, max_period=50, tol=1e-6 * max(scale, 1e-300))
    return found, run.final_y


def divergence_exponent(
    model: StickSlipModel,
    y0,
    t0: float,
    interval: float,
    n_intervals: int,
    *,
    n_blocks: int = 10,
    d0: float = 1e-8,
    seed: int = 0,
) -> tuple[float, float]:
    """Largest Lyapunov exponent from two nearby trajectories (Benettin et al. 1980),
    renormalised to a separation d0 (relative to |y|) every ``interval``: (lambda1,
    uncertainty) per unit of model time. The uncertainty is the package's one convention
    (:func:`chaosmeas.sim.lyapunov.uncertainty_of`): twice the standard error of
    ``n_blocks`` block means, floored at 1/duration; lambda1 counts as chaotic only above
    it (:func:`chaosmeas.sim.lyapunov.classify`).
    """
    if n_intervals < n_blocks or n_blocks < 2:
        raise InputError(
            f"need n_intervals >= n_blocks >= 2 for an uncertainty, got {n_intervals} "
            f"intervals in {n_blocks} blocks"
        )
    rng = np.random.default_rng(seed)
    y = np.asarray(y0, dtype=np.float64)
    scale = float(np.linalg.norm(y)) or 1.0
    delta = rng.standard_normal(y.size)
    separation = d0 * scale
    z = y + separation * delta / np.linalg.norm(delta)
    t = float(t0)
    logs = np.empty(n_intervals)
    for i in range(n_intervals):
        a = simulate(model, y, t + interval, t0=t, options=_OPTIONS, log_events=False)
        b = simulate(model, z, t + interval, t0=t, options=_OPTIONS, log_events=False)
        d = float(np.linalg.norm(b.final_y - a.final_y))
        # a separation lost to round-off (both stuck on the same stick line) contracts fully
        logs[i] = math.log(max(d, 1e-300) / separation)
        y = a.final_y
        t = a.final_t
        offset = b.final_y - a.final_y if d > 0 else rng.standard_normal(y.size)
        z = y + separation * offset / np.linalg.norm(offset)
    blocks = np.array([block.mean() for block in np.array_split(logs, n_blocks)]) / interval
    lambda1, _ = block_statistics(blocks)
    return lambda1, uncertainty_of(blocks, n_intervals * interval)


def largest_exponent(generator: Generator, n_intervals: int = 400) -> tuple[float, float, str]:
    """(lambda1, uncertainty, method) after the generator's transient.

    Forced models: :func:`chaosmeas.sim.protocols.lyapunov_after` (saltation matrices,
    ``n_intervals`` forcing periods after the whole forcing periods of the transient);
    autonomous ones: :func:`divergence_exponent` over ``n_intervals`` intervals.
    """
    model = generator.model()
    if model.forced:
        periods = math.ceil(generator.transient / protocols.period_length(model))
        result = protocols.lyapunov_after(
            model, generator.y0, periods, n_intervals, options=_OPTIONS
        )
        return result.lambda1, result.uncertainty, "lyapunov_spectrum (saltation matrices)"
    run = simulate(model, generator.y0, generator.transient, options=_OPTIONS, log_events=False)
    lam, err = divergence_exponent(
        model, run.final_y, run.final_t, generator.lyapunov_interval, n_intervals
    )
    return lam, err, "two-trajectory divergence (Benettin et al. 1980)"


def earn_label(generator: Generator, n_intervals: int = 400) -> Evidence:
    """The label of a model/structure generator from its own dynamics (module docstring)."""
    if generator.reference_label is not None:
        return Evidence(
            generator.reference_label, None, None, None, "", generator.reference_evidence
        )
    model = generator.model()
    period, _ = section_period(model, generator.y0, generator.transient)
    unit = "per unit tau" if generator.kind == "model" else "per second"
    # the exponent is evidence beside a period too: a periodic orbit has lambda1 <= 0 (= 0
    # along the flow of an autonomous model), so a positive one would contradict the period
    lam, err, method = largest_exponent(generator, n_intervals)
    if period is not None:
        return Evidence(
            "regular",
            period,
            lam,
            err,
            unit,
            f"period {period} on the {'Poincaré' if model.forced else 'event'} section "
            f"after a transient of {generator.transient:g}; lambda1 = {lam:.3g} +- {err:.2g} "
            f"{unit} ({method})",
        )
    if classify(lam, err) == "chaotic":
        label = "chaotic"
        why = f"no period <= 50; lambda1 = {lam:.4g} +- {err:.2g} {unit} > 0 ({method})"
    else:
        label = "regular"
        why = (
            f"no period <= 50 but lambda1 = {lam:.3g} +- {err:.2g} {unit} is not positive "
            f"beyond its uncertainty ({method}): quasi-periodic or a slowly converging "
            "periodic orbit"
        )
    return Evidence(label, None, lam, err, unit, why)


# ---------------------------------------------------------------------------------------
# the set


@dataclass(frozen=True)
class ManifestRow:
    """One line of manifest.csv (see :data:`MANIFEST_COLUMNS`)."""

    file: str
    label: str
    generator: str
    parameters: str
    seed: int
    noise_level: float
    n_samples: int
    sampling_rate_hz: float
    period: int | None
    lambda1: float | None
    lambda1_error: float | None
    lambda1_unit: str
    evidence: str

    def as_row(self) -> list[str]:
        return [manifest_cell(getattr(self, key)) for key in MANIFEST_COLUMNS]


def manifest_cell(value: object) -> str:
    """A manifest.csv cell: empty for None (not measured), 6 significant digits for a float."""
    if value is None:
        return ""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def build_set(
    out: str | os.PathLike = "data_synthetic",
    *,
    seed: int = 0,
    size: str = "small",
    only: tuple[str, ...] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[ManifestRow]:
    """Write every file of the set and ``manifest.csv`` into ``out``; returns the rows."""
    if size not in SIZES:
        raise InputError(f"size must be one of {', '.join(SIZES)}, got {size!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[ManifestRow] = []
    for name, generator in generators().items():
        if only is not None and name not in only:
            continue
        evidence = earn_label(generator)
        parameters = ";".join(f"{k}={_compact(v)}" for k, v in generator.parameters.items())
        for level in generator.noise_levels:
            for fmt in generator.formats:
                if fmt == "wav" and level not in (0.0, 0.05):
                    continue
                fname = file_name(generator, level, fmt)
                if progress is not None:
                    progress(fname)
                atomic_write(out / fname, generate(name, level, seed=seed, size=size, fmt=fmt))
                rows.append(
                    ManifestRow(
                        file=fname,
                        label=evidence.label,
                        generator=f"{name}: {generator.description}",
                        parameters=parameters,
                        seed=file_seed(seed, name, level),
                        noise_level=level,
                        n_samples=SIZES[size],
                        sampling_rate_hz=_rate_of(generator),
                        period=evidence.period,
                        lambda1=evidence.lambda1,
                        lambda1_error=evidence.lambda1_error,
                        lambda1_unit=evidence.lambda1_unit,
                        evidence=evidence.text,
                    )
                )
    if only is not None and (out / "manifest.csv").exists():
        # a partial rebuild keeps the other generators' rows, in generator order
        kept = [
            ManifestRow(**_typed(r))
            for r in read_manifest(out / "manifest.csv")
            if r["generator"].split(":")[0] not in only
        ]
        order = {name: i for i, name in enumerate(generators())}
        rows = sorted(
            kept + rows, key=lambda r: (order[r.generator.split(":")[0]], r.noise_level, r.file)
        )
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(MANIFEST_COLUMNS)
    for row in rows:
        writer.writerow(row.as_row())
    atomic_write(out / "manifest.csv", buffer.getvalue().encode(), what="--out")
    return rows


def _typed(row: dict[str, str]) -> dict:
    """A manifest row read back as ManifestRow fields."""

    def number(text, kind):
        return None if text == "" else kind(text)

    return {
        **row,
        "seed": int(row["seed"]),
        "noise_level": float(row["noise_level"]),
        "n_samples": int(row["n_samples"]),
        "sampling_rate_hz": float(row["sampling_rate_hz"]),
        "period": number(row["period"], int),
        "lambda1": number(row["lambda1"], float),
        "lambda1_error": number(row["lambda1_error"], float),
    }


def _rate_of(generator: Generator) -> float:
    if generator.kind == "structure":
        return float(generator.parameters["fs_hz"])
    if generator.kind == "model":
        return float(generator.parameters["sample_rate_per_tau"])
    return float(generator.make(64, 0)[1])


def _compact(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def read_manifest(path: str | os.PathLike) -> list[dict[str, str]]:
    """The rows of a manifest.csv as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))
