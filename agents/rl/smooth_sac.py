"""SAC with a temporal-smoothness loss on some of its action components (CAPS's L_T on the replay pairs).

The PPO runs smooth their arc commands with :class:`agents.rl.callbacks.ActionSmoothness`, a pass over the
consecutive observations of the last rollout. SAC has no rollout, but every transition in its replay buffer is a
pair (s, s') of consecutive observations of one episode (at an episode's end SB3 stores the terminal observation
as s', never the reset one), so the same loss needs no bookkeeping: after each of SAC's gradient steps,
:class:`SmoothSAC` samples one more batch of pairs and takes a step of the actor's own optimizer on

    mean Σ_c λ_c · (π_c(s') − π_c(s))²

where π is the deterministic action, tanh of the Gaussian mean (the action flown at evaluation), and c the
components in ``weights`` (Mysore et al., "Regularizing action policies for smooth control with reinforcement
learning", ICRA 2021, eq. 5; a separate step rather than a term of the actor loss, as for PPO, so that λ is read
on the same scale in both). ``skip_age``: (index, threshold) of the ``episode_age`` input (``obs.age_days``):
pairs whose s has a raw age entry below the threshold are left out, so the start of an episode keeps a quick
response (PPO counts the age from its rollout; a replay buffer has no episode index).

The smoothness settings are not saved with the model (they come from the run's config): :meth:`set_smoothness`
after ``SmoothSAC.load``. A saved SmoothSAC loads as a plain ``SAC`` for evaluation.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
import torch as th
from stable_baselines3 import SAC


class SmoothSAC(SAC):
    """``SAC`` plus the smoothness step (module docstring); without :meth:`set_smoothness` it is SB3's SAC."""

    _smooth_components: tuple[int, ...] = ()
    _smooth_weights: th.Tensor | None = None
    _smooth_skip: tuple[int, float] | None = None
    _smooth_groups: dict[str, tuple[int, ...]] = {}

    def set_smoothness(self, weights: Mapping[int, float], log_groups: Mapping[str, tuple[int, ...]] | None = None,
                       skip_age: tuple[int, float] | None = None) -> "SmoothSAC":
        """{component: λ > 0}; ``log_groups`` {name: components} logged as ``smooth/<name>_step_rms``."""
        if not weights or any(not (isinstance(w, (int, float)) and w > 0.0) for w in weights.values()):
            raise ValueError(f"SmoothSAC weights must be a non-empty {{component: weight > 0}}, got {weights!r}")
        n_act = int(np.prod(self.action_space.shape))
        bad = [c for c in weights if not 0 <= int(c) < n_act]
        if bad:
            raise ValueError(f"SmoothSAC components {bad} outside the action's {n_act} entries")
        if skip_age is not None:
            idx, thr = skip_age
            n_obs = int(np.prod(self.observation_space.shape))
            if not 0 <= int(idx) < n_obs or not np.isfinite(thr) or thr <= 0.0:
                raise ValueError(f"SmoothSAC skip_age must be (index < {n_obs}, threshold > 0), got {skip_age!r}")
            skip_age = (int(idx), float(thr))
        self._smooth_components = tuple(int(c) for c in weights)
        self._smooth_weights = th.as_tensor([float(weights[c]) for c in weights], dtype=th.float32, device=self.device)
        self._smooth_groups = dict(log_groups or {})
        self._smooth_skip = skip_age
        return self

    def _excluded_save_params(self) -> list[str]:
        return super()._excluded_save_params() + ["_smooth_components", "_smooth_weights", "_smooth_skip",
                                                  "_smooth_groups"]

    def _pairs(self, batch_size: int) -> tuple[th.Tensor, th.Tensor]:
        """A batch of (s, s') from the replay buffer, normalized as the actor sees them; age-filtered."""
        data = self.replay_buffer.sample(batch_size, env=None)  # raw observations
        a, b = data.observations.cpu().numpy(), data.next_observations.cpu().numpy()
        if self._smooth_skip is not None:
            idx, thr = self._smooth_skip
            keep = a[:, idx] >= thr
            a, b = a[keep], b[keep]
        vn = self._vec_normalize_env
        if vn is not None:
            a, b = vn.normalize_obs(a), vn.normalize_obs(b)
        return (th.as_tensor(a, dtype=th.float32, device=self.device),
                th.as_tensor(b, dtype=th.float32, device=self.device))

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        super().train(gradient_steps, batch_size)
        if self._smooth_components:
            self.smooth_steps(gradient_steps, batch_size)

    def pair_rms(self, components: tuple[int, ...], batch_size: int = 4096) -> float:
        """rms ‖Δπ‖ over ``components`` on a batch of replay pairs (no gradient)."""
        a, b = self._pairs(batch_size)
        with th.no_grad():
            d = (self.actor(b, deterministic=True) - self.actor(a, deterministic=True))[:, list(components)]
        return float(th.sqrt((d ** 2).sum(1).mean()))

    def smooth_steps(self, gradient_steps: int, batch_size: int) -> None:
        """``gradient_steps`` steps of the actor's optimizer on the smoothness loss, each on a fresh batch."""
        self.policy.set_training_mode(True)
        comps = list(self._smooth_components)
        sums = {name: 0.0 for name in self._smooth_groups}
        n = 0
        for _ in range(gradient_steps):
            a, b = self._pairs(batch_size)
            if len(a) == 0:
                continue
            d = self.actor(b, deterministic=True) - self.actor(a, deterministic=True)
            for name, group in self._smooth_groups.items():
                sums[name] += float(th.sqrt((d.detach()[:, list(group)] ** 2).sum(1).mean()))
            n += 1
            loss = (self._smooth_weights * d[:, comps] ** 2).sum(1).mean()
            self.actor.optimizer.zero_grad()
            loss.backward()
            self.actor.optimizer.step()
        self.policy.set_training_mode(False)
        if n:
            for name, s in sums.items():
                self.logger.record(f"smooth/{name}_step_rms", s / n)
