"""The propagator against analytic solutions, and its input checking."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from geosk_env.dynamics.propagator import (FORCE_MODEL_PRESETS, ForceModel, IntegratorSettings, Propagator,
                                           Spacecraft, ThrustArc, read_thrust_schedule)
from geosk_env.dynamics.station import StationPoint, lon_lat_radius, rsw_deviation, wrap_deg

EPOCH = "2024-03-21T12:00:00Z"
GM = 3.986004415e14
G0 = 9.80665


def kepler_state(r0, v0, dt, mu=GM):
    """Universal-variable Kepler propagation (Vallado 2013, Algorithm 8), solved by Newton's method."""
    r0 = np.asarray(r0, float)
    v0 = np.asarray(v0, float)
    rn, vn = np.linalg.norm(r0), np.linalg.norm(v0)
    alpha = 2.0 / rn - vn**2 / mu
    sqmu = math.sqrt(mu)
    chi = sqmu * abs(alpha) * dt
    rv = np.dot(r0, v0)
    for _ in range(50):
        psi = chi * chi * alpha
        c2 = (1 - math.cos(math.sqrt(psi))) / psi
        c3 = (math.sqrt(psi) - math.sin(math.sqrt(psi))) / math.sqrt(psi**3)
        r = chi**2 * c2 + rv / sqmu * chi * (1 - psi * c3) + rn * (1 - psi * c2)
        f_chi = sqmu * dt - chi**3 * c3 - rv / sqmu * chi**2 * c2 - rn * chi * (1 - psi * c3)
        step = f_chi / r
        chi += step
        if abs(step) < 1e-12:
            break
    psi = chi * chi * alpha
    c2 = (1 - math.cos(math.sqrt(psi))) / psi
    c3 = (math.sqrt(psi) - math.sin(math.sqrt(psi))) / math.sqrt(psi**3)
    f = 1 - chi**2 / rn * c2
    g = dt - chi**3 / sqmu * c3
    r = f * r0 + g * v0
    rnew = np.linalg.norm(r)
    gd = 1 - chi**2 / rnew * c2
    fd = sqmu / (rnew * rn) * chi * (psi * c3 - 1)
    return r, fd * r0 + gd * v0


@pytest.fixture(scope="module")
def geo_state():
    return StationPoint().state_eme2000(Propagator(EPOCH, (0.0, 1.0), FORCE_MODEL_PRESETS["two-body"]).epoch, 0.0)


def test_two_body_matches_kepler(geo_state):
    r0, v0 = geo_state
    prop = Propagator(EPOCH, (0.0, 10 * 86400.0), FORCE_MODEL_PRESETS["two-body"])
    t = np.linspace(0.0, 10 * 86400.0, 41)
    traj = prop.propagate(r0, v0, 1000.0, t)
    for k in (10, 25, 40):
        r_ref, v_ref = kepler_state(r0, v0, t[k])
        # 1 cm over 10 days: the integration error at the default tolerances (measured ~3 mm; the Kepler
        # solution is exact to ~1e-9 m)
        assert np.linalg.norm(traj.r_eme2000_m[k] - r_ref) < 1e-2
        assert np.linalg.norm(traj.v_eme2000_mps[k] - v_ref) < 1e-6
    assert np.all(traj.mass_kg == 1000.0)


def test_dense_output_equals_stopping_at_the_output_time(geo_state):
    """A state interpolated by the DOP853 dense output agrees with one integrated to that time exactly."""
    r0, v0 = geo_state
    prop = Propagator(EPOCH, (0.0, 3 * 86400.0), ForceModel(bodies=("sun", "moon")))
    t = np.arange(0.0, 3 * 86400.0 + 1.0, 600.0)
    dense = prop.propagate(r0, v0, 4500.0, t)
    for k in (7, 200, len(t) - 1):
        single = prop.propagate(r0, v0, 4500.0, np.array([0.0, t[k]]))
        # dense output is 7th order; the difference is of the order of the local error (< 1 mm)
        assert np.linalg.norm(single.r_eme2000_m[-1] - dense.r_eme2000_m[k]) < 1e-3


