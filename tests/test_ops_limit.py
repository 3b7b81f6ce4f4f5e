"""The operations track's yardstick (geosk_env/ops/limit.py): the burn cost of fixed thrusters against HiGHS
(scipy's linprog) and the closed forms of the anti-nadir layout, and the physical limit flown with thrusters on the
synthetic drift of test_ideal_dv_spans (secular rates known exactly) against its closed form."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from geosk_env.dynamics.ideal_dv import physical_limit
from geosk_env.ops.limit import ops_physical_limit, thruster_burn_cost
from geosk_env.ops.thrusters import Thruster, ThrustersConfig, anti_nadir_four, check_controllable
from test_ideal_dv_spans import B, C_A, DAY, OMEGA_E, V, _config, _drift


# HiGHS satisfies the equality rows to its feasibility tolerance, 1e-7: an absolute cost tolerance of 1e-6 (the
# burns here are of order 1) covers it for any cant up to 80 deg (1/cos 80 deg = 5.8)
HIGHS_ABS = 1e-6


def _highs(units, t, n):
    d = np.array([u.unit for u in units])
    res = linprog(np.ones(len(units)), A_eq=d[:, 1:3].T, b_eq=[t, n], bounds=(0, None), method="highs")
    assert res.status == 0, res.message
    return res.fun


@settings(max_examples=150, deadline=None)
@given(cant=st.floats(5.0, 80.0), slew=st.floats(1.0, 60.0), t=st.floats(-1.0, 1.0), n=st.floats(-1.0, 1.0))
def test_burn_cost_of_the_anti_nadir_layout_is_the_linear_programme(cant, slew, t, n):
    units = anti_nadir_four(0.075, cant, slew)
    assert thruster_burn_cost(units)(0.0, t, n) == pytest.approx(_highs(units, t, n), rel=1e-7, abs=HIGHS_ABS)


@settings(max_examples=60, deadline=None)
@given(dirs=st.lists(st.tuples(st.floats(-1, 0), st.floats(-1, 1), st.floats(-1, 1)), min_size=3, max_size=6),
       t=st.floats(-1.0, 1.0), n=st.floats(-1.0, 1.0))
def test_burn_cost_of_any_controllable_layout_is_the_linear_programme(dirs, t, n):
    units = tuple(Thruster(f"t{i}", d, 0.05) for i, d in enumerate(dirs) if np.linalg.norm(d) > 0.05)
    try:
        check_controllable(units)
    except ValueError:
        return
    d = np.array([u.unit[1:3] for u in units])
    if min(np.max(d[:, 0]), -np.min(d[:, 0]), np.max(d[:, 1]), -np.min(d[:, 1])) < 1e-3:
        return  # nearly uncontrollable: costs of 1e3 and more, ill-conditioned for both solvers
    assert thruster_burn_cost(units)(0.0, t, n) == pytest.approx(_highs(units, t, n), rel=1e-6, abs=HIGHS_ABS)


def test_anti_nadir_cost_closed_forms():
    c, s = math.radians(45.0), math.radians(10.0)
    cost = thruster_burn_cost(anti_nadir_four(0.075, 45.0, 10.0))
    assert cost(0.0, 0.0, 1.0) == pytest.approx(1.0 / math.cos(c), rel=1e-12)  # the cant loss
    assert cost(0.0, 0.0, -1.0) == pytest.approx(1.0 / math.cos(c), rel=1e-12)
    cap = math.tan(c) * math.sin(s)  # along-track the N-S pair gives for free, per unit of N
    assert cost(0.0, 0.99 * cap, 1.0) == pytest.approx(1.0 / math.cos(c), rel=1e-12)
    assert cost(0.0, 2.0 * cap, 1.0) > 1.0 / math.cos(c) * 1.01
    assert cost(123.0, 0.0, 1.0) == cost(0.0, 0.0, 1.0)  # radial left free
    # without a cant, body-axis thrusters: the separated burns' cost |T| + |N|
    axes = (Thruster("n", (0, 0, 1), 0.1), Thruster("s", (0, 0, -1), 0.1), Thruster("e", (0, 1, 0), 0.1),
            Thruster("w", (0, -1, 0), 0.1))
    assert thruster_burn_cost(axes)(0.0, 0.3, -0.4) == pytest.approx(0.7, rel=1e-12)


def _thruster_config(days, cant=45.0, slew=10.0):
    cfg = _config(days=days)
    cfg.thrusters = ThrustersConfig(cant_deg=cant, slew_deg=slew)
    return cfg


def test_ops_limit_on_the_synthetic_drift_is_the_free_limit_over_cos_cant():
    """The E-W job (C_A) is within what the pair's slew gives for free, so every N-S term scales by exactly 1/cos c,
    the E-W fold costs nothing, and the arcs are those of the pair at 2F for burns 1/cos c larger."""
    days, c = 30.0, math.radians(45.0)
    assert 0.5 * C_A * DAY <= 0.5 * V * np.linalg.norm(B) * DAY * math.tan(c) * math.sin(math.radians(10.0))
    free = physical_limit(_config(days=days), days, 0.05, drift=_drift())
    ops = ops_physical_limit(_thruster_config(days), days, 0.05, drift=_drift())
    assert ops.ns_true_mps == pytest.approx(free.ns_true_mps / math.cos(c), rel=1e-12)
    assert ops.ew_combined_mps == pytest.approx(0.0, abs=1e-12)
    assert free.ew_combined_mps > 0.0
    # the arc: angle φ = ω·(burn/2)·m/(2F) with the burn 1/cos c larger: shorter than the free arc by 2 cos c
    assert ops.arc_angle_deg == pytest.approx(free.arc_angle_deg / (2 * math.cos(c)), rel=2e-3)
    assert ops.limit_mps > free.limit_mps / math.cos(c) * 0.99
    # no cant and no slew limit: a thruster per body axis gives the separated burns, E-W no longer folded free
    axes = _config(days=days)
    axes.thrusters = ThrustersConfig(layout="custom", units=[
        {"name": "n", "direction_rsw": [0, 0, 1], "thrust_n": 0.075},
        {"name": "s", "direction_rsw": [0, 0, -1], "thrust_n": 0.075},
        {"name": "e", "direction_rsw": [0, 1, 0], "thrust_n": 0.075},
        {"name": "w", "direction_rsw": [0, -1, 0], "thrust_n": 0.075}])
    sep = ops_physical_limit(axes, days, 0.05, drift=_drift())
    assert sep.ns_true_mps == pytest.approx(free.ns_true_mps, rel=1e-12)
    assert sep.ew_combined_mps == pytest.approx(C_A * days * DAY, rel=1e-9)  # |T| + |N|: the E-W paid in full


def test_ops_limit_charges_a_burn_no_shorter_than_the_minimum_on_time():
    """Firing rules: a minimum on-time longer than every day's arc makes each node burn pay the efficiency of an arc
    that long, sinc(ω·min_on/2), so on the synthetic drift (no e control) the limit is the impulsive ideal over it;
    one shorter than every arc costs nothing."""
    days = 30.0
    cfg = _thruster_config(days)
    free = ops_physical_limit(cfg, days, 0.05, drift=_drift())
    assert free.granularity_mps == 0.0 and free.ecc_control_mps == 0.0
    for min_on in (2.0 * free.arc_duration_s, 4 * 3600.0):
        cfg.firing = SimpleNamespace(min_on_s=min_on)
        p = ops_physical_limit(cfg, days, 0.05, drift=_drift())
        assert p.limit_mps == pytest.approx(p.ideal_true_mps / sinc_half(OMEGA_E * min_on), rel=1e-12)
        assert p.granularity_mps == pytest.approx(p.limit_mps - free.limit_mps, rel=1e-12) and p.granularity_mps > 0
        assert p.arc_loss_mps == free.arc_loss_mps  # the finite-arc term is the arcs' own
    cfg.firing = SimpleNamespace(min_on_s=0.5 * free.arc_duration_s)
    assert ops_physical_limit(cfg, days, 0.05, drift=_drift()).limit_mps == free.limit_mps
    with pytest.raises(ValueError, match="min_arc_s must be >= 0, got -1.0"):
        physical_limit(_config(days=days), days, 0.05, drift=_drift(), min_arc_s=-1.0)


def test_ops_limit_needs_thrusters():
    from geosk_env.config import GeoSKConfig

    with pytest.raises(ValueError, match="needs a scenario with thrusters"):
        ops_physical_limit(GeoSKConfig(), 3.0)


# ---------------------------------------------------------------------------------------------------------------
# the eclipse term
# ---------------------------------------------------------------------------------------------------------------
from geosk_env.dynamics.constants import R_EARTH_EGM96, R_SUN  # noqa: E402
from geosk_env.ops.limit import lit_arc_efficiency, shadow_half_width  # noqa: E402
from geosk_env.dynamics.ideal_dv import NaturalDrift, sinc_half  # noqa: E402


def _brute_efficiency(phi, offset, eta, n=2000001):
    """The φ of lit angles with the largest cos θ, on a fine grid (an independent reading of the definition); the
    grid's rounding of φ to whole cells (3.1e-6 rad) bounds its error by ~dθ/(2φ) < 1e-5."""
    th = np.linspace(-math.pi, math.pi, n)
    dth = th[1] - th[0]
    lit = np.abs((th - offset + math.pi) % (2 * math.pi) - math.pi) > eta
    c = np.sort(np.cos(th[lit]))[::-1]
    k = int(round(phi / dth))
    return float(np.sum(c[:k]) * dth / phi)


