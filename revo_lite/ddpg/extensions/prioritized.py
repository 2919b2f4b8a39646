"""Prioritised experience replay on DDPG (Schaul, Quan, Antonoglou & Silver 2016,
"Prioritized Experience Replay", arXiv:1511.05952, Algorithm 1, the proportional variant).

One ``DDPGConfig`` field switches it on, ``replay_alpha`` alpha in (0, 1] (Schaul et al.'s
range; their proportional variant: 0.6); ``replay_beta0`` (0.4) and ``replay_beta_updates`` set the
anneal of beta below. It is off in every preset; the ablation arm ``per_n3_roll`` uses it.
It overrides the hooks of ``agent.DDPG`` for [3], [11] and [13]:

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
(``PrioritizedReplayBuffer``), and a draw is a cumulative sum
and a binary search: O(N) per minibatch, about 0.2 ms for 100k transitions against a few ms
for an update. Schaul et al.'s sum tree (their Appendix B.2.1) makes it O(log N), which
their 1e6-transition buffers need.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from revo_lite.core.files import DamagedContent
from revo_lite.ddpg.agent import DDPG
from revo_lite.ddpg.replay import Batch, NStepReplayBuffer

PRIORITY_EPS = 1e-6  # eps in p_i = |delta_i| + eps: every transition can be drawn


class PrioritizedReplayBuffer(NStepReplayBuffer):
    """``NStepReplayBuffer`` (n = 1: one-step transitions) with a priority p_i per stored
    transition (0 where nothing is stored), drawn by P(i) ~ p_i^alpha."""

    _STORED = (*NStepReplayBuffer._STORED, "priority")

    def __init__(self, obs_dim, act_dim, capacity, n_step: int, gamma: float, alpha: float):
        super().__init__(obs_dim, act_dim, capacity, n_step, gamma)
        self.alpha = alpha
        self.priority = np.zeros(capacity, dtype=np.float64)
        self.max_priority = 1.0  # the largest p_i so far: a new transition's priority

    def add(self, *args, **kwargs) -> None:
        """Store a transition (``ReplayBuffer.add``) with the largest priority so far."""
        self.priority[self.ptr] = self.max_priority
        super().add(*args, **kwargs)

    def scaled_cdf(self) -> tuple[np.ndarray, np.ndarray]:
        """p_i^alpha of the stored transitions and its cumulative sum."""
        scaled = self.priority[: self.size] ** self.alpha
        return scaled, np.cumsum(scaled)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """[11] by priority: i ~ P(i), stratified (one uniform number in each of B equal
        slices of the total priority); the batch's ``index`` holds the rows drawn."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        _, cdf = self.scaled_cdf()
        u = (np.arange(batch_size) + rng.uniform(0.0, 1.0, batch_size)) * (cdf[-1] / batch_size)
        idx = np.minimum(np.searchsorted(cdf, u, side="right"), self.size - 1)
        return self.rows(idx)._replace(index=idx)

    def weights(self, idx: np.ndarray, beta: float) -> np.ndarray:
        """The importance-sampling weights w_i = (N P(i))^(-beta) / max_j (N P(j))^(-beta)."""
        scaled, cdf = self.scaled_cdf()
        prob = scaled / cdf[-1]
        weight = (self.size * prob[idx]) ** -beta / (self.size * prob.min()) ** -beta
        return weight.astype(np.float32)

    def set_priorities(self, idx: np.ndarray, td_error: np.ndarray) -> None:
        """p_i <- |delta_i| + eps for the transitions of the last minibatch."""
        p = np.abs(td_error.astype(np.float64)) + PRIORITY_EPS
        self.priority[idx] = p
        self.max_priority = max(self.max_priority, float(p.max()))

    def state_dict(self) -> dict:
        return {**super().state_dict(), "max_priority": self.max_priority}

    def load_state_dict(self, state: dict) -> None:
        """As ``ReplayBuffer``'s, with the priorities checked (`DamagedContent` if not): a
        stored p_i is |delta_i| + eps or the largest priority when it was stored, so finite
        and > 0, and max_priority (from 1 up) is finite, >= 1 and >= each. A zero or
        negative p_i would never be drawn again, a NaN one poisons every draw."""
        super().load_state_dict(state)
        stored = self.priority[: self.size]
        bad = int(np.sum(~np.isfinite(stored) | ~(stored > 0)))
        if bad:
            raise DamagedContent(
                f"its replay priorities must be finite and > 0; {bad} of {self.size} are not"
            )
        largest = state["max_priority"]
        if not (isinstance(largest, float) and math.isfinite(largest)
                and largest >= max(1.0, stored.max(initial=0.0))):  # fmt: skip
            raise DamagedContent(
                "its largest replay priority must be finite, >= 1 and >= every stored one, "
                f"got {largest!r}"
            )
        self.max_priority = largest


class PrioritizedDDPG(DDPG):
    """DDPG whose replay is prioritised by TD error (``replay_alpha`` > 0)."""

    variant = "prioritized"

    def make_buffer(self) -> PrioritizedReplayBuffer:
        """[3] with priorities (and n-step returns if n_step > 1)."""
        cfg = self.config
        return PrioritizedReplayBuffer(self.obs_dim, self.act_dim, cfg.buffer_size, cfg.n_step,
                                       cfg.gamma, cfg.replay_alpha)  # fmt: skip

    def beta(self, updates_done: int) -> float:
        """The importance-sampling exponent after ``updates_done`` updates: replay_beta0 -> 1
        linearly over replay_beta_updates."""
        cfg = self.config
        done = 1.0 if cfg.replay_beta_updates == 0 else updates_done / cfg.replay_beta_updates
        return cfg.replay_beta0 + min(1.0, done) * (1.0 - cfg.replay_beta0)

    def sample(self) -> Batch:
        """[11] by priority, with the weights of beta now (``update`` has counted itself)."""
        batch = super().sample()
        beta = self.beta(self.n_updates - 1)
        weights = [m.buffer.weights(idx, beta) for m, idx in zip(self.members, batch.index,
                                                                strict=True)]  # fmt: skip
        return batch._replace(weight=np.stack(weights))

    def compute_loss_q(self, t: Batch, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """[13] with importance-sampling weights: L = 1/B sum_i w_i (y_i - Q(s_i, a_i))^2
        (DDPG's Q values, its unweighted loss unused)."""
        _, q = super().compute_loss_q(t, y)
        assert t.weight.shape == q.shape, (t.weight.shape, q.shape)
        return (t.weight * (y - q) ** 2).mean(dim=-1), q

    def after_critic_step(
        self, t: Batch, next_act: torch.Tensor, y: torch.Tensor, q: torch.Tensor
    ) -> dict[str, float]:
        """The batch's new priorities |delta_i| + eps, delta_i = y_i - Q(s_i, a_i) before the
        step."""
        td_error = (y - q).detach().numpy()
        for member, idx, delta in zip(self.members, t.index.numpy(), td_error, strict=True):
            member.buffer.set_priorities(idx, delta)
        return super().after_critic_step(t, next_act, y, q)