def test_thrust_mass_depletion_and_delta_v(geo_state):
    r0, v0 = geo_state
    sc = Spacecraft(mass_kg=4500.0, thrust_n=0.075, isp_s=1544.0)
    prop = Propagator(EPOCH, (0.0, 7200.0), FORCE_MODEL_PRESETS["two-body"], sc)
    arc = ThrustArc(1000.0, 4000.0, 0.075, "EME2000", (0.0, 0.0, 2.0))  # normalized to +z
    t = np.array([0.0, 1000.0, 4000.0, 7200.0])
    burn = prop.propagate(r0, v0, 4500.0, t, [arc])
    coast = prop.propagate(r0, v0, 4500.0, t)
    dm = 0.075 * 3000.0 / (1544.0 * G0)
    assert burn.mass_kg[1] == 4500.0
    assert burn.mass_kg[2] == pytest.approx(4500.0 - dm, abs=1e-9)
    assert burn.mass_kg[3] == burn.mass_kg[2]
    # Out-of-plane, the linearized motion is z'' = -n² z + F/m: a burn of length T from rest changes ż by
    # (F/m)/n · sin(nT) (1 % below F·T/m here). The remaining differences are the mass depletion during the
    # burn (~1e-5) and the nonlinearity of the 75-m excursion (~1e-6).
    n = math.sqrt(GM / np.linalg.norm(r0) ** 3)
    m_mean = 4500.0 - dm / 2
    expected = (0.075 / m_mean) / n * math.sin(n * 3000.0)
    dvz = burn.v_eme2000_mps[2, 2] - coast.v_eme2000_mps[2, 2]
    assert dvz == pytest.approx(expected, rel=1e-4)
    dv_rocket = 1544.0 * G0 * math.log(4500.0 / (4500.0 - dm))
    assert dv_rocket == pytest.approx(0.075 * 3000.0 / 4500.0, rel=1e-4)  # F·Δt/m to the mass-depletion term


def test_batch_equals_single_calls(geo_state):
    r0, v0 = geo_state
    prop = Propagator(EPOCH, (0.0, 86400.0), ForceModel(bodies=("sun", "moon")))
    rng = np.random.default_rng(0)
    y0 = np.tile(np.concatenate([r0, v0, [4500.0]]), (4, 1))
    y0[:, :3] += rng.normal(scale=100.0, size=(4, 3))
    out_s, _ = prop.propagate_batch(y0, 0.0, 86400.0)
    out_p, _ = prop.propagate_batch(y0, 0.0, 86400.0, parallel=True)
    for b in range(4):
        one, _ = prop.propagate_batch(y0[b:b + 1], 0.0, 86400.0)
        assert np.array_equal(one[0], out_s[b])
        assert np.array_equal(one[0], out_p[b])


def test_station_point_is_at_rest_in_itrf(geo_state):
    prop = Propagator(EPOCH, (0.0, 1.0), FORCE_MODEL_PRESETS["two-body"])
    r0, v0 = geo_state
    lon, lat, rad = lon_lat_radius(prop.epoch, 0.0, r0)
    assert lon[0] == pytest.approx(143.0, abs=1e-12)
    assert lat[0] == pytest.approx(0.0, abs=1e-12)
    assert rad[0] == pytest.approx(42165750.0, abs=1e-6)
    # 3074.7 m/s inertial = ω_E·r
    assert np.linalg.norm(v0) == pytest.approx(7.292115e-5 * 42165750.0, rel=1e-6)
    dr, dv = rsw_deviation(r0, v0, r0, v0)
    assert np.all(dr == 0.0) and np.all(dv == 0.0)
    assert wrap_deg(359.0 - 1.0) == pytest.approx(-2.0)


