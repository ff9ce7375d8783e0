"""A simulated signal "measured like an interferometer": the effects between motion and data.

The paper's beam and plate (section 5, figure 14) were measured with a laser interferometer
near the belt contact. To test the analysis on simulated data that looks like such a
measurement, a scene may name the measured quantity -- a state variable, or an
:class:`Observable` the model offers, such as the deflection z(x_m, t) of beam C -- and a
chain of effects applied to it:

    observe -> add_drift -> lowpass -> sample -> add_white_noise -> quantise

in whatever order the scene lists them. Each effect is one plain function over numpy arrays;
the frozen dataclasses below are the same effects as values (so a scene can hold them) and
:class:`MeasurementChain` applies them in order. Nothing is applied that is not named: an
empty chain returns the observed state variable untouched.

Units are those of the signal (the scene's units: metres for the paper's displacements,
seconds for time). The interferometer's resolution of a HeNe laser counted in eighths of a
fringe is ``HENE_FRINGE_STEP`` = 632.8 nm / 8 = 79.1 nm.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from chaosmeas.errors import InputError

HENE_WAVELENGTH = 632.8e-9
"""Vacuum wavelength of the helium-neon laser line, m."""

HENE_FRINGE_STEP = HENE_WAVELENGTH / 8.0
"""Displacement resolution of a HeNe interferometer counting eighths of a fringe, m."""

# Relative tolerance on the spacing of "uniform" time stamps: the engine's grid
# t_k = t0 + k/rate carries round-off only, so anything larger is a real irregularity.
_UNIFORM_RTOL = 1e-6


# --------------------------------------------------------------------------------------
# what is measured
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Observable:
    """A quantity computed from the state samples: ``evaluate(y)`` maps states of shape
    (N, n_state) to N values in ``unit`` ("m" for a displacement; "" for state units).

    Models offer their own (the beam's deflection at x_m: :mod:`chaosmeas.sim.models.continuous`);
    a plain state variable is :func:`state_variable`.
    """

    name: str
    unit: str
    evaluate: Callable[[np.ndarray], np.ndarray] = field(repr=False)


def state_variable(state_names: tuple[str, ...], quantity: str) -> Observable:
    """The state variable ``quantity`` as an :class:`Observable` (in the state's units)."""
    names = tuple(state_names)
    observe_quantity(np.zeros((1, len(names))), names, quantity)  # refuse unknown names now
    return Observable(
        quantity, "", functools.partial(observe_quantity, state_names=names, quantity=quantity)
    )


# --------------------------------------------------------------------------------------
# the effects as plain functions
# --------------------------------------------------------------------------------------
def observe_quantity(y: np.ndarray, state_names: tuple[str, ...], quantity: str) -> np.ndarray:
    """The column of the state samples ``y`` (shape (N, n_state)) named ``quantity``."""
    names = tuple(state_names)
    if quantity not in names:
        raise InputError(
            f"cannot observe {quantity!r}: the model's states are {', '.join(names)}; "
            "set measurement.quantity to one of them"
        )
    y = np.asarray(y, dtype=float)
    return y[:, names.index(quantity)].copy()


def add_white_noise(
    x: np.ndarray,
    rng: np.random.Generator,
    *,
    std: float | None = None,
    relative_std: float | None = None,
) -> np.ndarray:
    """``x`` plus independent Gaussian noise (white observational noise of the detector).

    Exactly one of ``std`` (absolute, in the signal's units) and ``relative_std`` (a
    fraction of the standard deviation of ``x`` itself, so "10 % noise" is
    ``relative_std=0.1``) must be given: the two conventions differ by orders of magnitude
    for the paper's signals, so neither is assumed.
    """
    if (std is None) == (relative_std is None):
        raise InputError("white noise needs exactly one of std (absolute) or relative_std")
    x = np.asarray(x, dtype=float)
    sigma = std if std is not None else relative_std * float(np.std(x))
    if not np.isfinite(sigma) or sigma < 0:
        raise InputError(f"noise standard deviation must be finite and >= 0, got {sigma}")
    return x + rng.normal(0.0, sigma, size=x.shape)


def quantise(x: np.ndarray, step: float = HENE_FRINGE_STEP) -> np.ndarray:
    """``x`` rounded to the nearest multiple of ``step`` (fringe counting, ADC resolution).

    ``step`` is in the signal's units; the default is a HeNe interferometer's eighth of a
    fringe in metres. The rounding error is at most ``step / 2``; values already on the grid
    are returned unchanged.
    """
    if not (np.isfinite(step) and step > 0):
        raise InputError(f"quantisation step must be finite and > 0, got {step}")
    x = np.asarray(x, dtype=float)
    return step * np.round(x / step)


def add_drift(
    t: np.ndarray,
    x: np.ndarray,
    *,
    rate: float | None = None,
    amplitude: float | None = None,
    period: float | None = None,
) -> np.ndarray:
    """``x`` plus a slow drift of the set-up (thermal expansion of the interferometer arms).

    Either a linear drift ``rate * (t - t[0])`` (``rate`` in signal units per second) or a
    sinusoidal wander ``amplitude * sin(2 pi (t - t[0]) / period)``; not both.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    elapsed = t - t[0] if t.size else t
    if rate is not None and amplitude is None and period is None:
        return x + rate * elapsed
    if rate is None and amplitude is not None and period is not None:
        if not period > 0:
            raise InputError(f"drift period must be > 0, got {period}")
        return x + amplitude * np.sin(2.0 * np.pi * elapsed / period)
    raise InputError("drift needs either rate, or amplitude together with period")


def lowpass(x: np.ndarray, fs: float, cutoff: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass (detector bandwidth, anti-alias filter).

    A digital Butterworth filter of ``order`` with its -3 dB point at ``cutoff`` (Hz, for
    ``fs`` in Hz), run forwards and backwards (``scipy.signal.sosfiltfilt``) so no phase lag
    shifts the signal in time. Running it twice squares the magnitude response: the
    attenuation at ``2 * cutoff`` is at least ``2 * 10 log10(1 + 4**order)`` dB.
    """
    x = np.asarray(x, dtype=float)
    nyquist = 0.5 * fs
    if not (0 < cutoff < nyquist):
        raise InputError(
            f"low-pass cutoff {cutoff} Hz must lie between 0 and the Nyquist frequency "
            f"{nyquist} Hz of the signal it filters"
        )
    if int(order) != order or order < 1:
        raise InputError(f"low-pass order must be a positive integer, got {order}")
    # scipy.signal costs about a second of imports: only a scene that filters pays it
    from scipy import signal as sps

    sos = sps.butter(int(order), cutoff, btype="low", fs=fs, output="sos")
    # sosfiltfilt pads by reflection; a signal shorter than the pad length cannot be filtered
    padlen = 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
    if x.size <= padlen:
        raise InputError(
            f"low-pass of order {order} needs more than {padlen} samples, got {x.size}; "
            "simulate longer or lower the order"
        )
    return sps.sosfiltfilt(sos, x)


def sample(t: np.ndarray, x: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Instantaneous samples of ``x(t)`` at ``t0 + k / rate`` (an ideal ADC).

    ``x`` must already be sampled uniformly and at least as fast as ``rate``; values between
    samples are linearly interpolated (accurate to second order in the source spacing).
    Nothing is filtered: sampling a signal with content above ``rate / 2`` aliases, as a real
    converter without an anti-alias filter would; put a ``lowpass`` before it to prevent that.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    source_rate = uniform_rate(t)
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"sampling rate must be finite and > 0, got {rate}")
    if rate > source_rate * (1.0 + _UNIFORM_RTOL):
        raise InputError(
            f"cannot sample at {rate} Hz a signal simulated at {source_rate:.6g} Hz "
            "(that would invent data); raise simulation.sample_rate"
        )
    n = int(np.floor((t[-1] - t[0]) * rate * (1.0 + _UNIFORM_RTOL))) + 1
    # t_k computed from k, never accumulated, so long records keep their clock
    t_new = t[0] + np.arange(n) / rate
    t_new = np.minimum(t_new, t[-1])
    return t_new, np.interp(t_new, t, x)


def uniform_rate(t: np.ndarray) -> float:
    """Sampling rate of uniformly spaced time stamps ``t``; InputError if they are not."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise InputError(f"a measured signal needs at least 2 samples, got {t.size}")
    spacing = (t[-1] - t[0]) / (t.size - 1)
    if not spacing > 0:
        raise InputError("time stamps must increase")
    if np.max(np.abs(np.diff(t) - spacing)) > _UNIFORM_RTOL * spacing:
        raise InputError("time stamps are not uniformly spaced; sample the signal first")
    return 1.0 / spacing


# --------------------------------------------------------------------------------------
# the effects as values
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class WhiteNoise:
    """Gaussian white noise, absolute ``std`` or ``relative_std`` (see add_white_noise)."""

    name: ClassVar[str] = "noise"
    seed: int
    std: float | None = None
    relative_std: float | None = None

    def __post_init__(self) -> None:
        if (self.std is None) == (self.relative_std is None):
            raise InputError("noise needs exactly one of std (absolute) or relative_std")

    def apply(self, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        return t, add_white_noise(x, rng, std=self.std, relative_std=self.relative_std)


@dataclass(frozen=True)
class Quantisation:
    """Rounding to a grid of ``step`` (signal units)."""

    name: ClassVar[str] = "quantisation"
    step: float = HENE_FRINGE_STEP

    def apply(self, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return t, quantise(x, self.step)


@dataclass(frozen=True)
class Drift:
    """Linear (``rate``) or sinusoidal (``amplitude``, ``period``) drift of the zero."""

    name: ClassVar[str] = "drift"
    rate: float | None = None
    amplitude: float | None = None
    period: float | None = None

    def __post_init__(self) -> None:
        linear = self.rate is not None and self.amplitude is None and self.period is None
        wave = self.rate is None and self.amplitude is not None and self.period is not None
        if not (linear or wave):
            raise InputError("drift needs either rate, or amplitude together with period")

    def apply(self, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return t, add_drift(t, x, rate=self.rate, amplitude=self.amplitude, period=self.period)


@dataclass(frozen=True)
class LowPass:
    """Zero-phase Butterworth low-pass at ``cutoff`` Hz of the given ``order``."""

    name: ClassVar[str] = "lowpass"
    cutoff: float
    order: int = 4

    def apply(self, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return t, lowpass(x, uniform_rate(t), self.cutoff, self.order)


@dataclass(frozen=True)
class Sampling:
    """Instantaneous samples at ``rate`` Hz (an ideal ADC, no anti-alias filter)."""

    name: ClassVar[str] = "sampling"
    rate: float

    def apply(self, t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return sample(t, x, self.rate)


Effect = WhiteNoise | Quantisation | Drift | LowPass | Sampling

EFFECTS: dict[str, type] = {
    cls.name: cls for cls in (WhiteNoise, Quantisation, Drift, LowPass, Sampling)
}
"""Effect name as written in a scene's ``[[measurement.chain]]`` -> its dataclass."""


@dataclass(frozen=True)
class MeasuredSignal:
    """The output of a measurement chain: uniformly sampled values of one quantity."""

    t: np.ndarray
    x: np.ndarray
    quantity: str
    sample_rate: float
    effects: tuple[str, ...]
    unit: str = ""


@dataclass(frozen=True)
class MeasurementChain:
    """Observe ``quantity`` and apply ``effects`` in the listed order, nothing else.

    ``quantity`` is a state name or the name of an observable the model offers; ``position``
    holds where that observable is taken (``{"x_m": 0.40}`` for the beam's deflection, in
    metres), empty for a state variable.
    """

    quantity: str
    effects: tuple[Effect, ...] = field(default_factory=tuple)
    position: Mapping[str, float] = field(default_factory=dict)

    def measure(
        self,
        t: np.ndarray,
        y: np.ndarray,
        state_names: tuple[str, ...],
        *,
        observable: Observable | None = None,
    ) -> MeasuredSignal:
        """Apply the chain to uniformly sampled states ``y`` (shape (N, n_state)) at ``t``.

        ``observable`` is the model's resolution of ``quantity`` when it is not a state
        (see :meth:`chaosmeas.sim.scene.Scene.observable`); a state is read from ``y``.
        """
        if observable is None:
            observable = state_variable(state_names, self.quantity)
        elif observable.name != self.quantity:
            raise InputError(
                f"the chain measures {self.quantity!r} but was given the observable "
                f"{observable.name!r}; resolve the chain's own quantity"
            )
        signal_t = np.asarray(t, dtype=float)
        signal_x = np.asarray(observable.evaluate(np.asarray(y, dtype=float)), dtype=float)
        uniform_rate(signal_t)
        for effect in self.effects:
            signal_t, signal_x = effect.apply(signal_t, signal_x)
        return MeasuredSignal(
            t=signal_t,
            x=signal_x,
            quantity=self.quantity,
            sample_rate=uniform_rate(signal_t),
            effects=tuple(effect.name for effect in self.effects),
            unit=observable.unit,
        )
