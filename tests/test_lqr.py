"""LQR reference policy (agents/policies/lqr.py): the CW/SS models, the discrete LQR, the policy interface, and closed-loop
station keeping in GeoSK-v0 on the Mandı & Salamcı scenario (Eutelsat 115 West B, 0.4 km along-track start)."""
from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg as sla

import geosk_env  # noqa: F401  (registers GeoSK-v0)
from agents.policies.lqr import LQRConfig, LQRPolicy, dlqr, finite_horizon_gains
from agents.policies.relmotion import OMEGA_STATION, cw_closed_form, cw_matrices, discretize_zoh, ss_c, ss_matrices

REPO = Path(__file__).resolve().parents[1]
SEED002 = str(REPO / "configs" / "eutelsat_115wb.yaml")
ZERO_NOISE = dict(radial_m=0.0, along_m=0.0, cross_m=0.0, radial_mps=0.0, along_mps=0.0, cross_mps=0.0)
DT = 1800.0


def test_cw_discretization_matches_closed_form_over_one_day():
    ad, bd = discretize_zoh(*cw_matrices(OMEGA_STATION), DT)
    x0 = np.array([120.0, 400.0, -35.0, 0.01, -0.02, 0.005])
    x = x0.copy()
    for k in range(1, 49):  # 48 × 1800 s = 1 day
        x = ad @ x
        ref = cw_closed_form(x0, OMEGA_STATION, k * DT)
        assert np.linalg.norm(x - ref) <= 1e-9 * np.linalg.norm(ref)
    # ZOH input matrix: a constant acceleration over one step equals the integral of the state transition
    a, b = cw_matrices(OMEGA_STATION)
    ts = np.linspace(0.0, DT, 2001)
    integrand = np.array([sla.expm(a * (DT - t)) @ b for t in ts])
    gam = np.trapezoid(integrand, ts, axis=0) if hasattr(np, "trapezoid") else np.trapz(integrand, ts, axis=0)
    assert np.allclose(bd, gam, rtol=1e-6, atol=1e-9)


def test_ss_reduces_to_cw_without_j2():
    assert ss_c(42165750.0, j2=0.0) == 1.0
    a_ss, b_ss = ss_matrices(OMEGA_STATION, ss_c(42165750.0, j2=0.0))
    a_cw, b_cw = cw_matrices(OMEGA_STATION)
    assert np.array_equal(a_ss, a_cw) and np.array_equal(b_ss, b_cw)
    # with EGM96 J2 at GEO: s = 1.5 J2 (R/r)^2 at i = 0
    c = ss_c(42165750.0)
    assert c == pytest.approx(math.sqrt(1.0 + 1.5 * 1.0826266835531513e-3 * (6378136.3 / 42165750.0) ** 2), rel=1e-12)
    p_cw = LQRPolicy(SEED002, {"model": "ss", "j2": 0.0})
    assert p_cw.c == 1.0 and np.array_equal(p_cw.ad, LQRPolicy(SEED002).ad)


@pytest.mark.parametrize("model", ["cw", "ss"])
def test_steady_state_gain_is_the_limit_of_the_recursion(model):
    pol = LQRPolicy(SEED002, {"model": model})
    ks, _ = finite_horizon_gains(pol.ad, pol.bd, pol.q, pol.r, 3000)
    k_dare, s_dare = dlqr(pol.ad, pol.bd, pol.q, pol.r)
    assert np.linalg.norm(ks[0] - k_dare) <= 1e-9 * np.linalg.norm(k_dare)
    # the DARE solution satisfies the recursion as a fixed point
    s_next = pol.q + pol.ad.T @ s_dare @ pol.ad - pol.ad.T @ s_dare @ pol.bd @ k_dare
    assert np.linalg.norm(s_next - s_dare) <= 1e-9 * np.linalg.norm(s_dare)
    assert np.array_equal(pol.k, k_dare)
    assert pol.closed_loop_spectral_radius() < 1.0
    # the observer loop too
    err = pol.obs_phi - pol.obs_gain @ pol.obs_h @ pol.obs_phi
    assert np.max(np.abs(np.linalg.eigvals(err))) < 1.0


def test_finite_horizon_policy_uses_time_varying_gains():
    pol = LQRPolicy(SEED002, {"horizon_steps": 10, "terminal_weight": 0.0})
    assert pol.k_seq.shape == (10, 3, 6)
    assert np.array_equal(pol.gain(9), np.zeros((3, 6)))  # S_N = 0: no feedback at the last step
    assert np.array_equal(pol.gain(10), pol.k) and not np.allclose(pol.gain(0), pol.gain(8))


