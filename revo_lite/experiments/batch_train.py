"""DDPG on N vehicles at once: Algorithm 1 with N trajectories per env step.

``revo_lite.ddpg.train`` steps one Gymnasium environment; this loop steps N
episodes of the same method together through the batch-first simulator
(``revo_lite.env.closed_loop.MethodBatch``, the closed loop of the batched evaluation and of
the vector env `revo_lite.env.vector`). Everything else is the same agent, buffer and
update: per step of the batch, [8]-[10] run for all N vehicles (up to N transitions into
the buffer) and then [11]-[15] run ``updates_per_step`` times *per stored transition*, so
the ratio of updates to experience is the paper's whatever N (``updates_per_step`` means
per env step of one vehicle). What N buys is speed: one vectorised simulator step for N
vehicles costs little more than one vehicle's (~1.2x at N = 8,
`benchmarks/speed/bench_simulator.py`), so the env's share of a run shrinks by ~N.

What changes for learning (the updates and their number do not):

* **policy lag**: the N transitions of a step come from one policy, and the N x
  ``updates_per_step`` updates that follow run before the next action; with one env the
  policy changes between every two transitions. The data is up to N x ``updates_per_step``
  updates older than it would be.
* **batch diversity**: the buffer fills with N paths at a time instead of one; the same
  number of transitions covers N times as many paths, each N times shorter in training time.
* the random paths differ from those ``train`` draws (also at N = 1).

Episodes are synchronised: the N vehicles start together on N new random paths and
drive until all of them have failed, reached their path's end, or run for
``episode_steps``; vehicles that ended early wait (their transitions are not stored).
A failure is ``terminated`` (no bootstrap), the time limit and the path end are
truncations (bootstrap), exactly as in ``VelocityControlEnv``.

Why not through the vector env (`revo_lite.env.vector`, the same closed loop with
per-vehicle autoreset, so no vehicle waits): resuming. Synchronised episodes come back
exactly from one seed and the actions since the batch started; with autoreset every
vehicle is somewhere else in its own episode, and a checkpoint would need each one's
generator state and actions since its own start, replayed with staggered restarts. The
waiting costs simulated vehicle-steps that store nothing (many when vehicles fail early),
not updates.

Exploration noise must be i.i.d. per vehicle (Gaussian): one OU process is one
trajectory's. Resuming works as in ``train``: a checkpoint holds the seed of the current
batch of paths and the actions taken so far, and the batch is replayed on resume.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from revo_lite.ddpg import (
    DDPG,
    flush_denormals,
    owed_updates,
    schedule_updates,
    select_action,
    use_torch_threads,
)
from revo_lite.env import EnvConfig, MethodBatch, check_method, is_truncated


def _paths(config: EnvConfig, n: int, seed: int) -> list:
    """N random paths of the batch with this seed (the env's generator, reproducible)."""
    rng = np.random.default_rng(seed)
    return [config.random_path(rng) for _ in range(n)]


class _Episodes:
    """The N synchronised episodes: which vehicles still run, and their returns."""

    def __init__(self, batch: MethodBatch, agent: DDPG, n: int) -> None:
        self.batch, self.agent, self.n = batch, agent, n

    def start(self) -> np.ndarray:
        """[5]-[6] for N vehicles: a new seed, N new paths, initial observations."""
        st = self.agent.train_state
        st.episode_seed = int(self.agent.rng.integers(2**31 - 1))
        st.episode_actions, st.episode_return = [], 0.0
        return self._reset(st.episode_seed)

    def _reset(self, seed: int) -> np.ndarray:
        self.running = np.ones(self.n, dtype=bool)
        self.returns = np.zeros(self.n)
        self.lengths = np.zeros(self.n, dtype=int)  # steps each vehicle drove
        self.failed = np.zeros(self.n, dtype=bool)  # which vehicles' episodes failed
        self.steps = 0
        return self.batch.reset(_paths(self.batch.config, self.n, seed))

    def replay(self) -> np.ndarray:
        """Bring the batch back to the saved state s_t (resume): same paths, same actions."""
        st = self.agent.train_state
        obs = self._reset(st.episode_seed)
        # A checkpoint stores the actions flat, (steps * N, act_dim): regroup by step.
        actions = np.asarray(st.episode_actions, dtype=self.agent.action_low.dtype)
        for action in actions.reshape(-1, self.n, self.agent.act_dim):
            obs, *_ = self.step(action)
        if not np.array_equal(obs, st.obs):
            raise RuntimeError("the batch did not reproduce the saved observation")
        return obs

    def step(self, action: np.ndarray):
        """[9] for all N; returns (next_obs, reward, terminated, stored-mask, batch over)."""
        stored = self.running.copy()  # vehicles whose transition of this step counts
        next_obs, reward, terminated = self.batch.step(action)
        self.steps += 1
        self.returns[stored] += reward[stored]
        self.lengths[stored] += 1
        self.failed |= terminated & stored
        reached_end = self.batch.sim.reached_end
        truncated = is_truncated(terminated, reached_end, self.steps, self.batch.config)
        self.running &= ~(terminated | truncated)  # the env's episode-end rules
        return next_obs, reward, terminated, stored, not self.running.any()


def train_batched(
    agent: DDPG,
    method: str,
    config: EnvConfig,
    n_envs: int,
    total_updates: int,
    *,
    callback: Callable[[DDPG, int], None] | None = None,
    eval_every: int = 1,
    warmup_policy: Callable[[np.ndarray], np.ndarray] | None = None,
) -> dict[str, list]:
    """Train ``agent`` on ``n_envs`` episodes of ``method`` at a time until
    ``agent.n_updates == total_updates`` (a total: resumes like ``train``).

    ``warmup_steps`` counts transitions (n_envs per step of the batch); each step of the
    batch is followed by ``updates_per_step`` updates per transition it stored.
    ``callback`` and ``eval_every`` as in ``train``. Returns ``TrainState.history()`` (one
    return and length per vehicle).
    """
    check_method(method)
    cfg, st = agent.config, agent.train_state
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    if n_envs > 1 and cfg.n_step > 1:
        raise ValueError("n-step returns need one trajectory at a time in the buffer: n_envs=1")
    if n_envs > 1 and cfg.noise == "ou":
        raise ValueError("OU noise is one process for one trajectory: use Gaussian noise")
    use_torch_threads(cfg)
    probe = _paths(config, n_envs, 0)  # the simulator is built once, paths change per batch
    episodes = _Episodes(MethodBatch(method, probe, config), agent, n_envs)
    with flush_denormals():
        obs = episodes.start() if st.obs is None else episodes.replay()
        while agent.n_updates < total_updates:
            if st.pending_updates == 0:
                action = select_action(agent, obs, warmup_policy)  # [8] for every vehicle
                # [9] execute a_t on all N, observe r_t and s_{t+1}
                next_obs, reward, terminated, stored, over = episodes.step(action)
                # [10] store the N transitions of the vehicles that were still driving
                for i in np.flatnonzero(stored):
                    agent.buffer.add(
                        obs[i], agent.env_to_unit(action[i]), reward[i], next_obs[i], terminated[i]
                    )
                obs = next_obs
                # bookkeeping, as in `train`
                st.env_steps += n_envs
                st.episode_actions.append(action)
                if over:  # the batch is done: record each vehicle's episode, start the next
                    st.episode_returns.extend(episodes.returns.tolist())
                    st.episode_lengths.extend(episodes.lengths.tolist())
                    for failed in episodes.failed:  # DDPG-Lagrangian (else nothing), as in train
                        agent.update_multiplier(episode_cost=float(failed))
                    obs = episodes.start()
                st.obs = obs
                schedule_updates(agent, int(stored.sum()))
            owed_updates(agent, total_updates, callback, eval_every)  # [11]-[15], per transition
    return st.history()
