"""chaosmeas.analysis.format: one number formatter for the whole report (PDG rounding of
uncertainties, "±", µm, shares that never round onto 0 % or 100 %)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chaosmeas.analysis.format import (
    duration,
    number,
    percent,
    prose,
    squared_unit,
    to_resolution,
    unit_label,
    with_uncertainty,
)


@pytest.mark.parametrize(
    ("value", "uncertainty", "unit", "text"),
    [
        (2.1, 0.12, "", "2.10 ± 0.12"),  # two digits of an uncertainty led by 100-354
        (1.0834, 0.06, "", "1.08 ± 0.06"),  # one digit when led by 355-949
        (1234.5, 56.0, "um", "1230 ± 60 µm"),
        (5.0, 0.97, "", "5.0 ± 1.0"),  # 950-999 round up to two digits of the next decade
        (-0.0330533, 0.0023, "1/s", "-0.0331 ± 0.0023 1/s"),
        (0.0712, 0.26, "1/s", "0.07 ± 0.26 1/s"),
        (3.0, None, "", "3"),
    ],
)
def test_uncertainty_sets_the_digits(value, uncertainty, unit, text):
    assert with_uncertainty(value, uncertainty, unit) == text


def test_value_and_uncertainty_share_their_last_decimal_place():
    rng = np.random.default_rng(1)
    for _ in range(500):
        value = rng.normal() * 10.0 ** rng.integers(-4, 4)
        uncertainty = abs(rng.normal()) * 10.0 ** rng.integers(-4, 3) + 1e-12
        shown, shown_unc = with_uncertainty(value, uncertainty).split(" ± ")
        decimals = [len(s.split(".")[1]) if "." in s else 0 for s in (shown, shown_unc)]
        assert decimals[0] == decimals[1], (value, uncertainty)
        # rounded, not truncated: within half a unit of the last place shown
        if decimals[1]:
            place = 10.0 ** -decimals[1]
        else:  # "60", "120": the last significant digit of the uncertainty
            place = 10.0 ** (len(shown_unc) - len(shown_unc.rstrip("0")))
        assert abs(float(shown) - value) <= 0.5 * place * (1 + 1e-9), (value, uncertainty)
        # the uncertainty keeps one or two significant digits
        digits = shown_unc.replace(".", "").lstrip("0")
        assert 1 <= len(digits.rstrip("0") or "0") <= 2


def test_shares_never_round_onto_the_ends():
    assert percent(0.99955) in ("99.95%", "99.96%")
    assert percent(1.0) == "100%" and percent(0.0) == "0%"
    assert percent(1.0 - 1e-9) != "100.0%" and not percent(1.0 - 1e-9).startswith("100")
    assert percent(2e-6) != "0.0%" and float(percent(2e-6).rstrip("%")) > 0
    assert percent(0.5) == "50.0%"


def test_units_as_a_physicist_writes_them():
    assert unit_label("um") == "µm"
    assert unit_label("us") == "µs"
    assert unit_label("m/s^2") == "m/s²"
    assert unit_label(None) == unit_label("") == "arbitrary units"
    assert unit_label("mm") == "mm" and unit_label("volume") == "volume"
    assert squared_unit("um") == "µm²"
    assert squared_unit("m/s") == "(m/s)²"
    assert squared_unit(None) == "(arbitrary units)²"


def test_prose_uses_the_report_typography():
    assert prose("D2 = 1.08 +- 0.06 over 4.6 um") == "D2 = 1.08 ± 0.06 over 4.6 µm"
    assert prose("a sum of lumen") == "a sum of lumen"  # only "um" after a number
    # one formatter: a value and its uncertainty written elsewhere are re-rounded here
    assert prose("D2 = 2.10 +- 0.4") == "D2 = 2.1 ± 0.4"
    assert prose("lambda1 0.071 +- 0.26 1/s") == "lambda1 0.07 ± 0.26 1/s"


def test_prose_gives_a_radius_the_unit_of_the_file():
    text = "a plateau over r = 4.6 .. 35.3 (a factor 7.7); counts above r = 46.55 are estimated"
    assert prose(text, "um") == (
        "a plateau over r = 4.6 to 35.3 µm (a factor 7.7); counts above r = 46.55 µm are estimated"
    )
    assert prose("r = 3e-05 .. 0.001.", None) == "r = 3e-05 .. 0.001."  # no unit given
    assert prose("r = 3e-05 .. 0.001.", "") == "r = 3e-05 to 0.001 arbitrary units."
    for already in ("r = 4.6 µm", "r = 4.6 to 35.3 µm", "r = 12 arbitrary units", "r = 2%"):
        assert prose(already, "um") == already


def test_numbers_durations_and_resolution():
    assert number(46.0) == "46" and number(0.000123) == "0.000123" and number(35.27) == "35.3"
    assert number(1.5e7) == "1.50e+7" and number(float("nan")) == "n/a"
    assert duration(0.008) == "8 ms" and duration(5.0) == "5 s" and duration(3e-6) == "3 µs"
    assert to_resolution(127.2, 0.8) == "127.2"  # 0.8 Hz bins: one decimal, not "127"
    assert to_resolution(127.2, 2.0) == "127"
    assert math.isclose(float(to_resolution(63.21, 0.05)), 63.21)
