"""SmoothSAC (agents/rl/smooth_sac.py) on a hand-filled replay buffer: the age cut-off (pairs whose s is younger than
the threshold are left out, a pair exactly at it is kept), the normalisation of both halves of a pair, the gradient
of the smoothness loss against autograd of the documented formula, the logged rms, and the settings' checks.

No training: the buffer is filled with known observations, so that each sampled batch can be recomputed from the
same indices (``np.random`` seeded before each sample). Gradients are compared with plain SGD (Adam would hide a
scaled loss) to 1e-6 relative (float32 networks).
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv

from agents.rl.smooth_sac import SmoothSAC

N_OBS, N_ACT = 4, 3
AGE = 3  # the observation entry that holds the episode age


class _Env(gym.Env):
    observation_space = spaces.Box(-100.0, 100.0, (N_OBS,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (N_ACT,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(N_OBS, np.float32), {}

    def step(self, action):
        return np.zeros(N_OBS, np.float32), 0.0, False, False, {}


class _Log:
    def __init__(self):
        self.rec = {}

    def record(self, key, value, *a, **k):
        self.rec[key] = value


def _model(n=40):
    """A SmoothSAC whose buffer holds n pairs: s = (sin k, cos k, k/10, age k % 10), s' = the next age."""
    th.manual_seed(0)
    m = SmoothSAC("MlpPolicy", DummyVecEnv([_Env]), buffer_size=1000, learning_starts=10 ** 6, seed=0,
                  policy_kwargs={"net_arch": [8, 8]})
    m._logger = _Log()
    for k in range(n):
        age = k % 10
        s = np.array([[np.sin(k), np.cos(k), k / 10.0, age]], np.float32)
        s2 = np.array([[np.sin(k + 1), np.cos(k + 1), (k + 1) / 10.0, age + 1]], np.float32)
        m.replay_buffer.add(s, s2, np.zeros((1, N_ACT), np.float32), np.zeros(1), np.zeros(1), [{}])
    return m


def _raw(m, batch, seed):
    np.random.seed(seed)
    d = m.replay_buffer.sample(batch, env=None)
    return d.observations.numpy(), d.next_observations.numpy()


def test_age_cut_off_keeps_the_pairs_at_and_above_the_threshold():
    m = _model()
    m.set_smoothness({0: 1.0}, skip_age=(AGE, 5.0))
    assert m._smooth_skip == (AGE, 5.0)
    np.random.seed(3)
    a, b = m._pairs(400)
    ra, rb = _raw(m, 400, 3)
    keep = ra[:, AGE] >= 5.0
    assert 0 < keep.sum() < 400 and np.any(ra[:, AGE] == 5.0)   # the batch has pairs exactly at the threshold
    assert np.array_equal(a.numpy(), ra[keep]) and np.array_equal(b.numpy(), rb[keep])
    # the filter reads s, not s': a pair 4 → 5 is left out
    assert not np.any(a.numpy()[:, AGE] == 4.0) and np.any(rb[:, AGE][~keep] == 5.0)
    # no cut-off: every pair
    m2 = _model()
    m2.set_smoothness({0: 1.0})
    np.random.seed(3)
    a2, b2 = m2._pairs(400)
    assert np.array_equal(a2.numpy(), ra) and np.array_equal(b2.numpy(), rb)


def test_both_halves_of_a_pair_are_normalised():
    m = _model()
    m.set_smoothness({0: 1.0}, skip_age=(AGE, 2.0))

    class _Norm:  # float64 out, as SB3's VecNormalize (its running mean is float64)
        @staticmethod
        def normalize_obs(x):
            return 2.0 * x.astype(np.float64) + 1.0

    m._vec_normalize_env = _Norm()
    np.random.seed(5)
    a, b = m._pairs(64)
    ra, rb = _raw(m, 64, 5)
    keep = ra[:, AGE] >= 2.0   # the cut-off is on the raw age, before normalisation
    assert np.allclose(a.numpy(), 2.0 * ra[keep] + 1.0) and np.allclose(b.numpy(), 2.0 * rb[keep] + 1.0)
    assert a.dtype == th.float32 and b.dtype == th.float32


def _loss_and_grads(m, a, b, weights):
    """The documented loss mean Σ_c λ_c (π_c(s') − π_c(s))² and its gradient, by autograd."""
    m.actor.zero_grad()
    d = m.actor(b, deterministic=True) - m.actor(a, deterministic=True)
    comps = list(weights)
    lam = th.tensor([weights[c] for c in comps])
    loss = (lam * d[:, comps] ** 2).sum(1).mean()
    loss.backward()
    grads = [th.zeros_like(p) if p.grad is None else p.grad.detach().clone() for p in m.actor.parameters()]
    m.actor.zero_grad()
    return float(loss.detach()), grads, d.detach()


def test_a_smoothness_step_is_the_gradient_of_the_documented_loss_and_logs_the_rms():
    m = _model()
    weights = {0: 2.0, 2: 0.5}
    m.set_smoothness(weights, {"arc": (0, 2), "s": (1,)}, skip_age=(AGE, 3.0))
    lr = 0.01
    m.actor.optimizer = th.optim.SGD(m.actor.parameters(), lr=lr)
    np.random.seed(11)
    a, b = m._pairs(128)
    _, grads, d = _loss_and_grads(m, a, b, weights)
    before = [p.detach().clone() for p in m.actor.parameters()]
    critic = [p.detach().clone() for p in m.critic.parameters()]
    modes = []
    hook = m.actor.register_forward_pre_hook(lambda mod, inp: modes.append(mod.training))
    np.random.seed(11)
    m.smooth_steps(1, 128)
    hook.remove()
    assert modes and all(modes) and not m.actor.training   # training mode during the step, off after it
    for p0, g, p in zip(before, grads, m.actor.parameters()):
        assert th.allclose(p.detach(), p0 - lr * g, rtol=1e-6, atol=1e-9)
    assert any(float(g.abs().max()) > 0 for g in grads)
    assert all(th.equal(p, q) for p, q in zip(critic, m.critic.parameters()))
    rms_arc = float(th.sqrt((d[:, [0, 2]] ** 2).sum(1).mean()))
    rms_s = float(th.sqrt((d[:, [1]] ** 2).sum(1).mean()))
    assert m.logger.rec["smooth/arc_step_rms"] == pytest.approx(rms_arc, rel=1e-6)
    assert m.logger.rec["smooth/s_step_rms"] == pytest.approx(rms_s, rel=1e-6)