# --- bad input -------------------------------------------------------------------------------------------
def test_bad_force_model_and_spacecraft():
    with pytest.raises(ValueError, match=r"unknown body name\(s\) \['pluton'\]"):
        ForceModel(bodies=("sun", "pluton"))
    with pytest.raises(ValueError, match="degree 80 is above the shipped EGM96 file"):
        Propagator(EPOCH, (0.0, 10.0), ForceModel(degree=80, order=80))
    with pytest.raises(ValueError, match="spacecraft mass_kg must be finite and > 0, got -1"):
        Spacecraft(mass_kg=-1)
    with pytest.raises(ValueError, match="spacecraft area_m2 must be finite and > 0, got 0"):
        Spacecraft(area_m2=0)
    with pytest.raises(ValueError, match="unknown shadow model 'cylinder'"):
        ForceModel(shadow="cylinder")
    with pytest.raises(ValueError, match=r"unknown force model key\(s\) \['degre'\]"):
        ForceModel.from_dict({"degre": 8})


def test_epoch_outside_ephemeris():
    with pytest.raises(ValueError, match="2250"):
        Propagator("2250-01-01T00:00:00Z", (0.0, 86400.0))


def test_nan_state_and_bad_times(geo_state):
    r0, v0 = geo_state
    prop = Propagator(EPOCH, (0.0, 3600.0), FORCE_MODEL_PRESETS["two-body"])
    with pytest.raises(ValueError, match="non-finite initial state: spacecraft 0, component 1 = nan"):
        prop.propagate([r0[0], np.nan, r0[2]], v0, 100.0, np.array([0.0, 60.0]))
    with pytest.raises(ValueError, match="mass_kg must be finite and > 0, got 0"):
        prop.propagate(r0, v0, 0.0, np.array([0.0, 60.0]))
    with pytest.raises(ValueError, match="outside the propagator's span"):
        prop.propagate(r0, v0, 100.0, np.array([0.0, 7200.0]))
    with pytest.raises(ValueError, match="thrust arcs overlap"):
        prop.propagate(r0, v0, 100.0, np.array([0.0, 600.0]),
                       [ThrustArc(0, 100, 0.1, "RSW", (1, 0, 0)), ThrustArc(50, 200, 0.1, "RSW", (1, 0, 0))])
    with pytest.raises(ValueError, match="direction must be 3 finite numbers"):
        ThrustArc(0, 100, 0.1, "RSW", (0, 0, 0))
    with pytest.raises(ValueError, match="frame must be one of"):
        ThrustArc(0, 100, 0.1, "LVLH", (1, 0, 0))


def test_thrust_schedule_reader(tmp_path):
    good = tmp_path / "s.csv"
    good.write_text("start_s,end_s,thrust_N,frame,d1,d2,d3\n100,200,0.075,RSW,0,2,0\n300,400,0.075,eme2000,1,1,0\n")
    arcs = read_thrust_schedule(good)
    assert arcs[0].direction == (0.0, 1.0, 0.0) and arcs[1].frame == "EME2000"
    bad = tmp_path / "b.csv"
    bad.write_text("start_s,end_s,thrust_N,frame,d1,d2,d3\n100,50,0.075,RSW,0,1,0\n")
    with pytest.raises(ValueError, match=r"b.csv:2: thrust arc needs finite start < end"):
        read_thrust_schedule(bad)
    bad.write_text("start,end\n")
    with pytest.raises(ValueError, match="header must be start_s,end_s,thrust_N,frame,d1,d2,d3"):
        read_thrust_schedule(bad)
    bad.write_text("start_s,end_s,thrust_N,frame,d1,d2,d3\n1,2,x,RSW,0,1,0\n")
    with pytest.raises(ValueError, match="non-numeric field"):
        read_thrust_schedule(bad)
    with pytest.raises(FileNotFoundError, match="missing.csv"):
        read_thrust_schedule(tmp_path / "missing.csv")


