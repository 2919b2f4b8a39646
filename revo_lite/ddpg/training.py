"""The DDPG training loop: Algorithm 1 of Lillicrap et al. 2015 (listed in ``revo_lite.ddpg``).

``train`` runs env steps and network updates, synchronised: after a warm-up of
``config.warmup_steps`` env steps with random (or prior) actions, every env step is followed
by ``config.updates_per_step`` updates. The loop body is Algorithm 1's lines [7]-[15] in
order; what is only there to stop and resume exactly (``TrainState``, saved with the agent)
is marked *bookkeeping* and kept out of the algorithm's lines. ``select_action``,
``schedule_updates`` and ``owed_updates`` are shared with the N-vehicle loop
(``revo_lite.experiments.batch_train``) and with ``train_seeds``, ``train`` for the K seeds
of an agent at once, one sub-environment of a vector env each, one update for all K.
``evaluate_returns`` runs the deterministic policy.

Two process-wide settings while ``train`` runs: denormal floats are flushed to zero
(``flush_denormals``), and torch uses ``config.torch_threads`` threads (default 1). Both are
about speed only (docs/benchmarks.md, "DDPG update").
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from revo_lite.core.progress import progress_bar
from revo_lite.ddpg.agent import DDPG
from revo_lite.ddpg.train_state import TrainState

Callback = Callable[[DDPG, int], None]  # callback(agent, n_updates), every eval_every updates


def use_torch_threads(config) -> None:
    """Set torch's threads (process-wide) to `config.torch_threads` of a `DDPGConfig`; None
    leaves torch's choice. Default 1: two threads gain at most ~30 % on an idle machine and
    collapse to 100-160 ms per update when the other core is busy (docs/benchmarks.md)."""
    if config.torch_threads is not None:
        torch.set_num_threads(config.torch_threads)


@contextmanager
def flush_denormals():
    """Flush denormal floats (|x| < 1.2e-38) to zero inside the block, then restore IEEE.

    Critic weights fed only by dead ReLU units and Adam's first moments decay into that
    range, where x86 arithmetic is much slower (docs/benchmarks.md). The setting is
    process-wide, hence switched off again on the way out (other code, e.g. hypothesis,
    needs IEEE subnormals); it changes only values below 1.2e-38.
    """
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


def _start_episode(env: gym.Env, agent: DDPG) -> np.ndarray:
    """[5] fresh noise process, [6] initial observation s_1 (env seeded from the agent's RNG)."""
    st = agent.train_state
    st.episode_seed = int(agent.rng.integers(2**31 - 1))
    st.episode_actions, st.episode_return = [], 0.0
    agent.noise.reset()
    obs, _ = env.reset(seed=st.episode_seed)
    st.obs = obs
    return obs


def _replay_episode(env: gym.Env, st: TrainState) -> np.ndarray:
    """Bring a fresh ``env`` to the saved s_t: reset with the episode seed, replay its actions."""
    obs, _ = env.reset(seed=st.episode_seed)
    for action in st.episode_actions:
        obs, *_ = env.step(action)
    if not np.array_equal(obs, st.obs):
        raise RuntimeError("env did not reproduce the saved observation: is it deterministic?")
    return obs


def select_action(agent: DDPG, obs: np.ndarray, warmup_policy=None) -> np.ndarray:
    """[8] a_t = mu(s_t) + N_t; during the warm-up uniform random actions, or those of
    ``warmup_policy`` (a prior controller), clipped to the action box. ``obs`` is one
    observation (obs_dim,) or a batch (N, obs_dim); for an agent of K seeds, one
    observation per seed (K, obs_dim), each seed drawing its own random actions."""
    lead = agent.members[0].train_state  # (the seeds of an agent step together)
    if lead.env_steps >= agent.config.warmup_steps:
        return agent.act(obs, explore=True)
    batch_shape = np.shape(obs)[:-1]
    if warmup_policy is None:
        if agent.n_members > 1:
            return np.stack([agent.random_action(k) for k in range(agent.n_members)])
        if not batch_shape:
            return agent.random_action()
        return np.stack([agent.random_action() for _ in range(batch_shape[0])])
    action = np.clip(warmup_policy(obs), agent.action_low, agent.action_high)
    return action.astype(agent.action_low.dtype).reshape(batch_shape + (-1,))


def schedule_updates(agent: DDPG, transitions: int = 1) -> None:
    """After an env step that stored `transitions` transitions per seed (one for one env, up
    to N for N vehicles at once): owe ``updates_per_step`` updates per transition once the
    warm-up is over and the buffer holds a minibatch (bookkeeping: the count survives a
    checkpoint mid-step)."""
    cfg = agent.config
    for member in agent.members:
        st = member.train_state
        if st.env_steps >= cfg.warmup_steps and len(member.buffer) >= cfg.batch_size:
            st.pending_updates = cfg.updates_per_step * transitions


def check_eval_every(eval_every: int) -> None:
    if isinstance(eval_every, bool) or not isinstance(eval_every, int) or eval_every < 1:
        raise ValueError(f"eval_every must be a whole number >= 1, got {eval_every!r}")


def owed_updates(
    agent: DDPG,
    total_updates: int,
    callback: Callback | None = None,
    eval_every: int = 1,
    bar=None,
) -> None:
    """[11]-[15] as often as the last env step still owes, never beyond ``total_updates``
    (one ``agent.update()`` for all its seeds); ``callback(agent, n_updates)`` after every
    ``eval_every``-th update."""
    check_eval_every(eval_every)
    lead = agent.members[0].train_state
    while lead.pending_updates > 0 and agent.n_updates < total_updates:
        losses = agent.update()  # [11]-[15]
        if agent.n_members == 1:  # (a one-seed agent reports floats, K seeds lists)
            losses = {name: [value] for name, value in losses.items()}
        for k, member in enumerate(agent.members):
            st = member.train_state
            st.pending_updates -= 1
            st.critic_losses.append(losses["critic_loss"][k])
            st.actor_losses.append(losses["actor_loss"][k])
        if bar is not None:
            bar.update(1)
        if callback is not None and agent.n_updates % eval_every == 0:
            callback(agent, agent.n_updates)


def train(
    env: gym.Env,
    agent: DDPG,
    total_updates: int,
    *,
    callback: Callback | None = None,
    eval_every: int = 1,
    warmup_policy: Callable[[np.ndarray], np.ndarray] | None = None,
    progress: bool = False,
) -> dict[str, list]:
    """Train ``agent`` on ``env`` until ``agent.n_updates == total_updates``; return the history.

    ``total_updates`` is a *total*, not an increment: after ``load_agent`` the same call
    continues an interrupted run where it stopped. Env steps = warmup_steps + updates /
    updates_per_step. ``callback(agent, n_updates)`` runs after every ``eval_every``-th
    update (to evaluate or ``agent.save``); it must not step ``env`` - use another env to
    evaluate. ``warmup_policy(obs) -> action`` replaces the uniform random warm-up actions
    (e.g. a prior controller); for exact resumes it must be deterministic.

    Returns ``TrainState.history()``: episode returns and lengths (exploration on, warm-up
    included) and the critic / actor loss of every update.
    """
    if agent.n_members > 1:
        raise ValueError(f"train steps one env for one seed; the agent has {agent.n_members} "
                         "seeds: train_seeds steps a vector env, one sub-env each")  # fmt: skip
    cfg, st = agent.config, agent.train_state
    check_eval_every(eval_every)
    use_torch_threads(cfg)
    with flush_denormals():
        # [4]-[6] a new episode; bookkeeping: or the episode a checkpoint stopped in
        obs = _start_episode(env, agent) if st.obs is None else _replay_episode(env, st)
        bar = progress_bar(
            total=total_updates, initial=agent.n_updates, disable=not progress, desc="DDPG"
        )
        while agent.n_updates < total_updates:  # [7] env steps (episodes restart inside)
            if st.pending_updates == 0:  # bookkeeping: > 0 only if we stopped mid-step
                action = select_action(agent, obs, warmup_policy)  # [8]
                next_obs, reward, terminated, truncated, _ = env.step(action)  # [9]
                # [10] store (s_t, a_t, r_t, s_{t+1}, terminated). Only `terminated` stops the
                # bootstrap in [12]; a time-limit truncation keeps it (see critic_target) and
                # only ends an n-step return.
                agent.buffer.add(
                    obs, agent.env_to_unit(action), reward, next_obs, terminated, truncated
                )
                obs = next_obs
                # bookkeeping: where the episode is, for the history and for resuming
                st.env_steps += 1
                st.episode_actions.append(action)
                st.episode_return += float(reward)
                if terminated or truncated:  # episode over: record it, then [4]-[6] again
                    st.episode_returns.append(st.episode_return)
                    st.episode_lengths.append(len(st.episode_actions))
                    # DDPG-Lagrangian (else nothing): the episode's cost sum_t c_t is its
                    # failure indicator, since only a failure terminates an episode
                    agent.update_multiplier(episode_cost=float(terminated))
                    bar.set_postfix(episode_return=f"{st.episode_return:.1f}", refresh=False)
                    obs = _start_episode(env, agent)
                st.obs = obs  # s_t, kept for checkpoints
                schedule_updates(agent)
            owed_updates(agent, total_updates, callback, eval_every, bar)  # [11]-[15]
        bar.close()
    return st.history()


# --------------------------------------------------------------------------- K seeds at once


def check_seed_envs(envs: gym.vector.VectorEnv, n_members: int) -> None:
    """``train_seeds`` needs one sub-environment per seed, none of which resets itself."""
    if not isinstance(envs, gym.vector.VectorEnv) or envs.num_envs != n_members:
        raise ValueError(f"train_seeds needs a vector env of {n_members} sub-environments, one "
                         f"per seed, got {envs!r}")  # fmt: skip
    if envs.metadata.get("autoreset_mode") != AutoresetMode.DISABLED:
        raise ValueError("train_seeds restarts each seed's episodes itself: make the vector env "
                         "with autoreset_mode=AutoresetMode.DISABLED")  # fmt: skip


def _start_seed_episodes(envs: gym.vector.VectorEnv, agent: DDPG, rows: np.ndarray) -> np.ndarray:
    """[5]-[6] for the seeds ``rows`` (bool (K,)): each a new episode seed from its own
    generator, a fresh noise process and its sub-env reset with that seed, as
    ``_start_episode`` does for one env. The observations of all K (the others unchanged)."""
    seeds: list[int | None] = [None] * agent.n_members
    for k in np.flatnonzero(rows):
        member = agent.members[k]
        st = member.train_state
        st.episode_seed = int(member.rng.integers(2**31 - 1))
        st.episode_actions, st.episode_return = [], 0.0
        member.noise.reset()
        seeds[k] = st.episode_seed
    return _reset_rows(envs, seeds, rows)


def _reset_rows(envs: gym.vector.VectorEnv, seeds: list, rows: np.ndarray) -> np.ndarray:
    """Reset the sub-environments ``rows`` (bool (K,)), sub-env k with ``seeds[k]``; the
    observations of all K (the others unchanged)."""
    chosen = [seed if row else None for seed, row in zip(seeds, rows, strict=True)]
    options = None if rows.all() else {"reset_mask": rows.copy()}
    obs, _ = envs.reset(seed=chosen, options=options)
    return obs


def _replay_seed_episodes(envs: gym.vector.VectorEnv, agent: DDPG) -> np.ndarray:
    """Bring the K sub-environments back to each seed's saved s_t (resume): sub-env k is
    reset with its episode's seed and replays its actions. The K step together, so seed k's
    episode, L_k steps long so far, restarts at step L - L_k of the replay (L the longest);
    until then its sub-env drives with zero actions, and is reset whenever that ends it."""
    members, n = agent.members, agent.n_members
    episodes = [m.train_state for m in members]
    lengths = np.array([len(st.episode_actions) for st in episodes])
    longest = int(lengths.max())
    seeds = [st.episode_seed for st in episodes]
    obs = _reset_rows(envs, seeds, np.ones(n, dtype=bool))
    for t in range(longest + 1):
        starting = lengths == longest - t  # the seeds whose episode begins at this step
        if t > 0 and starting.any():
            obs = _reset_rows(envs, seeds, starting)
        if t == longest:
            break
        action = np.zeros((n, agent.act_dim), dtype=agent.action_low.dtype)
        replaying = t >= longest - lengths
        for k in np.flatnonzero(replaying):
            action[k] = episodes[k].episode_actions[t - (longest - lengths[k])]
        obs, _, terminated, truncated, _ = envs.step(action)
        ended = terminated | truncated
        if (ended & replaying).any():
            raise RuntimeError("a sub-env ended an episode that was going on: is it deterministic?")
        if ended.any():  # a waiting one: keep it drivable until its episode begins
            obs = _reset_rows(envs, seeds, ended)
    for k, st in enumerate(episodes):
        if not np.array_equal(obs[k], st.obs):
            raise RuntimeError(f"sub-env {k} did not reproduce seed {members[k].seed}'s saved "
                               "observation: is the env deterministic?")  # fmt: skip
    return obs


def train_seeds(
    envs: gym.vector.VectorEnv,
    agent: DDPG,
    total_updates: int,
    *,
    callback: Callback | None = None,
    eval_every: int = 1,
    warmup_policy: Callable[[np.ndarray], np.ndarray] | None = None,
    progress: bool = False,
) -> list[dict[str, list]]:
    """Train the K seeds of ``agent`` together until ``agent.n_updates == total_updates``
    (a total, as in ``train``); return each seed's history.

    Seed k drives sub-environment k of ``envs``, a vector env of K sub-environments that do
    not reset themselves (``autoreset_mode=AutoresetMode.DISABLED``). The loop is
    ``train``'s, for K seeds: [8]-[10] for each seed, one env step of all K, then the
    ``updates_per_step`` updates, each one ``agent.update()`` for all K. A seed's episode
    ends and restarts on its own, its sub-env reset with an episode seed from the seed's
    generator as ``train`` resets its env. Everything random is the seed's own (noise,
    warm-up actions, episode seeds, minibatches), drawn in ``train``'s order, so seed k
    meets the episodes, actions and minibatches it meets alone in ``train`` (bitwise, where
    the stacked networks are: ``stacked.py``; tests/test_seeds.py). ``callback(agent,
    n_updates)`` and ``eval_every`` as in ``train``; a resumed agent (``load_seeds``) picks
    up every seed's episode where it stopped (``_replay_seed_episodes``).
    """
    members, n = agent.members, agent.n_members
    check_seed_envs(envs, n)
    check_eval_every(eval_every)
    use_torch_threads(agent.config)
    with flush_denormals():
        if all(m.train_state.obs is None for m in members):  # [4]-[6] every seed's first episode
            obs = _start_seed_episodes(envs, agent, np.ones(n, dtype=bool))
        else:  # bookkeeping: or the episodes a checkpoint stopped in
            obs = _replay_seed_episodes(envs, agent)
        bar = progress_bar(
            total=total_updates, initial=agent.n_updates, disable=not progress, desc="DDPG"
        )
        while agent.n_updates < total_updates:  # [7] env steps (episodes restart inside)
            if members[0].train_state.pending_updates == 0:  # (> 0 only if stopped mid-step)
                action = select_action(agent, obs, warmup_policy)  # [8] for each seed
                next_obs, reward, terminated, truncated, _ = envs.step(action)  # [9] all K
                ended = terminated | truncated
                for k, member in enumerate(members):  # [10] and bookkeeping, seed by seed
                    st = member.train_state
                    member.buffer.add(obs[k], agent.env_to_unit(action[k]), reward[k],
                                      next_obs[k], terminated[k], truncated[k])  # fmt: skip
                    st.env_steps += 1
                    st.episode_actions.append(action[k])
                    st.episode_return += float(reward[k])
                    if ended[k]:  # this seed's episode is over: record it, as in `train`
                        st.episode_returns.append(st.episode_return)
                        st.episode_lengths.append(len(st.episode_actions))
                        agent.update_multiplier(episode_cost=float(terminated[k]), member=k)
                obs = next_obs
                if ended.any():  # [4]-[6] again for the seeds whose episode ended
                    obs = _start_seed_episodes(envs, agent, ended)
                for k, member in enumerate(members):
                    member.train_state.obs = obs[k]  # s_t, kept for checkpoints
                schedule_updates(agent)
            owed_updates(agent, total_updates, callback, eval_every, bar)  # [11]-[15], all K
        bar.close()
    return [member.train_state.history() for member in members]


def evaluate_returns(env: gym.Env, agent: DDPG, n_episodes: int = 10, seed: int = 0) -> list[float]:
    """Returns of ``n_episodes`` with the deterministic policy a = mu(s), env seeds seed + i.

    Does not touch the agent's RNG, noise or training state (so it can run in a callback).
    """
    returns = []
    for i in range(n_episodes):
        obs, _ = env.reset(seed=seed + i)
        episode_return, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs, explore=False))
            episode_return += float(reward)
            done = terminated or truncated
        returns.append(episode_return)
    return returns
