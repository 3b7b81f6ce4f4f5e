"""Target point method policy (agents/policies/tpm.py): configuration, the drift form of eq. (5), the policy interface, and
closed-loop station keeping in GeoSK-v0 (Ikenaga et al. 2017 scenario, Case 2, full force model, GPS noise, 5 days)."""
from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import geosk_env  # noqa: F401  (registers GeoSK-v0)
from agents.policies.tpm import TargetPointPolicy, TPMConfig
from agents.policies.target_point import stm_blocks, tpm_delta_v
from agents.policies.tpm import tpm_delta_v_drift

REPO = Path(__file__).resolve().parents[1]
CASES = {1: (1.0e10, 1.0e10, 0.8e10), 2: (5.0e10, 5.0e10, 4.0e10), 3: (6.0e10, 6.0e10, 5.0e10)}
ENV = dict(action_mode="pulse", action_frame="EME2000", terminate_on_exit=False)


def _case(c: int) -> str:
    return str(REPO / "configs" / f"tpm_case{c}.yaml")


@pytest.mark.parametrize("c", [1, 2, 3])
def test_case_configs_hold_tables_4_and_6(c):
    cfg = TPMConfig.from_yaml(_case(c))
    assert cfg.q_diag == CASES[c]
    assert cfg.r_diag == (1.0, 1.0, 2.0) and cfg.s_diag == (1.0, 1.0, 2.0)
    assert (cfg.dt_int1_days, cfg.dt_int2_days, cfg.dt1_days, cfg.dt2_days) == (0.15, 0.10, 0.15, 0.35)
    assert cfg.dv_min_mps == 1.0e-4 and cfg.deadband_m == 2000.0


def test_construction_errors(tmp_path):
    with pytest.raises(ValueError, match="pulse"):
        TargetPointPolicy(dict(action_frame="EME2000"))  # default action_mode throttle
    TargetPointPolicy(dict(action_mode="pulse", episode_days=1.0))  # action_frame RSW: the alternative reading
    with pytest.raises(ValueError, match="epoch_range_days"):
        TargetPointPolicy(dict(ENV, epoch_range_days=2.0))
    bad = tmp_path / "bad.yaml"
    bad.write_text(Path(_case(2)).read_text() + "q_diagonal: [1, 1, 1]\n")
    with pytest.raises(ValueError, match="q_diagonal"):
        TargetPointPolicy(ENV, str(bad))
    with pytest.raises(ValueError, match="deadband_check"):
        TPMConfig(deadband_check="sometimes")
    with pytest.raises(ValueError, match="dt2_days"):
        TPMConfig(dt1_days=0.4)


def test_drift_form_equals_eq5_for_a_natural_nominal():
    rng = np.random.default_rng(3)
    phis = [np.eye(6) + rng.normal(scale=0.3, size=(6, 6)) * np.r_[[1.0] * 3, [1e4] * 3] for _ in range(4)]
    p0, e0 = rng.normal(size=3) * 1e3, rng.normal(size=3) * 0.1
    Q, R, S = CASES[2], (1.0, 1.0, 2.0), (1.0, 1.0, 2.0)
    ref = tpm_delta_v(phis[0], phis[1], phis[2], phis[3], p0, e0, Q, R, S)
    d = []
    for phi in phis[:2]:
        a, b, _, _ = stm_blocks(phi)
        d.append(a @ p0 + b @ e0)
    got = tpm_delta_v_drift(phis[2][:3, 3:], phis[3][:3, 3:], d[0], d[1], Q, R, S)
    assert np.allclose(got, ref, rtol=1e-10, atol=1e-15)


def test_predict_shapes():
    pol = TargetPointPolicy(dict(ENV, episode_days=1.0), _case(2))
    obs = np.zeros(19, dtype=np.float32)
    obs[0] = 0.05  # 3.7 km radial: outside the dead-band, plans a burn at once
    a, st = pol.predict(obs)
    assert a.shape == (3,) and a.dtype == np.float32 and st.shape == (TargetPointPolicy.STATE_DIM,)
    assert 0.0 < np.linalg.norm(a) <= 1.0 + 1e-6
    batch = np.tile(obs, (4, 1))
    batch[2, 0] = 0.0  # inside the dead-band
    a, st = pol.predict(batch, episode_start=np.ones(4, bool))
    assert a.shape == (4, 3) and st.shape == (4, TargetPointPolicy.STATE_DIM)
    assert np.all(np.linalg.norm(a, axis=1) <= 1.0 + 1e-6)
    assert np.linalg.norm(a[0]) > 0.0 and np.allclose(a[0], a[1]) and np.allclose(a[0], a[3])
    with pytest.raises(ValueError):
        pol.predict(np.zeros(5))


