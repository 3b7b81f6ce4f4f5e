"""Smoke tests of the independent Orekit reference (geosk_validation.orekit_reference).

The Orekit tests share one JVM and one data directory (built once per session in a temporary directory);
they are skipped, with the reason, where Java or orekit-jpype is missing.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import erfa
import numpy as np
import pytest

from geosk_validation import jpl_binary
from geosk_validation import orekit_reference as ref

AVAILABLE, REASON = ref.orekit_available()
TestFunction = TypeVar("TestFunction", bound=Callable[..., None])


def needs_orekit(test: TestFunction) -> TestFunction:
    """Mark a test as an Orekit test and skip it, with the reason, where Java/orekit-jpype are missing."""
    test = pytest.mark.skipif(not AVAILABLE, reason=REASON or "orekit unavailable")(test)
    return pytest.mark.usefixtures("orekit_data")(pytest.mark.orekit(test))


EPOCH = "2024-03-21T12:00:00Z"
R0_GEO = np.array([-33674880.0, 25375290.0, 0.0])  # m, EME2000, approximately geostationary
V0_GEO = np.array([-1850.4, -2455.6, 0.0])  # m/s


@pytest.fixture(scope="session")
def orekit_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Offline Orekit data directory (covering 2019-2029 to stay small) with the JVM configured on it."""
    if not AVAILABLE:
        pytest.skip(REASON)
    directory = ref.prepare_orekit_data(tmp_path_factory.mktemp("orekit-data"), ref.DEFAULT_EGM_PATH,
                                        start_jd_tdb=2458484.5, end_jd_tdb=2462137.5)
    ref._ensure_orekit(directory)  # noqa: SLF001 - start the JVM once for the whole session
    return directory


