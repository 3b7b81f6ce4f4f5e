"""The IERS 2010 sub-daily EOP model (geosk_env/dynamics/eop_subdaily.py) against the test cases published with the
IERS Conventions software, with no Java (the Orekit comparison is tests/test_orekit_validation.py):

* libration: ``PMSDNUT2.F`` (Table 5.1a; MJD 54335: Δx = 24.83144238273364834 µas, Δy = −14.09240692041837661 µas)
  and ``UTLIBR.F`` (Table 5.1b; MJD 44239.1: ΔUT1 = 2.441143834386761746 µs, ΔLOD = −14.78971247349449492 µs;
  MJD 55227.4: ΔUT1 = −2.655705844335680244 µs, ΔLOD = 27.39445826599846967 µs). The routines use their own
  polynomials of the fundamental arguments; the model here reproduces them to < 1e-6 µas / µs;
* ocean tides: ``ORTHO_EOP.F`` (Ray's model by orthoweights; MJD 47100: Δx = −162.8386373279636530 µas,
  Δy = 117.7907525842668974 µas, ΔUT1 = −23.39092370609808214 µs). Tables 8.2/8.3 are the same tides as 71
  harmonic terms; they agree with the orthoweights to < 0.5 µas and 0.03 µs here (tolerances 1 µas, 0.1 µs:
  a unit error, µas for mas or a wrong rad factor, is off by orders of magnitude);
* the rates: central differences of the values (1 min step: truncation (ωh)²/6 ~ 3e-6 relative), the rotation
  rate of GMST against ``erfa.gmst82`` and the Delaunay rates against the linear terms of IERS 2010 eq. 5.43.
"""
from __future__ import annotations

import math

import erfa
import numpy as np
import pytest

from geosk_env.dynamics import eop_subdaily as eop
from geosk_env.dynamics.eop_subdaily import (EOP_MODES, check_eop_mode, fundamental_arguments, libration_terms,
                                             ocean_tide_terms, subdiurnal_eop)

UAS = math.pi / 648000.0 * 1e-6   # rad per µas, written out here rather than taken from the module
ARCSEC = math.pi / 648000.0


def _t(mjd):
    return (mjd - 51544.5) / 36525.0


def test_libration_against_pmsdnut2_and_utlibr():
    x, y, u, lod, *_ = libration_terms(_t(54335.0))
    assert x[0] == pytest.approx(24.83144238273364834, abs=1e-6)
    assert y[0] == pytest.approx(-14.09240692041837661, abs=1e-6)
    for mjd, dut1, dlod in ((44239.1, 2.441143834386761746, -14.78971247349449492),
                            (55227.4, -2.655705844335680244, 27.39445826599846967)):
        _, _, u, lod, _, _, ud = libration_terms(_t(mjd))
        assert u[0] == pytest.approx(dut1, abs=1e-6)
        assert lod[0] == pytest.approx(dlod, abs=1e-6)
        # LOD = −dUT1/dt · 1 day; the table's LOD column is rounded: 2 % of the analytic rate
        assert -ud[0] * 86400.0 == pytest.approx(dlod, rel=0.03)


def test_ocean_tides_against_ortho_eop():
    x, y, u, *_ = ocean_tide_terms(_t(47100.0))
    assert x[0] == pytest.approx(-162.8386373279636530, abs=1.0)
    assert y[0] == pytest.approx(117.7907525842668974, abs=1.0)
    assert u[0] == pytest.approx(-23.39092370609808214, abs=0.1)


