"""``train.smooth_arcs`` / ``smooth_s`` with SAC: the CAPS loss on the replay pairs (agents/rl/smooth_sac.py)."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import Logger

from agents.rl.config import load_run_config
from agents.rl.smooth_sac import SmoothSAC

REPO = Path(__file__).resolve().parents[1]


class _Walk(gym.Env):
    """4 inputs that random-walk (entry 3 counts the episode's steps: an 'age'), 3 actions; 20-step episodes."""
    observation_space = spaces.Box(-100.0, 100.0, (4,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._x = self.np_random.normal(size=4).astype(np.float32)
        self._x[3] = 0.0
        return self._x.copy(), {}

    def step(self, action):
        self._x[:3] += self.np_random.normal(scale=0.5, size=3).astype(np.float32)
        self._x[3] += 1.0
        return self._x.copy(), 0.0, False, bool(self._x[3] >= 20), {}


def _model(**kw) -> SmoothSAC:
    venv = make_vec_env(_Walk, n_envs=2, seed=0)
    model = SmoothSAC("MlpPolicy", venv, learning_starts=200, batch_size=64, seed=0, learning_rate=1e-3,
                      policy_kwargs={"net_arch": [32, 32]}, **kw)
    model.set_logger(Logger(None, []))
    model.learn(200)  # fills the buffer (no update before learning_starts)
    return model


def test_bad_settings_name_the_value():
    m = _model()
    for w in ({}, {0: 0.0}, {0: 1.0, 2: -1.0}):
        with pytest.raises(ValueError, match=r"weights must be a non-empty \{component: weight > 0\}, got"):
            m.set_smoothness(w)
    with pytest.raises(ValueError, match=r"components \[3\] outside the action's 3 entries"):
        m.set_smoothness({3: 1.0})
    with pytest.raises(ValueError, match=r"skip_age must be \(index < 4, threshold > 0\), got \(7, 1.0\)"):
        m.set_smoothness({0: 1.0}, skip_age=(7, 1.0))


def test_every_replay_pair_is_one_step_of_one_episode():
    """The premise of the loss: s' of every stored pair is the step after s (the age entry advances by exactly 1),
    the episode's last step included (SB3 stores the terminal observation, not the reset one)."""
    m = _model()
    buf = m.replay_buffer
    n = buf.buffer_size if buf.full else buf.pos
    obs, nxt = buf.observations[:n].reshape(-1, 4), buf.next_observations[:n].reshape(-1, 4)
    assert np.all(nxt[:, 3] - obs[:, 3] == 1.0)
    assert np.any(nxt[:, 3] == 20.0)  # the terminal step is among them


def test_the_steps_smooth_the_named_components_and_leave_the_critic_alone():
    m = _model()
    m.set_smoothness({0: 1e3, 2: 1e3}, {"arc": (0, 2)})
    th.manual_seed(0)
    before, other = m.pair_rms((0, 2)), m.pair_rms((1,))
    critic = [p.detach().clone() for p in m.critic.parameters()]
    for _ in range(10):
        m.smooth_steps(5, 64)
    after = m.pair_rms((0, 2))
    assert before > 0.0 and after < 0.5 * before, (before, after)
    assert m.pair_rms((1,)) > 0.3 * other  # S is not the loss's (the hidden layers are shared, so it falls a bit)
    assert all(th.equal(p, q) for p, q in zip(critic, m.critic.parameters()))


def test_skip_age_leaves_out_the_young_pairs():
    m = _model()
    m.set_smoothness({0: 1.0}, skip_age=(3, 5.0))
    a, _ = m._pairs(512)
    raw = m.replay_buffer.sample(512, env=None).observations.numpy()
    assert len(a) < 512 and 0 < (raw[:, 3] >= 5.0).sum()
    vn = m.get_vec_normalize_env()
    assert vn is None  # here no VecNormalize: the batch is the raw observations of the kept pairs
    assert float(a[:, 3].min()) >= 5.0


def test_train_runs_the_sac_update_and_the_smoothness_step():
    m = _model()
    m.set_smoothness({0: 10.0}, {"r": (0,)})
    actor = [p.detach().clone() for p in m.actor.parameters()]
    m.train(gradient_steps=2, batch_size=64)
    assert any(not th.equal(p, q) for p, q in zip(actor, m.actor.parameters()))
    assert "smooth/r_step_rms" in m.logger.name_to_value
    assert np.isfinite(m.logger.name_to_value["smooth/r_step_rms"])


def test_the_settings_are_not_saved_and_a_saved_model_loads_as_sac(tmp_path):
    m = _model()
    m.set_smoothness({0: 1.0})
    m.save(tmp_path / "m.zip")
    plain = SAC.load(tmp_path / "m.zip")
    assert type(plain) is SAC
    again = SmoothSAC.load(tmp_path / "m.zip")
    assert again._smooth_components == ()  # from the config, at each load (agents/rl/train.py)


@pytest.mark.parametrize("sets, message", [
    (["act.w_phase=8", "obs.ivec_sun=true", "train.smooth_arcs=5", "train.smooth_after_days=1", "obs.age_days=0"],
     r"smooth_after_days 1 with SAC reads the episode_age input: it needs obs.age_days >= 1 \(got 0\)"),
    (["act.w_phase=8", "obs.ivec_sun=true", "train.smooth_arcs=5", "train.smooth_after_days=2", "obs.age_days=1"],
     r"needs obs.age_days >= 2 \(got 1\)"),
    (["act.w_phase=0", "train.smooth_arcs=5"], r"smooth_arcs 5 smooths the arc commands: it needs act.w_phase > 0"),
])
def test_sac_config_errors_name_the_value(sets, message):
    with pytest.raises(ValueError, match=message):
        load_run_config("sac.yaml", sets=sets)


def test_smoke_train_resume_and_evaluate(tmp_path):
    """train.py --config sac.yaml with the smoothness: progress.csv logs it, --resume continues it (the resumed
    model is a SmoothSAC again), and evaluate.py flies the saved agent as a plain SAC."""
    sets = ["act.w_phase=8", "obs.ivec_sun=true", "obs.age_days=1", "train.smooth_arcs=10", "train.smooth_s=3",
            "train.smooth_after_days=0.1", "algo.learning_starts=300", "train.checkpoint_freq=600",
            "train.total_timesteps=700"]
    base = [sys.executable, str(REPO / "train.py"), "--smoke", "--config", "sac.yaml", "--runs-dir", str(tmp_path)]
    cmd = base + ["--name", "ss"] + [x for s in sets for x in ("--set", s)]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = list(csv.DictReader((tmp_path / "ss" / "progress.csv").open()))
    for key in ("smooth/arc_step_rms", "smooth/s_step_rms"):
        vals = [float(r[key]) for r in rows if r.get(key)]
        assert vals and all(np.isfinite(vals)) and all(v >= 0 for v in vals), key
    res = subprocess.run([sys.executable, str(REPO / "train.py"), "--resume", str(tmp_path / "ss"),
                          "--set", "train.total_timesteps=1000"], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "resuming from checkpoint" in res.stdout
    resumed = [r for r in csv.DictReader(next((tmp_path / "ss").glob("progress-resume-*.csv")).open())]
    assert any(r.get("smooth/arc_step_rms") for r in resumed)
    ev = subprocess.run([sys.executable, str(REPO / "evaluate.py"), "--policy", str(tmp_path / "ss"), "--days", "0.5",
                         "--seeds", "0", "--no-traces", "--no-report", "--quiet", "--out", str(tmp_path / "ev")],
                        cwd=REPO, capture_output=True, text=True, timeout=240)
    assert ev.returncode == 0, ev.stdout + ev.stderr
    assert (tmp_path / "ev" / "metrics.json").is_file()
