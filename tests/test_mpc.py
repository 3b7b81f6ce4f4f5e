"""Receding-horizon convex MPC (agents/policies/mpc.py): the conic program's constraints (thrust bound, slack on an
infeasible step), the window held on a noise-free closed loop, and clear errors for a bad configuration."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark.episodes import evaluation_config, run_episode
from agents.benchmark.metrics import episode_metrics
from agents.policies.mpc import ConvexPlanner, MPCConfig, MPCPolicy
from agents.benchmark.registry import make_policy
from geosk_env.observe import OBS_DIM, OBS_FIX_DR, OBS_PROPELLANT

REPO = Path(__file__).resolve().parents[1]
DT = 1800.0
R0 = 42165750.0


def _planner(n=48, lim_m=30000.0, slack=10.0):
    return ConvexPlanner(n, DT, lim_m, lim_m, None, slack)


def test_thrust_bound_never_exceeded():
    """The free latitude error leaves the target fast: the plan must push hard, and no interval may exceed F/m·Δt."""
    n, lim = 48, 30000.0
    planner = _planner(n, lim)
    t = DT * np.arange(1, n + 1)
    dv_max = 0.075 / 4500.0 * DT  # Next-ETS: 0.030 m/s per interval
    rng = np.random.default_rng(1)
    for amp in (0.5, 1.0, 2.0, 5.0):  # up to an error 5× the target: the bound binds
        lat = amp * lim * np.sin(2.0 * math.pi * t / 86164.0 + rng.uniform(0, 2 * math.pi))
        lon = amp * lim * (t / t[-1]) * rng.choice([-1.0, 1.0])
        dv, info = planner.solve(lon, lat, None, dv_max)
        assert dv is not None, info
        assert np.all(np.isfinite(dv))
        assert np.max(np.linalg.norm(dv, axis=1)) <= dv_max * (1.0 + 1e-12)
    # the last case cannot be met with this bound: the bound is reached somewhere
    assert np.max(np.linalg.norm(dv, axis=1)) > 0.99 * dv_max


def test_constraints_hold_in_the_model_when_feasible():
    """Feasible case: the CW response of the plan keeps free + δ within the target (to the solver tolerance)."""
    n, lim = 48, 30000.0
    planner = _planner(n, lim)
    t = DT * np.arange(1, n + 1)
    lat = lim * (0.8 + 0.3 * t / t[-1]) * np.sin(2.0 * math.pi * t / 86164.0)  # 1.1× the target at the end
    lon = np.linspace(0.0, 1.2 * lim, n)
    dv, info = planner.solve(lon, lat, None, 0.03)
    assert info["slack_m"] < 1.0
    d = np.zeros(6)
    for k in range(n):  # replay the plan through the planner's scaled CW model (positions in pos_unit, Δv in mm/s)
        d = planner.ad @ d + planner.bv @ (dv[k] / 1e-3)
        pos = d[:3] * planner.pos_unit
        assert abs(lon[k] + pos[1]) <= lim + 1.0 and abs(lat[k] + pos[2]) <= lim + 1.0


def test_infeasible_step_uses_slack_and_returns_finite_thrust():
    """A start far outside the target (100× the target, out of reach of the thruster within the horizon)."""
    n, lim = 48, 3000.0
    planner = _planner(n, lim)
    far = np.full(n, 100.0 * lim)
    dv, info = planner.solve(far, -far, None, 0.03)
    assert dv is not None and np.all(np.isfinite(dv))
    assert info["slack_m"] > 1.0e3
    assert np.max(np.linalg.norm(dv, axis=1)) <= 0.03 * (1.0 + 1e-12)
    # the same through the policy: an observation 5 window half-widths off in longitude and latitude
    pol = MPCPolicy(dict(episode_days=1.0), REPO / "configs" / "mpc.yaml")
    obs = np.zeros(OBS_DIM)
    obs[OBS_FIX_DR] = (0.0, 5.0, 5.0)
    obs[OBS_PROPELLANT] = 0.0
    a, _ = pol.predict(obs)
    assert np.all(np.isfinite(a)) and np.linalg.norm(a) <= 1.0 + 1e-6
    assert pol.solver_failures == 0 and pol.plans[-1]["slack_m"] > 0.0


def test_solver_failure_falls_back(monkeypatch):
    pol = MPCPolicy(dict(episode_days=1.0), REPO / "configs" / "mpc.yaml")
    monkeypatch.setattr(pol.planner, "solve", lambda *a, **k: (None, {"status": "NumericalError"}))
    a, _ = pol.predict(np.zeros(OBS_DIM))
    assert np.all(a == 0.0) and pol.solver_failures == 1


def test_bad_config_raises_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="horizon_days"):
        MPCConfig(horizon_days=-1.0)
    with pytest.raises(ValueError, match="replan_hours"):
        MPCConfig(replan_hours=0.0)
    with pytest.raises(ValueError, match="solver_max_iter"):
        MPCConfig(solver_max_iter=2.5)
    with pytest.raises(ValueError, match="target_fraction"):
        MPCConfig(target_fraction=1.5)
    with pytest.raises(ValueError, match="planning_force_model"):
        MPCConfig(planning_force_model="nope")
    bad = tmp_path / "bad.yaml"
    bad.write_text("horizon_day: 1.0\n")
    with pytest.raises(ValueError, match="horizon_day"):
        MPCConfig.from_yaml(bad)
    with pytest.raises(ValueError, match="nav_margin_deg"):
        MPCPolicy(dict(episode_days=1.0), dict(nav_margin_deg=0.06))
    with pytest.raises(ValueError, match="action_mode"):
        MPCPolicy(dict(episode_days=1.0, action_mode="pulse"))
    with pytest.raises(ValueError, match="action_frame"):
        MPCPolicy(dict(episode_days=1.0, action_frame="EME2000"))
    with pytest.raises(ValueError, match="epoch_range_days"):
        MPCPolicy(dict(episode_days=1.0, epoch_range_days=3.0))


def test_window_target_held_noise_free():
    """Closed loop in GeoSK-v0, full model, no GPS noise, a ±0.01° window (target ±0.004°: 0.5 × 0.01° − 0.001°)
    so that the constraints bind within two days. Tolerance 2e-4° (150 m): the CW response and the plan held for
    3 h between plannings."""
    base = evaluation_config(None, 2.0, window=dict(lon_halfwidth_deg=0.01, lat_halfwidth_deg=0.01),
                             gps_noise=dict(radial_m=0, along_m=0, cross_m=0, radial_mps=0, along_mps=0, cross_mps=0),
                             injection="none")
    pol = MPCPolicy(base, dict(MPCConfig.from_yaml(REPO / "configs" / "mpc.yaml").to_dict(), nav_margin_deg=0.001))
    tr = run_episode(pol, base, 0)
    m = episode_metrics(tr)
    assert pol.solver_failures == 0
    assert m["max_abs_lon_err_deg"] <= 0.004 + 2e-4
    assert m["max_abs_lat_err_deg"] <= 0.004 + 2e-4
    assert m["dv_mps"] > 0.0  # the constraints were active: it had to thrust
    assert np.max(tr.thrust_on_time_s) <= DT


def test_registry_builds_mpc_behind_the_filter():
    pol, cfg = make_policy("mpc", evaluation_config(None, 1.0))
    assert cfg.action_mode == "throttle" and cfg.action_frame == "RSW"
    assert type(pol).__name__ == "NavFilteredPolicy" and isinstance(pol.policy, MPCPolicy)


def test_radial_window_adds_a_radial_target():
    """With a radial limit in the env window the plan also holds |ΔR| within target_fraction × that limit."""
    pol = MPCPolicy(dict(episode_days=1.0, window=dict(radial_halfwidth_m=20000.0)), REPO / "configs" / "mpc.yaml")
    assert pol.planner.nw == 3 and pol.planner.rad_max_m == pytest.approx(10000.0)
    n = pol.n_horizon
    rad = np.full(n, 15000.0)  # 1.5× the radial target everywhere: the plan must bring it down (slack otherwise)
    dv, info = pol.planner.solve(np.zeros(n), np.zeros(n), rad, 0.03)
    assert dv is not None and np.linalg.norm(dv, axis=1).sum() > 0.0


@pytest.mark.parametrize("name", ["mpc+nav", "oracle+nav"])
def test_nav_suffix_refused_where_it_has_no_meaning(name):
    from agents.benchmark.registry import baseline_names, nav_baseline

    assert name not in baseline_names()
    with pytest.raises(ValueError, match="takes no '\\+nav' suffix"):
        nav_baseline(name)