def test_corrections_in_si_units_per_mode():
    ocean = subdiurnal_eop("ocean_tides", [47100.0])
    assert ocean.xp_rad[0] == pytest.approx(-162.8386373279636530 * UAS, abs=1.0 * UAS)
    assert ocean.yp_rad[0] == pytest.approx(117.7907525842668974 * UAS, abs=1.0 * UAS)
    assert ocean.ut1_s[0] == pytest.approx(-23.39092370609808214e-6, abs=0.1e-6)
    # full = ocean tides + libration: the difference is PMSDNUT2's / UTLIBR's term
    d_pole = [np.subtract(a, b) for a, b in zip(subdiurnal_eop("full", 54335.0), subdiurnal_eop("ocean_tides", 54335.0))]
    assert d_pole[0][0] == pytest.approx(24.83144238273364834 * UAS, abs=1e-6 * UAS)
    assert d_pole[1][0] == pytest.approx(-14.09240692041837661 * UAS, abs=1e-6 * UAS)
    d_ut1 = [np.subtract(a, b) for a, b in zip(subdiurnal_eop("full", 44239.1), subdiurnal_eop("ocean_tides", 44239.1))]
    assert d_ut1[2][0] == pytest.approx(2.441143834386761746e-6, abs=1e-12)
    assert -d_ut1[5][0] * 86400.0 == pytest.approx(-14.78971247349449492e-6, rel=0.03)   # s/s → s/day
    simple = subdiurnal_eop("simple", np.array([[47100.0, 47100.5]]))
    assert all(np.shape(v) == (1, 2) and not np.any(v) for v in simple)
    assert all(v.dtype == np.float64 for v in subdiurnal_eop("simple", [47100]))   # an integer date: float zeros
    # a 2-D query: the same values as the flat one (to rounding), in its shape
    grid = np.array([[47100.0, 54335.0], [44239.1, 60400.25]])
    for a, b in zip(subdiurnal_eop("full", grid), subdiurnal_eop("full", grid.ravel())):
        assert a.shape == (2, 2)
        np.testing.assert_allclose(a.ravel(), b, rtol=1e-13, atol=0)   # matrix products in another order
    assert all(np.shape(v) == (1,) for v in subdiurnal_eop("full", 47100.0))


@pytest.mark.parametrize("mode", ["ocean_tides", "full"])
def test_rates_are_the_time_derivatives_of_the_values(mode):
    mjd = 60400.3 + np.array([0.0, 0.37])
    h_s = 60.0
    plus, minus, now = (subdiurnal_eop(mode, mjd + k * h_s / 86400.0) for k in (1.0, -1.0, 0.0))
    for val, rate in ((0, 3), (1, 4), (2, 5)):
        fd = (plus[val] - minus[val]) / (2.0 * h_s)
        scale = np.max(np.abs(fd))
        assert scale > 0.0
        np.testing.assert_allclose(now[rate], fd, rtol=0, atol=1e-5 * scale)


def test_fundamental_arguments_and_their_rates():
    t = np.array([-0.2, 0.0, 0.243])
    args, rates = fundamental_arguments(t)
    assert args.shape == rates.shape == (3, 6)
    # chi = GMST + π, GMST the IAU 1982 polynomial (erfa.gmst82) on the same time argument
    days = t * 36525.0
    gmst = erfa.gmst82(2451545.0, days)
    # (the polynomial in erfa's own arrangement: agreement to rounding at 2.5e4 days, ~1e-9 rad)
    np.testing.assert_allclose(np.mod(args[:, 0] - gmst, 2 * math.pi) - math.pi, 0.0, atol=5e-9)
    assert np.all((args[:, 0] >= 0.0) & (args[:, 0] < 2 * math.pi))
    h = 100.0 / 86400.0   # long enough for rounding (1e-12 rad) to stay below 1e-10 of the rate
    erfa_rate = (erfa.gmst82(2451545.0, days + h) - erfa.gmst82(2451545.0, days - h)) / (2 * h * 86400.0)
    np.testing.assert_allclose(rates[:, 0], erfa_rate, rtol=1e-8)
    # the IAU 1982 polynomial (Aoki et al. 1982, as in the IERS routines), far from J2000 where its T², T³ terms
    # show: GMST [s] = 24110.54841 + 8640184.812866 T + 0.093104 T² − 6.2e-6 T³ (+ 876600 h·T for UT), and its rate
    far = np.array([-10.0, -5.0, 5.0, 10.0])
    fa, fr = fundamental_arguments(far)
    g = 67310.54841 + far * (876600 * 3600 + 8640184.812866) + 0.093104 * far ** 2 - 6.2e-6 * far ** 3
    np.testing.assert_allclose(np.mod(fa[:, 0] - (np.mod(g, 86400.0) * 2 * math.pi / 86400.0 + math.pi)
                                      + math.pi, 2 * math.pi) - math.pi, 0.0, atol=2e-9)
    g_rate = (876600 * 3600 + 8640184.812866) + 2 * 0.093104 * far - 3 * 6.2e-6 * far ** 2   # s per century
    np.testing.assert_allclose(fr[:, 0], g_rate * (2 * math.pi / 86400.0) / (36525.0 * 86400.0), rtol=1e-14)
    assert rates[1, 0] == pytest.approx(7.2921158553e-5, rel=1e-10)   # sidereal rate at J2000
    for j, f in enumerate((erfa.fal03, erfa.falp03, erfa.faf03, erfa.fad03, erfa.faom03), start=1):
        np.testing.assert_allclose(args[:, j], f(t), rtol=0, atol=1e-12)
    # the linear terms of eq. 5.43 ("/century), to the quadratic terms' share at |T| < 0.25 (< 1e-7)
    linear = (1717915923.2178, 129596581.0481, 1739527262.8478, 1602961601.2090, -6962890.5431)
    for j, c in enumerate(linear, start=1):
        want = c * ARCSEC / (36525.0 * 86400.0)
        np.testing.assert_allclose(rates[:, j], want, rtol=2e-6)
    a1, r1 = fundamental_arguments(0.1)
    assert a1.shape == (1, 6) and r1.shape == (1, 6)


