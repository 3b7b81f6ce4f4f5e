"""The training callbacks: episode statistics, checkpoints of a run folder, the statistics of the best model."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

from .runs import CHECKPOINT_PREFIX

if TYPE_CHECKING:
    from .runs import RunFolder


class GeoSKStats(BaseCallback):
    """Logs the ΔV of each finished training episode and the share ended by leaving the window (``geosk/``)."""

    def _on_step(self) -> bool:
        for done, info in zip(self.locals.get("dones", ()), self.locals.get("infos", ())):
            if done:
                self.logger.record_mean("geosk/ep_dv_mps", float(info.get("dv_total_mps", 0.0)))
                self.logger.record_mean("geosk/exit_rate", float(not info.get("TimeLimit.truncated", False)))
        return True


class RunCheckpoint(CheckpointCallback):
    """SB3's checkpoints (model, VecNormalize, replay buffer), then old replay buffers pruned and ``on_save(n)``.

    ``at_rollout_start`` (PPO): a checkpoint falls due every ``save_freq`` calls as in SB3, but is written at the
    start of the next rollout, when the policy has been trained on every step counted. A resumed PPO then collects
    the same whole rollouts an uninterrupted run does and ends at the same step (SB3 ends PPO at
    ``total_timesteps`` rounded up to a whole rollout); a checkpoint written mid-rollout would shift every later
    rollout (a smoke run resumed from step 1000 ended at 40 984 instead of 40 960).
    ``rollout_start_timesteps``: the step count at the start of the current rollout.
    """

    def __init__(self, run: "RunFolder", save_freq: int, keep_buffers: int, on_save: Callable[[int], None],
                 at_rollout_start: bool = False):
        super().__init__(save_freq, str(run.checkpoints), name_prefix=CHECKPOINT_PREFIX, save_replay_buffer=True,
                         save_vecnormalize=True)
        self.run, self.keep_buffers, self.on_save = run, keep_buffers, on_save
        self.at_rollout_start = at_rollout_start
        self.rollout_start_timesteps = 0
        self._due = False

    def _save(self) -> None:
        n_calls, self.n_calls = self.n_calls, self.save_freq  # SB3's _on_step saves when n_calls % save_freq == 0
        try:
            super()._on_step()
        finally:
            self.n_calls = n_calls
        self.run.prune_replay_buffers(self.keep_buffers)
        self.on_save(self.num_timesteps)

    def _on_rollout_start(self) -> None:
        self.num_timesteps = self.model.num_timesteps  # SB3 updates it in on_step only
        self.rollout_start_timesteps = self.num_timesteps
        if self._due:
            self._due = False
            self._save()

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            if self.at_rollout_start:
                self._due = True
            else:
                self._save()
        return True


class SaveVecNormalize(BaseCallback):
    """On a new best model: the VecNormalize statistics it was evaluated with (``best_vecnormalize.pkl``)."""

    def __init__(self, path: Path):
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        vn = self.model.get_vec_normalize_env()
        if vn is not None:
            vn.save(str(self.path))
        return True


class GeoSKEval(EvalCallback):
    """SB3's EvalCallback that also keeps the ΔV of each held-out episode of the last evaluation (``last_dv_mps``,
    m/s), for whoever reads the evaluation afterwards (``callback_after_eval``, e.g. a Ray Tune trial)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.last_dv_mps: list[float] = []
        self._dv: list[float] = []

    def _log_success_callback(self, locals_, globals_) -> None:
        super()._log_success_callback(locals_, globals_)
        if locals_["done"]:  # evaluate_policy calls this only for the episodes it counts
            self._dv.append(float(locals_["info"].get("dv_total_mps", float("nan"))))

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self._dv = []
            self.last_dv_mps = self._dv  # filled during the evaluation, before callback_after_eval runs
        return super()._on_step()


