"""End-to-end checks, without Orekit, of two things only the Orekit comparison used to catch:

* the ephemeris time argument: the force model's Sun and Moon at a propagator time t (TT seconds after a UTC
  epoch) are DE405 at the TDB instant of t — checked through ``Propagator.acceleration`` against jplephem evaluated
  at the TDB that erfa computes from the UTC epoch (UTC→TAI→TT by erfa, TDB−TT by erfa's full ``dtdb`` series);
* the Earth's shadow: the lighting ratio inside the SRP acceleration, its eclipse entry/exit (penumbra
  contacts and 50 % points) against an independent conical-shadow computation (Montenbruck & Gill 2000, eq.
  3.87) from jplephem Sun positions, on a geostationary orbit at the March 2024 equinox (eclipse season).
"""
from __future__ import annotations

import math

import de405
import erfa
import numpy as np
import pytest
from jplephem.ephem import Ephemeris
from scipy.optimize import brentq

from geosk_env.dynamics.ephemeris import gm_m3ps2
from geosk_env.dynamics.propagator import ForceModel, Propagator, Spacecraft

EPOCH = "2024-03-21T12:00:00Z"
SPAN_S = 3.0 * 86400.0
R_GEO = 42164.17e3
R_EARTH = 6378137.0  # WGS84 equatorial radius: the occulting sphere of Orekit's and this model's conical shadow
R_SUN = 6.957e8  # IAU 2015 nominal solar radius


@pytest.fixture(scope="module")
def de():
    return Ephemeris(de405)


def _jd_tt_of_epoch(iso: str) -> tuple[float, float]:
    """(jd1, jd2) TT of a UTC ISO epoch, by erfa (independent of geosk_env.dynamics.timescales)."""
    y, mo, d = int(iso[0:4]), int(iso[5:7]), int(iso[8:10])
    h, mi, s = int(iso[11:13]), int(iso[14:16]), float(iso[17:19])
    u1, u2 = erfa.dtf2d("UTC", y, mo, d, h, mi, s)
    a1, a2 = erfa.utctai(u1, u2)
    return erfa.taitt(a1, a2)


def _jd_tdb(t_s: float, scale: str = "TDB") -> tuple[float, float]:
    """The instant t_s TT seconds after EPOCH as (jd1, jd2) in TDB (or, for the sensitivity checks, TT or UTC)."""
    tt1, tt2 = _jd_tt_of_epoch(EPOCH)
    tt2 = tt2 + t_s / 86400.0
    if scale == "TT":
        return tt1, tt2
    if scale == "UTC":  # the wrong argument a time-scale mix-up would give: TT − UTC = 69.184 s in 2024
        return tt1, tt2 - 69.184 / 86400.0
    # TDB − TT at the geocentre (observer at the Earth's centre: ut, elong, u, v = 0)
    return tt1, tt2 + erfa.dtdb(tt1, tt2, 0.0, 0.0, 0.0, 0.0) / 86400.0


def _geocentric_eme2000_m(de, body: str, jd: tuple[float, float]) -> np.ndarray:
    moon = de.position("moon", jd[0], jd[1])
    if body == "moon":
        r = moon
    else:
        earth = de.position("earthmoon", jd[0], jd[1]) - moon / (1.0 + de.EMRAT)
        r = de.position(body, jd[0], jd[1]) - earth
    rb = erfa.bp06(2451545.0, 0.0)[0]  # ICRS/GCRS → mean J2000 (EME2000) frame bias, independent of our constant
    return rb @ (np.asarray(r, float).reshape(3) * 1e3)


def _third_body(r: np.ndarray, s: np.ndarray, gm: float) -> np.ndarray:
    d = s - r
    return gm * (d / np.linalg.norm(d) ** 3 - s / np.linalg.norm(s) ** 3)


