"""Lyapunov spectrum from data (Sano & Sawada 1985; Eckmann et al. 1986; Parlitz 1992)."""

import numpy as np
import pytest

from chaosmeas.analysis.lyapunov_spectrum import kaplan_yorke_dimension, lyapunov_spectrum
from chaosmeas.datasets.reference_systems import henon, lorenz
from chaosmeas.errors import InputError


@pytest.fixture(scope="module")
def henon_x():
    return henon(20000, seed=1)[:, 0]


def test_henon_spectrum_at_2e4(henon_x):
    ls = lyapunov_spectrum(henon_x, 2)
    # textbook (0.42, -1.62) per iteration; measured (0.419, -1.583)
    assert ls.exponents[0] == pytest.approx(0.42, rel=0.05)
    assert ls.exponents[1] == pytest.approx(-1.62, rel=0.15)
    assert np.all(ls.uncertainty < 0.02)
    assert ls.time_unit == "1/sample"
    assert not np.any(ls.spurious)
    # D_KY = 1 + 0.42 / 1.62 = 1.26, beside D2 = 1.22
    assert ls.kaplan_yorke == pytest.approx(1.26, abs=0.03)
    assert any("negative exponents" in note for note in ls.notes)


def test_henon_spurious_exponent_in_m3_is_flagged_by_time_reversal(henon_x):
    ls = lyapunov_spectrum(henon_x, 3)
    # measured forward (0.78, 0.418, -1.633), reversed mirrored (0.94, 0.419, -1.62):
    # the 0.78 does not reverse, the true two do
    assert ls.spurious.tolist() == [True, False, False]
    true = ls.exponents[~ls.spurious]
    assert true[0] == pytest.approx(0.42, rel=0.05)
    assert true[1] == pytest.approx(-1.62, rel=0.15)
    assert ls.kaplan_yorke == pytest.approx(1.26, abs=0.03)
    assert any("spurious" in note for note in ls.notes)


def test_lorenz_spectrum_at_2e4():
    x = lorenz(20000, dt=0.01, seed=1)[:, 0]
    ls = lyapunov_spectrum(x, 3, 5, evolve=5, sampling_interval=0.01)
    # textbook (0.906, 0, -14.57) per time unit; measured (0.899, -0.028, -11.7)
    assert ls.time_unit == "1/time unit"
    assert ls.exponents[0] == pytest.approx(0.906, rel=0.15)
    assert abs(ls.exponents[1]) < 0.15 * 0.906
    assert ls.exponents[2] < -5  # negative exponents from data are poor
    assert 1.95 < ls.kaplan_yorke < 2.2  # textbook D_KY 2.06
    # the reversed Lorenz series expands at 14.6 per time unit, faster than the fits can
    # follow: the check says it is inconclusive instead of flagging the true exponents
    assert ls.spurious is None
    assert any("inconclusive" in note for note in ls.notes)


def test_kaplan_yorke_formula():
    assert kaplan_yorke_dimension([0.42, -1.62]) == pytest.approx(1 + 0.42 / 1.62)
    assert kaplan_yorke_dimension([0.906, 0.0, -14.57]) == pytest.approx(2 + 0.906 / 14.57)
    assert kaplan_yorke_dimension([-0.1, -0.5]) == 0.0
    assert kaplan_yorke_dimension([0.1, 0.0]) == 2.0


def test_refusals():
    x = henon(300, seed=1)[:, 0]
    with pytest.raises(InputError, match="too short"):
        lyapunov_spectrum(x[:40], 3)
    with pytest.raises(InputError, match="neighbours"):
        lyapunov_spectrum(x, 3, neighbours=2)
    with pytest.raises(InputError, match="NaN"):
        lyapunov_spectrum(np.r_[x, np.inf], 2)
    with pytest.raises(InputError, match="sampling interval"):
        lyapunov_spectrum(x, 2, sampling_interval=0.0)
