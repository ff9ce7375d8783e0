"""One number formatter for everything the report prints: values with uncertainties,
percentages, durations and the units of the file.

Rules, so that the same number reads the same in the summary, the HTML and the plots:

* A value with an uncertainty gets the uncertainty rounded after the Particle Data
  Group's convention (Review of Particle Physics, "Rounding"): two significant digits
  when its three leading digits are 100-354, one when 355-949, and 950-999 round up to
  two digits of the next power of ten; the value is rounded to the same decimal place.
  So 2.1 +- 0.12 prints "2.10 ± 0.12" and 1.0834 +- 0.06 prints "1.08 ± 0.06".
* "±" everywhere, never "+-"; "µm" (micro sign), never "um".
* A share is never rounded onto 0 % or 100 % unless it is exactly 0 or 1: 0.99955 is
  "99.96%", not "100.0%".
* Every quantity carries a unit; a series without one is in "arbitrary units".
"""

from __future__ import annotations

import math
import re

__all__ = [
    "ARBITRARY",
    "duration",
    "number",
    "percent",
    "prose",
    "quantity",
    "squared_unit",
    "to_resolution",
    "unit_label",
    "with_uncertainty",
]

ARBITRARY = "arbitrary units"

# SI prefixes written in ASCII by instruments and files, and what they mean
_MICRO = re.compile(r"(?<![A-Za-z])u(?=(m|s|V|A|g|N|Pa|W)(?![A-Za-z]))")
_POWERS = {"^2": "²", "^3": "³", "**2": "²", "**3": "³", "^-1": "⁻¹", "^-2": "⁻²"}


def unit_label(unit: str | None) -> str:
    """The unit as a physicist writes it: "um" -> "µm", "m/s^2" -> "m/s²"; no unit ->
    "arbitrary units"."""
    if unit is None or not str(unit).strip():
        return ARBITRARY
    text = _MICRO.sub("µ", str(unit).strip())
    for ascii_power, superscript in _POWERS.items():
        text = text.replace(ascii_power, superscript)
    return text


def squared_unit(unit: str | None) -> str:
    """The square of a unit for a power density: "um" -> "µm²", "m/s" -> "(m/s)²"."""
    label = unit_label(unit)
    if label == ARBITRARY:
        return "(arbitrary units)²"
    if re.fullmatch(r"[µA-Za-z]+", label):
        return f"{label}²"
    return f"({label})²"


