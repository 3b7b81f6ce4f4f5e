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


# -- the physical limit (ideal_dv.physical_limit) ---------------------------------------------------------------
from geosk_env.dynamics.constants import EARTH_ROTATION_RATE  # noqa: E402
from geosk_env.dynamics.ideal_dv import (YEAR_S, natural_drift, physical_limit, secular_fit,  # noqa: E402
                                         sinc_half, srp_eccentricity_radius)

ARCSEC = math.pi / 648000.0
JD_EPOCH = 2460391.0  # 2024-03-21 12:00 UTC (the default epoch; 69 s of TT-UTC do not matter here)


@pytest.fixture(scope="module")
def drift():
    return natural_drift(GeoSKConfig(), 365.25)


@pytest.fixture(scope="module")
def limit(drift):
    return physical_limit(GeoSKConfig(), DAYS, 0.05, drift=drift)


def _mean_lunar_node_rad(days):
    """Mean longitude of the Moon's ascending node on the ecliptic (Meeus, Astronomical Algorithms, eq. 47.7)."""
    t = (JD_EPOCH + np.asarray(days) - 2451545.0) / 36525.0
    return np.radians(125.04452 - 1934.136261 * t)


def test_inclination_drift_matches_the_luni_solar_formula(drift):
    """Secular ṅ (EME2000) vs the classical quadrupole formula (Soop 1994 §4.3; Agrawal 1986):
    ṅ = Σ_b (3/4) GM_b / (a_b³ (1 − e_b²)^{3/2} ω) (k_b·ẑ)(ẑ × k_b), k_b the orbit pole of the Sun / Moon (mean
    elements: obliquity 23.439°, lunar inclination 5.145° on the ecliptic, node from Meeus), averaged over the year.

    Tolerance 2 % (1.0 m/s/yr): the formula keeps the quadrupole only (the Moon's P4 term is (a/d_Moon)² ≈ 1.2 % of it),
    circular mean orbits (the Moon's evection/variation change ⟨1/r³⟩ by a few 0.1 %) and no planets."""
    gm_sun, gm_moon, au, a_moon = 1.32712440018e20, 4.902800066e12, 1.495978707e11, 3.844e8
    eps = math.radians(23.439279)
    i_moon = math.radians(5.145)
    z = np.array([0.0, 0.0, 1.0])

    def rate(k, gm, a, e):
        return 0.75 * gm / (a ** 3 * (1.0 - e * e) ** 1.5 * EARTH_ROTATION_RATE) * (k @ z) * np.cross(z, k)

    n_dot = rate(np.array([0.0, -math.sin(eps), math.cos(eps)]), gm_sun, au, 0.0167)
    for om in _mean_lunar_node_rad(np.arange(0.0, 365.25, 0.5)):
        ke = np.array([math.sin(i_moon) * math.sin(om), -math.sin(i_moon) * math.cos(om), math.cos(i_moon)])
        k = np.array([ke[0], ke[1] * math.cos(eps) - ke[2] * math.sin(eps), ke[1] * math.sin(eps) + ke[2] * math.cos(eps)])
        n_dot = n_dot + rate(k, gm_moon, a_moon, 0.0549) / 730.0
    formula = drift.v_mps * float(np.linalg.norm(n_dot[:2])) * YEAR_S
    fitted = drift.v_mps * float(np.linalg.norm(secular_fit(drift.t_s, drift.inc_eme2000).rate)) * YEAR_S
    assert fitted == pytest.approx(formula, abs=1.0)


def test_true_equator_correction_is_the_pole_motion(drift, limit):
    """The ITRF pole p(t) moves against EME2000 at the IAU precession rate in X, 5038.48″/cy·sin ε (IERS 2010 §5.6),
    plus the 18.6-yr nutation, 17.206″ sin ε cos Ω · Ω̇ (X) and 9.205″ sin Ω · Ω̇ (Y) (Ω the lunar node): 22.3″/yr in 2024.
    Tolerance 0.3″/yr (0.005 m/s/yr): the node's rate averaged through its mean over the year; the semi-annual and
    fortnightly nutation terms average out in the fit. And the N–S drift against the true equator is the EME2000 one
    minus v·ṗ·T along the drift (the pole moves with n): within 0.03 m/s (the 0.8° between b and ṗ, and the y parts)."""
    eps = math.radians(23.439279)
    om = _mean_lunar_node_rad(np.arange(0.0, 365.25, 1.0))
    om_dot = 2.0 * math.pi / 18.5996  # rad/yr (the node regresses: the sign is in the cos/sin below)
    px = 5038.481507 * math.sin(eps) / 100.0 + 17.2064 * math.sin(eps) * float(np.mean(np.cos(om))) * om_dot
    py = 9.2052 * float(np.mean(np.sin(om))) * om_dot
    assert limit.pole_rate_arcsec_per_year == pytest.approx(math.hypot(px, py), abs=0.3)
    shift = drift.v_mps * limit.pole_rate_arcsec_per_year * ARCSEC * DAYS / 365.25
    assert limit.ns_eme2000_net_mps - limit.ns_true_net_mps == pytest.approx(shift, abs=0.03)


