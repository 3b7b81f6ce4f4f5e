"""The MPC and the navigation filter on the operations track: on/off firing rules (the relaxation's rounding),
the eclipses ahead as zero bounds, announced failures, sparse fixes and outages (the filter's gains after
coasting), the yardstick the reports use, the policies a thrusters scenario refuses, and the ops suites."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

from agents.benchmark.registry import resolve_policy, with_policy_env
from agents.benchmark.suites import held_out_from, load_suite
from agents.policies.nav import NavFilter
from agents.policies.relmotion import (
    OMEGA_STATION,
    bias_observer,
    cw_matrices,
    discretize_zoh,
)
from geosk_env.config import GeoSKConfig
from geosk_env.dynamics.constants import R_EARTH_EQUATORIAL_WGS84, R_SUN
from geosk_env.dynamics.forces import lighting_ratio_conical_nb
from geosk_env.dynamics.ideal_dv import sun_unit_eme2000
from geosk_env.dynamics.timescales import Epoch
from geosk_env.env import GeoSKEnv
from geosk_env.observe import VEL_SCALE_MPS as VEL
from geosk_env.ops.limit import ops_physical_limit, track_yardstick
from geosk_env.ops.preset import GEOSK_OPS_V0

DAY = 86400.0


def _fly(cfg: GeoSKConfig, name: str = "mpc", seed: int = 0):
    """(the resolved policy, the per-step info records) of one episode of ``cfg``."""
    r = resolve_policy(name, cfg)
    env = GeoSKEnv(r.env_config)
    obs, _ = env.reset(seed=seed)
    r.policy.reset()
    infos, actions = [], []
    for _ in range(env.engine.max_steps):
        a, _ = r.policy.predict(obs)
        obs, _, term, trunc, info = env.step(a)
        infos.append(info)
        actions.append(np.asarray(a))
        if term or trunc:
            break
    return r, infos, np.array(actions)


# -- the filter's gains after coasting ------------------------------------------------------------------------
def _observer():
    cfg = GeoSKConfig()
    ad, bd = discretize_zoh(*cw_matrices(OMEGA_STATION), cfg.control_interval_s)
    return bias_observer(ad, bd, cfg.gps_noise.sigmas(), 1e-7, 1e-9)


def test_a_fix_every_step_gets_the_steady_gain_and_every_nth_the_n_step_models():
    obs = _observer()
    g1 = obs.gains_after_coasting(1, 4)
    assert np.allclose(g1[0], obs.gain, rtol=1e-6, atol=1e-12)
    # the N-step model's steady state, built here from its definition (Φᴺ, Σ ΦⁱQΦⁱᵀ)
    n = 4
    phi_n = np.linalg.matrix_power(obs.phi, n)
    q_n = sum(np.linalg.matrix_power(obs.phi, i) @ obs.qn @ np.linalg.matrix_power(obs.phi, i).T for i in range(n))
    p = sla.solve_discrete_are(phi_n.T, obs.h.T, q_n + np.eye(9) * 1e-30, obs.rv)
    want = p @ obs.h.T @ np.linalg.inv(obs.h @ p @ obs.h.T + obs.rv)
    gains = obs.gains_after_coasting(n, 48)
    assert np.allclose(gains[n - 1], want, rtol=1e-6, atol=1e-12)
    # a fix after a longer gap weighs more: the position gain grows with the coasting (toward 1, the fix alone)
    pos = gains[:, 0, 0]
    assert np.all(np.diff(pos) > 0) and 1.0 > pos[-1] > 3.0 * pos[0]


def test_a_coasting_row_ignores_the_held_fix():
    cfg = GeoSKConfig(navigation={"fix_every": 3})
    f = NavFilter(cfg)
    rng = np.random.default_rng(1)
    obs = np.zeros((2, 19))
    obs[:, 0:6] = rng.normal(0.0, 0.01, (2, 6))
    state = np.zeros((2, 11))
    state[:, :6] = rng.normal(0.0, 10.0, (1, 6))  # the same estimate in both rows
    state[:, 6:9] = 1e-8
    state[:, 9] = 1.0
    state[:, 10] = 5.0
    obs_b = obs.copy()
    obs_b[1, 0:6] += 0.5  # another fix in row 1
    z_a, _ = f.update(obs, state, np.array([0, 0]))
    z_b, _ = f.update(obs_b, state, np.array([0, 0]))
    assert np.array_equal(z_a, z_b)
    z_c, _ = f.update(obs_b, state, np.array([3, 3]))  # a fix after 3 steps: its gain moves the estimate
    assert not np.allclose(z_c[1], z_b[1])
    # after more than a day without a fix the filter restarts at the new one, bias zero, keeping its step count
    z_d, st_d = f.update(obs_b, state, np.array([len(f.gains) + 1, 1]))
    y = np.concatenate([obs_b[0, 0:3] * f.pos_scale_m, obs_b[0, 3:6] * VEL])
    y[3] += OMEGA_STATION * y[1]
    y[4] -= OMEGA_STATION * y[0]
    assert np.allclose(z_d[0, :6], y, rtol=1e-12, atol=1e-9) and np.all(z_d[0, 6:] == 0.0)
    assert st_d[0, 10] == state[0, 10] + 1.0
    with pytest.raises(ValueError, match="coast must be"):
        f.update(obs, state, np.array([-1, 0]))


def test_the_filter_gets_the_day_mean_bias_from_the_first_outage_step_only():
    """Which bias the filter coasts on, step by step (a fix every 2nd step, an outage of 6 h): its own on a fresh fix
    and on a regular held step (fewer than fix_every steps since the fix), the day mean from the first step that
    is fix_every steps after the last fix; the day mean follows each fresh fix's bias by fix_every·Δt / 1 day."""
    from agents.policies.nav import BIAS_MEAN_TIME_S, NavFilteredPolicy
    from agents.policies.zero import ZeroPolicy

    cfg = GeoSKConfig(episode_days=1.0, navigation={"fix_every": 2, "outages": [[0.25, 0.5]]})
    pol = NavFilteredPolicy(ZeroPolicy(cfg), cfg)
    nf = pol.filter.STATE_DIM
    seen = []
    update = pol.filter.update

    def spy(obs, state, coast=None):
        z, new = update(obs, state, coast)
        seen.append((state[0, 6:9].copy(), z[0, 6:9].copy()))
        return z, new

    pol.filter.update = spy
    env = GeoSKEnv(cfg)
    obs, _ = env.reset(seed=0)
    state = pol.initial_state(1)
    kinds = set()
    w = 2 * cfg.control_interval_s / BIAS_MEAN_TIME_S
    for k in range(env.engine.max_steps):
        prev = state.copy()
        _, state = pol.predict(obs.reshape(1, -1), state=state)
        handed, z_bias = seen[-1]
        fresh = obs[-1] <= 0.0  # fix_age_days, the last observation entry
        since = prev[0, nf] + 1.0
        slow = prev[0, nf + 1:nf + 4]
        if not fresh and since >= 2:
            kinds.add("outage")
            assert np.array_equal(handed, slow), k
            assert np.array_equal(state[0, nf + 1:nf + 4], slow), k  # no fix: the day mean holds
        else:
            kinds.add("fresh" if fresh else "held")
            assert np.array_equal(handed, prev[0, 6:9]), k
            want = slow + w * (z_bias - slow) if fresh else slow
            assert np.allclose(state[0, nf + 1:nf + 4], want, rtol=0, atol=1e-20), k
        obs, *_ = env.step(np.zeros(3))
    assert kinds == {"fresh", "held", "outage"}


