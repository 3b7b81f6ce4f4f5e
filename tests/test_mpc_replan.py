"""The MPC (agents/policies/mpc.py) between plannings: what it flies after a failed re-plan (the rest of the previous
plan, then zero thrust), that the per-axis error targets are the planner's bounds, that a plan's thrust response is
the Clohessy–Wiltshire motion under a held acceleration, and the planning call's inputs.

The failure sequence replaces ``plan`` by a scripted one (known Δv, known failures) and the station→satellite thrust
rotation by the identity, so that the action of each step is Δv·m/(F·Δt) exactly. The thrust response is checked
against an independent integration of the CW equations (scipy, rtol 1e-11) to 1e-6 relative of the largest
deviation.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agents.policies import mpc as mpc_mod
from agents.policies.mpc import C_INIT, C_K, C_PLAN, C_SINCE, DV_UNIT, ConvexPlanner, MPCPolicy
from geosk_env.observe import OBS_DIM, OBS_PROPELLANT

DT = 1800.0
OMEGA = 7.2921159e-5
FAST = dict(horizon_days=0.25, replan_hours=1.0)   # N = 12 intervals, re-plan every 2, the state keeps 4


def _policy(**kw):
    return MPCPolicy(dict(episode_days=1.0), {**FAST, **kw})


def test_sizes_of_the_plan_and_of_the_state():
    pol = _policy()
    assert pol.n_horizon == 12 and pol.replan_steps == 2 and pol.n_keep == 4
    assert pol.STATE_DIM == C_PLAN + 12 and pol.initial_state(3).shape == (3, C_PLAN + 12)
    assert not pol.initial_state(2).any()
    # the re-plan interval rounds to whole intervals, at least 1, at most the horizon
    assert MPCPolicy(dict(episode_days=1.0), dict(horizon_days=0.25, replan_hours=0.2)).replan_steps == 1
    long = MPCPolicy(dict(episode_days=1.0), dict(horizon_days=0.125, replan_hours=5.0))
    assert long.n_horizon == 6 and long.replan_steps == 6 and long.n_keep == 6
    assert MPCPolicy(dict(episode_days=1.0), dict(horizon_days=0.01)).n_horizon == 1
    assert pol.span_end_s == (48 + 2 + 12) * DT + 3600.0
    assert _policy().__class__(dict(episode_days=1.0), FAST, max_episode_steps=10).span_end_s == (10 + 2 + 12) * DT + 3600.0


def test_after_a_failed_re_plan_it_flies_the_rest_of_the_plan_then_coasts(monkeypatch):
    pol = _policy()
    monkeypatch.setattr(mpc_mod, "station_to_satellite_rsw_nb", lambda xs, rel, dv, out: out.__setitem__(slice(None), dv))
    first = np.array([[1e-4 * (k + 1), -2e-4 * (k + 1), 3e-4] for k in range(12)])
    second = np.array([[0.0, 5e-4, -1e-4 * (k + 1)] for k in range(12)])
    script = [first, None, None, second]
    calls = []

    def plan(obs_row, t_s, mass_kg):
        calls.append((t_s, mass_kg))
        dv = script[len(calls) - 1]
        return {"t_s": t_s, "status": "Solved" if dv is not None else "NumericalError", "dv": dv}

    monkeypatch.setattr(pol, "plan", plan)
    obs = np.zeros((1, OBS_DIM))
    obs[0, OBS_PROPELLANT] = 10.0                    # 10 % of m0 used: m = 0.9 m0
    m = 0.9 * pol.mass0_kg
    to_action = m / (pol.thrust_n * DT)
    state = pol.initial_state(1)
    flown = []
    for _ in range(8):
        a, state = pol._act(obs, state)
        flown.append(a[0].copy())
    flown = np.array(flown)
    # plans at steps 0, 2, 4, 6 (every replan_steps), at t = k·Δt, with the observed mass
    assert [c[0] for c in calls] == [0.0, 2 * DT, 4 * DT, 6 * DT]
    assert all(c[1] == pytest.approx(m, rel=1e-15) for c in calls)
    np.testing.assert_allclose(flown[0:2], first[0:2] * to_action, rtol=1e-14)
    # the first failure: the plan's intervals 2, 3 (kept in the state as the fallback)
    np.testing.assert_allclose(flown[2:4], first[2:4] * to_action, rtol=1e-14)
    # the second failure: nothing left of the plan, zero thrust
    assert not flown[4:6].any()
    np.testing.assert_allclose(flown[6:8], second[0:2] * to_action, rtol=1e-14)
    assert pol.solver_failures == 2
    assert [p["row"] for p in pol.plans] == [0, 0, 0, 0] and "dv" not in pol.plans[0]
    np.testing.assert_array_equal(pol.plans[0]["dv_first"], first[:2])
    assert "dv_first" not in pol.plans[1]
    assert state[0, C_K] == 8.0 and state[0, C_SINCE] == 2.0 and state[0, C_INIT] == 1.0
    np.testing.assert_array_equal(state[0, C_PLAN:].reshape(4, 3), second[:4])


def test_a_failure_at_the_first_step_coasts_and_rows_are_independent(monkeypatch):
    pol = _policy()
    monkeypatch.setattr(mpc_mod, "station_to_satellite_rsw_nb", lambda xs, rel, dv, out: out.__setitem__(slice(None), dv))
    dv_ok = np.full((12, 3), 2e-4)
    monkeypatch.setattr(pol, "plan", lambda o, t, m: {"dv": None if o[OBS_PROPELLANT] == 1.0 else dv_ok})
    obs = np.zeros((2, OBS_DIM))
    obs[0, OBS_PROPELLANT] = 1.0                     # row 0's plan fails
    a, state = pol._act(obs, pol.initial_state(2))
    assert not a[0].any() and pol.solver_failures == 1
    m1 = pol.mass0_kg
    np.testing.assert_allclose(a[1], dv_ok[0] * m1 / (pol.thrust_n * DT), rtol=1e-14)
    # a large plan is clipped to the thruster's limit, direction kept
    monkeypatch.setattr(pol, "plan", lambda o, t, m: {"dv": np.tile([0.3, 0.4, 0.0], (12, 1))})
    a, _ = pol._act(np.zeros((1, OBS_DIM)), pol.initial_state(1))
    np.testing.assert_allclose(a[0], [0.6, 0.8, 0.0], rtol=1e-14)


@pytest.mark.parametrize("fr, want", [(dict(lon_target_fraction=0.3, lat_target_fraction=0.7), (0.026, 0.066)),
                                      (dict(target_fraction=0.4), (0.036, 0.036)),
                                      (dict(lat_target_fraction=0.2), (0.046, 0.016))])
def test_per_axis_targets_are_the_planner_bounds(fr, want):
    pol = _policy(**fr)
    r0 = pol.station_radius_m
    assert (pol.lon_target_deg, pol.lat_target_deg) == pytest.approx(want, abs=1e-12)
    assert pol.planner.lon_max_m == pytest.approx(r0 * math.radians(want[0]), rel=1e-14)
    assert pol.planner.lat_max_m == pytest.approx(r0 * math.radians(want[1]), rel=1e-14)
    assert pol.planner.axes == [(1, pol.planner.lon_max_m), (2, pol.planner.lat_max_m)]
    assert pol.planner.rad_max_m is None


def test_each_bound_acts_on_its_own_axis():
    """A constant free error between the two bounds: inside the looser axis it costs nothing, inside the tighter
    one it needs thrust (or slack)."""
    lon_max, lat_max = 20000.0, 5000.0
    p = ConvexPlanner(12, DT, lon_max, lat_max, None, 10.0)
    n, c = 12, np.full(12, 10000.0)
    z = np.zeros(n)
    dv, info = p.solve(c, z, None, 0.03)
    assert np.abs(dv).max() == 0.0 and info["slack_m"] < 1e-3
    dv, info = p.solve(z, c, None, 0.03)
    assert np.linalg.norm(dv, axis=1).sum() > 1e-3 or info["slack_m"] > 1.0
    # the free error's sign does not matter (the bound is two-sided)
    dv2, info2 = p.solve(z, -c, None, 0.03)
    np.testing.assert_allclose(dv2[:, 2], -dv[:, 2], atol=1e-5)
    # the radial bound, when there is one, is its own axis too
    pr = ConvexPlanner(12, DT, lon_max, lat_max, 3000.0, 10.0)
    assert pr.axes[2] == (0, 3000.0)
    dv, info = pr.solve(z, z, np.full(n, 2000.0), 0.03)
    assert np.abs(dv).max() == 0.0
    dv, info = pr.solve(z, z, np.full(n, 4000.0), 0.03)
    assert np.linalg.norm(dv, axis=1).sum() > 1e-4 or info["slack_m"] > 1.0


def _cw_response(dv, dt):
    """Positions (N, 3) [m] after each interval under the held acceleration Δv_k/Δt (CW, RSW = x, y, z)."""
    def rhs(_, s, u):
        x, y, z, xd, yd, zd = s
        return [xd, yd, zd, 3 * OMEGA ** 2 * x + 2 * OMEGA * yd + u[0], -2 * OMEGA * xd + u[1], -OMEGA ** 2 * z + u[2]]

    s, out = np.zeros(6), []
    for k in range(len(dv)):
        s = solve_ivp(rhs, (0.0, dt), s, args=(dv[k] / dt,), rtol=1e-11, atol=1e-9, method="DOP853").y[:, -1]
        out.append(s[:3])
    return np.array(out)


@pytest.mark.parametrize("position_only", [True, False])
def test_the_plan_holds_the_targets_in_the_cw_motion(position_only):
    n, lon_max, lat_max = 12, 8000.0, 6000.0
    p = ConvexPlanner(n, DT, lon_max, lat_max, None, 10.0, position_only=position_only)
    t = DT * np.arange(1, n + 1)
    lon = 1.3 * lon_max * t / t[-1]
    lat = 1.2 * lat_max * np.sin(2 * math.pi * t / 86164.0 + 0.4)
    dv, info = p.solve(lon, lat, None, 0.03)
    assert info["status"] in ("Solved", "AlmostSolved") and info["slack_m"] < 1.0
    pos = _cw_response(dv, DT)
    tol = 1e-6 * np.abs(pos).max() + 1.0
    assert np.all(np.abs(lon + pos[:, 1]) <= lon_max + tol) and np.all(np.abs(lat + pos[:, 2]) <= lat_max + tol)
    # the bound binds: minimum fuel stops at the edge, it does not overshoot into the target
    assert max(np.max(np.abs(lon + pos[:, 1])) / lon_max, np.max(np.abs(lat + pos[:, 2])) / lat_max) > 0.99
    assert info["dv_mps"] == pytest.approx(np.linalg.norm(dv, axis=1).sum(), rel=1e-12)
    assert np.max(np.linalg.norm(dv, axis=1)) <= 0.03 * (1 + 1e-12)


def test_planner_settings_and_scaling():
    p = ConvexPlanner(4, DT, 1000.0, 2000.0, None, 7.0, max_iter=33, tol=1e-6, refine_max_iter=3)
    st = p._settings
    assert st.max_iter == 33 and st.tol_gap_abs == st.tol_gap_rel == st.tol_feas == 1e-6
    assert st.iterative_refinement_enable and st.iterative_refinement_max_iter == 3 and not st.presolve_enable
    assert not st.verbose
    off = ConvexPlanner(4, DT, 1000.0, 2000.0, None, 7.0)._settings
    assert not off.iterative_refinement_enable and off.iterative_refinement_max_iter == 1
    # the cost: 1 per mm/s of ‖Δv‖ (τ), ρ per km of slack (positions in km)
    assert np.all(p.q[p.i_tau:p.i_tau + 4] == 1.0) and np.all(p.q[p.i_s:p.i_s + 8] == 7.0 * 1e3)
    assert np.all(p.q[:p.i_tau] == 0.0) and np.all(p.q[p.i_d:p.i_s] == 0.0)
    assert DV_UNIT == 1e-3 and p.pos_unit == 1e3
    p.set_rhs([np.full(4, 100.0), np.full(4, -300.0)], 0.02)
    np.testing.assert_allclose(p.b[p.r_tau:p.r_tau + 4], 20.0)          # 0.02 m/s in mm/s
    np.testing.assert_allclose(p.b[p.r_win:p.r_win + 8], np.tile([0.9, 1.1], 4))      # (1000 ∓ 100) m in km
    np.testing.assert_allclose(p.b[p.r_win + 8:p.r_win + 16], np.tile([2.3, 1.7], 4))
    assert p.nx == (4 + 3 + 2) * 4 and p.m == p.A.shape[0]


def test_plan_hands_the_free_errors_and_the_bound_to_the_planner(monkeypatch):
    pol = _policy()
    seen = {}

    def solve(lon, lat, rad, dv_max):
        seen.update(lon=lon, lat=lat, rad=rad, dv_max=dv_max)
        return np.zeros((pol.n_horizon, 3)), {"status": "Solved"}

    monkeypatch.setattr(pol.planner, "solve", solve)
    obs = np.zeros(OBS_DIM)
    obs[0:3] = (0.0, -0.3, 0.1)
    rec = pol.plan(obs, 4 * DT, 4000.0)
    assert rec["t_s"] == 4 * DT and rec["status"] == "Solved" and rec["dv"].shape == (12, 3)
    x, _ = pol.state_eme2000(obs, 4 * DT)
    free = pol.free_errors(x, 4 * DT, 4000.0)
    np.testing.assert_allclose(seen["lon"], free[:, 1], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(seen["lat"], free[:, 2], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(seen["rad"], free[:, 0], rtol=1e-9, atol=1e-6)
    assert seen["dv_max"] == pytest.approx(pol.thrust_n / 4000.0 * DT, rel=1e-15)
    # the free errors start near the observed deviation (0, −0.3, 0.1 window half-widths; CW drift over Δt: < 5 %) and are angles × r₀
    hw = pol.station_radius_m * math.radians(0.1)
    assert free[0, 1] == pytest.approx(-0.3 * hw, rel=0.05) and free[0, 2] == pytest.approx(0.1 * hw, rel=0.1)
    # past the propagated span: no plan
    late = pol.span_end_s - pol.n_horizon * DT + 1.0
    rec = pol.plan(obs, late, 4000.0)
    assert rec["status"] == "beyond_span" and rec["dv"] is None


def test_planning_force_model_setting():
    from geosk_env.dynamics.propagator import FORCE_MODEL_PRESETS, ForceModel

    c = mpc_mod.MPCConfig(planning_force_model={"degree": 2, "order": 0, "bodies": [], "srp": False})
    assert isinstance(c.planning_force_model, ForceModel) and c.planning_force_model.degree == 2
    assert mpc_mod.MPCConfig(planning_force_model="j2").planning_force_model == "j2"
    fm = FORCE_MODEL_PRESETS["two-body"]
    assert mpc_mod.MPCConfig(planning_force_model=fm).planning_force_model is fm
    assert mpc_mod.MPCConfig().planning_force_model is None
    with pytest.raises(ValueError, match=r"^unknown MPC planning_force_model preset 'nope'; valid: \['full', "):
        mpc_mod.MPCConfig(planning_force_model="nope")
    with pytest.raises(ValueError, match=r"^MPC planning_force_model must be null, a preset name or a mapping, got 3$"):
        mpc_mod.MPCConfig(planning_force_model=3)
    # the policy plans with it: the planning propagator's model
    pol = _policy(planning_force_model="two-body")
    assert pol.prop.force_model == FORCE_MODEL_PRESETS["two-body"]


class _FailingSolver:
    def __init__(self, exc=False):
        self.exc = exc

    def is_data_update_allowed(self):
        return True

    def update(self, b):
        pass

    def solve(self):
        if self.exc:
            raise RuntimeError("kkt")
        return type("Sol", (), dict(status="NumericalError", x=[np.nan], iterations=7, solve_time=0.0))()


def test_a_failed_solve_is_retried_once_with_the_default_refinement():
    p = ConvexPlanner(6, DT, 5000.0, 5000.0, None, 10.0)
    assert p._settings.max_iter == 100 and p._settings.tol_feas == 1e-7 and p.retries == 0
    lon = np.linspace(0.0, 7000.0, 6)
    dv0, _ = p.solve(lon, np.zeros(6), None, 0.03)
    p.solver = _FailingSolver()
    dv, info = p.solve(lon, np.zeros(6), None, 0.03)
    assert info["retried"] and info["status"] == "Solved" and p.retries == 1 and info["iterations"] > 7
    assert np.abs(dv - dv0).max() <= 5e-5
    careful = p._careful._settings if hasattr(p._careful, "_settings") else None
    assert careful is None or careful.max_iter == 100
    # both solves raise: no plan, the error named, nothing iterated
    p.solver = _FailingSolver(exc=True)
    p._careful = _FailingSolver(exc=True)
    dv, info = p.solve(lon, np.zeros(6), None, 0.03)
    assert dv is None and info == {"status": "exception: kkt", "iterations": 0, "retried": True}
    assert p.last_info is info and p.retries == 2
    # with refinement already on, a failure is not retried
    q = ConvexPlanner(6, DT, 5000.0, 5000.0, None, 10.0, refine_max_iter=5)
    q.solver = _FailingSolver()
    dv, info = q.solve(lon, np.zeros(6), None, 0.03)
    assert dv is None and not info["retried"] and q.retries == 0 and info["status"] == "NumericalError"


# -- the failure horizon (thrusters only) -------------------------------------------------------------------------
def _thruster_policy(**kw):
    return MPCPolicy(dict(episode_days=1.0, thrusters={}), {**FAST, "failure_horizon_days": 0.5, **kw})


def test_the_failure_horizon_is_for_thrusters_only_and_covered_by_the_span():
    assert _policy(failure_horizon_days=0.5).n_horizon_failed is None  # GeoSK-v0: the plans are unchanged
    assert _policy().span_end_s == (48 + 2 + 12) * DT + 3600.0
    pol = _thruster_policy()
    assert pol.n_horizon == 12 and pol.n_horizon_failed == 24
    assert pol.span_end_s == (48 + 2 + 24) * DT + 3600.0
    assert _thruster_policy(failure_horizon_days=None).n_horizon_failed is None  # null: horizon_days
    assert _thruster_policy(failure_horizon_days=0.1).n_horizon_failed is None   # not longer: never used
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="failure_horizon_days"):
            _thruster_policy(failure_horizon_days=bad)


def test_every_plan_after_a_failure_uses_the_failure_horizon_with_a_zero_bound(monkeypatch):
    pol = _thruster_policy()
    calls, bounds = [], []

    def fake_solver(n):
        def solve(lon, lat, rad, dv_max):
            assert lon.shape == (n,) and np.shape(dv_max)[-1] == 4  # the free errors of its own horizon
            calls.append(n)
            bounds.append(np.asarray(dv_max, dtype=float))
            return np.zeros((n, 4)), {"status": "Solved"}
        return solve

    monkeypatch.setattr(pol.planner, "solve", fake_solver(12))
    obs = np.zeros(OBS_DIM)
    rec = pol.plan(obs, 0.0, 4000.0, np.ones(4, dtype=bool))
    assert calls == [12] and "horizon_steps" not in rec and pol._planner_failed is None  # built on first use only
    pol._planner_failed = ConvexPlanner(24, *pol._planner_args, thruster_dirs=pol._thruster_dirs)
    monkeypatch.setattr(pol._planner_failed, "solve", fake_solver(24))
    rec = pol.plan(obs, 0.0, 4000.0, np.array([True, False, True, True]))
    assert calls[1:] == [24] and rec["horizon_steps"] == 24 and rec["dv"].shape == (24, 4)
    assert bounds[-1][1] == 0.0 and np.all(bounds[-1][[0, 2, 3]] > 0.0)