class ActionSmoothness(BaseCallback):
    """A temporal-smoothness loss on some components of a PPO actor's mean, after each PPO update.

    CAPS's L_T (Mysore et al., "Regularizing action policies for smooth control with reinforcement learning",
    ICRA 2021): ``mean Σ_c λ_c·(μ_c(s_{t+1}) − μ_c(s_t))²`` over the components c of the mean action μ named in
    ``weights`` ({c: λ_c}), on the pairs of consecutive observations of one episode in the last rollout. One pass in
    minibatches of ``batch_size`` pairs with the policy's own optimizer (so the loss shares the PPO loss's Adam
    statistics and learning rate, and λ sets its strength against it), run when the next rollout starts, i.e.
    after ``PPO.train()`` (run at the rollout's end it would change the policy between the rollout and the PPO
    ratios taken against it).
    Why: the arc agents' w command (the R, W outputs under ``act.w_phase``) turns 12–19° rms within each day,
    answering the daily swing of the other inputs, so the +W and −W arcs of a day point different ways
    (docs/rl.md); smoothing in the env (``act.w_smooth_days``) hid PPO's exploration from the
    flown command, while this loss leaves the exploration as it is and shapes only the mean.
    ``skip_steps``: pairs whose first observation is fewer than this many steps into its episode are left out, so
    that the start of an episode (a drift to stop within hours) keeps a quick response. The age of each observation
    is counted from the rollout's ``episode_starts``, carried from one rollout to the next.
    Logs ``smooth/<name>_step_rms`` for each ``log_groups`` entry {name: components}: the rms ‖Δμ‖ per step over
    those components in the rollout, before the pass.
    """

    def __init__(self, weights: Mapping[int, float], batch_size: int,
                 log_groups: Mapping[str, tuple[int, ...]] | None = None, skip_steps: int = 0):
        super().__init__()
        if not weights or any(not w > 0.0 for w in weights.values()):
            raise ValueError(f"ActionSmoothness weights must be a non-empty {{component: weight > 0}}, got {weights!r}")
        if isinstance(skip_steps, bool) or not isinstance(skip_steps, (int, np.integer)) or skip_steps < 0:
            raise ValueError(f"ActionSmoothness skip_steps must be an integer >= 0, got {skip_steps!r}")
        self.skip_steps = int(skip_steps)
        self._age_carry: np.ndarray | None = None  # per env: the age of the next rollout's first observation
        self.components = tuple(int(c) for c in weights)
        self.weights = th.as_tensor([float(weights[c]) for c in weights], dtype=th.float32)
        self.batch_size = int(batch_size)
        self.log_groups = dict(log_groups or {})
        self._pairs: tuple[np.ndarray, np.ndarray] | None = None
        self.last_rms: dict[str, float] = {}

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buf = self.model.rollout_buffer
        starts = buf.episode_starts > 0.0  # (n_steps, n_envs); starts[t]: obs[t] opens an episode
        age = np.zeros(starts.shape, dtype=np.int64)
        carry = self._age_carry if self._age_carry is not None else np.zeros(starts.shape[1], dtype=np.int64)
        for t in range(len(starts)):
            carry = np.where(starts[t], 0, carry)
            age[t] = carry
            carry = carry + 1
        self._age_carry = carry
        # (t, t + 1) straddles a reset if obs[t + 1] opens an episode
        keep = ~starts[1:] & (age[:-1] >= self.skip_steps)
        self._pairs = (buf.observations[:-1][keep].copy(), buf.observations[1:][keep].copy())

    def _mean(self, obs: th.Tensor) -> th.Tensor:
        return self.model.policy.get_distribution(obs).distribution.mean

    def pair_rms(self, components: tuple[int, ...]) -> float:
        """rms ‖Δμ‖ over ``components`` of the stored pairs (no gradient)."""
        a, b = (th.as_tensor(x, device=self.model.device) for x in self._pairs)
        with th.no_grad():
            d = (self._mean(b) - self._mean(a))[:, list(components)]
            return float(th.sqrt((d ** 2).sum(1).mean()))

    def _on_rollout_start(self) -> None:
        if self._pairs is None or len(self._pairs[0]) == 0:
            return
        policy = self.model.policy
        was_training = policy.training  # collect_rollouts has just put the policy in eval mode: put it back after
        policy.set_training_mode(True)
        for name, comps in self.log_groups.items():
            self.last_rms[name] = self.pair_rms(comps)
            self.logger.record(f"smooth/{name}_step_rms", self.last_rms[name])
        a_all, b_all = (th.as_tensor(x, device=self.model.device) for x in self._pairs)
        lam = self.weights.to(self.model.device)
        order = np.random.permutation(len(a_all))  # numpy is seeded by the run's seed
        for lo in range(0, len(order), self.batch_size):
            sel = th.as_tensor(order[lo:lo + self.batch_size], device=self.model.device)
            d = (self._mean(b_all[sel]) - self._mean(a_all[sel]))[:, list(self.components)]
            loss = (lam * d ** 2).sum(1).mean()
            policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(policy.parameters(), self.model.max_grad_norm)
            policy.optimizer.step()
        policy.set_training_mode(was_training)
        self._pairs = None