def test_old_ideal_numbers_are_kept(ideal, limit):
    """The old terms survive under their names (same sampling, same trapezoids): to rounding."""
    assert limit.ns_eme2000_net_mps == pytest.approx(ideal.ns_mps, rel=1e-9)
    assert limit.ew_separate_mps == pytest.approx(ideal.ew_mps, rel=1e-9)
    assert limit.ideal_old_mps == pytest.approx(ideal.ns_mps + ideal.ew_mps, rel=1e-9)


def test_east_west_folded_into_the_burns_is_second_order(limit):
    """Per day 2√(N² + (T/2)²) − 2N ≈ T²/(4N) (N the N–S per burn, T the daily E–W): tolerance 1 % of the term
    (the next order is (T/2N)² ~ 1e-4 relative). The secular E–W itself matches the J22 formula 1.74|sin 2(λ − λ22)|
    (Soop §4.2) to 10 % (J31, J33 and the luni-solar along-track trend)."""
    n_burn = limit.ns_true_mps / (2.0 * DAYS)
    t_day = limit.ew_secular_mps / DAYS
    assert limit.ew_combined_mps == pytest.approx(DAYS * t_day ** 2 / (4.0 * n_burn), rel=0.01)
    formula = 1.74 * abs(math.sin(2.0 * math.radians(143.0 + 14.9))) * DAYS / 365.25
    assert limit.ew_secular_mps == pytest.approx(formula, rel=0.10)
    assert limit.ew_combined_mps < 0.05 * limit.ew_separate_mps


def test_finite_arc_loss_is_the_sinc_of_the_arc(limit):
    """Loss = ns·(1/sinc(φ/2) − 1) with φ = ω_E·(ns/(2·days))·m0/F (Next-ETS: ~69 min, ~17.5°). Tolerance 5 % of the
    loss (0.01 m/s): the mass drops 1.1 % over the year (φ with it, the loss ∝ φ²) and the E–W part of the vector."""
    sc = GeoSKConfig().spacecraft_model
    phi = EARTH_ROTATION_RATE * (limit.ns_true_mps / (2.0 * DAYS)) * sc.mass_kg / sc.thrust_n
    assert limit.arc_loss_mps == pytest.approx(limit.ns_true_mps * (1.0 / sinc_half(phi) - 1.0), rel=0.05)
    assert 60.0 * 60 < limit.arc_duration_s < 75.0 * 60  # the issue's ~70 min at Next-ETS thrust
    assert sinc_half(1e-12) == 1.0 and sinc_half(math.pi) == pytest.approx(2.0 / math.pi)


def test_eccentricity_control_cost_with_a_large_area():
    """4× the Next-ETS area: e_r ≈ 1.3e-3, the ±2e libration (0.15°) exceeds ±0.05°, so e is held on the shrunk
    ellipse e_c = (target − drift share)/2. Checks: e_r against Soop's (3/2)·P·Cr·(A/m)/(v·n_sun) to 5 % (the ellipse
    of the inclined ecliptic and the Sun's distance, ±3.4 % in SRP); the separate cost (v/2)·(e_r − e_c)·(ellipse
    perimeter per year ≈ π(1 + cos ε)) to 5 %; the folded cost against its second-order average
    Σ_d (v Δe_d)²·(5/32)/N (Δe's direction uniformly distributed about the node line) to 30 %."""
    cfg = GeoSKConfig(spacecraft={"mass_kg": 4500.0, "area_m2": 400.0, "cr": 1.3, "thrust_n": 0.075, "isp_s": 1544.0,
                                  "propellant_kg": 330.0})
    lim = physical_limit(cfg, DAYS, 0.05, step_s=3600.0)
    assert lim.ecc_natural == pytest.approx(srp_eccentricity_radius(cfg), rel=0.05)
    assert lim.ecc_held == pytest.approx(0.5 * math.radians(0.05 - lim.drift_share_deg), rel=1e-9)
    v = 3074.66
    de_year = (lim.ecc_natural - lim.ecc_held) * math.pi * (1.0 + math.cos(math.radians(23.44)))
    assert lim.ecc_separate_mps == pytest.approx(0.5 * v * de_year * DAYS / 365.25, rel=0.05)
    n_burn = lim.ns_true_mps / (2.0 * DAYS)
    de_day = de_year / 365.25
    second_order = DAYS * (v * de_day) ** 2 * (5.0 / 32.0) / n_burn
    assert lim.ecc_control_mps == pytest.approx(second_order, rel=0.30)
    # second order in Δe against first order: folding it into the N–S arcs is what makes it cheap (0.21× here)
    assert lim.ecc_control_mps < 0.5 * lim.ecc_separate_mps
    small = physical_limit(GeoSKConfig(), DAYS, 0.1, step_s=3600.0)
    assert small.ecc_control_mps == 0.0 and small.ecc_held == small.ecc_natural  # Next-ETS fits ±0.1°


