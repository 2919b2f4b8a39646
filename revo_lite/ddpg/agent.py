"""The DDPG agent: actor, critic, their targets, optimisers, replay buffer and noise.

Lines [1]-[3] of Algorithm 1 (see ``revo_lite.ddpg``) are in ``DDPG.__init__``, [8] in
``act`` and [11]-[15] in ``update``; the loop around them is ``revo_lite.ddpg.training``.

Checkpoints (``agent.save`` / ``DDPG.load``) hold *everything*: config, the four networks,
both Adam states, the update count, the numpy RNG state, the OU state, the whole replay
buffer (filled part), and the training-loop state ``TrainState`` (env step count, updates
still owed to the current env step, current observation, episode seed and actions so far,
episode return so far, and the recorded history of returns and losses). So
``train(N)`` == ``train(N/2); save; load; train(N)`` bitwise. A 1e6-transition buffer with
small observations is a few tens of MB on disk.

DDPG-Lagrangian (``config.cost_budget`` set; off in every preset) is a short, named
difference to Algorithm 1: ``_init_lagrangian`` adds a cost critic Q_c(s, a), its target
and Adam to [1]-[2]; ``update_cost_critic`` is [12]-[13] for Q_c on the cost c_t (the
failure indicator); ``compute_loss_lagrangian_actor`` replaces [14]'s loss with
-(Q - lambda Q_c) / (1 + lambda); [15] also tracks Q_c'; and ``update_multiplier``, called
by the training loop after every episode, moves lambda (``parts.PIDLagrangian``).
Checkpoints then also hold these and the multiplier's state.
"""

from __future__ import annotations

import copy
import os

import gymnasium as gym
import numpy as np
import torch

from revo_lite.core.files import atomic_write, load_torch  # atomic writes, checked reads
from revo_lite.ddpg.config import DDPGConfig
from revo_lite.ddpg.parts import (
    Actor,
    Batch,
    Critic,
    GaussianNoise,
    OUNoise,
    PIDLagrangian,
    ReplayBuffer,
    TrainState,
    critic_target,
    polyak_update,
    tracked_tensors,
)

CHECKPOINT_FORMAT = "revo_lite.ddpg/1"
MAX_OBS_DIM = 100_000  # the task's observation has 51-54 numbers
MAX_BUFFER_BYTES = 16 * 2**30  # the paper's 1e6-transition buffer of 53 numbers: 0.4 GiB
_NETS = ("actor", "critic", "actor_targ", "critic_targ")
_TWIN_NETS = ("critic2", "critic2_targ")  # only with config.twin_critics (TD3)
_AVERAGE_NETS = ("actor_avg",)  # only with config.policy_average_tau > 0
_COST_NETS = ("cost_critic", "cost_critic_targ")  # only with config.cost_budget (Lagrangian)
_OPTIMIZERS = ("actor_opt", "critic_opt")
_COST_OPTIMIZERS = ("cost_critic_opt",)