def test_an_outage_coasts_on_the_day_mean_bias_and_the_mpc_holds_the_window():
    """GeoSK-Ops-v0 with a fix every 2nd step and a 3-day outage: the filter coasts on its bias's day mean, so its
    along-track error grows by the unmodelled periodic forces only (~3 km a day, measured 8.5 km after 3 days); on
    the bias's latest value, which swings by ~5e-7 m/s² around each firing, it grew as 1.5·b·t² to 112 km and the
    MPC left the window (0.123°). The truth is the env's own deviation from the station point."""
    cfg = GeoSKConfig(episode_days=6.0, terminate_on_exit=False).with_overrides(
        **GEOSK_OPS_V0, navigation={"fix_every": 2, "outages": [[2.0, 5.0]]})
    r = resolve_policy("mpc", cfg)
    env = GeoSKEnv(r.env_config)
    obs, info = env.reset(seed=0)
    r.policy.reset()
    state, err_s, lon = None, [], []
    for k in range(env.engine.max_steps):
        a, state = r.policy.predict(obs, state=state)
        if k > 0:  # the estimate at this step's start against the truth the previous step ended at
            err_s.append(abs(np.asarray(state).reshape(-1)[1] - info["rsw_deviation_m"][1]))
        obs, _, _, _, info = env.step(a)
        lon.append(abs(info["lon_err_deg"]))
        assert not info["outside_window"], f"left the window at step {k}"
    steps_per_day = int(DAY / cfg.control_interval_s)
    in_outage = np.array(err_s[2 * steps_per_day - 1:5 * steps_per_day - 1])
    assert in_outage.max() < 15e3, in_outage.max()
    assert np.array(err_s[-steps_per_day:]).max() < 1e3  # fixes again: back to the fix's accuracy
    assert max(lon) < 0.06


# -- the MPC on the thrusters under the operations options ---------------------------------------------------
def test_the_mpc_commands_only_firings_the_rules_accept_and_holds_the_window():
    cfg = GeoSKConfig(episode_days=6.0, terminate_on_exit=False).with_overrides(
        thrusters={}, action_mode="pulse", firing={"min_on_s": 600.0, "min_off_s": 1800.0, "max_per_day": 4})
    r, infos, _ = _fly(cfg)
    assert r.env_config.action_mode == "pulse"
    refused = np.array([i["firing_refused"] for i in infos])
    on = np.array([i["thruster_on_time_s"] for i in infos])
    assert not refused.any(), "the MPC's rounding commanded a firing the env refused"
    assert on.sum() > 3600.0  # it fires
    # every firing it starts lasts at least min_on (a continuation of a whole-step firing may be shorter)
    dt = cfg.control_interval_s
    for j in range(on.shape[1]):
        for k in range(on.shape[0]):
            if on[k, j] > 0.0 and not (k > 0 and on[k - 1, j] >= dt - 1e-6):
                assert on[k, j] >= 600.0 - 1e-6
    assert max(abs(i["lon_err_deg"]) for i in infos) < 0.1
    assert not any(i["outside_window"] for i in infos)