def test_limit_terms_add_up(limit):
    assert limit.limit_mps == pytest.approx(limit.ns_true_mps + limit.ew_combined_mps + limit.arc_loss_mps
                                            + limit.ecc_control_mps)
    d = limit.to_dict()
    assert d["limit_mps_per_year"] == pytest.approx(limit.limit_mps * 365.25 / DAYS)
    assert limit.ideal_true_mps < limit.ideal_old_mps


def test_bad_limit_arguments():
    with pytest.raises(ValueError, match="error_target_deg"):
        physical_limit(GeoSKConfig(), 10.0, 0.0)
    with pytest.raises(ValueError, match="days"):
        physical_limit(GeoSKConfig(), -1.0)


def test_episode_bound_subtracts_the_box_credit():
    """The episode bound is the limit less the start offset and v·(target − libration), the free inclination."""
    from geosk_env.config import GeoSKConfig
    from geosk_env.dynamics.ideal_dv import physical_limit

    cfg = GeoSKConfig(force_model="sun-moon")
    wide, narrow = physical_limit(cfg, 30.0, 0.05), physical_limit(cfg, 30.0, 0.02)
    v = 3074.7  # m/s, GEO circular speed: the credit is v times an angle in radians
    for lim in (wide, narrow):
        expected = min(v * max(math.radians(lim.error_target_deg - lim.inc_libration_deg), 0.0), lim.ns_true_mps)
        assert lim.ns_box_credit_mps == pytest.approx(expected, rel=1e-3)  # v to 1e-3 (a = 42 164 km ± 20 km)
        assert lim.episode_bound_mps == pytest.approx(
            max(lim.limit_mps - lim.ns_start_offset_mps - lim.ns_box_credit_mps, 0.0), abs=1e-12)
    assert wide.ns_box_credit_mps > narrow.ns_box_credit_mps  # a wider target leaves more inclination unpaid


def test_natural_drift_station_and_pole_match_the_erfa_path():
    """natural_drift samples the station state and the ITRF pole through the frame table; against the ERFA
    reference path over 20 days: positions within 1e-3 m, velocities within 5e-6 m/s (the table's ±0.5 s central
    difference divides its ~1e-6 m interpolation noise by 1 s: 1.5e-6 m/s measured, 5e-10 of 3 075 m/s), the pole within 1e-11 rad (0.4 mm at GEO) — each far below what moves an
    ideal ΔV figure (1e-11 rad of pole is 3e-8 m/s of N–S ΔV)."""
    from geosk_env.dynamics.frames import itrf_to_eme2000_matrix
    from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, Propagator
    from geosk_env.dynamics.station import StationPoint, station_pv_pole_batch_nb

    prop = Propagator("2024-03-21T12:00:00Z", (0.0, 21 * 86400.0), FORCE_MODEL_PRESETS["two-body"])
    st = StationPoint(143.0, 0.0, 42165750.0)
    t = np.linspace(0.0, 20 * 86400.0, 97)
    x, pole = np.empty((t.size, 6)), np.empty((t.size, 2))
    ft = prop.frame_table
    station_pv_pole_batch_nb(ft.meta, ft.values, np.ascontiguousarray(st.r_itrf_m), t, x, pole)
    r_ref, v_ref = st.state_eme2000(prop.epoch, t)
    pole_ref = itrf_to_eme2000_matrix(prop.epoch, t)[:, :2, 2]
    assert np.max(np.abs(x[:, :3] - r_ref)) < 1e-3
    assert np.max(np.abs(x[:, 3:] - v_ref)) < 5e-6
    assert np.max(np.abs(pole - pole_ref)) < 1e-11
