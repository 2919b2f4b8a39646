"""The DDPG agent of Algorithm 1 (Lillicrap et al. 2015; listed in ``revo_lite.ddpg``).

Read top to bottom: [1]-[3] are in ``DDPG.__init__``, [8] in ``act``, [11]-[15] in
``update``, one named step per line, as Spinning Up's ddpg.py (``compute_loss_q``,
``compute_loss_pi``, ``update``) and Stable-Baselines3's td3.py shape them. The loop
around them is ``training.py``.

Two options the presets use are part of this agent, each a few lines:

* n-step returns (``DDPGConfig.n_step`` > 1): the buffer of [3] is a
  ``replay.NStepReplayBuffer``, whose minibatches carry the n-step return and its
  discount gamma^m (``update`` is the same: [12] takes the batch's discount);
* a Polyak-averaged evaluation actor (``policy_average_tau`` tau_avg > 0):
  mu_avg <- tau_avg mu + (1 - tau_avg) mu_avg on every actor step ([15]), and the
  deterministic policy - ``act(explore=False)``, evaluations, checkpoints, shipped
  policies - is mu_avg; exploration still uses mu, so what is learned is unchanged. An
  average over ~1/tau_avg updates smooths the swings of the online actor between
  checkpoints (Polyak & Juditsky 1992; in deep RL Nikishin, Izmailov, Athiwaratkun et
  al. 2018, "Improving stability in deep reinforcement learning with weight averaging").

K seeds at once. An agent holds the K seeds it is given (``make_agent(config, env,
seed=(0, 1, 2, 3, 4))``; one seed is K = 1): each seed's own generator, noise, replay
buffer and training state (a ``Member``), and its networks stacked with the other seeds'
(``stacked.py``: member k of every network is seed k's); the K buffers keep their
transitions in one block of memory (``replay.SeedReplay``), so that [11] gathers the K
minibatches at once. ``update`` then runs once for all K: the minibatches stacked
[K, B, ...], each seed's losses its own mean over its B rows, and one Adam step on their
sum, which is K Adam steps, since the seeds share no weight.
A seed trained with others computes bitwise what it computes alone (tests/test_seeds.py);
with one seed the networks are the plain ``Actor`` and ``Critic``, whose layers map
[1, B, in] to [1, B, out] as they map [B, in] to [B, out].

The variants are subclasses in ``revo_lite.ddpg.extensions`` (``TD3``, ``DDPGLagrangian``,
...), each overriding the hooks where it acts and calling ``super()``: ``make_buffer``,
``sample`` ([11]), ``target_action`` and ``target_q`` ([12]), ``compute_loss_q`` and
``after_critic_step`` ([13]), ``actor_turn``, ``actor_objective`` and ``compute_loss_pi``
([14]), ``update_targets`` ([15]). ``make_agent(config, ...)`` (``factory.py``) builds the
one a config asks for. A checkpoint holds everything of one seed (``state_dict``; of seed k of
K, ``member_state_dict(k)``), so ``train(N)`` == ``train(N/2); save; load_agent; train(N)``
bitwise, and a K-seed run's checkpoints are K one-seed checkpoints (``load_seeds``).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import gymnasium as gym
import numpy as np
import torch

from revo_lite.ddpg import checkpoint
from revo_lite.ddpg.config import DDPGConfig
from revo_lite.ddpg.parts import (
    Actor,
    Critic,
    GaussianNoise,
    OUNoise,
    critic_target,
    polyak_update,
    tracked_tensors,
)
from revo_lite.ddpg.replay import (
    Batch,
    NStepReplayBuffer,
    ReplayBuffer,
    SeedReplay,
    stack_batches,
)
from revo_lite.ddpg.stacked import (
    load_network_state,
    load_optimizer_state,
    network_state,
    optimizer_state,
    stack_networks,
)
from revo_lite.ddpg.train_state import TrainState


def target_copy(net: torch.nn.Module) -> torch.nn.Module:
    """[2] a target network: an exact copy theta' <- theta, never trained directly."""
    return copy.deepcopy(net).requires_grad_(False).eval()