def test_fix_reconstruction_matches_the_env_fix():
    env = gym.make("GeoSK-v0", episode_days=1.0, **ENV)
    pol = TargetPointPolicy(env.unwrapped.config, _case(2))
    obs, info = env.reset(seed=1)
    for k in range(4):
        fix = pol.fix_eme2000(np.asarray(obs, float), k * pol.dt_s)
        assert np.linalg.norm(fix[:3] - info["fix_eme2000"][:3]) < 0.05
        assert np.linalg.norm(fix[3:] - info["fix_eme2000"][3:]) < 1e-5
        obs, _, _, _, info = env.step(np.zeros(3, np.float32))


def test_case2_keeps_the_window_for_5_days():
    days = 5.0
    env = gym.make("GeoSK-v0", episode_days=days, **ENV)  # full force model, default GPS noise
    pol = TargetPointPolicy(env.unwrapped.config, _case(2))
    obs, info = env.reset(seed=0)
    pol.reset()
    lon, lat, start = [], [], True
    while True:
        a, _ = pol.predict(obs, episode_start=start)
        start = False
        obs, _, term, trunc, info = env.step(a)
        lon.append(info["lon_err_deg"])
        lat.append(info["lat_err_deg"])
        assert not info["outside_window"]
        if term or trunc:
            break
    assert trunc and not term
    dv_per_day = info["dv_total_mps"] / days
    burns = pol.burns()
    dur = np.array([b["duration_s"] for b in burns])
    t_plan = np.array([b["t_s"] for b in burns])
    print(f"\nTPM Case 2, {days} d: dV {info['dv_total_mps']:.3f} m/s ({dv_per_day:.3f} m/s/day), "
          f"max|lon| {np.max(np.abs(lon)):.4f} deg, max|lat| {np.max(np.abs(lat)):.4f} deg, {len(burns)} arcs "
          f"{dur.min():.0f}..{np.median(dur):.0f}..{dur.max():.0f} s, intervals {np.diff(t_plan).min():.0f}.."
          f"{np.diff(t_plan).max():.0f} s")
    assert np.max(np.abs(lon)) < 0.1 and np.max(np.abs(lat)) < 0.1
    assert np.isfinite(dv_per_day) and 0.0 < dv_per_day < 5.0
    assert len(burns) >= 5
    assert np.all(dur > 0.0) and np.all(dur < 0.15 * 86400.0)
    assert np.all(np.diff(t_plan) >= 0.10 * 86400.0 - 1e-6)  # never faster than Δt_int2
    # the pulses play the planned arcs out exactly (eq. 6 durations), the last one possibly cut by the episode end
    on_total = info["thrust_on_time_total_s"]
    assert dur[:-1].sum() - 1e-3 * len(dur) <= on_total <= dur.sum() + 1e-3 * len(dur)


def test_j2_stm_plans_the_same_dv_as_the_full_model_stm():
    """stm_force_model="j2" (default) vs the full model's STM: the same burns to 1e-4 relative over 2 days (measured
    over 30 days: 4e-6), because B of the two models differs by < 4e-5 relative over 0.35 d."""
    base = dict(ENV, episode_days=2.0)
    dv = {}
    for sfm in (None, "j2"):
        env = gym.make("GeoSK-v0", **base)
        cfg = TPMConfig.from_dict({**TPMConfig.from_yaml(_case(2)).to_dict(), "stm_force_model": sfm})
        pol = TargetPointPolicy(env.unwrapped.config, cfg)
        obs, _ = env.reset(seed=0)
        while True:
            a, _ = pol.predict(obs)
            obs, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
        dv[sfm] = info["dv_total_mps"]
        assert pol.stm_prop is pol.prop if sfm is None else pol.stm_prop is not pol.prop
    assert dv["j2"] > 0.0 and dv["j2"] == pytest.approx(dv[None], rel=1e-4)