@pytest.mark.parametrize("phi, offset, eta", [(0.3, 0.0, 0.15), (0.3, 0.1, 0.15), (0.2, -0.05, 0.147),
                                              (0.25, 0.3, 0.15), (0.4, 0.5, 0.1)])
def test_lit_arc_efficiency_is_the_best_lit_placement(phi, offset, eta):
    assert lit_arc_efficiency(phi, offset, eta) == pytest.approx(_brute_efficiency(phi, offset, eta), abs=2e-5)


def test_lit_arc_efficiency_closed_forms():
    phi, eta = 0.3, 0.147
    # node on the anti-Sun line: two half-arcs just outside the shadow
    assert lit_arc_efficiency(phi, 0.0, eta) == pytest.approx(2 * (math.sin(eta + phi / 2) - math.sin(eta)) / phi,
                                                              rel=1e-12)
    assert lit_arc_efficiency(phi, eta + phi / 2 + 1e-9, eta) == sinc_half(phi)  # the shadow clear of the arc
    assert lit_arc_efficiency(phi, 0.5, 0.0) == sinc_half(phi)  # no eclipse
    effs = [lit_arc_efficiency(phi, x, eta) for x in np.linspace(0.0, eta + phi / 2, 50)]
    assert all(b >= a - 1e-12 for a, b in zip(effs, effs[1:]))  # the farther the shadow, the better