def test_an_announced_failure_is_never_commanded_after_its_flag_and_the_window_holds():
    cfg = GeoSKConfig(episode_days=5.0, terminate_on_exit=False).with_overrides(
        thrusters={}, action_mode="pulse", failures={"thruster": "SE", "at_day": 1.0})
    _, infos, actions = _fly(cfg)
    ok = np.array([i["thruster_ok"] for i in infos])
    dead = int(np.argmin(ok[-1]))
    first_flag = int(np.argmin(ok[:, dead]))  # the step whose info first says it fails in the next
    assert first_flag > 0 and np.all(actions[first_flag + 1:, dead] == 0.0)
    assert not any(i["outside_window"] for i in infos)


def test_the_mpc_plans_no_firing_in_the_shadow_it_predicts():
    # the 2024 March equinox: a daily eclipse of ~70 min at GEO
    cfg = GeoSKConfig(episode_days=2.0).with_overrides(thrusters={}, action_mode="pulse",
                                                       eclipse_no_fire={"min_power_fraction": 0.5})
    mpc = resolve_policy("mpc", cfg).policy.policy
    dt = cfg.control_interval_s
    t0 = np.arange(48) * dt
    got = mpc.firing_window(t0)
    # the lit prefix of each interval on a 1 s grid of the station's path, the Sun from ERFA at every second
    epoch = Epoch.from_utc_iso(str(cfg.epoch))
    want = np.empty(48)
    for k, t in enumerate(t0):
        ts = t + np.arange(0.0, dt + 1.0, 1.0)
        r = mpc.station_state(ts)[:, :3]
        u, d = sun_unit_eme2000(epoch, ts)
        nu = np.array([lighting_ratio_conical_nb(r[i], u[i] * d[i], R_EARTH_EQUATORIAL_WGS84, R_SUN)
                       for i in range(ts.size)])
        dark = np.flatnonzero(nu <= 0.5)
        want[k] = 1.0 if dark.size == 0 else dark[0] / dt
    assert (want < 1.0).sum() >= 1 and (want == 0.0).sum() >= 1  # the day has an eclipse
    assert np.all(got <= want + 1e-9)  # never plans into the shadow ...
    assert np.all(want - got <= 31.0 / dt)  # ... and loses at most a grid step (30 s) of the lit time


# -- the yardstick, the refusals, the suites ------------------------------------------------------------------
def test_a_thrusters_scenario_is_scored_against_the_tracks_limit():
    cfg = GeoSKConfig(episode_days=30.0).with_overrides(thrusters={})
    rec = track_yardstick(cfg, 30.0)
    lim = ops_physical_limit(cfg, 30.0, 0.05)
    assert rec["physical_limit"]["track"] == "ops"
    assert rec["physical_limit"]["total_mps_per_year"] == pytest.approx(lim.limit_mps_per_year, rel=1e-12)
    assert "track" not in track_yardstick(GeoSKConfig(episode_days=30.0), 30.0)["physical_limit"]


def test_a_thrusters_scenario_refuses_vector_policies_and_a_mode_change_under_firing_rules():
    ops = GeoSKConfig(episode_days=1.0).with_overrides(**GEOSK_OPS_V0)
    with pytest.raises(ValueError, match=r"lqr commands a thrust vector .* 'lqr\+thrusters' flies it"):
        resolve_policy("lqr", ops)
    with pytest.raises(ValueError, match=r"fire on/off under firing rules, so its action_mode 'pulse' is the "
                                         r"scenario's; the policy asks for 'throttle'"):
        with_policy_env(ops, {"action_mode": "throttle"}, "mine")
    assert resolve_policy("mpc", ops).env_config.action_mode == "pulse"


def test_the_ops_test_suite_is_held_out_and_has_failures_and_model_uncertainty():
    test = load_suite("ops-test")
    assert held_out_from(test, [load_suite("ops-train"), load_suite("ops-validation")]) == []
    cfgs = [s.config for s in test.scenarios]
    assert len(cfgs) >= 6 and all(c.thrusters is not None and c.firing is not None for c in cfgs)
    assert sum(c.failures is not None for c in cfgs) >= 2
    wide = [c for c in cfgs if c.model_uncertainty is not None
            and c.model_uncertainty.thrust_scale[1] - c.model_uncertainty.thrust_scale[0] > 0.1 + 1e-12]
    assert len(wide) >= 2
    assert test.policies == ("mpc",)
    assert math.isclose(min(c.episode_days for c in cfgs), 365.0)
