"""The observation kernel (geosk_env/observe.py) against independent geometry, fast enough to run with
NUMBA_DISABLE_JIT=1 (the mutation-testing command of docs/reliability.md, "Mutation testing", for observe.py).

The engine's state is set by hand (position, mass, the previous action, the elapsed fraction and the GPS noise
draws) and observed once; each field is recomputed here with numpy from the station's EME2000 state of the erfa
path (``StationPoint.state_eme2000``, not the interpolation table the kernel uses) and the Sun/Moon positions from
jplephem at the TDB of erfa."""
from __future__ import annotations

import math

import erfa
import numpy as np
import pytest

from geosk_env.config import GeoSKConfig
from geosk_env.engine import S_M0, S_NOISE, S_PREV_A, S_TFRAC, S_Y, Engine
from geosk_env.observe import _wrap_pi, rsw_to_eme2000_nb, station_states_nb

LON, LAT = 12.5, 0.04  # station [deg]: a non-zero latitude shows a missing latitude offset
SIG = dict(radial_m=15.0, along_m=2.5, cross_m=4.0, radial_mps=0.05, along_mps=0.02, cross_mps=0.03)


def _basis(r, v):
    rh = r / np.linalg.norm(r)
    w = np.cross(r, v)
    wh = w / np.linalg.norm(w)
    return np.array([rh, np.cross(wh, rh), wh])


def _engine(**kw):
    cfg = GeoSKConfig(station_lon_deg=LON, station_lat_deg=LAT, episode_days=1.0, force_model="two-body",
                      gps_noise=kw.pop("gps_noise", SIG), **kw)
    eng = Engine(cfg, 1)
    eng.reset_one(0, np.random.default_rng(0))
    return cfg, eng


def _set(eng, dr_rsw, dv_rsw, mass, prev, tfrac, noise):
    """Put the satellite at station + (dr, dv) (station RSW of the erfa path) and set the other state fields."""
    r_s, v_s = eng.station.state_eme2000(eng.prop.epoch, 0.0)
    b = _basis(r_s, v_s)
    st = eng.state[0]
    st[S_Y:S_Y + 3] = r_s + b.T @ dr_rsw
    st[S_Y + 3:S_Y + 6] = v_s + b.T @ dv_rsw
    st[S_Y + 6] = mass
    st[S_PREV_A:S_PREV_A + 3] = prev
    st[S_TFRAC] = tfrac
    st[S_NOISE:S_NOISE + 6] = noise
    return r_s, v_s, b


def test_truth_fix_and_observation_against_independent_geometry():
    cfg, eng = _engine()
    m0 = eng.state[0, S_M0]
    noise = np.array([0.7, -1.3, 0.4, 2.0, -0.5, 1.1])
    dr, dv = np.array([1200.0, -30000.0, 8000.0]), np.array([0.3, -0.2, 0.1])
    r_s, v_s, b = _set(eng, dr, dv, m0 - 12.5, [0.1, -0.2, 0.3], 0.375, noise)
    obs, info = eng.observe(np.array([0]))
    obs = obs[0].astype(float)
    r, v = info["r_eme2000_m"][0], info["v_eme2000_mps"][0]
    # truth: deviation in the station RSW frame (the kernel's frame table agrees with erfa to millimetres)
    assert np.allclose(info["rsw_deviation_m"][0], dr, atol=5e-3)
    assert np.allclose(info["rsw_velocity_deviation_mps"][0], dv, atol=1e-6)
    assert info["radial_err_m"][0] == pytest.approx(np.linalg.norm(r) - cfg.station_radius_m, abs=5e-3)
    # the GPS fix: noise σ_i·n_i along the SATELLITE's own RSW axes (position and velocity separately)
    fix = info["fix_eme2000"][0]
    bs = _basis(r, v)
    sig = np.array([SIG[k] for k in ("radial_m", "along_m", "cross_m", "radial_mps", "along_mps", "cross_mps")])
    assert np.allclose(bs @ (fix[:3] - r), sig[:3] * noise[:3], atol=1e-6)
    assert np.allclose(bs @ (fix[3:] - v), sig[3:] * noise[3:], atol=1e-9)
    # observation: the fix relative to the station in station RSW, scaled
    pos_scale = cfg.station_radius_m * math.radians(cfg.window.lon_halfwidth_deg)
    assert np.allclose(obs[0:3] * pos_scale, b @ (fix[:3] - r_s), rtol=1e-6, atol=5e-3)
    assert np.allclose(obs[3:6], b @ (fix[3:] - v_s), rtol=1e-6, atol=1e-6)
    # longitude/latitude errors of the fix (obs) and of the truth (info): the pole is ẑ = sin φ R̂ + cos φ Ŵ of the
    # station frame, the station meridian's equatorial direction x̂ = (R̂ − sin φ ẑ)/cos φ
    phi = math.radians(LAT)
    zh = math.sin(phi) * b[0] + math.cos(phi) * b[2]
    xh = (b[0] - math.sin(phi) * zh) / math.cos(phi)
    for p, lon_err, lat_err, scale in ((fix[:3], obs[6], obs[7], True),
                                       (r, info["lon_err_deg"][0], info["lat_err_deg"][0], False)):
        lon = math.degrees(math.atan2(p @ b[1], p @ xh))
        lat = math.degrees(math.asin(p @ zh / np.linalg.norm(p))) - LAT
        if scale:
            lon, lat = lon / cfg.window.lon_halfwidth_deg, lat / cfg.window.lat_halfwidth_deg
        assert lon_err == pytest.approx(lon, abs=2e-6) and lat_err == pytest.approx(lat, abs=2e-6)
    # propellant used [% of m0], elapsed fraction, previous action
    assert obs[14] == pytest.approx(12.5 / m0 * 100.0, rel=1e-6)
    assert obs[15] == 0.375 and np.allclose(obs[16:19], [0.1, -0.2, 0.3])


