"""GeoSK-v0 baselines on body-fixed thrusters (agents/policies/allocation.py, the ``+thrusters`` names): the
allocation against the yardstick's dual closed form, saturation, failed thrusters, the names, and a closed loop."""
from __future__ import annotations

import numpy as np
import pytest

from agents.benchmark.registry import resolve_policy
from agents.benchmark.suites import check_policy_names
from agents.policies.allocation import ThrusterAllocation
from agents.policies.nav import NavFilteredPolicy
from agents.policies.zero import ZeroPolicy
from geosk_env.config import GeoSKConfig
from geosk_env.env import GeoSKEnv
from geosk_env.ops.limit import thruster_burn_cost

CFG = GeoSKConfig(episode_days=3.0, thrusters={})


def _alloc(cfg=CFG):
    return ThrusterAllocation(ZeroPolicy(cfg.without_ops()), cfg)


@pytest.mark.parametrize("f_sw", [(0.0, 0.05), (0.0, -0.05), (0.004, 0.05), (-0.004, -0.03), (0.01, 0.0)])
def test_allocation_delivers_the_along_and_cross_track_force_at_the_least_propellant(f_sw):
    p = _alloc()
    u = p.allocate(np.array(f_sw), np.ones(4, dtype=bool))
    assert np.all((0.0 <= u) & (u <= 1.0))
    dirs = np.array([x.unit for x in p.units])
    got = (u * p.thrust) @ dirs
    assert np.allclose(got[1:], f_sw, atol=1e-9)
    # the least Σ u_i F_i is the dual closed form of the yardstick (an independent solution of the same programme)
    assert np.sum(u * p.thrust) == pytest.approx(thruster_burn_cost(p.units)(0.0, *f_sw), rel=1e-7, abs=1e-10)


def test_a_force_beyond_reach_becomes_the_closest_deliverable_one():
    p = _alloc()
    dirs = np.array([x.unit for x in p.units])
    f = np.array([0.02, 0.2])  # 0.2 N cross-track: more than two canted 75 mN thrusters give (0.106 N)
    u = p.allocate(f, np.ones(4, dtype=bool))
    err = np.abs((u * p.thrust) @ dirs - np.array([0.0, *f]))[1:].sum()
    rng = np.random.default_rng(0)  # no command does better (random ones, and the corners of the box)
    others = np.vstack([rng.random((20000, 4)), np.array(np.meshgrid(*[[0, 1]] * 4)).reshape(4, -1).T])
    errs = np.abs((others * p.thrust) @ dirs[:, 1:] - f).sum(axis=1)
    assert err <= errs.min() + 1e-9
    assert np.max(u) == pytest.approx(1.0)


def test_a_failed_thruster_is_never_commanded():
    cfg = GeoSKConfig(episode_days=3.0, thrusters={}, failures={"thruster": "NE", "at_day": 0.0})
    p = _alloc(cfg)
    obs = np.zeros(23)
    obs[19:] = [0.0, 1.0, 1.0, 1.0]  # NE announced failed
    working = obs[19:] > 0.5
    # a south push: the north pair without NE pushes south only with an east side effect (the diagonal pair NW + SE
    # moves along one line): NW alone, the cross-track part exact and the along-track error the least there is
    u = p.allocate(np.array([0.0, -0.05]), working)
    assert u[0] == 0.0 and u[1] > 0.0
    got = (u * p.thrust) @ np.array([x.unit for x in p.units])
    assert got[2] == pytest.approx(-0.05, abs=1e-9)
    act, _ = p.predict(obs)
    assert act.shape == (4,)


def test_thrusters_names_resolve_and_refuse_by_name():
    r = resolve_policy("lqr+thrusters", CFG)
    assert isinstance(r.policy, ThrusterAllocation) and r.env_config == CFG
    assert r.policy.inner.env_config.thrusters is None and r.policy.inner.env_config.action_mode == "throttle"
    with pytest.raises(ValueError, match="this scenario has none"):
        resolve_policy("mpc+thrusters", GeoSKConfig(episode_days=3.0))
    with pytest.raises(ValueError, match="takes a classical baseline"):
        resolve_policy("ppo+thrusters", CFG)
    # the target point method plans its arcs held in the fix's RSW frame here (EME2000 on GeoSK-v0), in pulse mode
    for name in ("tpm-case2+thrusters", "tpm-case2b+nav+thrusters"):
        inner = resolve_policy(name, CFG).policy.inner
        assert (inner.env_config.action_frame, inner.env_config.action_mode) == ("RSW", "pulse"), name
        assert inner.env_config.thrusters is None
    assert isinstance(resolve_policy("tpm-case2b+nav+thrusters", CFG).policy.inner, NavFilteredPolicy)
    # with sparse fixes its filter reads the fix's age (it coasts on a held fix) and the planner the 19 entries
    nav = CFG.with_overrides(navigation={"fix_every": 4, "outages": [[1.0, 1.5]]})
    alloc = resolve_policy("tpm-case2b+nav+thrusters", nav).policy
    assert alloc.inner_dim == 20 and alloc.inner._age_col == 0 and alloc.inner.policy.obs_dim == 19
    env = GeoSKEnv(nav)
    obs, _ = env.reset(seed=0)
    alloc.reset()
    for _ in range(6):  # fresh and held fixes
        a, _ = alloc.predict(obs)
        assert a.shape == (4,) and np.all((a >= 0) & (a <= 1))
        obs, *_ = env.step(a)
    assert resolve_policy("tpm-case2", GeoSKConfig(episode_days=3.0)).env_config.action_frame == "EME2000"
    # evaluate.py's name check before anything runs: a +thrusters name passes on its stem, a learned one is refused
    check_policy_names(["tpm-case2b+nav+thrusters", "mpc+thrusters"])
    with pytest.raises(ValueError, match=r"'\+thrusters' takes a classical baseline .*'ppo' is not one"):
        check_policy_names(["ppo+thrusters"])


