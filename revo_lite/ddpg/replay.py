"""Replay buffer R of Algorithm 1 ([3], [10], [11]): transitions stored in time order and
drawn as minibatches, uniformly (``ReplayBuffer``, the paper's) or by priority
(``PrioritizedReplayBuffer``, for ``prioritized.Prioritized``).

Shapes: B = batch size, obs_dim / act_dim = observation / action dimension; actions are
unit actions in [-1, 1]^act_dim (see ``revo_lite.ddpg.config``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import torch

from revo_lite.core.files import DamagedContent

PRIORITY_EPS = 1e-6  # prioritised replay's eps in p_i = |delta_i| + eps: every i can be drawn


class Batch(NamedTuple):
    """A minibatch of transitions (s_i, a_i, r_i, s_{i+1}, terminated_i), float32 arrays.

    With n-step returns (``ReplayBuffer.sample(..., n_step=n)``) ``reward`` is the
    discounted sum of up to n rewards, ``next_obs`` the state after them and ``discount``
    gamma^m for the m <= n steps summed; for one-step transitions ``discount`` is None
    (the target then uses the config's gamma). ``cost`` (only when sampled with
    ``with_cost``, for DDPG-Lagrangian) is the cost return summed like ``reward``, with the
    failure indicator c_t = terminated_t as the per-step cost.
    ``weight`` and ``index`` are set by prioritised replay only (``prioritized.py``).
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


class ReplayBuffer:
    """Replay buffer R: a preallocated numpy ring buffer of the last ``capacity`` transitions.

    ``ptr`` is where the next transition goes; once full, it overwrites the oldest one.
    Sampling is uniform with replacement over the stored transitions.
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

    def sample(
        self,
        batch_size: int,
        rng: np.random.Generator,
        n_step: int = 1,
        gamma: float = 1.0,
        with_cost: bool = False,
        index: np.ndarray | None = None,
    ) -> Batch:
        """A minibatch of ``batch_size`` transitions drawn uniformly (with replacement), or
        the rows ``index`` (prioritised replay draws them: ``prioritized.py``).

        ``n_step > 1``: each drawn s_t comes with the n-step return of the transitions that
        followed it in the same episode (Sutton & Barto 2018, Sec. 7.1),

            R_t = r_t + gamma r_{t+1} + ... + gamma^(m-1) r_{t+m-1},   s' = s_{t+m},

        with m = n, or fewer where the episode ended (terminated or truncated) or the
        newest stored transition is reached; ``discount`` = gamma^m. The transitions must
        have been added in time order, one trajectory at a time (a single env).

        ``with_cost``: also the cost return C_t = c_t + ... + gamma^(m-1) c_{t+m-1} over the
        same steps, with c_t = terminated_t (the failure indicator: the cost of this task).
        It draws no random numbers, so the rest of the batch is the same either way.
        """
        cost_per_step = self.terminated  # c_t; a task with other costs would store its own
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size) if index is None else index
        if n_step == 1:
            return Batch(
                self.obs[idx],
                self.act[idx],
                self.reward[idx],
                self.next_obs[idx],
                self.terminated[idx],
                cost=cost_per_step[idx] if with_cost else None,
            )
        # how many transitions were stored after idx (ptr - 1 is the newest one)
        newer = (self.ptr - 1 - idx) % self.capacity
        ret = self.reward[idx].astype(np.float64)
        cost = cost_per_step[idx].astype(np.float64) if with_cost else None
        discount = np.full(batch_size, gamma)
        last = idx.copy()
        going = self.episode_end[idx] == 0  # does the episode go on after step t + k - 1?
        for k in range(1, n_step):
            j = (idx + k) % self.capacity
            going &= k <= newer
            ret += np.where(going, gamma**k * self.reward[j], 0.0)
            if with_cost:
                cost += np.where(going, gamma**k * cost_per_step[j], 0.0)
            discount = np.where(going, gamma ** (k + 1), discount)
            last = np.where(going, j, last)
            going &= self.episode_end[j] == 0
        return Batch(
            self.obs[idx],
            self.act[idx],
            ret.astype(np.float32),
            self.next_obs[last],
            self.terminated[last],
            discount.astype(np.float32),
            None if cost is None else cost.astype(np.float32),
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


class PrioritizedReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` with a priority p_i per stored transition (0 where nothing is stored)."""

    _STORED = (*ReplayBuffer._STORED, "priority")

    def __init__(self, obs_dim: int, act_dim: int, capacity: int) -> None:
        super().__init__(obs_dim, act_dim, capacity)
        self.priority = np.zeros(capacity, dtype=np.float64)
        self.max_priority = 1.0  # the largest p_i so far: a new transition's priority

    def add(self, *args, **kwargs) -> None:
        """Store a transition (``ReplayBuffer.add``) with the largest priority so far."""
        self.priority[self.ptr] = self.max_priority
        super().add(*args, **kwargs)

    def draw(
        self, batch_size: int, rng: np.random.Generator, alpha: float, beta: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Indices i ~ P(i) (stratified) and their importance-sampling weights w_i."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        scaled = self.priority[: self.size] ** alpha  # p_i^alpha
        cdf = np.cumsum(scaled)
        total = cdf[-1]
        u = (np.arange(batch_size) + rng.uniform(0.0, 1.0, batch_size)) * (total / batch_size)
        idx = np.minimum(np.searchsorted(cdf, u, side="right"), self.size - 1)
        prob = scaled / total
        weight = (self.size * prob[idx]) ** -beta / (self.size * prob.min()) ** -beta
        return idx, weight.astype(np.float32)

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
        if not (np.all(np.isfinite(stored)) and np.all(stored > 0)):
            raise DamagedContent(
                "its replay priorities must be finite and > 0, got "
                f"{np.sum(~(stored > 0) | ~np.isfinite(stored))} of {self.size} that are not"
            )
        largest = state["max_priority"]
        if not (isinstance(largest, float) and math.isfinite(largest) and largest >= 1.0
                and largest >= stored.max(initial=0.0)):  # fmt: skip
            raise DamagedContent(
                f"its largest replay priority must be finite, >= 1 and >= every stored one, "
                f"got {largest!r}"
            )
        self.max_priority = largest
