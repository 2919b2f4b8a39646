"""Replay buffer R of Algorithm 1 ([3], [10], [11]): transitions stored in time order and
drawn as minibatches. ``ReplayBuffer`` is the paper's (uniform one-step draws);
``NStepReplayBuffer`` returns n-step returns (``DDPGConfig.n_step``). The variants'
buffers build on them: costs (``extensions.lagrangian.CostReplayBuffer``) and priorities
(``extensions.prioritized.PrioritizedReplayBuffer``).

Shapes: B = batch size, obs_dim / act_dim = observation / action dimension; actions are
unit actions in [-1, 1]^act_dim (see ``revo_lite.ddpg.config``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """A minibatch of transitions (s_i, a_i, r_i, s_{i+1}, terminated_i), float32 arrays.

    From ``NStepReplayBuffer`` ``reward`` is the discounted sum of up to n rewards,
    ``next_obs`` the state after them and ``discount`` gamma^m for the m <= n steps summed;
    from ``ReplayBuffer`` ``discount`` is None (the target then uses the config's gamma).
    ``cost`` is set by DDPG-Lagrangian's buffer only (the cost return, summed like
    ``reward``), ``weight`` and ``index`` by prioritised replay's only.
    """

    obs: np.ndarray  # [B, obs_dim]
    act: np.ndarray  # [B, act_dim]  unit actions
    reward: np.ndarray  # [B]
    next_obs: np.ndarray  # [B, obs_dim]
    terminated: np.ndarray  # [B]  1.0 if s_{i+1} is terminal (NOT on time-limit truncation)
    discount: np.ndarray | None = None  # [B]  gamma^m of an m-step return; None: one step
    cost: np.ndarray | None = None  # [B]  (m-step) cost return; None: not sampled
    weight: np.ndarray | None = None  # [B]  importance-sampling weights (prioritised replay)
    index: np.ndarray | None = None  # [B]  the rows drawn (prioritised replay)


def stack_batches(batches: list[Batch]) -> Batch:
    """The minibatches of K seeds as one, every field stacked [K, B, ...] (None stays None)."""
    return Batch(*(None if x[0] is None else np.stack(x) for x in zip(*batches, strict=True)))


class ReplayBuffer:
    """Replay buffer R: a preallocated numpy ring buffer of the last ``capacity`` transitions.

    ``ptr`` is where the next transition goes; once full, it overwrites the oldest one.
    Sampling is uniform with replacement over the stored transitions. ``episode_end`` marks
    where an episode ended (terminated or truncated): n-step returns stop there.
    """

    _STORED = ("obs", "act", "reward", "next_obs", "terminated", "episode_end")

    def __init__(self, obs_dim: int, act_dim: int, capacity: int) -> None:
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.act = np.zeros((capacity, act_dim), dtype=np.float32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        # 1.0 where an episode ended (terminated *or* truncated): an n-step return stops there
        self.episode_end = np.zeros(capacity, dtype=np.float32)
        self.ptr = 0  # index of the next write
        self.size = 0  # number of valid transitions, <= capacity

    def __len__(self) -> int:
        return self.size

    def add(
        self, obs, act, reward: float, next_obs, terminated: bool, truncated: bool = False
    ) -> None:
        """Store (s, a, r, s', terminated); overwrite the oldest transition when full.

        ``truncated`` (a time limit) is stored only as the end of the episode, for n-step
        returns; it never stops the bootstrap (see ``critic_target``).
        """
        i = self.ptr
        self.obs[i] = obs
        self.act[i] = act
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = float(terminated)
        self.episode_end[i] = float(terminated or truncated)
        self.ptr = (self.ptr + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """[11] a minibatch of ``batch_size`` transitions, drawn uniformly with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return self.rows(rng.integers(0, self.size, size=batch_size))

    def rows(self, idx: np.ndarray) -> Batch:
        """The transitions stored at rows ``idx``."""
        return Batch(
            self.obs[idx], self.act[idx], self.reward[idx], self.next_obs[idx], self.terminated[idx]
        )

    def state_dict(self) -> dict:
        """The stored transitions (only the filled part) and the write position."""
        n = self.size
        return {
            "ptr": self.ptr,
            "size": n,
            **{k: torch.from_numpy(getattr(self, k)[:n].copy()) for k in self._STORED},
        }

    def load_state_dict(self, state: dict) -> None:
        n = state["size"]
        if n > self.capacity:
            raise ValueError(f"checkpoint holds {n} transitions, capacity is {self.capacity}")
        for k in self._STORED:
            getattr(self, k)[:n] = state[k].numpy()
        self.ptr, self.size = state["ptr"], n


class NStepReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` whose minibatches carry n-step returns (``DDPGConfig.n_step`` n > 1).

    Each drawn s_t comes with the return of the transitions that followed it in the same
    episode (Sutton & Barto 2018, Sec. 7.1; as in D4PG, Barth-Maron et al. 2018,
    arXiv:1804.08617, and Rainbow, Hessel et al. 2018), and [12] bootstraps from the state
    after them:

        R_t = r_t + gamma r_{t+1} + ... + gamma^(m-1) r_{t+m-1},   s' = s_{t+m},
        y   = R_t + gamma^m (1 - terminated_{t+m-1}) Q'(s_{t+m}, mu'(s_{t+m})),

    with m = n, or fewer where the episode ended (terminated or truncated) or the newest
    stored transition is reached; the batch's ``discount`` is gamma^m. A reward - the speed
    now, a failure 2 s from now - reaches the value of the state that caused it in 1/n of
    the updates. The n - 1 later actions are the exploring ones that were taken, not mu's,
    and no correction is made (as in D4PG and Rainbow): the target leans towards the value
    of the noisy policy, which near a roll-over cliff is the more cautious one (Sutton &
    Barto's cliff walk: on-policy values keep a margin).

    The transitions must have been added in time order, one trajectory at a time (a single
    env). With n = 1 the batch is the one-step batch, with ``discount`` = gamma per row.
    """

    def __init__(self, obs_dim: int, act_dim: int, capacity: int, n_step: int, gamma: float):
        super().__init__(obs_dim, act_dim, capacity)
        self.n_step, self.gamma = n_step, gamma

    def rows(self, idx: np.ndarray) -> Batch:
        """The n-step transitions starting at rows ``idx``."""
        reward, discount, last = self.discounted_sum(self.reward, idx)
        return Batch(
            self.obs[idx], self.act[idx], reward, self.next_obs[last], self.terminated[last],
            discount,
        )  # fmt: skip

    def discounted_sum(
        self, per_step: np.ndarray, idx: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """sum_{k<m} gamma^k x_{t+k} of the stored ``per_step`` values x (rewards, or costs),
        gamma^m and the last row t + m - 1 summed, for every t in ``idx``."""
        newer = (self.ptr - 1 - idx) % self.capacity  # rows stored after t (ptr - 1: newest)
        total = per_step[idx].astype(np.float64)
        discount = np.full(len(idx), self.gamma)
        last = idx.copy()
        going = self.episode_end[idx] == 0  # does the episode go on after step t + k - 1?
        for k in range(1, self.n_step):
            j = (idx + k) % self.capacity
            going &= k <= newer
            total += np.where(going, self.gamma**k * per_step[j], 0.0)
            discount = np.where(going, self.gamma ** (k + 1), discount)
            last = np.where(going, j, last)
            going &= self.episode_end[j] == 0
        return total.astype(np.float32), discount.astype(np.float32), last