def test_rate_of_an_angle_across_the_wrap():
    f = lambda t: np.mod(10.0 * t, 2 * math.pi)                       # noqa: E731
    t = np.array([math.pi / 5.0, 0.3])                                # f wraps at the first point
    np.testing.assert_allclose(eop._wrapped_rate(f, t, 1e-4), 10.0, rtol=1e-9)
    g = lambda t: np.mod(-10.0 * t, 2 * math.pi)                      # noqa: E731
    np.testing.assert_allclose(eop._wrapped_rate(g, t, 1e-4), -10.0, rtol=1e-9)


def test_series_is_sine_and_cosine_sums_with_their_derivative():
    mult = np.array([[1.0, 0, 0, 0, 0, 0], [0, 2.0, 0, 0, 0, -1.0]])
    sc = np.array([[3.0, 5.0], [-7.0, 11.0]])
    args = np.array([[0.4, 1.1, 0, 0, 0, 0.3]])
    rates = np.array([[2.0, 0.5, 0, 0, 0, 0.1]])
    v, r = eop._series(mult, sc, args, rates)
    th1, th2 = 0.4, 2.2 - 0.3
    assert v[0] == pytest.approx(3 * math.sin(th1) + 5 * math.cos(th1) - 7 * math.sin(th2) + 11 * math.cos(th2))
    d1, d2 = 2.0, 1.0 - 0.1
    assert r[0] == pytest.approx(d1 * (3 * math.cos(th1) - 5 * math.sin(th1))
                                 + d2 * (-7 * math.cos(th2) - 11 * math.sin(th2)))


def test_modes_and_the_table_checksum(tmp_path):
    assert EOP_MODES == ("simple", "ocean_tides", "full")
    for m in EOP_MODES:
        assert check_eop_mode(m) == m
    for bad in ("Full", "", None, 3):
        with pytest.raises(ValueError, match=r"eop must be one of \['simple', 'ocean_tides', 'full'\], got"):
            check_eop_mode(bad)
    with pytest.raises(ValueError, match="eop must be one of"):
        subdiurnal_eop("none", 47100.0)
    rows = eop._load(eop.OCEAN_TIDE_FILE)
    assert len(rows) == 71 and all(len(r) == 12 for r in rows)
    lib = eop._load(eop.LIBRATION_FILE)
    assert sum(r[0] == "pole" for r in lib) == 10 and sum(r[0] == "ut1" for r in lib) == 11
    bad = tmp_path / eop.OCEAN_TIDE_FILE.name
    bad.write_bytes(eop.OCEAN_TIDE_FILE.read_bytes() + b"\n")
    with pytest.raises(ValueError, match=r"sha256 [0-9a-f]{64} does not match the shipped table"):
        eop._load(bad)