def set_requires_grad(params: list[torch.nn.Parameter], on: bool) -> None:
    for p in params:
        p.requires_grad_(on)


def adam_step(optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
    """One gradient step of ``optimizer`` on ``loss``."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()


def critic_adam(config: DDPGConfig, *critics: Critic) -> torch.optim.Adam:
    """One Adam over the parameters of ``critics``, with the critic's lr and L2: weight_decay
    c adds c theta to the gradient, the gradient of the paper's L2 penalty (c / 2) |theta|^2.
    fused=True: the whole step in one kernel."""
    params = [p for critic in critics for p in critic.parameters()]
    return torch.optim.Adam(params, config.critic_lr, weight_decay=config.critic_weight_decay,
                            fused=True)  # fmt: skip


def as_tensors(b: Batch, gamma: float) -> Batch:
    """A numpy minibatch as tensors; ``discount`` is [12]'s gamma (per row: gamma^m)."""
    t = Batch(*(x if x is None else torch.from_numpy(x) for x in b))
    return t._replace(discount=gamma if t.discount is None else t.discount)


def seed_tuple(seed: int | Sequence[int]) -> tuple[int, ...]:
    """(seed,) for one seed, or the K seeds, which must differ."""
    seeds = (int(seed),) if isinstance(seed, int | np.integer) else tuple(int(s) for s in seed)
    if not seeds or len(set(seeds)) < len(seeds):
        raise ValueError(f"an agent's seeds must differ (and be at least one), got {seed!r}")
    return seeds


@dataclass
class Member:
    """What one seed of an agent holds of its own (its networks are member k of the agent's
    stacked networks). All its randomness after initialisation comes from ``rng``: the
    noise N, the warm-up actions, its minibatches and its episode seeds, so that a seed
    trained with others draws the numbers it draws alone."""

    seed: int
    rng: np.random.Generator
    noise: OUNoise | GaussianNoise  # [5]'s random process N
    buffer: ReplayBuffer  # [3] its replay buffer R
    train_state: TrainState = field(default_factory=TrainState)  # where its training loop is
    last_actor_loss: float = float("nan")  # its actor's loss of its last step


class DDPG:
    """DDPG: actor, critic, their targets, optimisers; per seed a replay buffer and noise."""

    variant: ClassVar[str | None] = None  # the DDPGConfig.variants() name a subclass runs

    def __init__(
        self, obs_dim: int, action_low, action_high, config: DDPGConfig, seed: int | Sequence[int]
    ):
        self.action_low = np.asarray(action_low).reshape(-1)
        self.action_high = np.asarray(action_high).reshape(-1)
        checkpoint.check_arguments(obs_dim, self.action_low, self.action_high, config)
        check_runs(self, config)
        self.obs_dim, self.act_dim = int(obs_dim), self.action_low.size
        self.config, self.seeds = config, seed_tuple(seed)
        cfg = config

        # Network init from one generator per seed (no global torch state).
        self.init_gens = [torch.Generator().manual_seed(s) for s in self.seeds]
        # [1] actor mu(s | theta_mu) and critic Q(s, a | theta_Q)
        self.actor, self.critic = self.new_actor(), self.new_critic()
        # [2] target networks Q', mu' with theta' <- theta; their tensors [15] moves, collected once
        self.critic_targ, self.actor_targ = target_copy(self.critic), target_copy(self.actor)
        self.critic_tracked = tracked_tensors(self.critic_targ, self.critic)
        self.actor_tracked = tracked_tensors(self.actor_targ, self.actor)
        self.critic_params = list(self.critic.parameters())  # frozen in [14], listed once
        # mu_avg, the evaluated actor (policy_average_tau > 0), starts as mu
        self.actor_avg = target_copy(self.actor) if cfg.policy_average_tau > 0 else None
        if self.actor_avg is not None:
            self.avg_tracked = tracked_tensors(self.actor_avg, self.actor)

        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = critic_adam(cfg, self.critic)
        # [3] and [5] per seed: all randomness after initialisation comes from its generator
        self.members = [self.make_member(s) for s in self.seeds]
        # ... and with K > 1 their buffers in one block, to draw the K minibatches of [11] at
        # once (one seed samples its buffer itself; the variants' buffers, with costs or
        # priorities, are sampled seed by seed)
        buffers = [member.buffer for member in self.members]
        grouped = len(buffers) > 1 and SeedReplay.holds(buffers)
        self.replay = SeedReplay(buffers) if grouped else None
        self.n_updates = 0  # updates done (the current one included, inside `update`)

    def make_member(self, seed: int) -> Member:
        """A seed's own part: its generator, noise process N and replay buffer R."""
        cfg, rng = self.config, np.random.default_rng(seed)
        if cfg.noise == "ou":
            noise = OUNoise(self.act_dim, rng, cfg.ou_theta, cfg.noise_sigma, cfg.ou_dt)
        else:
            noise = GaussianNoise(self.act_dim, rng, cfg.noise_sigma)
        return Member(seed, rng, noise, self.make_buffer())

    # ------------------------------------------------------------- one seed's agent
    @property
    def n_members(self) -> int:
        """K, the number of seeds."""
        return len(self.members)

    def only_member(self) -> Member:
        if self.n_members > 1:
            raise ValueError(f"this agent has {self.n_members} seeds: ask agent.members[k]")
        return self.members[0]

    @property
    def seed(self) -> int:
        """A one-seed agent's seed (``seeds``: all of them)."""
        return self.only_member().seed

    @property
    def rng(self) -> np.random.Generator:
        """A one-seed agent's generator (``members[k].rng``: seed k's)."""
        return self.only_member().rng

    @property
    def noise(self) -> OUNoise | GaussianNoise:
        return self.only_member().noise

    @property
    def buffer(self) -> ReplayBuffer:
        return self.only_member().buffer

    @property
    def train_state(self) -> TrainState:
        return self.only_member().train_state

    @property
    def last_actor_loss(self) -> float:
        return self.only_member().last_actor_loss

    # ------------------------------------------------------------------ what it is built of
    def make_actor(self, init_gen: torch.Generator) -> Actor:
        """[1] one seed's new actor mu(s), initialised from its init generator (batch norm, if
        on, uses running statistics except inside ``update``)."""
        cfg = self.config
        return Actor(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.batch_norm, cfg.final_layer_init,
            init_gen,
        ).eval()  # fmt: skip

    def make_critic(self, init_gen: torch.Generator) -> Critic:
        """[1] one seed's new critic Q(s, a), initialised from its init generator."""
        cfg = self.config
        return Critic(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.critic_action_layer,
            cfg.batch_norm, cfg.final_layer_init, init_gen, cfg.critic_layer_norm,
        ).eval()  # fmt: skip

    def new_actor(self):
        """[1] an actor per seed, stacked: [K, B, obs_dim] -> [K, B, act_dim]."""
        return stack_networks([self.make_actor(gen) for gen in self.init_gens])

    def new_critic(self):
        """[1] a critic per seed, stacked: ([K, B, obs_dim], [K, B, act_dim]) -> [K, B]."""
        return stack_networks([self.make_critic(gen) for gen in self.init_gens])

    def make_buffer(self) -> ReplayBuffer:
        """[3] the replay buffer R: one-step transitions, or n-step returns (n_step > 1)."""
        cfg = self.config
        if cfg.n_step > 1:
            return NStepReplayBuffer(self.obs_dim, self.act_dim, cfg.buffer_size, cfg.n_step,
                                     cfg.gamma)  # fmt: skip
        return ReplayBuffer(self.obs_dim, self.act_dim, cfg.buffer_size)

    def learners(self) -> list[torch.nn.Module]:
        """The networks ``update`` trains."""
        return [self.actor, self.critic]

    def learning(self, on: bool) -> None:
        """Batch norm (if on) uses batch statistics while the learners learn, running ones
        otherwise (when acting and in the targets)."""
        if self.config.batch_norm:
            for net in self.learners():
                net.train(on)

    @classmethod
    def from_env(cls, env: gym.Env | gym.vector.VectorEnv, config: DDPGConfig, seed: int) -> DDPG:
        """An agent sized for ``env`` (1-D Box observations, Box actions with finite bounds);
        for a vector env, for one of its sub-environments."""
        if isinstance(env, gym.vector.VectorEnv):
            obs_space, act_space = env.single_observation_space, env.single_action_space
        else:
            obs_space, act_space = env.observation_space, env.action_space
        if not (isinstance(obs_space, gym.spaces.Box) and len(obs_space.shape) == 1):
            raise ValueError(f"need a 1-D Box observation space, got {obs_space}")
        if not isinstance(act_space, gym.spaces.Box):
            raise ValueError(f"DDPG needs a Box action space, got {act_space}")
        return cls(obs_space.shape[0], act_space.low, act_space.high, config, seed)

    # ---------------------------------------------------------------------------- actions
    def unit_to_env(self, a_unit: np.ndarray) -> np.ndarray:
        """[-1, 1] -> [low, high]:  a = low + (u + 1) / 2 * (high - low), clipped, env dtype."""
        a = self.action_low + (np.asarray(a_unit, np.float64) + 1.0) * 0.5 * (
            self.action_high - self.action_low
        )
        return np.clip(a, self.action_low, self.action_high).astype(self.action_low.dtype)

    def env_to_unit(self, a_env: np.ndarray) -> np.ndarray:
        """[low, high] -> [-1, 1], the inverse of ``unit_to_env`` (what the critic sees)."""
        span = self.action_high - self.action_low
        u = 2.0 * (np.asarray(a_env, np.float64) - self.action_low) / span - 1.0
        return np.clip(u, -1.0, 1.0).astype(np.float32)

    def random_action(self, member: int = 0) -> np.ndarray:
        """Uniform over the action box (warm-up), from seed ``member``'s generator."""
        rng = self.members[member].rng
        return self.unit_to_env(rng.uniform(-1.0, 1.0, self.act_dim))

    @property
    def policy_actor(self) -> Actor:
        """The actor of the deterministic policy (evaluations, checkpoints), mu, or mu_avg when
        the policy is averaged."""
        return self.actor if self.actor_avg is None else self.actor_avg

    def exploration_noise(self, n: int | None, member: int = 0) -> np.ndarray:
        """N_t of seed ``member``: one sample of its noise process (n None), or n i.i.d.
        (Gaussian) samples."""
        noise = self.members[member].noise
        if n is None:
            return noise.sample()
        if isinstance(noise, OUNoise):
            raise ValueError("OU noise is one process for one trajectory: act one obs")
        return np.stack([noise.sample() for _ in range(n)])

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """[8] a = mu(s) (+ N if ``explore``), inside the action box.

        One seed: ``obs`` of shape (obs_dim,) gives (act_dim,); (B, obs_dim) gives
        (B, act_dim). K seeds: ``obs`` (K, obs_dim), one observation per seed, gives
        (K, act_dim), seed k's action from its actor and its noise. With ``explore`` each
        call advances the noise process(es). Without, mu is ``policy_actor``.
        """
        obs = np.asarray(obs, dtype=np.float32)
        one_each = obs.ndim == 1 or self.n_members > 1  # one observation per seed
        if self.n_members > 1 and obs.shape != (self.n_members, self.obs_dim):
            raise ValueError(f"{self.n_members} seeds act on ({self.n_members}, {self.obs_dim}) "
                             f"observations, one each; got {obs.shape}")  # fmt: skip
        rows = obs.reshape(self.n_members, -1, self.obs_dim)  # [K, B, obs_dim]
        actor = self.actor if explore else self.policy_actor
        with torch.no_grad():
            a = actor(torch.as_tensor(rows)).numpy()  # [K, B, act_dim]
        if explore:  # noise may leave [-1, 1]; the env must not
            n = None if one_each else rows.shape[1]
            noise = [self.exploration_noise(n, k) for k in range(self.n_members)]
            a = np.clip(a + np.reshape(noise, a.shape), -1.0, 1.0)
        return self.unit_to_env(a).reshape(obs.shape[:-1] + (self.act_dim,))

    def member_policy(self, member: int = 0):
        """Seed ``member``'s deterministic policy, obs (B, obs_dim) -> actions (B, act_dim):
        a plain ``Actor`` with its weights of ``policy_actor`` (evaluations: exactly the
        numbers a one-seed agent's ``act(obs, explore=False)`` gives)."""
        actor = self.make_actor(torch.Generator())  # the weights are replaced next
        actor.load_state_dict(network_state(self.policy_actor, member))

        def policy(obs: np.ndarray) -> np.ndarray:
            obs = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs_dim)
            with torch.no_grad():
                return self.unit_to_env(actor(torch.as_tensor(obs)).numpy())

        return policy

    def seeds_policy(self):
        """Every seed's deterministic policy at once: obs (K * B, obs_dim), B rows per seed
        one after the other, -> actions (K * B, act_dim), seed k's rows from its
        ``policy_actor`` (one forward of the stacked networks: the numbers of
        ``member_policy(k)`` for B >= 8 rows, ``stacked.py``)."""

        def policy(obs: np.ndarray) -> np.ndarray:
            obs = np.asarray(obs, dtype=np.float32).reshape(self.n_members, -1, self.obs_dim)
            with torch.no_grad():
                a = self.policy_actor(torch.as_tensor(obs)).numpy()
            return self.unit_to_env(a).reshape(-1, self.act_dim)

        return policy

    def policy_state_dict(self, member: int = 0) -> dict:
        """Seed ``member``'s evaluated actor and its critic, as a run's policies/ file holds
        them (the plain ``Actor`` / ``Critic`` state dicts)."""
        return {"actor": network_state(self.policy_actor, member),
                "critic": network_state(self.critic, member)}  # fmt: skip

    # ----------------------------------------------------------------------------- update
    def update(self, batch: Batch | None = None) -> dict:
        """One update, lines [11]-[15], for every seed at once, on sampled minibatches (or on
        ``batch``, [K, B, ...], or [B, ...] for one seed: lesson 03 does one update by hand
        on the same minibatch). Returns the losses and the mean Q: floats for one seed,
        lists of K floats for K seeds."""
        self.n_updates += 1  # this is update number n_updates (TD3's delay counts them)
        if batch is not None and self.n_members == 1 and batch.obs.ndim == 2:
            batch = stack_batches([batch])
        t = as_tensors(self.sample() if batch is None else batch, self.config.gamma)  # [11]
        self.learning(True)  # batch norm (if on): batch statistics while learning

        # [12] y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1})), no gradient
        with torch.no_grad():
            next_act = self.target_action(t.next_obs)
            y = critic_target(t.reward, t.terminated, self.target_q(t.next_obs, next_act),
                              t.discount)  # fmt: skip
        # [13] one Adam step of the critic on L = 1/N sum_i (y_i - Q(s_i, a_i))^2, each seed's
        # own; their sum, since the seeds share no weight
        loss_q, q = self.compute_loss_q(t, y)
        adam_step(self.critic_opt, loss_q.sum())
        info = {"critic_loss": loss_q.tolist(), "q_mean": q.mean(dim=-1).tolist()}
        info |= self.after_critic_step(t, next_act, y, q)  # DDPG: nothing more

        # [14] one Adam step of the actor on -1/N sum_i Q(s_i, mu(s_i)), on its turns; the
        # critic is frozen meanwhile: it only passes the gradient through
        actor_turn = self.actor_turn()
        if actor_turn:
            set_requires_grad(self.critic_params, False)
            loss_pi = self.compute_loss_pi(t.obs, self.actor(t.obs))
            adam_step(self.actor_opt, loss_pi.sum())
            set_requires_grad(self.critic_params, True)
            for member, loss in zip(self.members, loss_pi.tolist(), strict=True):
                member.last_actor_loss = loss
        # [15] the targets follow: theta' <- tau theta + (1 - tau) theta'
        self.update_targets(actor_turn)

        self.learning(False)
        info["actor_loss"] = [member.last_actor_loss for member in self.members]
        return info if self.n_members > 1 else {name: v[0] for name, v in info.items()}

    # ------------------------------------------------------------- the update's hooks
    def sample(self) -> Batch:
        """[11] sample a random minibatch of N transitions from R: each seed's from its own,
        with its generator, stacked [K, N, ...]."""
        n = self.config.batch_size
        if self.replay is not None:  # the same minibatches, drawn in one gather
            return self.replay.sample(n, [m.rng for m in self.members])
        return stack_batches([m.buffer.sample(n, m.rng) for m in self.members])

    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        """[12]'s a' = mu'(s') of the target actor."""
        return self.actor_targ(next_obs)

    def target_q(self, next_obs: torch.Tensor, next_act: torch.Tensor) -> torch.Tensor:
        """[12]'s Q'(s', a') of the target critic."""
        return self.critic_targ(next_obs, next_act)

    def compute_loss_q(self, t: Batch, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """[13] L = 1/N sum_i (y_i - Q(s_i, a_i))^2 of each seed [K], and Q(s_i, a_i) [K, N]."""
        q = self.critic(t.obs, t.act)
        shape = (self.n_members, self.config.batch_size)
        assert q.shape == y.shape == shape, (q.shape, y.shape)  # [K, B] vs [K, B, 1]
        # (a [K, B, 1] Q against the [K, B] y would broadcast: lesson 03's planted bug)
        return ((q - y) ** 2).mean(dim=-1), q

    def after_critic_step(
        self, t: Batch, next_act: torch.Tensor, y: torch.Tensor, q: torch.Tensor
    ) -> dict[str, float]:
        """What a variant learns from the minibatch once the critic has stepped (a cost
        critic, new priorities), with [12]'s a' and y and [13]'s Q; DDPG: nothing."""
        return {}

    def actor_turn(self) -> bool:
        """Whether this update moves the actor ([14]) and the targets ([15]): every one."""
        return True

    def actor_objective(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """[14]'s objective per state, Q(s_i, mu(s_i)): the actor climbs it."""
        return self.critic(obs, mu)

    def compute_loss_pi(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """[14]'s loss -1/N sum_i Q(s_i, mu(s_i)) of each seed [K]: minimising it lets
        autograd form exactly the sampled policy gradient grad_a Q * grad_theta mu."""
        return -self.actor_objective(obs, mu).mean(dim=-1)

    def update_targets(self, actor_turn: bool) -> None:
        """[15] theta' <- tau theta + (1 - tau) theta' for the critic's and the actor's
        targets on the actor's turns, and mu_avg <- tau_avg mu + (1 - tau_avg) mu_avg."""
        if actor_turn:
            polyak_update(*self.critic_tracked, self.config.tau)
            polyak_update(*self.actor_tracked, self.config.tau)
            if self.actor_avg is not None:
                polyak_update(*self.avg_tracked, self.config.policy_average_tau)

    def update_multiplier(self, episode_cost: float, member: int = 0) -> None:
        """After a training episode of seed ``member`` with cost ``episode_cost``: nothing
        (DDPG-Lagrangian moves that seed's multiplier here)."""

    # ------------------------------------------------------------------------ checkpoints
    def member_state_dict(self, k: int) -> dict:
        """Everything of seed k, as a one-seed agent's checkpoint holds it: config,
        networks, optimisers, RNG, noise, buffer, the loop's state (tensors and plain values
        only: ``checkpoint.py`` writes and reads it)."""
        networks = ["actor", "critic", "actor_targ", "critic_targ"]
        if self.actor_avg is not None:
            networks.append("actor_avg")
        member = self.members[k]
        return {
            "config": self.config.to_dict(),
            "obs_dim": self.obs_dim,
            "action_low": torch.from_numpy(self.action_low.copy()),
            "action_high": torch.from_numpy(self.action_high.copy()),
            "seed": member.seed,
            **{name: network_state(getattr(self, name), k) for name in networks},
            **{
                name: optimizer_state(getattr(self, name), k, self.n_members)
                for name in ("actor_opt", "critic_opt")
            },  # fmt: skip
            "last_actor_loss": member.last_actor_loss,
            "n_updates": self.n_updates,
            "rng": member.rng.bit_generator.state,
            "noise": member.noise.state_dict(),
            "buffer": member.buffer.state_dict(),
            "train_state": member.train_state.state_dict(self.act_dim, self.action_low.dtype),
        }

    def load_member_state_dict(self, k: int, state: dict) -> None:
        """The inverse of ``member_state_dict(k)``, on an agent built with the same config
        (and seed k as ``state``'s seed); the update counts of all seeds must agree."""
        if state["seed"] != self.seeds[k]:
            raise ValueError(f"a checkpoint of seed {state['seed']} for seed {self.seeds[k]}")
        if k > 0 and state["n_updates"] != self.n_updates:
            raise ValueError(f"the seeds step together: a checkpoint at {state['n_updates']} "
                             f"updates for an agent at {self.n_updates}")  # fmt: skip
        networks = ["actor", "critic", "actor_targ", "critic_targ"]
        if self.actor_avg is not None:
            networks.append("actor_avg")
        for name in networks:
            load_network_state(getattr(self, name), k, state[name])
        for name in ("actor_opt", "critic_opt"):
            load_optimizer_state(getattr(self, name), k, self.n_members, state[name])
        member = self.members[k]
        member.last_actor_loss, self.n_updates = state["last_actor_loss"], state["n_updates"]
        member.rng.bit_generator.state = state["rng"]  # its noise process shares this generator
        member.noise.load_state_dict(state["noise"])
        member.buffer.load_state_dict(state["buffer"])
        member.train_state = TrainState.from_state_dict(state["train_state"])

    def state_dict(self) -> dict:
        """Everything of a one-seed agent (``member_state_dict``)."""
        self.only_member()
        return self.member_state_dict(0)

    def load_state_dict(self, state: dict) -> None:
        """The inverse of ``state_dict``, on a one-seed agent built with the same config."""
        self.only_member()
        self.load_member_state_dict(0, state)

    def save(self, path: str | os.PathLike, member: int = 0) -> None:
        """Write the complete agent + training state of seed ``member`` (of a one-seed
        agent: its only one) to ``path`` atomically (read it back with ``load_agent``, K
        seeds' files with ``load_seeds``)."""
        checkpoint.write(self.member_state_dict(member), path)


def check_runs(agent: DDPG, config: DDPGConfig) -> None:
    """Refuse to build ``agent`` for a config whose variant it is not (``DDPG(td3_config)``
    would silently run plain DDPG): ``make_agent`` builds the config's class. Each class
    names the variant it runs (``variant``, one of ``DDPGConfig.variants()``'s names; None
    for DDPG), so every class runs a config without variant fields (TD3's with all three off
    is DDPG), and so does a copy of this module (lesson 3's homework plants a bug in one)."""
    needed = config.variants()
    if needed and type(agent).variant != needed[0]:
        raise ValueError(
            f"{type(agent).__name__} cannot run this config: it needs the {needed[0]} variant "
            "(make_agent(config, ...) builds it)"
        )
