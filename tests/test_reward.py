"""The reward's terms (``info["reward_terms"]``, geosk_env/reward.py): they add up to the step's reward and each
is the documented formula, in the single and the batched env.

Every weight differs from every other (and from 1) so that a swapped weight or slot changes a term.
"""
from __future__ import annotations

import numpy as np
import pytest

from geosk_env.env import GeoSKEnv
from geosk_env.reward import (RP_SIZE, TERM_NAMES, RewardConfig, pack_reward_params, reward_terms_reference)
from geosk_env.vector import GeoSKVectorEnv

DT = 1800.0
WEIGHTS = dict(alive=1.3, dv_weight=2.5, deviation_weight=0.7, outside_weight=3.1, exit_penalty=11.0,
               deviation_free=0.25, lon_factor=1.9, band=0.45, band_weight=1.7)
# 90 km along-track (~0.122°): outside the ±0.1° window at once, so the outside and exit terms fire too
FAR = dict(injection="offset", injection_offset=(0.0, 9e4, 0.0, 0.0, 0.0, 0.0))
NEAR = dict(injection="offset", injection_offset=(0.0, 5e4, 0.0, 0.0, 0.0, 0.0))
ACTIONS = ([0.3, 0.2, -0.5], [0.0, 0.0, 0.0], [-1.0, 0.4, 0.0], [0.0, 0.05, 0.0])


def _expected(env, info, terminated):
    cfg, w, sc = env.config.reward, env.config.window, env.config.spacecraft_model
    dv_max = sc.thrust_n / sc.mass_kg * env.config.control_interval_s
    exited = bool(terminated) and not bool(info["propellant_exhausted"])
    return reward_terms_reference(cfg, info["lon_err_deg"], info["lat_err_deg"], w.lon_halfwidth_deg,
                                  w.lat_halfwidth_deg, info["dv_mps"], dv_max, info["outside_window"], exited)


def _check(terms, reward, expected):
    assert tuple(terms) == TERM_NAMES
    total = sum(terms.values())
    assert total == pytest.approx(reward, rel=1e-12, abs=1e-15)
    for name in TERM_NAMES:
        assert terms[name] == pytest.approx(float(expected[name]), rel=1e-12, abs=1e-15), name


@pytest.mark.parametrize("start, terminate", [(NEAR, True), (FAR, False), (FAR, True)])
def test_terms_sum_to_the_reward_and_are_the_documented_formula(start, terminate):
    env = GeoSKEnv(reward=WEIGHTS, terminate_on_exit=terminate, episode_days=1.0, **start)
    env.reset(seed=0)
    seen = {n: False for n in TERM_NAMES}
    for a in ACTIONS:
        _, reward, term, trunc, info = env.step(np.array(a, np.float32))
        _check(info["reward_terms"], reward, _expected(env, info, term))
        for n, v in info["reward_terms"].items():
            seen[n] |= v != 0.0
        if term or trunc:
            break
    assert seen["alive"] and seen["dv"] and seen["deviation"] and seen["band"]
    if start is FAR:
        assert seen["outside"] and seen["exit"] == terminate


def test_vector_env_reports_the_terms_of_each_row():
    n = 3
    venv = GeoSKVectorEnv(num_envs=n, parallel=False, reward=WEIGHTS, episode_days=1.0, terminate_on_exit=False,
                          **NEAR)
    single = GeoSKEnv(reward=WEIGHTS, episode_days=1.0, terminate_on_exit=False, **NEAR)
    venv.reset(seed=7)
    rng = np.random.default_rng(0)
    for _ in range(3):
        a = rng.uniform(-1, 1, (n, 3))
        _, rew, term, _, info = venv.step(a)
        terms = info["reward_terms"]
        for i in range(n):
            assert terms["_" + TERM_NAMES[0]][i] and info["_reward_terms"][i]
            row = {k: terms[k][i] for k in TERM_NAMES}
            row_info = {k: (v[i] if not isinstance(v, dict) else None) for k, v in info.items()}
            _check(row, rew[i], _expected(single, row_info, term[i]))


def test_packing_puts_each_weight_in_its_own_slot():
    """Changing one weight changes exactly one slot (no two weights share or swap a slot)."""
    base = pack_reward_params(RewardConfig(**WEIGHTS), 0.03)
    assert base.shape == (RP_SIZE,)
    changed = set()
    for k in WEIGHTS:
        v = WEIGHTS[k] * 0.5
        diff = np.flatnonzero(pack_reward_params(RewardConfig(**dict(WEIGHTS, **{k: v})), 0.03) != base)
        assert len(diff) == 1, k
        changed.add(int(diff[0]))
    diff = np.flatnonzero(pack_reward_params(RewardConfig(**WEIGHTS), 0.06) != base)
    assert len(diff) == 1
    changed.add(int(diff[0]))
    assert changed == set(range(RP_SIZE))


def test_band_costs_each_axis_beyond_it():
    """The band term: 0 inside β of the half-width, −w_band for each axis beyond it (longitude and latitude
    counted apart), and the default (band 1, weight 0) adds nothing."""
    from geosk_env.reward import N_TERMS, T_BAND, reward_nb
    cfg = RewardConfig(**WEIGHTS)
    rp = pack_reward_params(cfg, 0.03)
    terms = np.zeros(N_TERMS)
    for lon_n, lat_n, n in [(0.44, -0.44, 0), (0.46, 0.0, 1), (0.0, -0.46, 1), (-0.9, 0.5, 2), (1.2, 0.0, 1)]:
        r = reward_nb(rp, lon_n, lat_n, 0.0, float(abs(lon_n) > 1), 0.0, terms)
        assert terms[T_BAND] == -1.7 * n, (lon_n, lat_n)
        assert r == pytest.approx(terms.sum(), rel=1e-14)
    default = pack_reward_params(RewardConfig(), 0.03)
    reward_nb(default, 0.99, 0.99, 0.0, 0.0, 0.0, terms)
    assert terms[T_BAND] == 0.0
    for bad in (0.0, 1.01, float("nan")):
        with pytest.raises(ValueError, match="band"):
            RewardConfig(band=bad)
