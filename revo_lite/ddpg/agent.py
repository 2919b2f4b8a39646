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

The variants are subclasses in ``revo_lite.ddpg.extensions`` (``TD3``, ``DDPGLagrangian``,
...), each overriding the hooks where it acts and calling ``super()``: ``make_buffer``,
``sample`` ([11]), ``target_action`` and ``target_q`` ([12]), ``compute_loss_q`` and
``after_critic_step`` ([13]), ``actor_turn``, ``actor_objective`` and ``compute_loss_pi``
([14]), ``update_targets`` ([15]). ``make_agent(config, ...)`` (``factory.py``) builds the
one a config asks for. A checkpoint holds everything (``state_dict``), so ``train(N)`` ==
``train(N/2); save; load_agent; train(N)`` bitwise.
"""

from __future__ import annotations

import copy
import os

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
from revo_lite.ddpg.replay import Batch, NStepReplayBuffer, ReplayBuffer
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


class DDPG:
    """DDPG: actor, critic, their targets, optimisers, replay buffer and noise."""

    def __init__(self, obs_dim: int, action_low, action_high, config: DDPGConfig, seed: int):
        self.action_low = np.asarray(action_low).reshape(-1)
        self.action_high = np.asarray(action_high).reshape(-1)
        checkpoint.check_arguments(obs_dim, self.action_low, self.action_high, config)
        check_runs(self, config)
        self.obs_dim, self.act_dim = int(obs_dim), self.action_low.size
        self.config, self.seed = config, int(seed)
        cfg = config

        # All randomness after initialisation comes from this one generator (saved in checkpoints).
        self.rng = np.random.default_rng(seed)
        self.init_gen = torch.Generator().manual_seed(seed)  # network init, no global torch state

        # [1] actor mu(s | theta_mu) and critic Q(s, a | theta_Q)
        self.actor, self.critic = self.make_actor(), self.make_critic()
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
        self.buffer = self.make_buffer()  # [3]
        if cfg.noise == "ou":  # [5]'s random process N
            self.noise = OUNoise(self.act_dim, self.rng, cfg.ou_theta, cfg.noise_sigma, cfg.ou_dt)
        else:
            self.noise = GaussianNoise(self.act_dim, self.rng, cfg.noise_sigma)
        self.n_updates = 0  # updates done (the current one included, inside `update`)
        self.last_actor_loss = float("nan")  # the actor's loss of its last step
        self.train_state = TrainState()

    # ------------------------------------------------------------------ what it is built of
    def make_actor(self) -> Actor:
        """[1] a new actor mu(s), initialised from the agent's init generator (batch norm, if
        on, uses running statistics except inside ``update``)."""
        cfg = self.config
        return Actor(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.batch_norm, cfg.final_layer_init,
            self.init_gen,
        ).eval()  # fmt: skip

    def make_critic(self) -> Critic:
        """[1] a new critic Q(s, a), initialised from the agent's init generator."""
        cfg = self.config
        return Critic(
            self.obs_dim, self.act_dim, cfg.hidden_sizes, cfg.critic_action_layer,
            cfg.batch_norm, cfg.final_layer_init, self.init_gen, cfg.critic_layer_norm,
        ).eval()  # fmt: skip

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

    def random_action(self) -> np.ndarray:
        """Uniform over the action box (warm-up)."""
        return self.unit_to_env(self.rng.uniform(-1.0, 1.0, self.act_dim))

    @property
    def policy_actor(self) -> Actor:
        """The actor of the deterministic policy (evaluations, checkpoints): mu, or mu_avg."""
        return self.actor if self.actor_avg is None else self.actor_avg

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
    def update(self, batch: Batch | None = None) -> dict[str, float]:
        """One update, lines [11]-[15], on a sampled minibatch (or on ``batch``: lesson 03
        does one update by hand on the same minibatch). Returns the losses and the mean Q."""
        self.n_updates += 1  # this is update number n_updates (TD3's delay counts them)
        t = as_tensors(self.sample() if batch is None else batch, self.config.gamma)  # [11]
        self.learning(True)  # batch norm (if on): batch statistics while learning

        # [12] y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1})), no gradient
        with torch.no_grad():
            next_act = self.target_action(t.next_obs)
            y = critic_target(t.reward, t.terminated, self.target_q(t.next_obs, next_act),
                              t.discount)  # fmt: skip
        # [13] one Adam step of the critic on L = 1/N sum_i (y_i - Q(s_i, a_i))^2
        loss_q, q = self.compute_loss_q(t, y)
        adam_step(self.critic_opt, loss_q)
        info = {"critic_loss": loss_q.item(), "q_mean": q.mean().item()}
        info |= self.after_critic_step(t, next_act, y, q)  # DDPG: nothing more

        # [14] one Adam step of the actor on -1/N sum_i Q(s_i, mu(s_i)), on its turns; the
        # critic is frozen meanwhile: it only passes the gradient through
        actor_turn = self.actor_turn()
        if actor_turn:
            set_requires_grad(self.critic_params, False)
            loss_pi = self.compute_loss_pi(t.obs, self.actor(t.obs))
            adam_step(self.actor_opt, loss_pi)
            set_requires_grad(self.critic_params, True)
            self.last_actor_loss = loss_pi.item()
        # [15] the targets follow: theta' <- tau theta + (1 - tau) theta'
        self.update_targets(actor_turn)

        self.learning(False)
        return {**info, "actor_loss": self.last_actor_loss}

    # ------------------------------------------------------------- the update's hooks
    def sample(self) -> Batch:
        """[11] sample a random minibatch of N transitions from R."""
        return self.buffer.sample(self.config.batch_size, self.rng)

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
        """[14]'s loss -1/N sum_i Q(s_i, mu(s_i)): minimising it lets autograd form exactly
        the sampled policy gradient grad_a Q * grad_theta mu."""
        return -self.actor_objective(obs, mu).mean()

    def update_targets(self, actor_turn: bool) -> None:
        """[15] theta' <- tau theta + (1 - tau) theta' for the critic's and the actor's
        targets on the actor's turns, and mu_avg <- tau_avg mu + (1 - tau_avg) mu_avg."""
        if actor_turn:
            polyak_update(*self.critic_tracked, self.config.tau)
            polyak_update(*self.actor_tracked, self.config.tau)
            if self.actor_avg is not None:
                polyak_update(*self.avg_tracked, self.config.policy_average_tau)

    def update_multiplier(self, episode_cost: float) -> None:
        """After a training episode with cost ``episode_cost``: nothing (DDPG-Lagrangian
        moves its multiplier here)."""

    # ------------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        """Everything: config, networks, optimisers, RNG, noise, buffer, the loop's state
        (tensors and plain values only: ``checkpoint.py`` writes and reads it)."""
        networks = ["actor", "critic", "actor_targ", "critic_targ", "actor_opt", "critic_opt"]
        if self.actor_avg is not None:
            networks.append("actor_avg")
        return {
            "config": self.config.to_dict(),
            "obs_dim": self.obs_dim,
            "action_low": torch.from_numpy(self.action_low.copy()),
            "action_high": torch.from_numpy(self.action_high.copy()),
            "seed": self.seed,
            **{name: getattr(self, name).state_dict() for name in networks},
            "last_actor_loss": self.last_actor_loss,
            "n_updates": self.n_updates,
            "rng": self.rng.bit_generator.state,
            "noise": self.noise.state_dict(),
            "buffer": self.buffer.state_dict(),
            "train_state": self.train_state.state_dict(self.act_dim, self.action_low.dtype),
        }

    def load_state_dict(self, state: dict) -> None:
        """The inverse of ``state_dict``, on an agent built with the same config."""
        for name in ("actor", "critic", "actor_targ", "critic_targ", "actor_opt", "critic_opt"):
            getattr(self, name).load_state_dict(state[name])
        if self.actor_avg is not None:
            self.actor_avg.load_state_dict(state["actor_avg"])
        self.last_actor_loss, self.n_updates = state["last_actor_loss"], state["n_updates"]
        self.rng.bit_generator.state = state["rng"]  # noise objects share this generator
        self.noise.load_state_dict(state["noise"])
        self.buffer.load_state_dict(state["buffer"])
        self.train_state = TrainState.from_state_dict(state["train_state"])

    def save(self, path: str | os.PathLike) -> None:
        """Write the complete agent + training state to ``path`` atomically (read it back
        with ``load_agent``)."""
        checkpoint.write(self.state_dict(), path)


def check_runs(agent: DDPG, config: DDPGConfig) -> None:
    """Refuse to build ``agent`` for a config whose variant it is not (``DDPG(td3_config)``
    would silently run plain DDPG): ``make_agent`` builds the config's class. Every class
    runs a config without variant fields (TD3's with all three off is DDPG)."""
    from revo_lite.ddpg.factory import agent_class  # the factory imports this module

    needed = agent_class(config)
    if needed is not DDPG and not isinstance(agent, needed):
        raise ValueError(
            f"{type(agent).__name__} cannot run this config: it needs {needed.__name__} "
            "(make_agent(config, ...) builds it)"
        )