def test_shadow_half_width_at_geo():
    r, d = 42164170.0, 1.496e11
    r_u = R_EARTH_EGM96 - r * (R_SUN - R_EARTH_EGM96) / d
    assert r_u == pytest.approx(6.183e6, rel=1e-3)
    assert shadow_half_width(0.0, r, d) == pytest.approx(math.asin(r_u / r), rel=1e-12)  # equinox: 8.4 deg
    edge = math.acos(math.sqrt(1 - (r_u / r) ** 2))  # the season's edge in declination
    assert shadow_half_width(edge - 1e-4, r, d) > 0.0 and shadow_half_width(edge + 1e-4, r, d) == 0.0


def _drift_with_node(node_deg):
    """test_ideal_dv_spans' drift with its inclination rate turned so that burn 0 sits at right ascension node_deg."""
    base = _drift()
    nb = np.linalg.norm(B)
    L = math.radians(node_deg)
    b = nb * np.array([-math.sin(L), math.cos(L)])  # node = atan2(-b0, b1)
    t = base.t_s
    inc = np.outer(t, b) + (base.inc_true - np.outer(t, B))
    return NaturalDrift(t, inc + base.pole, base.pole, base.along_mps, base.torque_over_r_mps, base.ecc, base.v_mps,
                        base.r_m)


def test_ops_limit_moves_the_burns_out_of_the_shadow():
    """From the 2024 March equinox: burn 0 on the anti-Sun line (RA ~180 deg) pays the eclipse term; burns 90 deg
    away from it pay nothing more."""
    days = 10.0
    cfg = _thruster_config(days)
    cfg.eclipse_no_fire = object()
    cfg.station_radius_m = 42164170.0
    plain = _thruster_config(days)
    aligned = ops_physical_limit(cfg, days, 0.05, drift=_drift_with_node(180.0))
    aligned_free = ops_physical_limit(plain, days, 0.05, drift=_drift_with_node(180.0))
    across = ops_physical_limit(cfg, days, 0.05, drift=_drift_with_node(90.0))
    across_free = ops_physical_limit(plain, days, 0.05, drift=_drift_with_node(90.0))
    assert across.limit_mps == pytest.approx(across_free.limit_mps, rel=1e-12)
    loss = aligned.limit_mps / aligned_free.limit_mps - 1.0
    # an arc of ~12 deg around a node inside a shadow of ±8.4 deg: efficiency ~0.96, each of the two burns' half
    eta, phi = math.radians(8.4), math.radians(aligned_free.arc_angle_deg)
    expect = 0.5 * (sinc_half(phi) / (2 * (math.sin(eta + phi / 2) - math.sin(eta)) / phi) - 1.0)
    assert 0.5 * expect < loss < 1.5 * expect