class DDPG:
    """The DDPG agent: actor, critic, their targets, optimisers, replay buffer and noise."""

    def __init__(
        self,
        obs_dim: int,
        action_low: np.ndarray,
        action_high: np.ndarray,
        config: DDPGConfig,
        seed: int,
    ) -> None:
        self.action_low = np.asarray(action_low).reshape(-1)
        self.action_high = np.asarray(action_high).reshape(-1)
        if not (np.all(np.isfinite(self.action_low)) and np.all(np.isfinite(self.action_high))):
            raise ValueError("action bounds must be finite (the tanh actor is rescaled to them)")
        if not np.all(self.action_high > self.action_low):
            raise ValueError("action_high must be > action_low in every dimension")
        if isinstance(obs_dim, bool) or not isinstance(obs_dim, int | np.integer):
            raise ValueError(f"obs_dim must be a whole number, got {obs_dim!r}")
        self.obs_dim, self.act_dim = int(obs_dim), self.action_low.size
        self.config, self.seed = config, int(seed)
        cfg = config
        # Sized before anything is allocated: the buffer's float32 arrays (obs and next obs,
        # action, reward, flags) - a crafted checkpoint must not end in a MemoryError.
        buffer_bytes = 4 * cfg.buffer_size * (2 * self.obs_dim + self.act_dim + 3)
        if not 1 <= self.obs_dim <= MAX_OBS_DIM or buffer_bytes > MAX_BUFFER_BYTES:
            raise ValueError(
                f"a replay buffer of {cfg.buffer_size} transitions of {self.obs_dim} "
                f"observations needs {buffer_bytes / 2**30:.1f} GiB; at most "
                f"{MAX_BUFFER_BYTES / 2**30:.0f} GiB and {MAX_OBS_DIM} observations are allowed"
            )

        # All randomness after initialisation comes from this one generator (saved in checkpoints).
        self.rng = np.random.default_rng(seed)
        init_gen = torch.Generator().manual_seed(seed)  # network init, no global torch state

        # [1] actor mu(s | theta_mu) and critic Q(s, a | theta_Q)
        self.actor = Actor(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.batch_norm, cfg.final_layer_init,
            init_gen,
        )  # fmt: skip

        def make_critic() -> Critic:
            return Critic(
                self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.critic_action_layer,
                cfg.batch_norm, cfg.final_layer_init, init_gen, cfg.critic_layer_norm,
            )  # fmt: skip

        self.critic = make_critic()
        # TD3's clipped double Q: a second, independently initialised critic.
        self.critic2 = make_critic() if cfg.twin_critics else None
        # [2] targets start as exact copies: theta' <- theta. They are never trained directly.
        self.actor_targ = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_targ = copy.deepcopy(self.critic).requires_grad_(False)
        if cfg.twin_critics:
            self.critic2_targ = copy.deepcopy(self.critic2).requires_grad_(False)
        if cfg.policy_average_tau > 0:  # the Polyak-averaged actor that evaluations use
            self.actor_avg = copy.deepcopy(self.actor).requires_grad_(False)
        for name in [n for n in self._net_names() if n not in _COST_NETS]:  # _init_lagrangian's
            getattr(self, name).eval()  # batch norm uses running stats except inside update()
        # [15]'s (target, online) tensor pairs, collected once (see parts.soft_update)
        self._tracking = {"critic_targ": tracked_tensors(self.critic_targ, self.critic)}
        self._tracking["actor_targ"] = tracked_tensors(self.actor_targ, self.actor)
        if cfg.twin_critics:
            self._tracking["critic2_targ"] = tracked_tensors(self.critic2_targ, self.critic2)
        if cfg.policy_average_tau > 0:
            self._tracking["actor_avg"] = tracked_tensors(self.actor_avg, self.actor)
        self._critic_params = list(self.critic.parameters())  # frozen during [14]

        # fused=True: the whole Adam step in one C++ kernel (CPU support since torch 2.4); it
        # made the update ~15 % faster here. weight_decay adds c * theta to the gradient, the
        # gradient of the paper's L2 penalty (c / 2) |theta_Q|^2.
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        critic_params = list(self.critic.parameters())
        if cfg.twin_critics:  # one optimiser for both: the loss below is their sum
            critic_params += list(self.critic2.parameters())
        self.critic_opt = torch.optim.Adam(
            critic_params,
            lr=cfg.critic_lr,
            weight_decay=cfg.critic_weight_decay,
            fused=True,
        )
        self.buffer = ReplayBuffer(self.obs_dim, self.act_dim, cfg.buffer_size)  # [3]
        if cfg.noise == "ou":
            self.noise = OUNoise(self.act_dim, self.rng, cfg.ou_theta, cfg.noise_sigma, cfg.ou_dt)
        else:
            self.noise = GaussianNoise(self.act_dim, self.rng, cfg.noise_sigma)
        self.n_updates = 0
        self.last_actor_loss = float("nan")  # with policy_delay > 1 the actor skips updates
        self.train_state = TrainState()
        # DDPG-Lagrangian: created last, so that every other network is initialised as without
        self.multiplier: PIDLagrangian | None = None
        if cfg.cost_budget is not None:
            self._init_lagrangian(make_critic)

    def _init_lagrangian(self, make_critic) -> None:
        """DDPG-Lagrangian's [1]-[2]: the cost critic Q_c(s, a | theta_C) (the reward critic's
        architecture), its target Q_c' <- Q_c, its Adam (the critic's lr and weight decay),
        and the multiplier lambda (see DDPGConfig.cost_budget)."""
        cfg = self.config
        self.cost_critic = make_critic().eval()
        self.cost_critic_targ = copy.deepcopy(self.cost_critic).requires_grad_(False)
        self._tracking["cost_critic_targ"] = tracked_tensors(
            self.cost_critic_targ, self.cost_critic
        )
        self._cost_critic_params = list(self.cost_critic.parameters())  # frozen during [14]
        self.cost_critic_opt = torch.optim.Adam(
            self._cost_critic_params,
            lr=cfg.critic_lr,
            weight_decay=cfg.critic_weight_decay,
            fused=True,
        )
        self.multiplier = PIDLagrangian(
            cfg.cost_budget, cfg.lagrangian_kp, cfg.lagrangian_ki, cfg.lagrangian_kd,
            cfg.lagrangian_init, cfg.lagrangian_window,
        )  # fmt: skip

    def _net_names(self) -> tuple[str, ...]:
        return (
            _NETS
            + (_TWIN_NETS if self.config.twin_critics else ())
            + (_AVERAGE_NETS if self.config.policy_average_tau > 0 else ())
            + (_COST_NETS if self.config.cost_budget is not None else ())
        )

    def _optimizer_names(self) -> tuple[str, ...]:
        return _OPTIMIZERS + (_COST_OPTIMIZERS if self.config.cost_budget is not None else ())

    @property
    def policy_actor(self) -> Actor:
        """The actor of the deterministic policy: the averaged one if policy_average_tau > 0."""
        return self.actor_avg if self.config.policy_average_tau > 0 else self.actor

    def noise_scale(self) -> float:
        """Exploration noise multiplier now: 1, or the linear anneal of noise_decay_updates."""
        cfg = self.config
        if cfg.noise_decay_updates == 0 or cfg.noise_sigma == 0:
            return 1.0
        done = min(1.0, self.n_updates / cfg.noise_decay_updates)
        sigma_now = cfg.noise_sigma + done * (cfg.noise_sigma_final - cfg.noise_sigma)
        return sigma_now / cfg.noise_sigma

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
        u = (
            2.0
            * (np.asarray(a_env, np.float64) - self.action_low)
            / (self.action_high - self.action_low)
            - 1.0
        )
        return np.clip(u, -1.0, 1.0).astype(np.float32)

    def random_action(self) -> np.ndarray:
        """Uniform over the action box (warm-up)."""
        return self.unit_to_env(self.rng.uniform(-1.0, 1.0, self.act_dim))

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """[8] a = mu(s) (+ N if ``explore``), inside the action box.

        Without ``explore`` mu is ``policy_actor`` (the averaged actor if the config asks
        for one). ``obs`` of shape (obs_dim,) gives (act_dim,); (B, obs_dim) gives
        (B, act_dim). With ``explore`` each call advances the noise process; a batch needs
        i.i.d. (Gaussian) noise, since one OU process belongs to one trajectory.
        """
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        actor = self.actor if explore else self.policy_actor
        with torch.no_grad():
            a = actor(torch.as_tensor(obs.reshape(-1, self.obs_dim))).numpy()
        if explore:
            if single:
                noise = self.noise.sample()
            elif isinstance(self.noise, OUNoise):
                raise ValueError("OU noise is one process for one trajectory: act one obs")
            else:
                noise = np.stack([self.noise.sample() for _ in range(len(a))])
            if self.config.noise_decay_updates > 0:  # annealed exploration (off: exactly N_t)
                noise = noise * self.noise_scale()
            a = np.clip(a + noise, -1.0, 1.0)  # noise may leave [-1, 1]; the env must not
        a_env = self.unit_to_env(a)
        return a_env[0] if single else a_env

    # ----------------------------------------------------------------------------- update
    def update(self) -> dict[str, float]:
        """One DDPG update, lines [11]-[15]. Returns the losses and the mean Q."""
        # [11] sample a random minibatch of N transitions from R (n-step: see DDPGConfig.n_step)
        cfg = self.config
        lagrangian = self.multiplier is not None  # the cost return too (draws no numbers)
        return self.update_from_batch(
            self.buffer.sample(cfg.batch_size, self.rng, cfg.n_step, cfg.gamma, lagrangian)
        )

    def update_from_batch(self, b: Batch) -> dict[str, float]:
        """Lines [12]-[15] on a given minibatch (``update`` without the sampling)."""
        cfg = self.config
        learners = [self.actor, self.critic] + ([self.critic2] if cfg.twin_critics else [])
        if self.multiplier is not None:
            learners.append(self.cost_critic)
        if cfg.batch_norm:  # batch statistics while learning, running statistics when acting
            for net in learners:
                net.train()
        obs, act = torch.from_numpy(b.obs), torch.from_numpy(b.act)
        reward, next_obs = torch.from_numpy(b.reward), torch.from_numpy(b.next_obs)
        terminated = torch.from_numpy(b.terminated)

        # [12] y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1})), no gradient
        with torch.no_grad():
            next_act = self.actor_targ(next_obs)
            if cfg.target_noise > 0:  # TD3 target policy smoothing (off in plain DDPG)
                eps = self.rng.normal(0.0, cfg.target_noise, tuple(next_act.shape))
                eps = np.clip(eps, -cfg.target_noise_clip, cfg.target_noise_clip)
                next_act = (next_act + torch.from_numpy(eps.astype(np.float32))).clamp(-1, 1)
            next_q = self.critic_targ(next_obs, next_act)
            if cfg.twin_critics:  # TD3 clipped double Q: the smaller of the two estimates
                next_q = torch.minimum(next_q, self.critic2_targ(next_obs, next_act))
            # one step: gamma; an n-step return: gamma^m of the m steps it sums
            gamma = cfg.gamma if b.discount is None else torch.from_numpy(b.discount)
            y = critic_target(reward, terminated, next_q, gamma)

        # [13] critic: minimise L = 1/N sum_i (y_i - Q(s_i, a_i))^2 (TD3: for both critics)
        q = self.critic(obs, act)
        assert q.shape == y.shape == (cfg.batch_size,), (q.shape, y.shape)  # [B] vs [B, 1] bug
        critic_loss = ((q - y) ** 2).mean()
        if cfg.twin_critics:
            critic_loss = critic_loss + ((self.critic2(obs, act) - y) ** 2).mean()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()
        if self.multiplier is not None:  # DDPG-Lagrangian: [12]-[13] for the cost critic
            cost_critic_loss = self.update_cost_critic(b, next_act, gamma)
        self.n_updates += 1

        # TD3's delayed policy updates: [14] and [15] only every policy_delay-th update
        # (policy_delay = 1 in plain DDPG: every update). During the critic warm-up the
        # actor and its target wait, the critic's targets keep tracking the critic.
        warm = self.n_updates <= cfg.critic_warmup_updates
        actor_turn = not warm and self.n_updates % cfg.policy_delay == 0
        if actor_turn:
            # [14] actor: ascend Q(s, mu(s)). Minimising -mean Q(s_i, mu(s_i)) lets autograd
            # form exactly grad_a Q * grad_theta mu. The critic is frozen meanwhile: it only
            # passes the gradient through (and we save computing its weight gradients).
            # TD3 also uses only the first critic here.
            for p in self._critic_params:
                p.requires_grad_(False)
            mu = self.actor(obs)
            if self.multiplier is None:
                actor_loss = -self.critic(obs, mu).mean()
            else:  # DDPG-Lagrangian: -(Q - lambda Q_c) / (1 + lambda)
                actor_loss = self.compute_loss_lagrangian_actor(obs, mu)
            if cfg.actor_action_l2 > 0:  # stay near a = 0 (for REVO+A: near VOD) unless Q pays
                actor_loss = actor_loss + cfg.actor_action_l2 * (mu**2).mean()
            self.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_opt.step()
            for p in self._critic_params:
                p.requires_grad_(True)
            self.last_actor_loss = actor_loss.item()

        # [15] slowly track the learned networks: theta' <- tau theta + (1 - tau) theta'
        track = self._tracking  # soft_update(target, online, tau) on pairs collected once
        if actor_turn or warm:
            polyak_update(*track["critic_targ"], cfg.tau)
            if cfg.twin_critics:
                polyak_update(*track["critic2_targ"], cfg.tau)
            if self.multiplier is not None:  # DDPG-Lagrangian: Q_c' tracks Q_c like Q' does
                polyak_update(*track["cost_critic_targ"], cfg.tau)
        if actor_turn:
            polyak_update(*track["actor_targ"], cfg.tau)
            if cfg.policy_average_tau > 0:  # the evaluated policy: a slow average of mu
                polyak_update(*track["actor_avg"], cfg.policy_average_tau)

        if cfg.batch_norm:
            for net in learners:
                net.eval()
        losses = {
            "critic_loss": critic_loss.item(),
            "actor_loss": self.last_actor_loss,
            "q_mean": q.mean().item(),
        }
        if self.multiplier is not None:
            losses.update(cost_critic_loss=cost_critic_loss, multiplier=self.multiplier.value)
        return losses

    # ------------------------------------------------------------ DDPG-Lagrangian's steps
    def update_cost_critic(self, b: Batch, next_act: torch.Tensor, gamma) -> float:
        """[12]-[13] for the cost critic, with [12]'s a' = mu'(s') and gamma (gamma^m):

            y_c = C + gamma^m (1 - terminated) Q_c'(s', a'),   L_c = 1/N sum_i (y_c - Q_c(s, a))^2

        C is the (m-step) cost return, c_t = 1 on the failing step (``Batch.cost``). One
        cost critic even with twin reward critics: a minimum of two cost estimates would be
        optimistic about the failures."""
        if b.cost is None:
            raise ValueError("DDPG-Lagrangian needs a batch with costs (sample with_cost=True)")
        obs, act = torch.from_numpy(b.obs), torch.from_numpy(b.act)
        next_obs, terminated = torch.from_numpy(b.next_obs), torch.from_numpy(b.terminated)
        with torch.no_grad():
            next_qc = self.cost_critic_targ(next_obs, next_act)
            y_c = critic_target(torch.from_numpy(b.cost), terminated, next_qc, gamma)
        cost_critic_loss = ((self.cost_critic(obs, act) - y_c) ** 2).mean()
        self.cost_critic_opt.zero_grad(set_to_none=True)
        cost_critic_loss.backward()
        self.cost_critic_opt.step()
        return cost_critic_loss.item()

    def compute_loss_lagrangian_actor(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """[14]'s loss of the Lagrangian: -mean (Q(s, mu(s)) - lambda Q_c(s, mu(s))) / (1 + lambda).

        Dividing by 1 + lambda (as OmniSafe's DDPGLag does) keeps the gradient's size that of
        a mix of grad Q and grad Q_c, whatever lambda is: Adam's second-moment estimate
        adapts over ~1000 updates, so a fast rise of lambda would otherwise give steps
        several times the learning rate. Only the weighting of the two critics changes;
        lambda -> infinity means "only reduce failures". The cost critic, like the reward
        critic, only passes the gradient through."""
        lam = self.multiplier.value
        for p in self._cost_critic_params:
            p.requires_grad_(False)
        objective = (self.critic(obs, mu) - lam * self.cost_critic(obs, mu)) / (1.0 + lam)
        for p in self._cost_critic_params:
            p.requires_grad_(True)
        return -objective.mean()

    def update_multiplier(self, episode_cost: float) -> None:
        """After a training episode with cost ``episode_cost`` (for revo_lite: 1 if it
        failed, else 0): one step of lambda's controller (``parts.PIDLagrangian``). Nothing
        without ``config.cost_budget``."""
        if self.multiplier is not None:
            self.multiplier.update(episode_cost, self.n_updates)

    # ------------------------------------------------------------------------ checkpoints
    def save(self, path: str | os.PathLike) -> None:
        """Write the complete agent + training state to ``path`` atomically (see module doc)."""
        ckpt = {
            "format": CHECKPOINT_FORMAT,
            "config": self.config.to_dict(),
            "obs_dim": self.obs_dim,
            "action_low": torch.from_numpy(self.action_low.copy()),
            "action_high": torch.from_numpy(self.action_high.copy()),
            "seed": self.seed,
            **{
                name: getattr(self, name).state_dict()
                for name in self._net_names() + self._optimizer_names()
            },
            "last_actor_loss": self.last_actor_loss,
            "n_updates": self.n_updates,
            "rng": self.rng.bit_generator.state,
            "noise": self.noise.state_dict(),
            "buffer": self.buffer.state_dict(),
            "train_state": self.train_state.state_dict(self.act_dim, self.action_low.dtype),
        }
        if self.multiplier is not None:  # DDPG-Lagrangian (the cost nets are in _net_names)
            ckpt["lagrangian"] = self.multiplier.state_dict()
        # Atomic write: a crash mid-save leaves the previous checkpoint intact, never half a file.
        atomic_write(path, lambda f: torch.save(ckpt, f))

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        expect_config: DDPGConfig | None = None,
        expect_obs_dim: int | None = None,
    ) -> DDPG:
        """The agent saved by ``save``, bitwise identical, ready to act, update or train on.

        A damaged or foreign file raises ``RunFileError`` (a ValueError) naming it. With
        `expect_config` / `expect_obs_dim` (a run's config.json), a checkpoint made with
        other settings is refused too - before anything is allocated for it."""
        # weights_only=True: the checkpoint holds only tensors and plain Python values.
        return load_torch(
            path, use=lambda ckpt: cls._from_checkpoint(ckpt, expect_config, expect_obs_dim)
        )

    @classmethod
    def _from_checkpoint(
        cls, ckpt: dict, expect_config: DDPGConfig | None = None, expect_obs_dim=None
    ) -> DDPG:
        if ckpt.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"not a {CHECKPOINT_FORMAT} checkpoint")
        config = DDPGConfig(**ckpt["config"])  # validated: widths and buffer are capped
        if expect_config is not None and config != expect_config:
            raise ValueError("its DDPGConfig is not the run's (config.json)")
        obs_dim = ckpt["obs_dim"]
        if expect_obs_dim is not None and obs_dim != expect_obs_dim:
            raise ValueError(f"its obs_dim {obs_dim} is not the environment's {expect_obs_dim}")
        low, high = ckpt["action_low"].numpy(), ckpt["action_high"].numpy()
        agent = cls(obs_dim, low, high, config, ckpt["seed"])
        for name in agent._net_names() + agent._optimizer_names():
            getattr(agent, name).load_state_dict(ckpt[name])
        if agent.multiplier is not None:
            agent.multiplier.load_state_dict(ckpt["lagrangian"])
        agent.last_actor_loss = ckpt.get("last_actor_loss", float("nan"))
        agent.n_updates = ckpt["n_updates"]
        agent.rng.bit_generator.state = ckpt["rng"]  # noise objects share this generator
        agent.noise.load_state_dict(ckpt["noise"])
        agent.buffer.load_state_dict(ckpt["buffer"])
        agent.train_state = TrainState.from_state_dict(ckpt["train_state"])
        return agent
