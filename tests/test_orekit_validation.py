"""The propagator against Orekit 13 on the same model (the issue's acceptance criteria).

Orekit is an independent implementation (Java; Holmes–Featherstone geopotential, its own IERS 2010 frames,
its own JPL reader and SRP model). It runs offline from a data directory built from the same packaged
sources (astropy-iers-data, de405, our EGM96 file). Skipped, with the reason, only where Java or
orekit-jpype is missing; CI has both.

Tolerances:
* 30-day uncontrolled propagation: < 1 m (issue criterion). The Orekit reference is integrated at a 1e-6 m
  position tolerance (~3 cm accurate over 30 days in this eclipse season); the residual is both integration
  errors plus implementation differences (shadow-boundary handling, EOP interpolation).
* with thrust arcs and mass depletion: < 5 m (issue criterion; switching instants are exact on both sides).
* frames: < 0.1 m at GEO radius (0.5 mas) and < 1e-5 m/s.
* gravity: 1e-12 relative to the total acceleration (issue criterion).
* ephemeris: < 1 m (issue criterion; both read the same DE405 coefficients).
* same ITRF point: the CLI from ``--target-lon`` vs Orekit started from the same point at
  rest in its ITRF, simple and tidal EOP: < 1 m after 30 days; the point's velocity to 3e-8 m/s; the
  sub-daily EOP terms to 0.01 uas / 1 ns / 10 ns of LOD (reasons in the tests).
"""
from __future__ import annotations

import numpy as np
import pytest

from geosk_env.dynamics import frames
from geosk_env.dynamics import kernel as K
from geosk_env.dynamics.gravity import Geopotential
from geosk_env.dynamics.propagator import ForceModel, Propagator, Spacecraft, ThrustArc
from geosk_env.dynamics.station import StationPoint
from geosk_env.dynamics.timescales import Epoch, tdb_minus_tt_s
from geosk_validation import orekit_reference as ore

pytestmark = pytest.mark.orekit

EPOCH = "2024-03-21T12:00:00Z"
DAYS = 30.0
STEP = 3600.0


@pytest.fixture(scope="module")
def orekit_data():
    ok, reason = ore.orekit_available()
    if not ok:
        pytest.skip(f"Orekit unavailable: {reason}")
    return ore.default_data_dir()


@pytest.fixture(scope="module")
def station_state():
    r0, v0 = StationPoint().state_eme2000(Epoch.from_utc_iso(EPOCH), 0.0)
    return r0, v0


def _ours(fm: ForceModel, r0, v0, arcs=()):
    t_out = np.arange(0.0, DAYS * 86400.0 + 1.0, STEP)
    prop = Propagator(EPOCH, (0.0, DAYS * 86400.0), fm, Spacecraft())
    return prop.propagate(r0, v0, 4500.0, t_out, arcs)


def _theirs(fm: ForceModel, r0, v0, data_dir, arcs=()):
    return ore.propagate_orekit(EPOCH, r0, v0, 4500.0, DAYS * 86400.0, STEP, degree=fm.degree, order=fm.order,
                                bodies=fm.bodies, srp=fm.srp, area_m2=100.0, cr=1.3,
                                thrust_arcs=[(a.start_s, a.end_s, a.thrust_n, a.frame, *a.direction) for a in arcs],
                                isp_s=1544.0, position_tolerance_m=1e-6, data_dir=data_dir)


def _max_position_error(ours, theirs):
    assert np.allclose(ours.t_s, theirs["t_s"])
    return float(np.max(np.linalg.norm(ours.r_eme2000_m - theirs["r_eme2000_m"], axis=1)))


@pytest.mark.parametrize("bodies", [("sun", "moon"), "all"])
def test_30_days_uncontrolled_matches_orekit(orekit_data, station_state, bodies):
    fm = ForceModel(degree=36, order=36, bodies=bodies, srp=True, shadow="conical")
    r0, v0 = station_state
    ours = _ours(fm, r0, v0)
    theirs = _theirs(fm, r0, v0, orekit_data)
    err = _max_position_error(ours, theirs)
    print(f"30 days, bodies={bodies}: max |dr| = {err:.3f} m")
    assert err < 1.0
    # The model is not trivially satisfied: SRP alone moves the orbit by ~24 km in 30 days.
    assert np.max(np.linalg.norm(ours.r_eme2000_m - ours.r_eme2000_m[0], axis=1)) > 1e7


