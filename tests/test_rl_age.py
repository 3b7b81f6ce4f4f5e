"""``obs.age_days``: the episode-age input of the RL pipeline (agents/rl/obs.py, item 5)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import geosk_env  # noqa: F401  (registers GeoSK-v0)
from agents.rl.act import ActConfig
from agents.rl.config import load_run_config
from agents.rl.obs import GeoSKObsVecEnv, ObsConfig, ObsPipeline
from agents.rl.policy import load_rl_policy
from geosk_env.config import GeoSKConfig

REPO = Path(__file__).resolve().parents[1]
STEPS_PER_DAY = 48  # the default 1 800-s control interval


@pytest.mark.parametrize("act", [ActConfig(), ActConfig(w_phase=8, w_smooth_days=1.0)])
def test_age_counts_days_capped_and_keeps_the_other_state(act):
    """min(t, c)/c with t from the step count: 0 at the first observation, 0.5 after half a day with c = 1, 1 from
    day 1 (1.5 days flown: the start's drift leaves the window by day 1.9); with w_smooth_days the flown command's
    state still rides beside it (every other input and the env actions are those of the pipeline without the age)."""
    cfg = GeoSKConfig()
    with_age = ObsPipeline(cfg, ObsConfig(ivec_sun=True, drift=True, age_days=1.0), act)
    without = ObsPipeline(cfg, ObsConfig(ivec_sun=True, drift=True), act)
    assert with_age.names[len(without.names) - (2 if act.w_smooth_days else 0) - 1:][:2] == ("drift", "episode_age")
    assert with_age.state_dim == without.state_dim + 1
    env = gym.make("GeoSK-v0", config=cfg)
    obs, _ = env.reset(seed=0)
    s1, s2 = with_age.initial_state(1), without.initial_state(1)
    i_age = with_age.names.index("episode_age")
    a = np.array([[0.02, 0.0, 0.03]], np.float32)  # a trickle: the window holds for the 1.5 days
    for k in range(3 * STEPS_PER_DAY // 2):
        x1, s1 = with_age.transform(obs[None], s1)
        x2, s2 = without.transform(obs[None], s2)
        assert x1[0, i_age] == pytest.approx(min(k / STEPS_PER_DAY, 1.0), abs=1e-6)
        np.testing.assert_array_equal(np.delete(x1, i_age, axis=1), x2)  # every other input is the same
        e1, s1 = with_age.to_env(a, obs[None], s1)
        e2, s2 = without.to_env(a, obs[None], s2)
        np.testing.assert_array_equal(e1, e2)
        obs, *_ = env.step(e1[0])


def test_age_restarts_with_each_episode_in_the_training_vecenv():
    """GeoSKObsVecEnv zeroes a finished env's state: its next episode's first input has age 0 again."""
    run = load_run_config(sets=["obs.age_days=1", "env.episode_days=0.25", "train.num_envs=2", "train.env_mix=null"],
                          smoke=True)
    from agents.rl.train import make_train_env
    venv = make_train_env(run, None)
    inner = venv
    while not isinstance(inner, GeoSKObsVecEnv):
        inner = inner.venv
    i_age = inner.pipeline.names.index("episode_age")
    inner.reset()
    ages = []
    for _ in range(14):  # 0.25 day = 12 steps per episode
        out, _, dones, _ = inner.step(np.zeros((2, 3), np.float32))
        ages.append((out[0, i_age], bool(dones[0])))
    steps = [round(a * STEPS_PER_DAY) for a, _ in ages]
    assert steps[:11] == list(range(1, 12))
    assert ages[11][1] and steps[11] == 0 and steps[12] == 1  # the episode ended at step 12; the next starts at 0


@pytest.mark.parametrize("value, message", [(-1.0, r"obs age_days must be .*got -1"), ("soon", r"obs age_days")])
def test_bad_age_days_names_the_value(value, message):
    with pytest.raises(ValueError, match=message):
        ObsConfig(age_days=value)


def test_smoke_train_and_evaluate_with_the_age_input(tmp_path):
    """train.py → evaluate.py with obs.age_days: the saved agent's input ends with episode_age and a year's
    evaluation flies it (capped at 1 after c days)."""
    res = subprocess.run([sys.executable, str(REPO / "train.py"), "--smoke", "--runs-dir", str(tmp_path), "--name",
                          "age", "--set", "obs.age_days=0.25", "--set", "obs.drift=true"],
                         cwd=REPO, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stdout + res.stderr
    pol = load_rl_policy(tmp_path / "age")
    assert pol.pipeline.names[-2:] == ("drift", "episode_age")
    ev = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", str(tmp_path / "age"), "--days", "0.5",
                         "--seeds", "0", "--no-traces", "--no-report", "--quiet", "--out", str(tmp_path / "ev")],
                        cwd=REPO, capture_output=True, text=True, timeout=240)
    assert ev.returncode == 0, ev.stdout + ev.stderr
    assert (tmp_path / "ev" / "metrics.json").is_file()