def test_several_steps_average_the_logged_rms_and_pair_rms_matches():
    m = _model()
    m.set_smoothness({1: 1.0}, {"s": (1,)})
    m.actor.optimizer = th.optim.SGD(m.actor.parameters(), lr=0.0)   # no change: the same actor each step
    np.random.seed(2)
    values = []
    for _ in range(2):
        a, b = m._pairs(32)
        with th.no_grad():
            d = m.actor(b, deterministic=True) - m.actor(a, deterministic=True)
        values.append(float(th.sqrt((d[:, [1]] ** 2).sum(1).mean())))
    np.random.seed(2)
    m.smooth_steps(2, 32)
    assert m.logger.rec["smooth/s_step_rms"] == pytest.approx(sum(values) / 2, rel=1e-6)
    np.random.seed(2)
    assert m.pair_rms((1,), batch_size=32) == pytest.approx(values[0], rel=1e-6)


def test_an_empty_batch_is_skipped_and_the_next_one_used(monkeypatch):
    m = _model()
    m.set_smoothness({0: 1.0})
    m.actor.optimizer = th.optim.SGD(m.actor.parameters(), lr=0.1)
    np.random.seed(4)
    full = m._pairs(32)
    empty = (full[0][:0], full[1][:0])
    batches = iter([empty, full])
    monkeypatch.setattr(m, "_pairs", lambda n: next(batches))
    before = [p.detach().clone() for p in m.actor.parameters()]
    m.smooth_steps(2, 32)
    assert any(not th.equal(p, q) for p, q in zip(before, m.actor.parameters()))


def test_default_batch_sizes(monkeypatch):
    m = _model()
    seen = []
    monkeypatch.setattr("stable_baselines3.SAC.train", lambda self, g, b=64: seen.append(b))
    m.train(1)
    assert seen == [64]
    sizes = []
    real = m.replay_buffer.sample
    monkeypatch.setattr(m.replay_buffer, "sample", lambda n, env=None: sizes.append(n) or real(n, env))
    m.pair_rms((0,))
    assert sizes == [4096]


def test_a_batch_with_no_old_enough_pair_is_skipped():
    m = _model()
    m.set_smoothness({0: 1.0}, {"arc": (0,)}, skip_age=(AGE, 50.0))   # every age is < 10
    before = [p.detach().clone() for p in m.actor.parameters()]
    m.smooth_steps(3, 64)
    assert all(th.equal(p, q) for p, q in zip(before, m.actor.parameters()))
    assert m.logger.rec == {} and not m.actor.training


def test_train_adds_the_smoothness_steps_only_when_set(monkeypatch):
    calls = []
    monkeypatch.setattr("stable_baselines3.SAC.train", lambda self, g, b=64: calls.append(("sac", g, b)))
    m = _model(5)
    monkeypatch.setattr(m, "smooth_steps", lambda g, b: calls.append(("smooth", g, b)))
    m.train(3, 16)
    assert calls == [("sac", 3, 16)]
    m.set_smoothness({0: 1.0})
    calls.clear()
    m.train(4, 8)
    assert calls == [("sac", 4, 8), ("smooth", 4, 8)]


def test_settings_are_checked_and_stored():
    m = _model(5)
    m.set_smoothness({0: 1.0}, skip_age=(0, 1.0))                    # the first entry is allowed
    assert m._smooth_skip == (0, 1.0)
    m.set_smoothness({2: 3, 0: 0.5}, skip_age=(N_OBS - 1, 0.01))   # the last entries are allowed
    assert m._smooth_components == (2, 0)
    assert m._smooth_weights.dtype == th.float32 and m._smooth_weights.tolist() == [3.0, 0.5]
    assert m._smooth_skip == (N_OBS - 1, 0.01) and isinstance(m._smooth_skip[1], float)
    assert m._smooth_groups == {}
    for bad in ({N_ACT: 1.0}, {-1: 1.0}):
        with pytest.raises(ValueError, match=rf"SmoothSAC components \[-?\d\] outside the action's {N_ACT} entries"):
            m.set_smoothness(bad)
    for w in ({}, {0: 0.0}, {0: "1"}, {0: -2.0}):
        with pytest.raises(ValueError, match=r"SmoothSAC weights must be a non-empty \{component: weight > 0\}"):
            m.set_smoothness(w)
    for skip in ((N_OBS, 1.0), (-1, 1.0), (0, 0.0), (0, -1.0), (0, float("nan")), (0, float("inf"))):
        with pytest.raises(ValueError, match=rf"SmoothSAC skip_age must be \(index < {N_OBS}, threshold > 0\)"):
            m.set_smoothness({0: 1.0}, skip_age=skip)
    assert {"_smooth_components", "_smooth_weights", "_smooth_skip", "_smooth_groups"} <= set(
        m._excluded_save_params())
    assert set(m._excluded_save_params()) > {"_smooth_components"}   # SB3's own exclusions kept