def test_30_days_with_thrust_and_mass_depletion_matches_orekit(orekit_data, station_state):
    fm = ForceModel(degree=36, order=36, bodies=("sun", "moon"), srp=True)
    arcs = []
    for k in range(20):  # 3000-s arcs every 1.5 days, alternating frames and directions
        start = 0.3 * 86400.0 + k * 1.5 * 86400.0
        if k % 2 == 0:
            arcs.append(ThrustArc(start, start + 3000.0, 0.075, "RSW", (0.0, 1.0 if k % 4 == 0 else -1.0, 0.3)))
        else:
            arcs.append(ThrustArc(start, start + 3000.0, 0.075, "EME2000", (0.2, -0.5, 1.0)))
    r0, v0 = station_state
    ours = _ours(fm, r0, v0, arcs)
    theirs = _theirs(fm, r0, v0, orekit_data, arcs)
    err = _max_position_error(ours, theirs)
    print(f"30 days with 20 thrust arcs: max |dr| = {err:.3f} m")
    assert err < 5.0
    dm_expected = 20 * 0.075 * 3000.0 / (1544.0 * 9.80665)
    assert ours.mass_kg[-1] == pytest.approx(4500.0 - dm_expected, abs=1e-9)
    assert theirs["mass_kg"][-1] == pytest.approx(ours.mass_kg[-1], abs=1e-6)


def test_itrf_to_eme2000_matches_orekit(orekit_data):
    epoch = Epoch.from_utc_iso(EPOCH)
    t = np.linspace(0.0, 365 * 86400.0, 25)
    r_itrf = np.tile(StationPoint().r_itrf_m, (t.size, 1))
    v_itrf = np.zeros_like(r_itrf)
    r_ours, v_ours = frames.itrf_to_eme2000_pv(epoch, t, r_itrf, v_itrf)
    r_ore, v_ore = ore.orekit_itrf_to_eme2000(EPOCH, t, r_itrf, v_itrf, data_dir=orekit_data)
    dr = np.linalg.norm(r_ours - r_ore, axis=1).max()
    dv = np.linalg.norm(v_ours - v_ore, axis=1).max()
    print(f"ITRF->EME2000 over a year at GEO radius: max |dr| = {dr * 1e3:.3f} mm, |dv| = {dv:.2e} m/s")
    assert dr < 0.1
    assert dv < 1e-5


def test_geopotential_matches_orekit_holmes_featherstone(orekit_data):
    rng = np.random.default_rng(7)
    r = rng.normal(size=(10, 3))
    r *= (rng.uniform(7e6, 4.3e7, size=10) / np.linalg.norm(r, axis=1))[:, None]
    g = Geopotential(36, 36)
    ours = g.acceleration_itrf(r)
    theirs = ore.orekit_gravity_acceleration_itrf(EPOCH, np.zeros(10), r, 36, 36, data_dir=orekit_data)
    rel = np.linalg.norm(ours - theirs, axis=1) / np.linalg.norm(theirs, axis=1)
    print(f"geopotential 36x36 vs Orekit: max relative difference {rel.max():.2e}")
    assert rel.max() < 1e-12


@pytest.mark.parametrize("body", ["sun", "moon", "jupiter"])
def test_ephemeris_matches_orekit(orekit_data, body):
    prop = Propagator(EPOCH, (0.0, 40 * 86400.0), ForceModel(bodies=(body,), srp=False, degree=0, order=0))
    t = np.linspace(0.0, 40 * 86400.0, 17)
    ore_pos = ore.orekit_body_positions_eme2000(EPOCH, t, body, data_dir=orekit_data)
    ours = np.array([_body_position(prop, ti, body) for ti in t])
    err = np.linalg.norm(ours - ore_pos, axis=1)
    dist = np.linalg.norm(ore_pos, axis=1)
    print(f"{body}: max |dr| vs Orekit {err.max():.2e} m ({(err / dist).max():.1e} rad)")
    # Both read the same DE405 coefficients at the same TDB; what remains is the frame bias: Orekit's IAU 2000
    # EME2000 bias differs from erfa's IAU 2006 bp06 by ~1.3e-12 rad (0.27 µas), i.e. 0.2 m at the Sun, ~0.8 m
    # at Jupiter — and 5e-5 m at GEO. Hence an angular bound, plus 1 cm.
    assert np.all(err < 2e-12 * dist + 0.01)
    if body in ("sun", "moon"):
        assert err.max() < 1.0  # the criterion