@pytest.mark.slow
def test_mpc_on_thrusters_keeps_the_station_in_closed_loop():
    cfg = GeoSKConfig(episode_days=3.0, thrusters={}, terminate_on_exit=False)
    r = resolve_policy("mpc+thrusters", cfg)
    env = GeoSKEnv(r.env_config)
    obs, _ = env.reset(seed=0)
    r.policy.reset()
    worst = 0.0
    for _ in range(env.engine.max_steps):
        a, _ = r.policy.predict(obs)
        assert a.shape == (4,) and np.all((a >= 0) & (a <= 1))
        obs, _, _, _, info = env.step(a)
        worst = max(worst, abs(info["lon_err_deg"]), abs(info["lat_err_deg"]))
    assert worst < 0.1 and not info["outside_window"]


# ---------------------------------------------------------------------------------------------------------------
# the MPC planning each thruster's Δv
# ---------------------------------------------------------------------------------------------------------------
def _free_errors(n, lim):
    import math

    t = 1800.0 * np.arange(1, n + 1)
    lat = lim * (0.8 + 0.3 * t / t[-1]) * np.sin(2.0 * math.pi * t / 86164.0)  # 1.1× the target at the end
    lon = np.linspace(0.0, 1.2 * lim, n)
    return lon, lat


def test_thruster_planner_holds_the_window_in_its_model_with_nonnegative_thrusters():
    from agents.policies.mpc import ConvexPlanner

    n, lim = 48, 30000.0
    dirs = np.array([u.unit for u in CFG.thrusters.resolve(0.075)])
    p = ConvexPlanner(n, 1800.0, lim, lim, None, 10.0, thruster_dirs=dirs)
    lon, lat = _free_errors(n, lim)
    dv_max = np.full(4, 0.075 / 4500.0 * 1800.0)
    w, info = p.solve(lon, lat, None, dv_max)
    assert w.shape == (n, 4) and np.all(w >= 0.0) and np.all(w <= dv_max * (1 + 1e-12))
    assert info["slack_m"] < 1.0 and info["dv_mps"] == pytest.approx(np.sum(w))
    d = np.zeros(6)
    for k in range(n):  # the plan's Δv through the planner's CW model: the window held
        d = p.ad @ d + p.bv @ (dirs.T @ w[k] / 1e-3)
        pos = d[:3] * p.pos_unit
        assert abs(lon[k] + pos[1]) <= lim + 1.0 and abs(lat[k] + pos[2]) <= lim + 1.0


def test_thruster_planner_on_axis_thrusters_pays_between_the_l2_and_l1_of_the_free_plan():
    """Six thrusters along ±R, ±S, ±W: the same dynamics and windows as the free planner, the propellant the L1 norm
    of each Δv; so the thruster plan costs at least the free plan's Σ‖Δv‖₂ and at most that plan's Σ‖Δv‖₁."""
    from agents.policies.mpc import ConvexPlanner

    n, lim = 48, 30000.0
    axes = np.vstack([np.eye(3), -np.eye(3)])
    free = ConvexPlanner(n, 1800.0, lim, lim, None, 10.0)
    thr = ConvexPlanner(n, 1800.0, lim, lim, None, 10.0, thruster_dirs=axes)
    lon, lat = _free_errors(n, lim)
    dv, _ = free.solve(lon, lat, None, 0.03 / np.sqrt(3))  # a cube inside the free bound: the L1 plan fits it
    w, info = thr.solve(lon, lat, None, np.full(6, 0.03 / np.sqrt(3)))
    l2 = np.sum(np.linalg.norm(dv, axis=1))
    l1 = np.sum(np.abs(dv))
    assert l2 * (1 - 1e-4) <= np.sum(w) <= l1 * (1 + 1e-4)


def test_mpc_names_on_a_thrusters_scenario_plan_the_thrusters():
    from agents.policies.mpc import MPCPolicy

    r = resolve_policy("mpc", GeoSKConfig(episode_days=2.0, thrusters={}))
    mpc = r.policy.policy  # behind the navigation filter
    assert isinstance(mpc, MPCPolicy) and mpc.nu == 4
    env = GeoSKEnv(r.env_config)
    obs, _ = env.reset(seed=0)
    r.policy.reset()
    a, _ = r.policy.predict(obs)
    assert a.shape == (4,) and np.all((a >= 0) & (a <= 1))
