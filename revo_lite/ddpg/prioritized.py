"""Prioritised experience replay on DDPG (Schaul, Quan, Antonoglou & Silver 2016,
"Prioritized Experience Replay", arXiv:1511.05952, Algorithm 1, the proportional variant).

One ``DDPGConfig`` field switches it on, ``replay_alpha`` alpha in (0, 1] (Schaul et al.'s
range); it is off in every preset, and for one critic only (``DDPGConfig`` refuses it with
``twin_critics`` or a ``cost_budget``). It overrides two steps of ``agent.DDPG``:

* [11] draws transition i with probability

      P(i) = p_i^alpha / sum_k p_k^alpha,      p_i = |delta_i| + eps,

  where delta_i = y_i - Q(s_i, a_i) is i's TD error the last time it was in a minibatch. A
  new transition gets the largest priority seen so far, so that it is replayed soon. The
  draw is stratified: one uniform number in each of B equal slices of the total priority.
* [13] weights each squared error by its importance-sampling weight, because sampling by
  priority changes the distribution that the critic's expectation is taken over:

      L = 1/B sum_i w_i (y_i - Q(s_i, a_i))^2,   w_i = (N P(i))^(-beta) / max_j (N P(j))^(-beta),

  with N the stored transitions and the max over all of them (as in OpenAI Baselines), so
  that w <= 1. beta rises linearly from ``replay_beta0`` to 1 over the first
  ``replay_beta_updates`` updates: full correction by the end, when the values should be
  unbiased. After the step, the batch's priorities become |delta_i| + eps.

Why try it for the vehicle (docs/results.md, "Ablations"): over the paper's VOD the learner
does not take the straights. The transitions that would teach it are rare in a buffer of
ordinary driving: fast on a straight, and the sharp curve that appears after it. Their TD
errors are large, so prioritised replay shows them to the critic more often.

The priorities are a plain numpy array beside the buffer's
(``replay.PrioritizedReplayBuffer``), and a draw is a cumulative sum
and a binary search: O(N) per minibatch, about 0.2 ms for 100k transitions against a few ms
for an update. Schaul et al.'s sum tree (their Appendix B.2.1) makes it O(log N), which
their 1e6-transition buffers need.
"""

from __future__ import annotations

import torch

from revo_lite.ddpg.agent import DDPG
from revo_lite.ddpg.config import DDPGConfig
from revo_lite.ddpg.replay import Batch, PrioritizedReplayBuffer


class Prioritized(DDPG):
    """DDPG whose replay is prioritised by TD error (``replay_alpha`` > 0)."""

    @staticmethod
    def used_by(config: DDPGConfig) -> bool:
        return config.replay_alpha > 0

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # For one critic only: DDPGConfig refuses it with twin_critics or a cost_budget.
        self.buffer = PrioritizedReplayBuffer(self.obs_dim, self.act_dim, self.config.buffer_size)

    def beta(self) -> float:
        """The importance-sampling exponent now: replay_beta0 -> 1 over replay_beta_updates."""
        cfg = self.config
        done = 1.0 if cfg.replay_beta_updates == 0 else self.n_updates / cfg.replay_beta_updates
        return cfg.replay_beta0 + min(1.0, done) * (1.0 - cfg.replay_beta0)

    def sample(self, **options) -> Batch:
        """[11] by priority: the drawn rows, with their weights and indices."""
        idx, weight = self.buffer.draw(
            self.config.batch_size, self.rng, self.config.replay_alpha, self.beta()
        )
        batch = super().sample(index=idx, **options)
        return batch._replace(weight=weight, index=idx)

    def compute_loss_q(self, t: Batch, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """[13] with importance-sampling weights: L = 1/B sum_i w_i (y_i - Q(s_i, a_i))^2."""
        q = self.critic(t.obs, t.act)
        assert q.shape == y.shape == t.weight.shape == (self.config.batch_size,)
        td_error = y - q
        self.last_td_error = td_error.detach()
        return (t.weight * td_error**2).mean(), q

    def update_critic(self, t: Batch, next_act: torch.Tensor) -> dict[str, float]:
        """[12]-[13], then the batch's new priorities |delta_i| + eps."""
        losses = super().update_critic(t, next_act)
        self.buffer.set_priorities(t.index.numpy(), self.last_td_error.numpy())
        return losses