def _body_position(prop: Propagator, t_s: float, body: str) -> np.ndarray:
    mf = prop._mf
    dt = mf[K.MF_TT_MINUS_EPH_REF_DAYS] + (t_s + tdb_minus_tt_s(mf[K.MF_EPOCH_DAYS_J2000_TT] + t_s / 86400.0)) / 86400.0
    return prop.ephemeris.positions_eme2000(np.array([dt]), (body,))[body][0]


# ------------------------------------------------------------------------------------------------------
# Same ITRF point, same trajectory, and the sub-daily EOP against Orekit's

from geosk_env import propagate as cli  # noqa: E402
from geosk_env.dynamics import eop_subdaily  # noqa: E402
from geosk_env.dynamics.constants import EARTH_ROTATION_RATE, FRAME_BIAS_GCRS_TO_EME2000  # noqa: E402

# geosk eop mode -> the Orekit ITRF it corresponds to (simpleEOP flag). Orekit's "full" EOP (simpleEOP=false)
# is the IERS 2010 ocean-tide model only; geosk "full" adds the libration terms, which Orekit does not have.
OREKIT_SIMPLE_EOP = {"simple": True, "ocean_tides": False}


def test_subdaily_eop_matches_orekit_tidal_corrections(orekit_data):
    """Our ocean-tide terms vs Orekit's (full minus simple EOP history), 241 instants over 30 days.

    Same tables and the same arguments (GMST and Delaunay on TT, as the IERS routines): what remains is
    Orekit's interpolation of its hourly correction cache (8-point Hermite) and float rounding: measured
    3e-4 uas, 3e-5 us of UT1, 3e-4 us of LOD; the corrections themselves reach 740 uas, 73 us, 600 us.
    Tolerances 0.01 uas / 0.001 us / 0.01 us (0.3 mm / 0.1 mm at GEO; 4e-10 m/s)."""
    epoch = Epoch.from_utc_iso(EPOCH)
    t = np.linspace(0.0, 30 * 86400.0, 241)
    theirs = ore.orekit_tidal_eop_corrections(EPOCH, t, data_dir=orekit_data)
    ours = eop_subdaily.subdiurnal_eop("ocean_tides", epoch.mjd_tai(t) + 32.184 / 86400.0)
    uas = np.pi / 648000.0 * 1e-6
    assert np.max(np.abs(ours.xp_rad - theirs["xp_rad"])) < 0.01 * uas
    assert np.max(np.abs(ours.yp_rad - theirs["yp_rad"])) < 0.01 * uas
    assert np.max(np.abs(ours.ut1_s - theirs["ut1_s"])) < 1e-9
    assert np.max(np.abs(-86400.0 * ours.ut1_rate - theirs["lod_s"])) < 1e-8
    assert np.max(np.abs(theirs["ut1_s"])) > 3e-5 and np.max(np.abs(theirs["xp_rad"])) > 300 * uas