def _geo_state(t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """A circular equatorial orbit at the geostationary radius (EME2000; positions only matter here)."""
    n = math.sqrt(3.986004415e14 / R_GEO**3)
    a = n * t_s + 0.3
    return (R_GEO * np.array([math.cos(a), math.sin(a), 0.0]),
            R_GEO * n * np.array([-math.sin(a), math.cos(a), 0.0]))


@pytest.mark.parametrize("body", ["moon", "sun"])
def test_force_model_evaluates_the_bodies_at_tdb(de, body):
    """Third-body acceleration of the force model at propagator time t = the one from jplephem at TDB(t), with a
    tolerance set by what a time-scale error would do: the same comparison at TT instead of TDB (1.6 ms off)
    or at UTC (69 s off) must fail by far (asserted, so the test is known to discriminate)."""
    fm = ForceModel(degree=0, order=0, bodies=(body,), srp=False)
    prop = Propagator(EPOCH, (0.0, SPAN_S), fm, Spacecraft())
    p0 = Propagator(EPOCH, (0.0, SPAN_S), ForceModel(degree=0, order=0, bodies=(), srp=False), Spacecraft())
    gm = gm_m3ps2(body)
    worst = {"TDB": 0.0, "TT": 0.0, "UTC": 0.0}
    for t in np.linspace(0.0, SPAN_S, 13):
        r, v = _geo_state(t)
        a_model = prop.acceleration(t, r, v, 4500.0)
        a_third = a_model - p0.acceleration(t, r, v, 4500.0)  # minus the model's own central term
        for scale in worst:
            ref = _third_body(r, _geocentric_eme2000_m(de, body, _jd_tdb(t, scale)), gm)
            worst[scale] = max(worst[scale], float(np.linalg.norm(a_third - ref) / np.linalg.norm(ref)))
    # TDB: the model's two-term TDB − TT (Orekit's, ~30 µs from erfa's full series: ~3 cm of Moon motion, 1e-10
    # relative) and float64 rounding; the TT argument shifts the Moon by ~1.6 m (8e-9 relative), the UTC argument
    # 40 000 times more
    tol = 3e-10 if body == "moon" else 3e-10
    assert worst["TDB"] < tol, worst
    assert worst["UTC"] > 100 * tol, worst
    if body == "moon":
        assert worst["TT"] > 10 * tol, worst  # the model really resolves TDB − TT through the Moon


def _nu_reference(r: np.ndarray, s: np.ndarray) -> float:
    """Lighting ratio of a conical Earth shadow (Montenbruck & Gill 2000, eq. 3.87), from scratch."""
    d = s - r
    a = math.asin(R_SUN / np.linalg.norm(d))
    b = math.asin(R_EARTH / np.linalg.norm(r))
    c = math.acos(np.clip(-(r @ d) / (np.linalg.norm(r) * np.linalg.norm(d)), -1.0, 1.0))
    if c >= a + b:
        return 1.0
    if c <= b - a:
        return 0.0
    x = (c * c + a * a - b * b) / (2.0 * c)
    y = math.sqrt(max(a * a - x * x, 0.0))
    area = a * a * math.acos(x / a) + b * b * math.acos((c - x) / b) - c * y
    return 1.0 - area / (math.pi * a * a)


def test_eclipse_entry_and_exit_against_conical_shadow_from_jplephem(de):
    """The SRP acceleration's lighting ratio ν(t) along a GEO orbit on 2024-03-21/22: the penumbra entry
    (ν = 0.99), the 50 % point, the umbra contact (ν = 0.01) and the same at exit agree with the independent
    conical shadow to 0.5 s (the penumbra lasts ~2 min at GEO; a wrong occulting radius, solar radius, frame or
    a UTC-for-TDB time argument shifts the contacts by seconds to minutes)."""
    sc = Spacecraft(mass_kg=4500.0, area_m2=100.0, cr=1.3)
    p_srp = Propagator(EPOCH, (0.0, SPAN_S), ForceModel(degree=0, order=0, bodies=(), srp=True, shadow="conical"), sc)
    p_free = Propagator(EPOCH, (0.0, SPAN_S), ForceModel(degree=0, order=0, bodies=(), srp=True, shadow="none"), sc)
    p_none = Propagator(EPOCH, (0.0, SPAN_S), ForceModel(degree=0, order=0, bodies=(), srp=False), sc)

    def nu_model(t):
        r, v = _geo_state(t)
        a0 = p_none.acceleration(t, r, v, 4500.0)
        full = p_free.acceleration(t, r, v, 4500.0) - a0
        return float(np.linalg.norm(p_srp.acceleration(t, r, v, 4500.0) - a0) / np.linalg.norm(full))

    def nu_ref(t):
        r, _ = _geo_state(t)
        return _nu_reference(r, _geocentric_eme2000_m(de, "sun", _jd_tdb(t)))

    ts = np.arange(0.0, 1.2 * 86400.0, 60.0)
    lit = np.array([nu_ref(t) for t in ts])
    dark = np.flatnonzero(lit < 1.0)
    assert dark.size > 0, "no eclipse found: the test's geometry is wrong"
    # the first eclipse: from the first dark sample to the end of that run of dark samples
    end = dark[np.flatnonzero(np.diff(dark) > 1)[0]] if np.any(np.diff(dark) > 1) else dark[-1]
    t_in, t_out = ts[dark[0]] - 60.0, ts[end] + 60.0
    t_mid = ts[dark[0] + (end - dark[0]) // 2]
    assert nu_ref(t_mid) == 0.0 and nu_model(t_mid) == 0.0, "mid-eclipse must be umbra in both"
    assert 3000.0 < t_out - t_in < 5000.0  # ~70 min at the equinox (Soop 1994: up to 72 min)
    for level in (0.99, 0.5, 0.01):
        for lo, hi in ((t_in, t_mid), (t_mid, t_out)):
            te_ref = brentq(lambda t: nu_ref(t) - level, lo, hi, xtol=1e-4)
            te_mod = brentq(lambda t: nu_model(t) - level, lo, hi, xtol=1e-4)
            assert abs(te_mod - te_ref) < 0.5, (level, te_mod, te_ref)
    # the model is fully lit outside
    for t in (t_in - 600.0, t_out + 600.0):
        assert nu_model(t) == pytest.approx(1.0, abs=1e-15)


def test_shadow_boundary_functions_vanish_at_the_contacts():
    """``shadow_boundaries_nb`` (the integrator's contact predictor) returns (sep − a_occ − a_sun,
    sep − a_occ + a_sun) [rad] from independently computed angles, negative exactly inside penumbra and umbra of
    the reference conical shadow."""
    from geosk_env.dynamics.forces import shadow_boundaries_nb

    rng = np.random.default_rng(3)
    s = np.array([1.496e11, 0.0, 0.0])
    for _ in range(200):
        ang = math.pi + rng.uniform(-0.25, 0.25)  # around the night side, across the shadow edges
        r = R_GEO * np.array([math.cos(ang), math.sin(ang), rng.uniform(-0.05, 0.05)])
        d = s - r
        sep = math.acos(-(r @ d) / (np.linalg.norm(r) * np.linalg.norm(d)))
        a_occ, a_sun = math.asin(R_EARTH / np.linalg.norm(r)), math.asin(R_SUN / np.linalg.norm(d))
        g_pen, g_umb = shadow_boundaries_nb(r, s, R_EARTH, R_SUN)
        assert g_pen == pytest.approx(sep - a_occ - a_sun, abs=1e-12)
        assert g_umb == pytest.approx(sep - a_occ + a_sun, abs=1e-12)
        nu = _nu_reference(r, s)
        assert (g_pen < 0) == (nu < 1.0) and (g_umb < 0) == (nu == 0.0)