def number(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, without an exponent between 1e-4 and
    1e6, trailing zeros dropped as by ``%g`` (a number without an uncertainty claims no
    precision by its last digit)."""
    value = float(value)
    if not math.isfinite(value):
        return "n/a"
    if value == 0.0:
        return "0"
    exponent = math.floor(math.log10(abs(value)))
    if -4 <= exponent < 6:
        decimals = max(0, digits - 1 - exponent)
        text = f"{round(value, decimals):.{decimals}f}"
        return text.rstrip("0").rstrip(".") if "." in text else text
    return f"{value:.{digits - 1}e}".replace("e+0", "e+").replace("e-0", "e-")


def _uncertainty_digits(uncertainty: float) -> tuple[float, int]:
    """The PDG-rounded uncertainty and its number of decimals (negative: tens, ...)."""
    exponent = math.floor(math.log10(uncertainty))
    leading = int(uncertainty / 10.0 ** (exponent - 2) + 1e-9)  # three leading digits
    if leading < 355:
        significant = 2
    elif leading < 950:
        significant = 1
    else:
        exponent += 1
        significant = 2
        uncertainty = 10.0**exponent
    decimals = significant - 1 - exponent
    return round(uncertainty, decimals), decimals


def with_uncertainty(
    value: float, uncertainty: float | None, unit: str | None = "", digits: int = 3
) -> str:
    """Text "value ± uncertainty unit", both rounded to the decimal place the uncertainty allows
    (PDG convention, module docstring). Without a usable uncertainty: ``digits``
    significant digits. ``unit=""`` prints no unit (a pure number such as D2); ``None``
    prints "arbitrary units"."""
    suffix = "" if unit == "" else f" {unit_label(unit)}"
    if uncertainty is None or not math.isfinite(uncertainty) or uncertainty <= 0:
        return number(value, digits) + suffix
    rounded, decimals = _uncertainty_digits(float(uncertainty))
    if decimals > 0:
        return f"{float(value):.{decimals}f} ± {rounded:.{decimals}f}{suffix}"
    scale = 10.0 ** (-decimals)
    return f"{round(float(value) / scale) * scale:.0f} ± {rounded:.0f}{suffix}"


def to_resolution(value: float, resolution: float) -> str:
    """``value`` with as many decimals as a measurement of this ``resolution`` supports
    (a spectral line at 127.2 Hz with 0.8 Hz bins is "127.2", not "127")."""
    if not (math.isfinite(resolution) and resolution > 0):
        return number(value)
    decimals = max(0, math.ceil(-math.log10(resolution)))
    return f"{float(value):.{decimals}f}"


def quantity(value: float, unit: str | None, digits: int = 3) -> str:
    """A value with its unit: "4.6 µm", "1.2 arbitrary units"."""
    return f"{number(value, digits)} {unit_label(unit)}"


def percent(fraction: float) -> str:
    """A share as a percentage with one decimal, more when one decimal would round a share
    that is not exactly 0 or 1 onto 0 % or 100 % (0.99955 -> "99.96%")."""
    share = 100.0 * float(fraction)
    if share in (0.0, 100.0):
        return f"{share:.0f}%"
    for decimals in range(1, 7):
        text = f"{share:.{decimals}f}"
        if float(text) not in (0.0, 100.0):
            return f"{text}%"
    return "< 0.000001%" if share < 50 else "> 99.999999%"


def duration(seconds: float, digits: int = 3) -> str:
    """A time in s, ms or µs, whichever puts the value between 1 and 1000."""
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if abs(seconds) >= scale or unit == "µs":
            return f"{number(seconds / scale, digits)} {unit}"
    raise AssertionError  # pragma: no cover


_PLUS_MINUS = re.compile(r"\s*\+-\s*")
_UNIT_AFTER_NUMBER = re.compile(r"(?<=\d )um\b|(?<=\d)um\b")
_NUMBER = r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?"
_WITH_UNCERTAINTY = re.compile(rf"({_NUMBER}) ± ({_NUMBER})")
# a radius "r = 4.6 .. 35.3" or "r = 46.55"; prose() checks it has no unit yet
_RADIUS = re.compile(rf"\br = ({_NUMBER})(?: \.\. ({_NUMBER}))?(?![\d.]*\d)")


def prose(text: str, unit: str | None = None) -> str:
    """Sentences written by the analysis stages in ASCII, in the report's typography:
    "+-" -> "±" with both numbers re-rounded by :func:`with_uncertainty` (so "2.10 +- 0.4"
    reads "2.1 ± 0.4" as in the table), "um" after a number -> "µm"; with ``unit`` (the
    unit of the file) a radius without one gets it: "r = 4.6 .. 35.3" -> "r = 4.6 to
    35.3 µm", "r = 46.55" -> "r = 46.55 µm"."""
    text = _PLUS_MINUS.sub(" ± ", str(text))
    text = _UNIT_AFTER_NUMBER.sub("µm", text)
    text = _WITH_UNCERTAINTY.sub(
        lambda m: with_uncertainty(float(m.group(1)), float(m.group(2))), text
    )
    if unit is None:
        return text
    label = unit_label(unit)
    has_unit = re.compile(rf"[^\W\d_]| ?(\.\.|to\b|%|µ|arbitrary\b|{re.escape(label)})")

    def radius(m: re.Match) -> str:
        if has_unit.match(m.string, m.end()):
            return m.group(0)
        if m.group(2) is None:
            return f"r = {m.group(1)} {label}"
        return f"r = {m.group(1)} to {m.group(2)} {label}"

    return _RADIUS.sub(radius, text)