@pytest.mark.parametrize("eop", ["simple", "ocean_tides"])
def test_itrf_point_velocity_matches_orekit_and_the_two_terms_orekit_transform_omits(orekit_data, eop):
    """Inertial velocity of the station point at rest in ITRF, against Orekit at the epoch.

    (a) against the derivative of Orekit's own ITRF->EME2000 position transform of the point (the velocity
        of a point that stays at rest in Orekit's ITRF): < 3e-8 m/s (fit noise ~3e-9 m/s; measured 1.0e-8
        and 1.7e-8 m/s).
    (b) against Orekit's ``Transform`` velocity (3.8e-6 m/s off in simple mode): it equals ours minus the
        polar-motion rate term dW/dt (Orekit's ITRFProvider carries no rotation rate) plus the rotation-rate
        change from Orekit's LOD (the file's Bulletin-A LOD column, or LOD + tidal LOD, where we
        differentiate the UT1 series we rotate with), to the same 3e-8 m/s."""
    epoch = Epoch.from_utc_iso(EPOCH)
    point = StationPoint()
    r_itrf = point.r_itrf_m
    simple = OREKIT_SIMPLE_EOP[eop]
    _, v_ours = point.state_eme2000(epoch, 0.0, eop=eop)
    _, v_fit = ore.orekit_itrf_point_state(EPOCH, r_itrf, simple, "derivative", data_dir=orekit_data)
    _, v_tr = ore.orekit_itrf_point_state(EPOCH, r_itrf, simple, "transform", data_dir=orekit_data)
    print(f"eop={eop}: |v - v_orekit(derivative)| = {np.linalg.norm(v_ours - v_fit):.2e} m/s, "
          f"|v - v_orekit(Transform)| = {np.linalg.norm(v_ours - v_tr):.2e} m/s")
    assert np.linalg.norm(v_ours - v_fit) < 3e-8

    t = np.array([0.0])
    h = 600.0
    q, era, w, eop_values = frames._factors(epoch, t, None, True, eop)  # noqa: SLF001
    _, _, w_p, _ = frames._factors(epoch, t + h, None, True, eop)  # noqa: SLF001
    _, _, w_m, _ = frames._factors(epoch, t - h, None, True, eop)  # noqa: SLF001
    b = FRAME_BIAS_GCRS_TO_EME2000
    polar_motion_rate_term = b @ (q @ frames._r3_minus(era) @ ((w_p - w_m) / (2 * h)))[0] @ r_itrf  # noqa: SLF001
    lod_orekit = ore.orekit_lod_s(EPOCH, simple, data_dir=orekit_data)
    d_omega = EARTH_ROTATION_RATE * (-lod_orekit / 86400.0 - eop_values.ut1_minus_tai_rate[0])
    lod_term = b @ (q @ (d_omega * frames._dr3_minus(era)) @ w)[0] @ r_itrf  # noqa: SLF001
    print(f"  polar-motion rate term {np.linalg.norm(polar_motion_rate_term):.2e} m/s, "
          f"LOD term {np.linalg.norm(lod_term):.2e} m/s")
    # both terms are material (3.8e-6 / 8.0e-7 m/s and 1.6e-7 m/s here), far above the 3e-8 m/s tolerance
    assert np.linalg.norm(polar_motion_rate_term) > 5e-7 and np.linalg.norm(lod_term) > 1e-7
    assert np.linalg.norm(v_ours - polar_motion_rate_term + lod_term - v_tr) < 3e-8


@pytest.mark.parametrize("eop", ["simple", "ocean_tides"])
def test_cli_from_the_same_itrf_point_matches_orekit_30_days(orekit_data, tmp_path, eop):
    """``python -m geosk_env.propagate --target-lon 143 --eop MODE`` vs Orekit (IERS 2010, simple or full
    EOP) started from the same point at rest in its ITRF: < 1 m after 30 days (issue criterion).

    Full Table 1 model. Orekit at 1e-6 m with a 300 s maximum step: with its default maximum step its
    full-EOP run is itself 0.3 m off after 30 days in this eclipse season (its steps straddle the shadow
    contacts differently), 0.07 m with 300 s. Measured 0.062 m (simple) and 0.067 m (ocean tides); from
    Orekit's Transform velocity instead (3.8e-6 / 8e-7 m/s off) it would be 1.25 / 1.27 m (docs/validation.md)."""
    out = tmp_path / f"cli_{eop}.csv"
    rc = cli.main(["--epoch", EPOCH, "--days", str(DAYS), "--step", str(STEP), "--target-lon", "143",
                   "--eop", eop, "--out", str(out)])
    assert rc == 0
    ours = np.loadtxt(out, delimiter=",", skiprows=1)
    simple = OREKIT_SIMPLE_EOP[eop]
    r0, v0 = ore.orekit_itrf_point_state(EPOCH, StationPoint(longitude_deg=143.0).r_itrf_m, simple, "derivative",
                                         data_dir=orekit_data)
    theirs = ore.propagate_orekit(EPOCH, r0, v0, 4500.0, DAYS * 86400.0, STEP, bodies=list(ore.BODIES),
                                  srp=True, area_m2=100.0, cr=1.3, position_tolerance_m=1e-6,
                                  data_dir=orekit_data, max_step_s=300.0, simple_eop=simple)
    assert np.allclose(ours[:, 0], theirs["t_s"])
    err = float(np.max(np.linalg.norm(ours[:, 1:4] - theirs["r_eme2000_m"], axis=1)))
    print(f"CLI --eop {eop} vs Orekit from the same ITRF point, 30 days: max |dr| = {err:.3f} m")
    assert err < 1.0