def kepler_state(r0: np.ndarray, v0: np.ndarray, mu: float, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Analytic two-body state after ``t`` seconds (elliptic orbit, f and g functions)."""
    rn = np.linalg.norm(r0)
    a = 1.0 / (2.0 / rn - v0 @ v0 / mu)
    n = np.sqrt(mu / a ** 3)
    sigma0 = r0 @ v0 / np.sqrt(mu)
    dE = n * t  # solve Kepler's equation for the eccentric-anomaly change
    for _ in range(50):
        f = dE - (1 - rn / a) * np.sin(dE) + sigma0 / np.sqrt(a) * (1 - np.cos(dE)) - n * t
        fp = 1 - (1 - rn / a) * np.cos(dE) + sigma0 / np.sqrt(a) * np.sin(dE)
        dE -= f / fp
    F = 1 - a / rn * (1 - np.cos(dE))
    G = t + (np.sin(dE) - dE) / n
    r = F * r0 + G * v0
    rr = np.linalg.norm(r)
    Fdot = -np.sqrt(mu * a) / (rr * rn) * np.sin(dE)
    Gdot = 1 - a / rr * (1 - np.cos(dE))
    return r, Fdot * r0 + Gdot * v0


# ---------------------------------------------------------------------------------------------------------
# No JVM needed
# ---------------------------------------------------------------------------------------------------------
def test_model_constants_match_propagator() -> None:
    from geosk_env.dynamics import constants as c

    assert ref.MU_EARTH == c.GM_EARTH_EGM96
    assert ref.R_EARTH_SHADOW == c.R_EARTH_EQUATORIAL_WGS84
    assert ref.R_SUN == c.R_SUN
    assert ref.SRP_P_REF == c.SRP_P_REF
    assert ref.SRP_D_REF == c.SRP_D_REF
    assert ref.G0 == c.G0_STANDARD


def test_de405_binary_roundtrip(tmp_path: Path) -> None:
    from jplephem.ephem import Ephemeris
    import de405

    path = tmp_path / "lnxp2024.405"
    info = jpl_binary.write_de405_binary(path, 2460310.5, 2460400.5)
    assert info["record_doubles"] == 1018 and info["ncon"] == 156 and info["ipt"][10] == [753, 11, 2]
    assert path.stat().st_size == 8 * 1018 * (2 + info["n_records"])
    eph = Ephemeris(de405)
    for body in ("sun", "moon", "earthmoon", "jupiter"):
        for jd in (2460311.0, 2460355.123, info["jd_end"]):
            np.testing.assert_allclose(jpl_binary.read_de405_binary_position(path, body, jd),
                                       eph.position(body, jd).ravel(), rtol=0, atol=1e-6)


def test_leap_second_conversion_matches_erfa() -> None:
    text = ref.leap_seconds_to_tai_utc_dat(ref._leap_second_source())  # noqa: SLF001
    last = text.strip().splitlines()[-1]
    assert "2017 JAN  1 =JD 2457754.5" in last and "37.0000000 S" in last


def test_bad_inputs_raise_value_error() -> None:
    kwargs = dict(epoch_utc=EPOCH, r0_eme2000_m=R0_GEO, v0_eme2000_mps=V0_GEO, mass_kg=4500.0,
                  duration_s=600.0, step_s=60.0)
    with pytest.raises(ValueError, match="unknown body"):
        ref.propagate_orekit(**kwargs, bodies=("sun", "ceres"))
    with pytest.raises(ValueError, match="frame"):
        ref.propagate_orekit(**kwargs, thrust_arcs=[(0.0, 10.0, 0.1, "LVLH", 1, 0, 0)])
    with pytest.raises(ValueError, match="order <= degree"):
        ref.propagate_orekit(**kwargs, degree=4, order=5)
    with pytest.raises(ValueError, match="r0_eme2000_m"):
        ref.propagate_orekit(**dict(kwargs, r0_eme2000_m=[1.0, 2.0]))
    with pytest.raises(ValueError, match="unknown body"):
        ref.orekit_body_positions_eme2000(EPOCH, [0.0], "vulcan")


# ---------------------------------------------------------------------------------------------------------
# Orekit
# ---------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("body", ["sun", "moon"])
@needs_orekit
def test_orekit_ephemeris_matches_jplephem(body: str) -> None:
    # Same TDB Julian dates on both sides: a pure check of the repacked DE405 file (GCRF = ICRF axes).
    jd = np.linspace(2458540.0, 2462080.0, 97)
    orekit_km = ref.orekit_body_positions_gcrf_tdb(jd, body) / 1000.0
    assert np.max(np.abs(orekit_km - ref.jplephem_geocentric_km(body, jd))) < 1e-6
    # Through the public EME2000 API: UTC epoch + seconds, Orekit's TDB, IAU 2006 frame bias from erfa.
    t_s = np.linspace(0.0, 30 * 86400.0, 31)
    jd1, jd2 = ref.orekit_tdb_jd(EPOCH, t_s)
    rb = erfa.bp06(2451545.0, 0.0)[0]
    expected_m = ref.jplephem_geocentric_km(body, jd1, jd2) @ rb.T * 1000.0
    got_m = ref.orekit_body_positions_eme2000(EPOCH, t_s, body)
    assert np.max(np.linalg.norm(got_m - expected_m, axis=1)) < 1.0


@needs_orekit
def test_orekit_utc_uses_converted_leap_seconds() -> None:
    from org.orekit.time import AbsoluteDate, TimeScalesFactory

    utc = TimeScalesFactory.getUTC()
    for year, month, day in ((1962, 6, 1), (1980, 1, 1), (1999, 1, 1), (2017, 1, 1), (2024, 3, 21)):
        date = AbsoluteDate(year, month, day, 0, 0, 0.0, utc)
        assert -utc.offsetFromTAI(date).toDouble() == pytest.approx(erfa.dat(year, month, day, 0.0), abs=1e-9)


@needs_orekit
def test_two_body_matches_kepler() -> None:
    res = ref.propagate_orekit(EPOCH, R0_GEO, V0_GEO, 4500.0, 86400.0, 3600.0, degree=0, bodies=(), srp=False)
    np.testing.assert_allclose(res["t_s"], np.arange(25) * 3600.0)
    for t, r, v in zip(res["t_s"], res["r_eme2000_m"], res["v_eme2000_mps"]):
        r_k, v_k = kepler_state(R0_GEO, V0_GEO, ref.MU_EARTH, t)
        assert np.linalg.norm(r - r_k) < 1e-3
        assert np.linalg.norm(v - v_k) < 1e-6
    assert res["rhs_calls"] > 0 and res["wall_s"] > 0


@needs_orekit
def test_thrust_arc_mass_depletion() -> None:
    thrust, isp, m0, dt = 0.075, 1544.0, 4500.0, 3600.0
    res = ref.propagate_orekit(EPOCH, R0_GEO, V0_GEO, m0, 2 * 3600.0, 600.0, degree=0, bodies=(), srp=False,
                               thrust_arcs=[(1800.0, 1800.0 + dt, thrust, "EME2000", 0.0, 0.0, 2.0)], isp_s=isp)
    assert res["mass_kg"][-1] == pytest.approx(m0 - thrust * dt / (isp * ref.G0), abs=1e-9)
    assert np.all(res["mass_kg"][res["t_s"] <= 1800.0] == m0)
    # +Z inertial thrust on an equatorial orbit: out-of-plane velocity appears, of order F dt / m
    assert 0.0 < res["v_eme2000_mps"][-1, 2] < thrust * dt / m0 * 1.01


@needs_orekit
def test_gravity_reference_includes_central_term() -> None:
    r = np.array([[42164.0e3, 0.0, 0.0], [7000.0e3, 100.0e3, 2000.0e3]])
    a0 = ref.orekit_gravity_acceleration_itrf(EPOCH, [0.0, 0.0], r, 0, 0)
    a2 = ref.orekit_gravity_acceleration_itrf(EPOCH, [0.0, 0.0], r, 2, 0)
    np.testing.assert_allclose(np.linalg.norm(a0, axis=1), ref.MU_EARTH / np.sum(r ** 2, axis=1), rtol=1e-15)
    # J2 on the equator at GEO: -3/2 J2 mu Re^2 / r^4 along x (EGM96 C20 = -J2 / sqrt(5), normalized)
    j2 = -(-0.484165371736e-03) * np.sqrt(5.0)
    assert a2[0, 0] - a0[0, 0] == pytest.approx(-1.5 * j2 * ref.MU_EARTH * 6378136.3 ** 2 / 42164.0e3 ** 4,
                                                rel=1e-12)


def test_thrust_schedule_csv(tmp_path: Path) -> None:
    path = tmp_path / "schedule.csv"
    path.write_text("start_s,end_s,thrust_N,frame,d1,d2,d3\n0,3600,0.075,RSW,0,1,0\n7200,9000,0.05,EME2000,0,0,-1\n")
    arcs = ref.read_thrust_schedule(path)
    assert arcs == [(0.0, 3600.0, 0.075, "RSW", 0.0, 1.0, 0.0), (7200.0, 9000.0, 0.05, "EME2000", 0.0, 0.0, -1.0)]
    path.write_text("start,end,F,frame,x,y,z\n")
    with pytest.raises(ValueError, match="header"):
        ref.read_thrust_schedule(path)
