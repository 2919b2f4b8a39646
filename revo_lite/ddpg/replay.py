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

    def keep_in(self, arrays: dict[str, np.ndarray]) -> None:
        """From now on keep the transitions in ``arrays`` (one zero array per stored field,
        of this buffer's shapes and dtypes), the ones stored so far copied over: how
        ``SeedReplay`` puts the K seeds' buffers in one block of memory."""
        for name in self._STORED:
            own, new = getattr(self, name), arrays[name]
            if new.shape != own.shape or new.dtype != own.dtype:
                raise ValueError(f"{name}: {new.dtype}{list(new.shape)} for a buffer of "
                                 f"{own.dtype}{list(own.shape)}")  # fmt: skip
            new[: self.size] = own[: self.size]
            setattr(self, name, new)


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
        return n_step_sums(per_step, self.episode_end, idx, self.ptr, self.n_step, self.gamma)


def n_step_sums(
    per_step: np.ndarray, episode_end: np.ndarray, idx: np.ndarray, ptr, n_step: int,
    gamma: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """``NStepReplayBuffer.discounted_sum`` of one buffer, or of K buffers' rows at once.

    One buffer: ``per_step`` and ``episode_end`` [capacity], ``idx`` [B], ``ptr`` its write
    position. K buffers (``SeedReplay``): [K, capacity], [K, B] and ``ptr`` [K, 1], row k
    of each belonging to buffer k. Every step is elementwise or a gather along the last
    axis, so row k's numbers are those of buffer k alone, bitwise."""

    buffer = () if per_step.ndim == 1 else (np.arange(len(per_step))[:, None],)

    def at(x: np.ndarray, j: np.ndarray) -> np.ndarray:  # x[j] of each buffer
        return x[(*buffer, j)]

    capacity = per_step.shape[-1]
    newer = (ptr - 1 - idx) % capacity  # rows stored after t (ptr - 1: the newest)
    total = at(per_step, idx).astype(np.float64)
    discount = np.full(idx.shape, gamma)
    last = idx.copy()
    going = at(episode_end, idx) == 0  # does the episode go on after step t + k - 1?
    for k in range(1, n_step):
        j = (idx + k) % capacity
        going &= k <= newer
        total += np.where(going, gamma**k * at(per_step, j), 0.0)
        discount = np.where(going, gamma ** (k + 1), discount)
        last = np.where(going, j, last)
        going &= at(episode_end, j) == 0
    return total.astype(np.float32), discount.astype(np.float32), last


class SeedReplay:
    """The replay buffers of an agent's K seeds (``ReplayBuffer`` or ``NStepReplayBuffer``,
    one config) in one block of memory, so that [11] draws the K minibatches in one gather.

    Every stored field is one array [K, capacity, ...]; buffer k keeps its transitions in
    row k (``ReplayBuffer.keep_in``) and goes on working as before (``add``, ``sample``,
    checkpoints). ``sample`` draws each seed's rows from its own generator, as its buffer's
    ``sample`` does, so each seed's minibatch is bitwise the one it draws alone; what is
    saved is K - 1 rounds of numpy calls on 64 rows (docs/benchmarks.md, bench_k_seeds).
    Variants' buffers (costs, priorities) are sampled seed by seed instead (``holds``)."""

    def __init__(self, buffers: list[ReplayBuffer]) -> None:
        if not self.holds(buffers):
            raise ValueError("SeedReplay: buffers of one plain type and one shape only")
        self.buffers = buffers
        self.allocate()

    @staticmethod
    def holds(buffers: list[ReplayBuffer]) -> bool:
        """Whether ``buffers`` can share a block: all plain ``ReplayBuffer`` or all
        ``NStepReplayBuffer`` of one n and gamma, of one capacity and shape."""
        first = buffers[0]
        kinds = {(type(b), b.obs.shape, b.act.shape, getattr(b, "n_step", 1),
                  getattr(b, "gamma", None)) for b in buffers}  # fmt: skip
        return len(kinds) == 1 and type(first) in (ReplayBuffer, NStepReplayBuffer)

    def allocate(self) -> None:
        """One zero block per stored field; every buffer's transitions moved into its row
        (np.zeros maps its pages only when they are written: an unfilled capacity costs no
        memory)."""
        first = self.buffers[0]
        for name in ReplayBuffer._STORED:
            own = getattr(first, name)
            setattr(self, name, np.zeros((len(self.buffers), *own.shape), dtype=own.dtype))
        for k, buffer in enumerate(self.buffers):
            buffer.keep_in({name: getattr(self, name)[k] for name in ReplayBuffer._STORED})

    def __getstate__(self) -> dict:
        # The blocks are views' bases, which pickle does not keep: the buffers carry the
        # transitions, and unpickling puts them back into new blocks.
        return {"buffers": self.buffers}

    def __setstate__(self, state: dict) -> None:
        self.buffers = state["buffers"]
        self.allocate()

    def sample(self, batch_size: int, rngs: list[np.random.Generator]) -> Batch:
        """[11] each seed's minibatch of ``batch_size`` transitions from its buffer, drawn
        with its generator, stacked [K, batch_size, ...]."""
        if any(b.size == 0 for b in self.buffers):
            raise ValueError("cannot sample from an empty replay buffer")
        idx = np.stack([rng.integers(0, b.size, size=batch_size)
                        for b, rng in zip(self.buffers, rngs, strict=True)])  # fmt: skip
        seed = np.arange(len(self.buffers))[:, None]  # row k of the block: seed k's buffer
        first = self.buffers[0]
        if not isinstance(first, NStepReplayBuffer):
            return Batch(self.obs[seed, idx], self.act[seed, idx], self.reward[seed, idx],
                         self.next_obs[seed, idx], self.terminated[seed, idx])  # fmt: skip
        ptr = np.array([b.ptr for b in self.buffers])[:, None]
        reward, discount, last = n_step_sums(self.reward, self.episode_end, idx, ptr,
                                             first.n_step, first.gamma)  # fmt: skip
        return Batch(
            self.obs[seed, idx], self.act[seed, idx], reward, self.next_obs[seed, last],
            self.terminated[seed, last], discount,
        )  # fmt: skip
