"""Ideal ΔV of the scenario (geosk_env/dynamics/ideal_dv.py) against two independent estimates: the inclination-vector
change of an uncontrolled propagation (N–S) and the classical tesseral formula (E–W)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.ideal_dv import ideal_delta_v
from geosk_env.dynamics.propagator import Propagator
from geosk_env.dynamics.station import StationPoint

DAYS = 365.0


@pytest.fixture(scope="module")
def ideal():
    return ideal_delta_v(GeoSKConfig(), DAYS)


def _mean_normal(r, v):
    h = np.cross(r, v)
    return np.mean(h / np.linalg.norm(h, axis=1, keepdims=True), axis=0)


def test_north_south_matches_the_propagated_inclination_drift(ideal):
    """v·|Δi| of a free satellite from the station point, daily means of the orbit normal at both ends.

    Tolerance 3 %: the free satellite drifts ~107° west in the year (the daily-mean luni-solar torque does not
    depend on the longitude, the tesseral terms add < 0.1 %), its inclination grows to ~1° (the torque on an
    inclined orbit differs by ~cos i), and the daily means leave a residual of the half-monthly lunar term."""
    cfg = GeoSKConfig()
    span = (DAYS + 1.0) * 86400.0
    prop = Propagator(cfg.epoch, (0.0, span), cfg.force_model_resolved, cfg.spacecraft_model, cfg.integrator)
    r0, v0 = StationPoint(cfg.station_lon_deg).state_eme2000(prop.epoch, 0.0)
    t = np.arange(0.0, span + 1.0, 1800.0)
    traj = prop.propagate(r0, v0, cfg.spacecraft_model.mass_kg, t_out=t)
    traj_r, traj_v = traj.r_eme2000_m, traj.v_eme2000_mps
    day = int(round(86400.0 / 1800.0))
    n_start = _mean_normal(traj_r[:day], traj_v[:day])
    k = int(round(DAYS * 86400.0 / 1800.0))
    n_end = _mean_normal(traj_r[k:k + day], traj_v[k:k + day])
    v = float(np.mean(np.linalg.norm(traj_v, axis=1)))
    dv_prop = v * float(np.linalg.norm(n_end[:2] - n_start[:2]))
    assert ideal.ns_mps == pytest.approx(dv_prop, rel=0.03)
    assert 45.0 < ideal.ns_mps_per_year < 56.0  # Soop's 40-55 m/s/yr range of the luni-solar N-S cost


def test_east_west_matches_the_tesseral_formula(ideal):
    """Classical E–W cost 1.74·|sin 2(λ − λ22)| m/s/yr, λ22 = −14.9° (Soop 1994 §4.2): 1.21 m/s/yr at 143°E.

    Geopotential only (a station fixed in ITRF sees a constant tesseral force; 2 days suffice). Tolerance 10 %: the
    formula keeps J22 only (J31, J33 … move it by a few % at this longitude). The full model over the year adds the
    luni-solar along-track terms, which average out to < 5 %."""
    lam = math.radians(143.0 + 14.9)
    formula = 1.74 * abs(math.sin(2.0 * lam))
    geo = ideal_delta_v(GeoSKConfig(force_model={"bodies": [], "srp": False}), 2.0)
    assert geo.ew_mps_per_year == pytest.approx(formula, rel=0.10)
    assert geo.ns_mps_per_year < 0.01  # no torque from an axisymmetric-on-average field at the equator
    assert ideal.ew_mps_per_year == pytest.approx(geo.ew_mps_per_year, rel=0.05)


def test_bad_days():
    with pytest.raises(ValueError, match="days"):
        ideal_delta_v(GeoSKConfig(), 0.0)