def test_config_yaml_and_validation(tmp_path):
    assert LQRConfig.from_yaml(REPO / "configs" / "lqr_seed002.yaml") == LQRConfig()
    cfg = LQRConfig.from_yaml(REPO / "configs" / "lqr.yaml")
    assert cfg.reference == "natural" and not cfg.feedforward
    with pytest.raises(ValueError, match="reference"):
        LQRConfig(reference="moon")
    with pytest.raises(ValueError, match="unknown LQR config key"):
        LQRConfig.from_dict({"q_pos": 1.0})
    with pytest.raises(ValueError, match="model"):
        LQRConfig(model="pid")
    with pytest.raises(ValueError):
        LQRConfig(accel_sigma_mps2=-1.0)
    bad = tmp_path / "bad.yaml"
    bad.write_text("horizon: 3\n")
    with pytest.raises(ValueError, match="bad.yaml"):
        LQRConfig.from_yaml(bad)


def test_predict_shapes_saturation_and_errors():
    env = gym.make("GeoSK-v0", config=SEED002, episode_days=0.5)
    pol = LQRPolicy(env.unwrapped.config)
    obs, _ = env.reset(seed=1)
    a, state = pol.predict(obs)
    assert a.shape == (3,) and a.dtype == np.float32 and env.action_space.contains(a)
    big = np.tile(obs, (4, 1))
    big[1, 0:3] = [5.0, -3.0, 2.0]  # hundreds of km away: saturates
    big[2, 3:6] = [40.0, 0.0, 0.0]
    acts, st = pol.predict(big, episode_start=np.ones(4, bool))
    assert acts.shape == (4, 3) and st.shape == (4, LQRPolicy.STATE_DIM)
    nrm = np.linalg.norm(acts, axis=1)
    assert np.all(np.isfinite(acts)) and np.all(nrm <= 1.0 + 1e-6)
    assert nrm[1] == pytest.approx(1.0, abs=1e-6) and nrm[2] == pytest.approx(1.0, abs=1e-6)
    acts2, _ = pol.predict(big, state=st)  # functional use of the state
    assert acts2.shape == (4, 3)
    for bad in (np.zeros(18), np.zeros((2, 20)), np.zeros((1, 2, 19))):
        with pytest.raises(ValueError):
            pol.predict(bad)
    pol.reset()
    a_again, _ = pol.predict(obs)
    assert np.array_equal(a_again, a)  # reset forgets the filter
    env.close()


def _run(days: float, **overrides):
    env = gym.make("GeoSK-v0", config=SEED002, episode_days=days, terminate_on_exit=False, **overrides)
    pol = LQRPolicy(env.unwrapped.config)
    obs, info = env.reset(seed=0)
    pol.reset()
    d0 = float(np.linalg.norm(info["rsw_deviation_m"]))
    dist, outside = [], False
    while True:
        a, _ = pol.predict(obs)
        obs, _, term, trunc, info = env.step(a)
        dist.append(float(np.linalg.norm(info["rsw_deviation_m"])))
        outside |= bool(info["outside_window"])
        if term or trunc:
            break
    env.close()
    return d0, np.array(dist), outside, info


def test_seed002_two_body_noise_free_converges_to_metres():
    d0, dist, outside, info = _run(2.0, gps_noise=ZERO_NOISE, force_model="two-body")
    assert d0 == pytest.approx(400.0, abs=1e-6)
    assert not outside
    assert np.max(dist[48:]) < 5.0  # the whole second day within 5 m
    assert dist[-1] < 1.0
    assert info["dv_total_mps"] > 0.0


def test_seed002_full_model_with_gps_noise_stays_and_closes_in():
    d0, dist, outside, info = _run(2.0)
    assert not outside
    assert dist[-1] < d0


def test_rotating_frame_velocity_of_a_point_fixed_in_the_station_frame():
    """A point 40 km along-track at rest in the rotating frame moves at ω×Δr inertially (2.9 m/s): obs[3:6] holds
    that inertial difference, and the LQR must see zero rotating-frame velocity (v − ω×Δr)."""
    env = gym.make("GeoSK-v0", config=SEED002, episode_days=0.5)
    pol = LQRPolicy(env.unwrapped.config)
    w = pol.cfg.omega_rad_s
    obs = np.zeros((1, 19), dtype=float)
    d_s, d_r = 40_000.0, 1_000.0
    obs[0, 0] = d_r / pol.pos_scale_m
    obs[0, 1] = d_s / pol.pos_scale_m
    obs[0, 3:5] = [-w * d_s, w * d_r]  # ω Ŵ × (ΔR R̂ + ΔS Ŝ) = (−ωΔS, ωΔR, 0)
    x = pol.relative_state_rotating(obs, w)
    assert np.allclose(x[0, :3], [d_r, d_s, 0.0])
    assert np.allclose(x[0, 3:], 0.0, atol=1e-12)
    env.close()