def test_sun_and_moon_directions_at_tdb():
    """obs[8:14]: unit vectors to the Sun and the Moon in the station RSW frame, from jplephem (DE405) at the TDB
    of erfa; the Moon moves 1e-3 rad per 100 s, so a time-scale error of a minute would show."""
    import de405
    from jplephem.ephem import Ephemeris

    cfg, eng = _engine(gps_noise=dict.fromkeys(SIG, 0.0))
    r_s, v_s, b = _set(eng, np.zeros(3), np.zeros(3), eng.state[0, S_M0], np.zeros(3), 0.0, np.zeros(6))
    obs, _ = eng.observe(np.array([0]))
    de = Ephemeris(de405)
    iso = str(cfg.epoch).rstrip("Z")
    y, mo, d = (int(x) for x in iso[:10].split("-"))
    hh, mi, ss = (float(x) for x in iso[11:19].split(":"))
    u1, u2 = erfa.dtf2d("UTC", y, mo, d, int(hh), int(mi), ss)
    tt1, tt2 = erfa.taitt(*erfa.utctai(u1, u2))
    jd = (tt1, tt2 + erfa.dtdb(tt1, tt2, 0.0, 0.0, 0.0, 0.0) / 86400.0)
    rb = erfa.bp06(2451545.0, 0.0)[0]  # ICRS → EME2000 frame bias
    moon_geo = np.asarray(de.position("moon", *jd), float).reshape(3)
    earth = np.asarray(de.position("earthmoon", *jd), float).reshape(3) - moon_geo / (1.0 + de.EMRAT)
    sun = rb @ (np.asarray(de.position("sun", *jd), float).reshape(3) - earth)
    moon = rb @ moon_geo
    for sl, body in ((slice(8, 11), sun), (slice(11, 14), moon)):
        want = b @ (body / np.linalg.norm(body))
        assert np.allclose(obs[0, sl], want, atol=2e-6), (obs[0, sl], want)


def test_helpers_wrap_states_and_rotations():
    assert _wrap_pi(1.5 * math.pi) == pytest.approx(-0.5 * math.pi)
    assert _wrap_pi(-1.5 * math.pi) == pytest.approx(0.5 * math.pi)
    assert _wrap_pi(0.25) == pytest.approx(0.25)
    cfg, eng = _engine()
    t = np.array([0.0, 3600.0])
    out = np.zeros((2, 6))
    ft = eng.prop.frame_table
    station_states_nb(t, np.ascontiguousarray(eng.station.r_itrf_m), ft.meta, ft.values, out)
    r, v = eng.station.state_eme2000(eng.prop.epoch, t)
    assert np.allclose(out[:, :3], r, atol=5e-3) and np.allclose(out[:, 3:], v, atol=1e-6)
    vec = np.array([0.3, -0.5, 0.8])
    got = np.zeros(3)
    rsw_to_eme2000_nb(r[1], v[1], vec, got)
    assert np.allclose(got, _basis(r[1], v[1]).T @ vec, atol=1e-14)


def test_observation_bounds_match_the_layout():
    """The Box bounds have one entry per observation (OBS_DIM): deviations ±OBS_DEV_BOUND, unit vectors ±1,
    propellant used [0, 100] %, elapsed fraction [0, 1], previous action ±1; an observation lies inside."""
    from geosk_env.observe import OBS_DEV_BOUND, OBS_DIM, OBS_HIGH, OBS_LOW, OBS_NAMES

    assert OBS_LOW.shape == OBS_HIGH.shape == (OBS_DIM,) == (len(OBS_NAMES),)
    assert np.all(OBS_LOW[:8] == -OBS_DEV_BOUND) and np.all(OBS_HIGH[:8] == OBS_DEV_BOUND)
    assert np.all(OBS_LOW[8:14] == -1.0) and np.all(OBS_HIGH[8:14] == 1.0)
    assert (OBS_LOW[14], OBS_HIGH[14], OBS_LOW[15], OBS_HIGH[15]) == (0.0, 100.0, 0.0, 1.0)
    assert np.all(OBS_LOW[16:] == -1.0) and np.all(OBS_HIGH[16:] == 1.0)
    cfg, eng = _engine()
    _set(eng, np.array([1.0e10, -1.0e10, 0.0]), np.zeros(3), eng.state[0, S_M0], np.zeros(3), 0.5, np.zeros(6))
    obs, _ = eng.observe(np.array([0]))  # a fix far beyond the bound saturates at it
    assert np.all(obs[0] >= OBS_LOW) and np.all(obs[0] <= OBS_HIGH)
    assert obs[0, 0] == OBS_DEV_BOUND and obs[0, 1] == -OBS_DEV_BOUND
