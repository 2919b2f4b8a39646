"""The DDPG agent of Algorithm 1 (Lillicrap et al. 2015; listed in ``revo_lite.ddpg``).

[1]-[3] are in ``DDPG.__init__``, [8] in ``act``, [11] in ``update``, [12]-[15] in
``update_from_batch``: one named step per line, as in Spinning Up's ddpg.py
(``compute_loss_q``, ``compute_loss_pi``, ``update``). The loop around them is
``training.py``. This class is the paper's DDPG and nothing else: the remedies are its
subclasses (``td3.TD3``, ``lagrangian.DDPGLagrangian``, ``remedies.Remedies``), each
overriding the steps where it acts. ``DDPG(...)``, ``DDPG.from_env`` and ``DDPG.load``
build the class a config asks for (``agent_class``). Checkpoints hold everything, so
``train(N)`` == ``train(N/2); save; load; train(N)`` bitwise.
"""

from __future__ import annotations

import copy
import functools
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
from revo_lite.ddpg.replay import Batch, ReplayBuffer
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


class DDPG(checkpoint.Checkpointed):
    """DDPG: actor, critic, their targets, optimisers, replay buffer and noise (and, from
    ``checkpoint.Checkpointed``, ``save`` / ``load``)."""

    # The families of remedies DDPG(...) may layer over this class, outermost first (set in
    # revo_lite/ddpg/__init__.py, where all are imported; see ``agent_class``).
    remedy_families: ClassVar[tuple[type[DDPG], ...]] = ()

    def __new__(cls, obs_dim=None, action_low=None, action_high=None, config=None, seed=None):
        """An instance of ``agent_class(config)`` (of ``cls`` itself for copy.deepcopy)."""
        if config is None:
            return super().__new__(cls)
        chosen = agent_class(config)
        if not issubclass(chosen, cls):
            raise ValueError(f"{cls.__name__} cannot run this config: it needs {chosen.__name__}")
        return super().__new__(chosen)

    def __init__(self, obs_dim: int, action_low, action_high, config: DDPGConfig, seed: int):
        self.action_low = np.asarray(action_low).reshape(-1)
        self.action_high = np.asarray(action_high).reshape(-1)
        checkpoint.check_arguments(obs_dim, self.action_low, self.action_high, config)
        self.obs_dim, self.act_dim = int(obs_dim), self.action_low.size
        self.config, self.seed = config, int(seed)
        cfg = config

        # All randomness after initialisation comes from this one generator (saved in checkpoints).
        self.rng = np.random.default_rng(seed)
        self.init_gen = torch.Generator().manual_seed(seed)  # network init, no global torch state

        # [1] actor mu(s | theta_mu) and critic Q(s, a | theta_Q)
        self.actor = Actor(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.batch_norm, cfg.final_layer_init,
            self.init_gen,
        ).eval()  # fmt: skip  # batch norm uses running stats except inside update_from_batch
        self.critic = self.make_critic()
        # [2] target networks Q', mu' with theta' <- theta
        self.critic_targ, self.actor_targ = target_copy(self.critic), target_copy(self.actor)
        # The networks [15] moves, each as (its tensors, the online network's) collected once,
        # and which of them track a critic; what a checkpoint holds; what learns in update.
        self.tracking = {"critic_targ": tracked_tensors(self.critic_targ, self.critic)}
        self.tracking["actor_targ"] = tracked_tensors(self.actor_targ, self.actor)
        self.critic_targets = ["critic_targ"]
        self.saved = ["actor", "critic", "actor_targ", "critic_targ", "actor_opt", "critic_opt"]
        self.learners = [self.actor, self.critic]
        self.critic_params = list(self.critic.parameters())  # frozen in [14], listed once

        # Adam; the critic's weight_decay c adds c theta to the gradient, the gradient of the
        # paper's L2 penalty (c / 2) |theta_Q|^2. fused=True: the whole step in one kernel.
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = self.critic_optimizer(self.critic)
        self.buffer = ReplayBuffer(self.obs_dim, self.act_dim, cfg.buffer_size)  # [3]
        if cfg.noise == "ou":  # [5]'s random process N
            self.noise = OUNoise(self.act_dim, self.rng, cfg.ou_theta, cfg.noise_sigma, cfg.ou_dt)
        else:
            self.noise = GaussianNoise(self.act_dim, self.rng, cfg.noise_sigma)
        self.n_updates = 0
        self.last_actor_loss = float("nan")  # the actor's loss of its last step
        self.train_state = TrainState()

    def make_critic(self) -> Critic:
        """A new critic Q(s, a), initialised from the agent's init generator."""
        cfg = self.config
        return Critic(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.critic_action_layer,
            cfg.batch_norm, cfg.final_layer_init, self.init_gen, cfg.critic_layer_norm,
        ).eval()  # fmt: skip

    def critic_optimizer(self, *critics: Critic) -> torch.optim.Adam:
        """One Adam over the parameters of ``critics``, with the critic's lr and L2."""
        params, cfg = [p for critic in critics for p in critic.parameters()], self.config
        return torch.optim.Adam(params, cfg.critic_lr, weight_decay=cfg.critic_weight_decay,
                                fused=True)  # fmt: skip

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

    def random_action(self) -> np.ndarray:
        """Uniform over the action box (warm-up)."""
        return self.unit_to_env(self.rng.uniform(-1.0, 1.0, self.act_dim))

    @property
    def policy_actor(self) -> Actor:
        """mu, the actor of the deterministic policy (evaluations, checkpoints)."""
        return self.actor

    def exploration_noise(self, n: int | None) -> np.ndarray:
        """N_t: one sample of the noise process (n None), or n i.i.d. (Gaussian) samples."""
        if n is None:
            return self.noise.sample()
        if isinstance(self.noise, OUNoise):
            raise ValueError("OU noise is one process for one trajectory: act one obs")
        return np.stack([self.noise.sample() for _ in range(n)])

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """[8] a = mu(s) (+ N if ``explore``), inside the action box.

        ``obs`` of shape (obs_dim,) gives (act_dim,); (B, obs_dim) gives (B, act_dim). With
        ``explore`` each call advances the noise process. Without, mu is ``policy_actor``.
        """
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        actor = self.actor if explore else self.policy_actor
        with torch.no_grad():
            a = actor(torch.as_tensor(obs.reshape(-1, self.obs_dim))).numpy()
        if explore:  # noise may leave [-1, 1]; the env must not
            a = np.clip(a + self.exploration_noise(None if single else len(a)), -1.0, 1.0)
        a_env = self.unit_to_env(a)
        return a_env[0] if single else a_env

    # ----------------------------------------------------------------------------- update
    def update(self) -> dict[str, float]:
        """One update, lines [11]-[15]. Returns the losses and the mean Q."""
        return self.update_from_batch(self.sample())

    def sample(self, **options) -> Batch:
        """[11] sample a random minibatch of N transitions from R."""
        return self.buffer.sample(self.config.batch_size, self.rng, **options)

    def update_from_batch(self, b: Batch) -> dict[str, float]:
        """Lines [12]-[15] on a given minibatch (``update`` without the sampling)."""
        if self.config.batch_norm:  # batch statistics while learning, running ones when acting
            for net in self.learners:
                net.train()
        # as tensors; `discount` is [12]'s gamma (per row: gamma^m of an m-step return)
        t = Batch(*(x if x is None else torch.from_numpy(x) for x in b))
        t = t._replace(discount=self.config.gamma if t.discount is None else t.discount)
        with torch.no_grad():
            next_act = self.target_action(t.next_obs)  # [12] mu'(s_{i+1})
        losses = self.update_critic(t, next_act)  # [12]-[13]
        self.n_updates += 1
        actor_turn = self.actor_turn()
        if actor_turn:
            self.last_actor_loss = self.update_actor(t.obs)  # [14]
        self.update_targets(actor_turn)  # [15]
        if self.config.batch_norm:
            for net in self.learners:
                net.eval()
        return {**losses, "actor_loss": self.last_actor_loss}

    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        """[12]'s a' = mu'(s') of the target actor."""
        return self.actor_targ(next_obs)

    def target_q(self, next_obs: torch.Tensor, next_act: torch.Tensor) -> torch.Tensor:
        """[12]'s Q'(s', a') of the target critic."""
        return self.critic_targ(next_obs, next_act)

    def compute_loss_q(self, t: Batch, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """[13] L = 1/N sum_i (y_i - Q(s_i, a_i))^2, and Q(s_i, a_i)."""
        q = self.critic(t.obs, t.act)
        assert q.shape == y.shape == (self.config.batch_size,), (q.shape, y.shape)  # [B] vs [B, 1]
        return ((q - y) ** 2).mean(), q

    def update_critic(self, t: Batch, next_act: torch.Tensor) -> dict[str, float]:
        """[12] y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1})), no gradient;
        [13] one Adam step of the critic on L."""
        with torch.no_grad():
            y = critic_target(t.reward, t.terminated, self.target_q(t.next_obs, next_act),
                              t.discount)  # fmt: skip
        loss, q = self.compute_loss_q(t, y)
        adam_step(self.critic_opt, loss)
        return {"critic_loss": loss.item(), "q_mean": q.mean().item()}

    def actor_turn(self) -> bool:
        """Whether this update moves the actor ([14]) and the targets ([15]): every one."""
        return True

    def compute_loss_pi(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """[14]'s loss -1/N sum_i Q(s_i, mu(s_i)): minimising it lets autograd form exactly
        the sampled policy gradient grad_a Q * grad_theta mu."""
        return -self.critic(obs, mu).mean()

    def update_actor(self, obs: torch.Tensor) -> float:
        """[14] one Adam step of the actor on ``compute_loss_pi``. The critic is frozen
        meanwhile: it only passes the gradient through."""
        set_requires_grad(self.critic_params, False)
        loss = self.compute_loss_pi(obs, self.actor(obs))
        adam_step(self.actor_opt, loss)
        set_requires_grad(self.critic_params, True)
        return loss.item()

    def update_targets(self, actor_turn: bool) -> None:
        """[15] theta' <- tau theta + (1 - tau) theta' for the critics' and the actor's
        targets, on the actor's turns."""
        if actor_turn:
            self.update_critic_targets()
            self.track("actor_targ", self.config.tau)

    def update_critic_targets(self) -> None:
        for name in self.critic_targets:
            self.track(name, self.config.tau)

    def track(self, name: str, tau: float) -> None:
        """Soft update of network ``name`` towards its online network (``parts.soft_update``)."""
        polyak_update(*self.tracking[name], tau)

    def update_multiplier(self, episode_cost: float) -> None:
        """After a training episode with cost ``episode_cost``: nothing (DDPG-Lagrangian
        moves its multiplier here)."""


@functools.cache
def _layered(families: tuple[type[DDPG], ...]) -> type[DDPG]:
    if len(families) == 1:
        return families[0]
    name = "+".join(f.__name__ for f in reversed(families))
    return type(name, families, {"__module__": __name__, "__doc__": f"{name} over DDPG."})


def agent_class(config: DDPGConfig) -> type[DDPG]:
    """The class of an agent with ``config``: DDPG, with every family of remedies whose
    ``used_by(config)`` holds layered over it (one class of them: Python's method order,
    outermost first, is ``DDPG.remedy_families``'s)."""
    used = tuple(f for f in DDPG.remedy_families if f.used_by(config))
    return _layered(used) if used else DDPG
