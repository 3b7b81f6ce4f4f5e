"""The physical limit (geosk_env/dynamics/ideal_dv.py) on a synthetic natural drift whose secular and periodic parts
are known exactly: every term against its closed form from the module docstring, the sign of the start offset, the
box credit and its cap on a short span, and the eccentricity terms against the classical SRP circle.

The synthetic drift lies in the fit's own model space (a trend plus the fitted harmonics), so the least-squares
rates are the chosen ones to rounding (1e-9 relative asserted). The arcs' fixed point is solved here with a
bracketing root finder instead of the module's 8 iterations (which converge to rounding: contraction ~φ²/12).
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from geosk_env.dynamics import ideal_dv
from geosk_env.dynamics.ideal_dv import (HARMONIC_PERIODS_DAYS, IdealDeltaV, NaturalDrift, PhysicalLimit,
                                         ideal_delta_v, natural_drift, physical_limit, scenario_yardstick,
                                         secular_fit, sinc_half, srp_eccentricity_path, srp_eccentricity_radius,
                                         sun_unit_eme2000)

DAY = 86400.0
YEAR = 365.25 * DAY
OMEGA_E = 7.292115146706979e-5
G0 = 9.80665
V, A = 3074.66, 42164170.0
B = np.array([4.0e-10, -2.5e-10])          # secular inclination rate vs the true equator [rad/s]
B_HAT = B / np.linalg.norm(B)
P_RATE = np.array([1.0e-13, 2.0e-13])     # pole drift [rad/s]
C_A = 1.2 / YEAR                          # secular along-track acceleration [m/s²]: 1.2 m/s/yr
C_PER = 0.01                              # periodic along-track Δv amplitude [m/s]
W1 = 2 * math.pi / (HARMONIC_PERIODS_DAYS[0] * DAY)
W2 = 2 * math.pi / (HARMONIC_PERIODS_DAYS[1] * DAY)
EPOCH = "2024-03-21T00:00:00"
STEP = 0.25 * DAY


def _drift(alpha=2.0e-4):
    """A year of drift: inc_true = b t + α b̂ (cos ω₁t − 1), pole = ṗ t, ∫a_S = c_a t + C (cos ω₂t − 1)."""
    t = np.arange(0.0, 365.25 * DAY + 1.0, STEP)
    inc_true = np.outer(t, B) + alpha * np.outer(np.cos(W1 * t) - 1.0, B_HAT)
    pole = np.outer(t, P_RATE)
    along = C_A * t + C_PER * (np.cos(W2 * t) - 1.0)
    return NaturalDrift(t, inc_true + pole, pole, along, np.array([0.3, -0.4]), np.zeros((t.size, 2)), V, A)


def _config(srp=False, days=30.0, thrust=0.075, mass=4500.0):
    sc = SimpleNamespace(mass_kg=mass, thrust_n=thrust, isp_s=1544.0, cr=1.3, area_m2=100.0 if srp else 0.0)
    return SimpleNamespace(epoch=EPOCH, spacecraft_model=sc, episode_days=days)


def _arcs(days, thrust=0.075, mass=4500.0, de=None, node=0.0):
    """(Σ impulsive N–S, Σ 2|(N, T)|, Σ arc costs, Σ arc costs with the e control, arc angles) day by day, from
    the docstring's arc model: burns at L₁ and L₁ + π with T₁,₂ = T_d/2 ± v·Δe∥/4, R₁,₂ = ±v·Δe⊥/2 (so that
    T₁ − T₂ = vΔe∥/2, R₁ − R₂ = vΔe⊥), each periodic component at efficiency sinc(φ/2)."""
    edges = np.minimum(np.arange(math.ceil(days - 1e-9) + 1) * DAY, days * DAY)
    c_hat, s_hat = np.array([math.cos(node), math.sin(node)]), np.array([math.sin(node), -math.cos(node)])
    ns = ew = arc = full = 0.0
    dv_cum, phis = 0.0, []
    for d in range(len(edges) - 1):
        dt = edges[d + 1] - edges[d]
        n, tb = 0.5 * V * np.linalg.norm(B) * dt, 0.5 * C_A * dt
        m = mass * math.exp(-dv_cum / (1544.0 * G0))
        e_par, e_perp = (0.0, 0.0) if de is None else (float(de[d] @ c_hat), float(de[d] @ s_hat))

        def cost(p, with_e):
            eta = sinc_half(p)
            tp, rp = (V * e_par / 4.0, V * e_perp / 2.0) if with_e else (0.0, 0.0)
            return sum(math.sqrt((n / eta) ** 2 + (tb + sg * tp / eta) ** 2 + (sg * rp / eta) ** 2) for sg in (1, -1))

        # the arc angle: φ = ω_E·(mean burn size)·m/F
        phi_a = brentq(lambda p: p - OMEGA_E * m / thrust * cost(p, False) / 2, 1e-12, 3.0, xtol=1e-15)
        phi_f = brentq(lambda p: p - OMEGA_E * m / thrust * cost(p, True) / 2, 1e-12, 3.0, xtol=1e-15)
        c_arc, c_full = cost(phi_a, False), cost(phi_f, True)
        ns, ew, arc, full = ns + 2 * n, ew + 2 * math.hypot(n, tb), arc + c_arc, full + c_full
        dv_cum += c_full
        phis.append(phi_f)
    return ns, ew, arc, full, np.array(phis)


@pytest.mark.parametrize("days", [30.0, 2.5])
def test_terms_against_their_closed_forms(days):
    lim = physical_limit(_config(days=days), days, 0.05, drift=_drift())
    span = days * DAY
    k = int(round(span / STEP))
    t = np.arange(k + 1) * STEP
    assert lim.days == days and lim.error_target_deg == 0.05
    assert lim.ns_true_mps == pytest.approx(V * np.linalg.norm(B) * span, rel=1e-9)
    assert lim.ew_secular_mps == pytest.approx(C_A * span, rel=1e-9)
    inc_true_end = B * span + 2.0e-4 * B_HAT * (math.cos(W1 * span) - 1.0)
    assert lim.ns_true_net_mps == pytest.approx(V * np.linalg.norm(inc_true_end), rel=1e-12)
    assert lim.ns_eme2000_net_mps == pytest.approx(V * np.linalg.norm(inc_true_end + P_RATE * span), rel=1e-12)
    assert lim.ew_separate_mps == pytest.approx(abs(C_A * span + C_PER * (math.cos(W2 * span) - 1.0)), rel=1e-12)
    assert lim.inclination_rate_deg_per_year == pytest.approx(math.degrees(np.linalg.norm(B)) * YEAR, rel=1e-9)
    assert lim.pole_rate_arcsec_per_year == pytest.approx(math.degrees(np.linalg.norm(P_RATE)) * 3600 * YEAR,
                                                          rel=1e-6)
    # the first burn's node: its cross-track thrust moves n along (sin L, −cos L) = −b̂
    node = math.radians(lim.node_ra_deg)
    np.testing.assert_allclose([math.sin(node), -math.cos(node)], -B_HAT, atol=1e-12)
    assert 0.0 <= lim.node_ra_deg < 360.0
    # libration: half the range of α b̂_j cos ω₁t over the span, the larger axis
    cos_span = np.cos(W1 * t)
    assert lim.inc_libration_deg == pytest.approx(
        math.degrees(0.5 * 2.0e-4 * np.max(np.abs(B_HAT)) * np.ptp(cos_span)), rel=1e-9)
    # drift share: half the range of λ = −(3/a)·C sin(ω₂t)/ω₂, plus the daily parabola (3|c_a|/a)·day²/8
    lam = -3.0 / A * C_PER * np.sin(W2 * t) / W2
    assert lim.drift_share_deg == pytest.approx(math.degrees(0.5 * np.ptp(lam) + 3 * C_A / A * DAY ** 2 / 8),
                                                rel=1e-9)
    ns, ew, arc, _, phis = _arcs(days)
    assert lim.ew_combined_mps == pytest.approx(ew - ns, rel=1e-9)
    assert lim.arc_loss_mps == pytest.approx(arc - ew, rel=1e-8)
    assert lim.arc_loss_mps > 0.002 * lim.ns_true_mps             # a measurable loss at Next-ETS's F/m
    assert lim.arc_angle_deg == pytest.approx(math.degrees(np.mean(phis)), rel=1e-9)
    assert lim.arc_duration_s == pytest.approx(np.mean(phis) / OMEGA_E, rel=1e-9)
    # no SRP: no eccentricity control
    assert lim.ecc_natural == 0.0 and lim.ecc_held == 0.0
    assert lim.ecc_control_mps == 0.0 and lim.ecc_separate_mps == 0.0
    assert lim.ideal_true_mps == pytest.approx(lim.ns_true_mps + lim.ew_combined_mps, rel=1e-15)
    assert lim.limit_mps == pytest.approx(lim.ns_true_mps + (ew - ns) + (arc - ew), rel=1e-9)
    assert lim.ideal_old_mps == lim.ns_eme2000_net_mps + lim.ew_separate_mps


def test_the_mass_falls_day_by_day_with_the_rocket_equation():
    """A light spacecraft (600 kg) spends a visible share of its mass: later arcs are shorter."""
    lim = physical_limit(_config(days=30.0, mass=600.0, thrust=0.02), 30.0, 0.05, drift=_drift())
    _, ew, arc, _, phis = _arcs(30.0, thrust=0.02, mass=600.0)
    assert phis[-1] < phis[0]
    assert lim.arc_loss_mps == pytest.approx(arc - ew, rel=1e-8)
    assert lim.arc_angle_deg == pytest.approx(math.degrees(np.mean(phis)), rel=1e-9)


@pytest.mark.parametrize("alpha", [2.0e-4, -2.0e-4])
def test_start_offset_has_the_sign_of_the_periodic_start_along_the_drift(alpha):
    """P(t0) = α b̂: an episode from i = 0 saves v·α (α > 0) or pays it (α < 0); the bound moves by 2v|α|."""
    lim = physical_limit(_config(days=30.0), 30.0, 0.05, drift=_drift(alpha))
    assert lim.ns_start_offset_mps == pytest.approx(V * alpha, rel=1e-9)
    other = physical_limit(_config(days=30.0), 30.0, 0.05, drift=_drift(-alpha))
    assert lim.ns_box_credit_mps == pytest.approx(other.ns_box_credit_mps, rel=1e-12)
    assert other.episode_bound_mps - lim.episode_bound_mps == pytest.approx(2 * V * alpha, rel=1e-9)
    assert lim.episode_bound_mps == pytest.approx(
        lim.limit_mps - lim.ns_start_offset_mps - lim.ns_box_credit_mps, rel=1e-12)


def test_box_credit_and_its_cap_on_short_spans():
    # a year: the credit is v·(target − libration), below the secular N–S of the year
    year = physical_limit(_config(days=365.25), 365.25, 0.05, drift=_drift())
    lib = 2.0e-4 * np.max(np.abs(B_HAT))            # the whole cos range: libration = α·max|b̂_j|
    assert year.inc_libration_deg == pytest.approx(math.degrees(lib), rel=1e-3)
    assert year.ns_box_credit_mps == pytest.approx(V * (math.radians(0.05) - math.radians(year.inc_libration_deg)),
                                                   rel=1e-12)
    assert year.ns_box_credit_mps < year.ns_true_mps
    # two days: the same target would credit 2.6 m/s, more than the 0.25 m/s of N–S drift: capped at it
    short = physical_limit(_config(days=2.0), 2.0, 0.05, drift=_drift())
    assert V * math.radians(0.05) > 10 * short.ns_true_mps
    assert short.ns_box_credit_mps == short.ns_true_mps
    assert short.episode_bound_mps == pytest.approx(
        max(short.limit_mps - short.ns_start_offset_mps - short.ns_true_mps, 0.0), rel=1e-12)
    # a target inside the libration: no credit
    tight = physical_limit(_config(days=365.25), 365.25, 0.005, drift=_drift())
    assert math.radians(0.005) < lib and tight.ns_box_credit_mps == 0.0
    # the bound is never negative
    zero = PhysicalLimit(**{**{f: 0.0 for f in PhysicalLimit.__dataclass_fields__}, "days": 1.0,
                            "ns_start_offset_mps": 5.0})
    assert zero.episode_bound_mps == 0.0


def test_eccentricity_terms_against_the_classical_srp_circle():
    cfg = _config(srp=True, days=30.0)
    e_r = srp_eccentricity_radius(cfg)
    # Soop eq. 5.2.5: (3/2)·P·Cr·(A/m)/(v_sync·n_sun), with v_sync = ω_E·(μ/ω_E²)^(1/3)
    a_sync = (3.986004415e14 / OMEGA_E ** 2) ** (1 / 3)
    assert e_r == pytest.approx(1.5 * 4.56e-6 * 1.3 * 100.0 / 4500.0 / (OMEGA_E * a_sync * 2 * math.pi
                                                                       / (365.2422 * DAY)), rel=1e-12)
    wide = physical_limit(cfg, 30.0, 0.5, drift=_drift())
    path = srp_eccentricity_path(cfg, np.arange(0.0, 30 * DAY + 1, STEP))
    assert wide.ecc_natural > 0.0
    assert wide.ecc_held == wide.ecc_natural                    # fits the target: left alone, at no cost
    assert wide.ecc_control_mps == 0.0 and wide.ecc_separate_mps == 0.0
    tight = physical_limit(cfg, 30.0, 0.02, drift=_drift())
    e_allow = 0.5 * (math.radians(0.02) - math.radians(tight.drift_share_deg))
    assert 0.0 < e_allow < tight.ecc_natural and tight.ecc_held == pytest.approx(e_allow, rel=1e-12)
    shrink = 1.0 - e_allow / tight.ecc_natural
    # separate tangential control: (v/2)·shrink·(the e path's length over the span), |ė| ≈ e_r·n_sun·(au/d)²
    length = 30 * DAY * e_r * 2 * math.pi / (365.2422 * DAY)
    assert tight.ecc_separate_mps == pytest.approx(0.5 * V * shrink * length, rel=0.05)
    assert 0.0 < tight.ecc_control_mps < tight.ecc_separate_mps   # folded into the N–S burns: cheaper
    # the daily correction Δe_d = −shrink·Δe_nat over each day, folded into the two burns
    t_all = _drift().t_s
    e_nat = srp_eccentricity_path(cfg, t_all)
    edges = np.arange(31) * DAY
    e_at = np.column_stack([np.interp(edges, t_all, e_nat[:, j]) for j in range(2)])
    de = -shrink * np.diff(e_at, axis=0)
    _, ew, arc, full, phis = _arcs(30.0, de=de, node=math.radians(tight.node_ra_deg))
    assert tight.arc_loss_mps == pytest.approx(arc - ew, rel=1e-8)
    assert tight.ecc_control_mps == pytest.approx(full - arc, rel=1e-7)
    assert tight.arc_angle_deg == pytest.approx(math.degrees(np.mean(phis)), rel=1e-9)
    assert tight.limit_mps == pytest.approx(tight.ideal_true_mps + tight.arc_loss_mps + tight.ecc_control_mps)
    # the natural path over a year: the ellipse about 0 of semi-axes e_r and e_r·cos ε (the Sun's direction
    # projected on the equator), to the Sun's distance (±3.4 %)
    year = srp_eccentricity_path(cfg, np.arange(0.0, 365.25 * DAY + 1, DAY))
    r = np.linalg.norm(year, axis=1)
    assert r.max() == pytest.approx(e_r, rel=0.04)
    assert r.min() == pytest.approx(e_r * math.cos(math.radians(23.44)), rel=0.04)
    assert np.abs(year.mean(axis=0)).max() < 1e-12
    assert path.shape == (int(30 * DAY / STEP) + 1, 2)


def test_sun_direction_against_the_almanac_formula():
    """The Astronomical Almanac's low-precision Sun (0.01°), in EME2000 (J2000 ecliptic rotated by J2000's ε)."""
    from geosk_env.dynamics.timescales import Epoch

    ep = Epoch.from_utc_iso(EPOCH)
    t = np.array([0.0, 40 * DAY, 200 * DAY])
    s, d = sun_unit_eme2000(ep, t)
    tt1, tt2 = ep.tt_jd(t)
    n = (np.asarray(tt1) - 2451545.0) + np.asarray(tt2)
    g = np.radians(357.528 + 0.9856003 * n)
    # the Almanac's longitude is of the equinox of date: back to J2000's by the general precession (5029.1"/cy)
    lam = np.radians(280.460 + 0.9856474 * n + 1.915 * np.sin(g) + 0.020 * np.sin(2 * g) - 1.39697 * n / 36525.0)
    eps = np.radians(23.4393)  # J2000's mean obliquity (EME2000 axes)
    want = np.column_stack([np.cos(lam), np.cos(eps) * np.sin(lam), np.sin(eps) * np.sin(lam)])
    ang = np.degrees(np.arccos(np.clip(np.sum(s * want, axis=1), -1, 1)))
    assert np.all(ang < 0.02)
    r_au = 1.00014 - 0.01671 * np.cos(g) - 0.00014 * np.cos(2 * g)
    np.testing.assert_allclose(d, r_au * 149597870700.0, rtol=2e-4)
    np.testing.assert_allclose(np.linalg.norm(s, axis=1), 1.0, atol=1e-15)


def test_secular_fit_recovers_trend_and_harmonics():
    t = np.linspace(0.0, 400 * DAY, 801)
    w = 2 * math.pi / (np.array(HARMONIC_PERIODS_DAYS) * DAY)
    y = np.column_stack([3.0 + 2e-6 * t + 0.5 * np.cos(w[1] * t) - 0.25 * np.sin(w[2] * t),
                         -1e-6 * t + 0.125 * np.sin(w[0] * t)])
    f = secular_fit(t, y)
    np.testing.assert_allclose(f.y0, [3.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(f.rate, [2e-6, -1e-6], rtol=1e-9)
    np.testing.assert_allclose(f.cos, [[0, 0], [0.5, 0], [0, 0]], atol=1e-9)
    np.testing.assert_allclose(f.sin, [[0, 0.125], [0, 0], [-0.25, 0]], atol=1e-9)
    np.testing.assert_allclose(f.omega, w, rtol=1e-15)
    tq = np.array([10 * DAY, 123.4 * DAY])
    per = f.periodic(tq)
    np.testing.assert_allclose(per[:, 0], 0.5 * np.cos(w[1] * tq) - 0.25 * np.sin(w[2] * tq), atol=1e-9)
    # the integral's derivative is the periodic part
    h = 100.0
    np.testing.assert_allclose((f.periodic_integral(tq + h) - f.periodic_integral(tq - h)) / (2 * h), per,
                               rtol=1e-6, atol=1e-12)
    g = secular_fit(t, y[:, 0])
    assert g.rate.shape == (1,) and g.rate[0] == pytest.approx(2e-6, rel=1e-9)


def test_sinc_half():
    assert sinc_half(0.0) == 1.0 and sinc_half(1.9e-8) == 1.0
    assert sinc_half(math.pi) == pytest.approx(2 / math.pi, rel=1e-15)
    assert sinc_half(3e-8) == pytest.approx(1.0 - (1.5e-8) ** 2 / 6, rel=1e-15)
    assert sinc_half(0.3) == pytest.approx(math.sin(0.15) / 0.15, rel=1e-15)


def test_ideal_delta_v_from_a_drift(monkeypatch):
    seen = {}

    def fake(config, days, step_s):
        seen["args"], seen["config"] = (days, step_s), config
        return _drift()

    monkeypatch.setattr(ideal_dv, "natural_drift", fake)
    cfg = _config(days=10.0)
    r = ideal_delta_v(cfg, step_s=900.0)
    assert seen["args"] == (10.0, 900.0)
    assert r.days == 10.0 and r.ns_mps == pytest.approx(0.5, rel=1e-15)   # |(0.3, −0.4)|
    along_end = C_A * 365.25 * DAY + C_PER * (math.cos(W2 * 365.25 * DAY) - 1.0)
    assert r.ew_mps == pytest.approx(abs(along_end), rel=1e-12)
    assert r.ns_mps_per_year == pytest.approx(0.5 * 365.25 / 10.0, rel=1e-12)
    assert r.ew_mps_per_year == pytest.approx(abs(along_end) * 36.525, rel=1e-12)
    assert r.inclination_drift_deg == pytest.approx(math.degrees(0.5 / V), rel=1e-12)
    assert r.total_mps_per_year == r.ns_mps_per_year + r.ew_mps_per_year
    d = r.to_dict()
    assert d == {"days": 10.0, "ns_mps": r.ns_mps, "ew_mps": r.ew_mps, "ns_mps_per_year": r.ns_mps_per_year,
                 "ew_mps_per_year": r.ew_mps_per_year, "total_mps_per_year": r.total_mps_per_year,
                 "inclination_drift_deg": r.inclination_drift_deg}
    assert ideal_delta_v(cfg, 3.0).days == 3.0
    assert seen["args"] == (3.0, 1800.0) and seen["config"] is cfg           # the default sampling step
    with pytest.raises(ValueError, match="days must be > 0, got 0.0"):
        ideal_delta_v(cfg, 0.0)


def test_yardstick_record_and_default_target(monkeypatch):
    calls = {}
    monkeypatch.setattr(ideal_dv, "ideal_delta_v", lambda c, d: IdealDeltaV(d, 1.0, 2.0, 3.0, 4.0, 0.1))

    def fake_limit(c, d, target):
        calls["target"] = target
        return physical_limit(_config(days=d), d, target, drift=_drift())

    monkeypatch.setattr(ideal_dv, "physical_limit", fake_limit)
    cfg = _config(days=30.0)
    cfg.window = SimpleNamespace(lon_halfwidth_deg=0.1, lat_halfwidth_deg=0.06)
    rec = scenario_yardstick(cfg, 30.0)
    assert calls["target"] == pytest.approx(0.03, rel=1e-15)           # half the smaller half-width
    assert rec["total_mps_per_year"] == 7.0 and rec["days"] == 30.0
    pl = rec["physical_limit"]
    lim = fake_limit(cfg, 30.0, 0.03)
    assert pl["total_mps_per_year"] == pytest.approx(lim.limit_mps * 365.25 / 30.0, rel=1e-12)
    assert pl["episode_bound_mps_per_year"] == pytest.approx(lim.episode_bound_mps * 365.25 / 30.0, rel=1e-12)
    for k in ("ideal_old_mps", "ideal_true_mps", "limit_mps", "episode_bound_mps", "ns_true_mps"):
        assert pl[k + "_per_year"] == pytest.approx(pl[k] * 365.25 / 30.0, rel=1e-12), k
    assert pl["limit_mps"] == pytest.approx(lim.limit_mps) and pl["episode_bound_mps"] == lim.episode_bound_mps
    assert "days_per_year" not in pl and "ecc_held_per_year" not in pl
    scenario_yardstick(cfg, 30.0, 0.04)
    assert calls["target"] == 0.04
    assert lim.ideal_true_mps_per_year == pytest.approx(lim.ideal_true_mps * 365.25 / 30.0, rel=1e-12)
    assert lim.limit_mps_per_year == pytest.approx(lim.limit_mps * 365.25 / 30.0, rel=1e-12)


def test_bad_spans_and_targets():
    cfg = _config(days=30.0)
    for d in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="days must be > 0"):
            physical_limit(cfg, d, 0.05, drift=_drift())
    for tg in (0.0, -0.05, float("nan")):
        with pytest.raises(ValueError, match="error_target_deg must be > 0"):
            physical_limit(cfg, 30.0, tg, drift=_drift())
    assert physical_limit(cfg, None, 0.05, drift=_drift()).days == 30.0   # the episode's length by default
    for d in (0.0, float("inf")):
        with pytest.raises(ValueError, match="days must be > 0"):
            natural_drift(cfg, d)
    for s in (0.0, -5.0, float("nan")):
        with pytest.raises(ValueError, match="step_s must be > 0"):
            natural_drift(cfg, 1.0, s)


def test_natural_drift_integrals_along_the_station():
    """One day of the full force model: the station state from the ERFA frame path (M·r_itrf, dM/dt·r_itrf, not the
    propagator's frame table: 1e-3 m apart), a_p = a − (−μr/r³) from the model, and every integral with scipy's
    cumulative trapezoid; 1e-6 relative (the two station paths differ by 1e-11)."""
    from scipy.integrate import cumulative_trapezoid

    from geosk_env.config import GeoSKConfig
    from geosk_env.dynamics.frames import FRAME_BIAS_GCRS_TO_EME2000, itrf_to_gcrs_matrix_and_rate
    from geosk_env.dynamics.propagator import Propagator
    from geosk_env.dynamics.timescales import Epoch

    cfg = GeoSKConfig(episode_days=1.0)
    nd = natural_drift(cfg, 1.0, step_s=3600.0)
    t = np.arange(25) * 3600.0
    np.testing.assert_array_equal(nd.t_s, t)
    ep = Epoch.from_utc_iso(str(cfg.epoch))
    m, dm = itrf_to_gcrs_matrix_and_rate(ep, t)
    b = FRAME_BIAS_GCRS_TO_EME2000
    lon = math.radians(cfg.station_lon_deg)
    r_itrf = cfg.station_radius_m * np.array([math.cos(lon), math.sin(lon), 0.0])
    r = np.einsum("ij,njk,k->ni", b, m, r_itrf)
    v = np.einsum("ij,njk,k->ni", b, dm, r_itrf)
    pole = np.einsum("ij,njk,k->ni", b, m, np.array([0.0, 0.0, 1.0]))[:, :2]
    assert nd.r_m == pytest.approx(cfg.station_radius_m, rel=1e-12)
    assert nd.v_mps == pytest.approx(np.mean(np.linalg.norm(v, axis=1)), rel=1e-9)
    assert nd.v_mps == pytest.approx(OMEGA_E * cfg.station_radius_m, rel=1e-4)
    np.testing.assert_allclose(nd.pole, pole - pole[0], rtol=0, atol=1e-10)
    prop = Propagator(cfg.epoch, (0.0, DAY + 1.0), cfg.force_model_resolved, cfg.spacecraft_model, cfg.integrator)
    rn = np.linalg.norm(r, axis=1, keepdims=True)
    a_p = prop.accelerations(t, r, v, cfg.spacecraft_model.mass_kg) + 3.986004415e14 * r / rn ** 3
    torque = np.cross(r, a_p)[:, :2] / rn
    s_hat = np.cross(np.cross(r, v), r)
    s_hat /= np.linalg.norm(s_hat, axis=1, keepdims=True)
    a_s = np.sum(a_p * s_hat, axis=1)
    a_r = np.sum(a_p * r / rn, axis=1)
    lam = np.arctan2(r[:, 1], r[:, 0])
    e_rate = np.column_stack([a_r * np.sin(lam) + 2 * a_s * np.cos(lam), -a_r * np.cos(lam) + 2 * a_s * np.sin(lam)])
    cum = cumulative_trapezoid(torque, t, axis=0, initial=0.0)
    np.testing.assert_allclose(nd.torque_over_r_mps, cum[-1], rtol=1e-6)
    np.testing.assert_allclose(nd.inc_eme2000, cum / nd.v_mps, rtol=1e-6, atol=1e-15)
    np.testing.assert_allclose(nd.along_mps, cumulative_trapezoid(a_s, t, initial=0.0), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(nd.ecc, cumulative_trapezoid(e_rate, t, axis=0, initial=0.0) / nd.v_mps, rtol=1e-6,
                               atol=1e-15)
    np.testing.assert_allclose(nd.inc_true, nd.inc_eme2000 - nd.pole, rtol=1e-15)
    assert abs(nd.along_mps[-1]) > 1e-4 and np.linalg.norm(nd.torque_over_r_mps) > 1e-3   # the terms are there
