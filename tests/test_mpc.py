"""Receding-horizon convex MPC (agents/policies/mpc.py): the conic program's constraints (thrust bound, slack on an
infeasible step), the window held on a noise-free closed loop, and clear errors for a bad configuration."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents.benchmark.episodes import evaluation_config, run_episode
from agents.benchmark.metrics import episode_metrics
from agents.policies.mpc import DV_RESIDUE_FRACTION, ConvexPlanner, MPCConfig, MPCPolicy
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


def test_per_axis_targets_and_the_lat022_entry():
    """lat_target_fraction sets the latitude target apart (0.26 × 0.1° − 0.004° = 0.022°: mpc-lat022, the released
    PPO's latitude); the longitude keeps target_fraction; each is checked as target_fraction is."""
    pol, _ = make_policy("mpc-lat022", evaluation_config(None, 1.0))
    assert pol.policy.lat_target_deg == pytest.approx(0.022, abs=1e-12)
    assert pol.policy.lon_target_deg == pytest.approx(0.046, abs=1e-12)
    one = MPCPolicy(dict(episode_days=1.0), dict(lon_target_fraction=0.3))
    assert one.lon_target_deg == pytest.approx(0.026) and one.lat_target_deg == pytest.approx(0.046)
    for bad in (dict(lat_target_fraction=1.5), dict(lon_target_fraction=-0.2), dict(lat_target_fraction="x")):
        with pytest.raises(ValueError, match=next(iter(bad))):
            MPCConfig(**bad)
    with pytest.raises(ValueError, match=r"leaves no error target: target fractions × window half-widths = 0.05°, 0.004°"):
        MPCPolicy(dict(episode_days=1.0), dict(lat_target_fraction=0.04))


def test_radial_window_adds_a_radial_target():
    """With a radial limit in the env window the plan also holds |ΔR| within target_fraction × that limit."""
    pol = MPCPolicy(dict(episode_days=1.0, window=dict(radial_halfwidth_m=20000.0)), REPO / "configs" / "mpc.yaml")
    assert pol.planner.nw == 3 and pol.planner.rad_max_m == pytest.approx(10000.0)
    n = pol.n_horizon
    rad = np.full(n, 15000.0)  # 1.5× the radial target everywhere: the plan must bring it down (slack otherwise)
    dv, info = pol.planner.solve(np.zeros(n), np.zeros(n), rad, 0.03)
    assert dv is not None and np.linalg.norm(dv, axis=1).sum() > 0.0


@pytest.mark.parametrize("name", ["mpc+nav", "mpc-lat022+nav", "oracle+nav"])
def test_nav_suffix_refused_where_it_has_no_meaning(name):
    from agents.benchmark.registry import baseline_names, nav_baseline

    assert name not in baseline_names()
    with pytest.raises(ValueError, match="takes no '\\+nav' suffix"):
        nav_baseline(name)


def _reference_plan(n, dt, lim_m, slack, lon, lat, dv_max):
    """The original sparse formulation, built here independently of ConvexPlanner: Δv in mm/s, positions in m,
    velocities in mm/s, Clarabel at its default tolerances (1e-8) and iterative refinement. Returns (dv (n, 3)
    [m/s], objective [mm/s]: Σ‖Δv_k‖ + ρ·Σ s, total slack [m])."""
    import clarabel
    import scipy.sparse as sp
    from agents.policies.relmotion import OMEGA_STATION, cw_matrices, discretize_zoh

    ad, bd = discretize_zoh(*cw_matrices(OMEGA_STATION), dt)
    sc = np.array([1.0] * 3 + [1e-3] * 3)
    ad, bv = ad * sc[None, :] / sc[:, None], bd / dt * 1e-3 / sc[:, None]
    # x = (Δv (3n), τ (n), δ (6n), s_lon (n), s_lat (n))
    iv, it, idd, isl = 0, 3 * n, 4 * n, 10 * n
    nx = 12 * n
    eye_n = sp.identity(n, format="csr")
    shift = sp.eye(n, k=-1, format="csr")
    dyn = sp.hstack([-sp.kron(eye_n, bv), sp.csr_matrix((6 * n, n)),
                     sp.kron(eye_n, sp.identity(6)) - sp.kron(shift, ad), sp.csr_matrix((6 * n, 2 * n))])
    tau = sp.hstack([sp.csr_matrix((n, it)), eye_n, sp.csr_matrix((n, nx - it - n))])
    win, rhs = [], []
    for a_i, (comp, f) in enumerate(((1, lon), (2, lat))):
        pick = sp.csr_matrix((np.ones(n), (np.arange(n), 6 * np.arange(n) + comp)), shape=(n, 6 * n))
        sl = sp.csr_matrix((np.ones(n), (np.arange(n), isl + a_i * n + np.arange(n))), shape=(n, nx))
        pos = sp.hstack([sp.csr_matrix((n, idd)), pick, sp.csr_matrix((n, nx - idd - 6 * n))])
        win += [pos - sl, -pos - sl]
        rhs += [lim_m - f, lim_m + f]
    sneg = sp.hstack([sp.csr_matrix((2 * n, isl)), -sp.identity(2 * n)])
    soc = []
    for k in range(n):
        rows = sp.csr_matrix(([-1.0, -1.0, -1.0, -1.0], ([0, 1, 2, 3], [it + k, 3 * k, 3 * k + 1, 3 * k + 2])),
                             shape=(4, nx))
        soc.append(rows)
    a = sp.vstack([dyn, tau] + win + [sneg] + soc).tocsc()
    b = np.concatenate([np.zeros(6 * n), np.full(n, dv_max / 1e-3)] + rhs + [np.zeros(2 * n), np.zeros(4 * n)])
    cones = [clarabel.ZeroConeT(6 * n), clarabel.NonnegativeConeT(n + 6 * n)] + [clarabel.SecondOrderConeT(4)] * n
    q = np.zeros(nx)
    q[it:it + n] = 1.0
    q[isl:] = slack
    st = clarabel.DefaultSettings()
    st.verbose = False
    sol = clarabel.DefaultSolver(sp.csc_matrix((nx, nx)), q, a, b, cones, st).solve()
    assert str(sol.status) == "Solved", sol.status
    x = np.asarray(sol.x)
    return (x[:3 * n].reshape(n, 3) * 1e-3,
            float(np.linalg.norm(x[:3 * n].reshape(n, 3), axis=1).sum() + slack * x[isl:].sum()), float(x[isl:].sum()))


def _test_problems(pol, rng):
    """(lon, lat) free errors [m]: random ones (sinusoidal latitude, drifting longitude) at 0.9–1.3×
    the target (the constraints bind, little or no slack) and 2–3× (slack-bound), and real free motions of the full
    force model from states inside the window (station state + RSW offsets: along-track within the target, radial
    ~200 m, radial velocity ~0.5 m/s (eccentricity ~2e-4), cross-track velocity ~1.5 m/s (inclination ~0.03°))."""
    from geosk_env.dynamics.station import rsw_basis

    n, lim = pol.planner.n, pol.planner.lon_max_m
    t = DT * np.arange(1, n + 1)
    out = []
    for amp in list(rng.uniform(0.9, 1.3, 16)) + list(rng.uniform(2.0, 3.0, 6)):
        lat = amp * lim * np.sin(2.0 * math.pi * t / 86164.0 + rng.uniform(0, 2 * math.pi))
        lon = rng.uniform(-0.5, 0.5) * lim + rng.uniform(-1.0, 1.0) * amp * lim * (t / t[-1]) ** 2
        out.append((lon, lat))
    for i in range(8):
        ts = 3.0 * 3600.0 * i
        st = pol.station_state(np.array([ts]))[0]
        basis = rsw_basis(st[None, :3], st[None, 3:])[0]
        dr = np.array([rng.normal(0.0, 200.0), rng.uniform(-0.8, 0.8) * lim, 0.0])
        dvel = np.array([rng.normal(0.0, 0.5), -1.5 * 7.292e-5 * dr[0] + rng.normal(0.0, 0.01), rng.normal(0.0, 1.5)])
        free = pol.free_errors(st + np.r_[basis.T @ dr, basis.T @ dvel], ts, 2000.0)
        out.append((free[:, 1], free[:, 2]))
    return out


def test_fast_settings_match_the_original_formulation():
    """The planner as configured (positions in km, velocities eliminated, no iterative refinement) against the
    original formulation (m, full state, Clarabel defaults, built above) on the same 30 problems (:func:`_test_problems`). Tolerances, with what was
    measured (new planner | the original code at its 1e-7 tolerance, against the same reference):
    * without slack (Σ s ≤ 1 m): objective within 1e-4 mm/s + 1e-6 relative (measured ≤ 1.9e-4 mm/s, i.e.
      1.9e-7 m/s | ≤ 3e-5 mm/s), every Δv_k within 5e-5 m/s (measured ≤ 1.2e-5 | ≤ 2.4e-5 m/s);
    * slack-bound (targets out of reach; objective up to 1.3e7 mm/s-equivalent): objective within 1e-5 relative
      (measured ≤ 5.1e-6 | ≤ 3.1e-5) and every Δv_k within 2e-3 m/s (measured ≤ 7.8e-4 | ≤ 1.4e-3 m/s: the
      slack-bound optimum is flat)."""
    cfg = evaluation_config(None, 2.0)
    pol = MPCPolicy(cfg, REPO / "configs" / "mpc.yaml")
    planner = pol.planner
    n, lim = planner.n, planner.lon_max_m
    assert planner.lat_max_m == lim and planner.pos_unit == 1e3 and planner.position_only
    assert not planner._settings.iterative_refinement_enable
    dv_max = pol.thrust_n / 2000.0 * DT
    worst = {False: [0.0, 0.0], True: [0.0, 0.0]}
    n_slack = n_residue = 0
    for lon, lat in _test_problems(pol, np.random.default_rng(7)):
        dv, info = planner.solve(lon, lat, None, dv_max)
        assert dv is not None and info["status"] == "Solved" and not info["retried"], info
        # the solver's objective: the plan's, plus the residue intervals it zeroed (at most n of 1e-5 full-thrust)
        assert 0.0 <= info["dv_residue_mps"] <= n * DV_RESIDUE_FRACTION * dv_max
        obj = ((np.linalg.norm(dv, axis=1).sum() + info["dv_residue_mps"]) / 1e-3
               + pol.cfg.slack_weight * info["slack_m"])
        dv_ref, obj_ref, slack_ref = _reference_plan(n, DT, lim, pol.cfg.slack_weight, lon, lat, dv_max)
        needs_slack = slack_ref > 1.0  # [m] summed over the horizon
        n_slack += needs_slack
        w = worst[needs_slack]
        w[0] = max(w[0], abs(obj - obj_ref) / (1e-5 * abs(obj_ref) if needs_slack else 1e-4 + 1e-6 * abs(obj_ref)))
        w[1] = max(w[1], float(np.abs(dv - dv_ref).max()) / (2e-3 if needs_slack else 5e-5))
        # coasting intervals are exactly 0, not the interior point's residue (which the reference keeps)
        nrm, nrm_ref = np.linalg.norm(dv, axis=1), np.linalg.norm(dv_ref, axis=1)
        assert np.all((nrm == 0.0) | (nrm >= DV_RESIDUE_FRACTION * dv_max)), nrm
        n_residue += int(np.sum((nrm_ref > 0.0) & (nrm_ref < DV_RESIDUE_FRACTION * dv_max)))
    assert n_residue > 0  # the reference solutions do hold residue intervals: the zeroing is exercised
    print(f"worst difference / tolerance (objective, Δv): no slack {worst[False]}, slack-bound ({n_slack}) {worst[True]}")
    assert 3 <= n_slack <= 20  # both kinds are tested
    assert max(worst[False] + worst[True]) <= 1.0, worst


def test_failed_fast_solve_is_retried_with_refinement():
    """A solve of the refinement-free solver that does not end Solved is repeated with Clarabel's default iterative
    refinement: the same plan as the fast solver's (when it works), no failure counted."""
    planner = _planner()
    t = DT * np.arange(1, planner.n + 1)
    lat = 30000.0 * 1.2 * np.sin(2.0 * math.pi * t / 86164.0)
    lon = np.linspace(0.0, 36000.0, planner.n)
    dv_fast, _ = planner.solve(lon, lat, None, 0.03)

    class Failing:
        def is_data_update_allowed(self):
            return True

        def update(self, b):
            pass

        def solve(self):
            return type("Sol", (), dict(status="NumericalError", x=[np.nan], iterations=7, solve_time=0.0))()

    planner.solver = Failing()
    dv, info = planner.solve(lon, lat, None, 0.03)
    assert info["retried"] and info["status"] == "Solved" and planner.retries == 1
    assert info["iterations"] > 7  # both solves counted
    assert np.abs(dv - dv_fast).max() <= 5e-5


def test_compiled_thrust_rotation_matches_the_numpy_one():
    """station_to_satellite_rsw_nb against absolute_state + rsw_basis (the numpy path it replaces), 1e-13 m/s."""
    from agents.policies.base import absolute_state
    from agents.policies.mpc import station_to_satellite_rsw_nb
    from geosk_env.dynamics.station import rsw_basis

    pol = MPCPolicy(dict(episode_days=1.0), REPO / "configs" / "mpc.yaml")
    rng = np.random.default_rng(3)
    for k in range(20):
        st = pol.station_state(np.array([1800.0 * k]))[0]
        rel = np.r_[rng.normal(0.0, 3.0e4, 3), rng.normal(0.0, 2.0, 3)]
        dv = rng.normal(0.0, 0.01, 3)
        x, basis_station = absolute_state(st, rel)
        ref = rsw_basis(x[:3], x[3:]) @ (basis_station.T @ dv)
        out = np.empty(3)
        station_to_satellite_rsw_nb(st, rel, dv, out)
        assert np.abs(out - ref).max() <= 1e-13 and np.abs(out - dv).max() > 0.0  # the frames do differ


def test_the_dataclass_defaults_are_the_shipped_yaml():
    """One source per default: MPCConfig() plans what configs/mpc.yaml says (a user's MPCPolicy(cfg) is the
    registry's mpc), and the yardstick variant differs only in its latitude target."""
    from geosk_env.resources import packaged_config

    assert MPCConfig() == MPCConfig.from_yaml(packaged_config("mpc.yaml"))
    lat = MPCConfig.from_yaml(packaged_config("mpc_lat022.yaml"))
    assert lat.lat_target_fraction is not None and lat == MPCConfig(lat_target_fraction=lat.lat_target_fraction)