def test_cli_writes_csv_and_reports_errors(tmp_path):
    out = tmp_path / "traj.csv"
    cmd = [sys.executable, "-m", "geosk_env.propagate", "--epoch", EPOCH, "--days", "0.5", "--step", "3600",
           "--degree", "8", "--order", "8", "--bodies", "sun,moon", "--target-lon", "143", "--out", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,mass_kg"
    assert len(lines) == 1 + 13
    row = np.array(lines[1].split(","), dtype=float)
    assert np.linalg.norm(row[1:4]) == pytest.approx(42165750.0, abs=1e-3)
    bad = subprocess.run(cmd[:-2] + ["--bodies", "sun,vulcan", "--out", str(out)], capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2 and "vulcan" in bad.stderr
    bad = subprocess.run(cmd[:-2] + ["--mass", "-5", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "mass_kg must be finite and > 0, got -5" in bad.stderr


def test_cli_accepts_negative_vector_components(tmp_path):
    out = tmp_path / "neg.csv"
    cmd = [sys.executable, "-m", "geosk_env.propagate", "--days", "0.05", "--step", "600", "--degree", "2",
           "--order", "0", "--bodies", "none", "--no-srp", "--r0", "-33311472.2,25851312.4,77068.7",
           "--v0", "-1885.1,-2429.1,4.5", "--out", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    first = np.array(out.read_text().splitlines()[1].split(","), dtype=float)
    assert first[1] == -33311472.2 and first[4] == -1885.1


def test_accelerations_batch_equals_single_calls():
    """Propagator.accelerations (N states in one call) equals N acceleration() calls, and its central term is μ/r²."""
    prop = Propagator("2024-03-21T12:00:00Z", (0.0, 86400.0), FORCE_MODEL_PRESETS["full"])
    t = np.array([0.0, 3600.0, 40000.0])
    r, v = StationPoint().state_eme2000(prop.epoch, t)
    batch = prop.accelerations(t, r, v, 4500.0)
    for k in range(3):
        assert np.array_equal(batch[k], prop.acceleration(t[k], r[k], v[k], 4500.0))
    gm = 3.986004415e14
    assert np.allclose(np.linalg.norm(batch, axis=1), gm / np.linalg.norm(r, axis=1) ** 2, rtol=1e-3)
    with pytest.raises(ValueError, match="2 times, 3 positions"):
        prop.accelerations(t[:2], r, v, 4500.0)
    bad = r.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="r_eme2000_m holds non-finite"):
        prop.accelerations(t, bad, v, 4500.0)
    with pytest.raises(ValueError, match="mass_kg"):
        prop.accelerations(t, r, v, -1.0)


def test_lon_lat_radius_table_matches_the_erfa_path():
    """The frame-table longitude/latitude (what the oracle's daily fit uses) against the ERFA reference path over a
    sidereal day of GEO-like positions. Tolerance 1e-3 m at GEO: the table's interpolation is documented at the
    sub-millimetre level (tests/test_timescales_frames.py), far below any window error that matters (0.01° = 7 km)."""
    from geosk_env.dynamics.station import lon_lat_radius_table

    prop = Propagator(EPOCH, (0.0, 10 * 86400.0), FORCE_MODEL_PRESETS["two-body"])
    t = 3.0 * 86400.0 + np.arange(0.0, 86164.0, 600.0)
    phase = 7.292115e-5 * t + 1.0
    r = np.column_stack([42.164e6 * np.cos(phase), 42.164e6 * np.sin(phase), 3.0e4 * np.cos(0.3 * phase)])
    lon_ref, lat_ref, rad_ref = lon_lat_radius(prop.epoch, t, r)
    lon, lat, rad = lon_lat_radius_table(prop.frame_table, t, r)
    assert np.max(np.abs(wrap_deg(lon - lon_ref))) * np.pi / 180.0 * 42.164e6 < 1e-3
    assert np.max(np.abs(lat - lat_ref)) * np.pi / 180.0 * 42.164e6 < 1e-3
    assert np.max(np.abs(rad - rad_ref)) < 1e-3
    with pytest.raises(ValueError, match=r"t = 864001\.0 s is outside the frame table span"):
        lon_lat_radius_table(prop.frame_table, [864001.0], r[:1])
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        lon_lat_radius_table(prop.frame_table, t[:2], r[:3])
