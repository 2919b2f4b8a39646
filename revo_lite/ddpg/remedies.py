"""Five more remedies on DDPG, each a ``DDPGConfig`` field, all off in DDPG's presets.

Each overrides the step of ``agent.DDPG`` where it acts (the fields' comments in
``config.py`` say more):

* n-step returns (``n_step`` n; Sutton & Barto 2018, Sec. 7.1; as in D4PG, Barth-Maron et
  al. 2018, arXiv:1804.08617, and Rainbow, Hessel et al. 2018): [11] samples with every
  s_t the return of the next m <= n rewards of its episode, and [12] becomes
      y = r_t + gamma r_{t+1} + ... + gamma^(m-1) r_{t+m-1}
          + gamma^m (1 - terminated) Q'(s_{t+m}, mu'(s_{t+m}))
  (``ReplayBuffer.sample``; the batch's ``discount`` is gamma^m).
* a Polyak-averaged evaluation actor (``policy_average_tau`` tau_avg; Polyak & Juditsky
  1992; in deep RL Nikishin et al. 2018): [15] also moves mu_avg <- tau_avg mu +
  (1 - tau_avg) mu_avg on the actor's turns, and [8] without exploration (evaluations,
  checkpoints) acts with mu_avg. What is learned is unchanged.
* annealed exploration (``noise_decay_updates``, ``noise_sigma_final``; "greedy in the
  limit", Singh, Jaakkola, Littman & Szepesvari 2000): [8]'s N_t scaled so that its
  sigma falls linearly to noise_sigma_final over the first noise_decay_updates updates.
* the prior's L2 term (``actor_action_l2`` c; the behaviour-cloning term of TD3+BC,
  Fujimoto & Gu 2021, arXiv:2106.06860, with a = 0, i.e. VOD for REVO+A, as the
  behaviour): [14]'s loss + c mean |mu(s)|^2.
* the critic warm-up (``critic_warmup_updates`` k; residual RL: Silver et al. 2018,
  arXiv:1812.06298; Johannink et al. 2019, arXiv:1812.03201): for the first k updates
  [14] and the actor's target wait, the critics and their targets learn.

(The sixth, ``critic_layer_norm``, is part of the network: ``parts.Critic``.)
"""

from __future__ import annotations

import numpy as np
import torch

from revo_lite.ddpg.agent import DDPG, target_copy
from revo_lite.ddpg.config import DDPGConfig
from revo_lite.ddpg.parts import Actor, tracked_tensors
from revo_lite.ddpg.replay import Batch


class Remedies(DDPG):
    """DDPG with the remedies above (those of its config that are on)."""

    @staticmethod
    def used_by(config: DDPGConfig) -> bool:
        return (
            config.n_step > 1
            or config.policy_average_tau > 0
            or config.noise_decay_updates > 0
            or config.actor_action_l2 > 0
            or config.critic_warmup_updates > 0
        )

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.config.policy_average_tau > 0:  # mu_avg starts as mu
            self.actor_avg = target_copy(self.actor)
            self.tracking["actor_avg"] = tracked_tensors(self.actor_avg, self.actor)
            self.saved.append("actor_avg")

    # ------------------------------------------------------------------------ n-step returns
    def sample(self, **options) -> Batch:
        """[11] with n-step returns (n = 1: one-step transitions, as in DDPG)."""
        return super().sample(n_step=self.config.n_step, gamma=self.config.gamma, **options)

    # ---------------------------------------------------------------- the averaged actor
    @property
    def policy_actor(self) -> Actor:
        """mu_avg if policy_average_tau > 0, else mu."""
        return self.actor_avg if self.config.policy_average_tau > 0 else self.actor

    def update_targets(self, actor_turn: bool) -> None:
        """[15]; in the critic warm-up the critics' targets move too; then mu_avg."""
        super().update_targets(actor_turn)
        if self.warming_up():
            self.update_critic_targets()
        if actor_turn and self.config.policy_average_tau > 0:
            self.track("actor_avg", self.config.policy_average_tau)

    # ---------------------------------------------------------------- annealed exploration
    def noise_scale(self) -> float:
        """Exploration noise multiplier now: 1, or the linear anneal of noise_decay_updates."""
        cfg = self.config
        if cfg.noise_decay_updates == 0 or cfg.noise_sigma == 0:
            return 1.0
        done = min(1.0, self.n_updates / cfg.noise_decay_updates)
        sigma_now = cfg.noise_sigma + done * (cfg.noise_sigma_final - cfg.noise_sigma)
        return sigma_now / cfg.noise_sigma

    def exploration_noise(self, n: int | None) -> np.ndarray:
        noise = super().exploration_noise(n)
        if self.config.noise_decay_updates > 0:
            noise = noise * self.noise_scale()
        return noise

    # ------------------------------------------------------------------ the prior's L2 term
    def compute_loss_pi(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """Stay near a = 0 (for REVO+A: near VOD) unless Q pays for leaving it."""
        loss = super().compute_loss_pi(obs, mu)
        if self.config.actor_action_l2 > 0:
            loss = loss + self.config.actor_action_l2 * (mu**2).mean()
        return loss

    # ------------------------------------------------------------------- the critic warm-up
    def warming_up(self) -> bool:
        """Within the first critic_warmup_updates updates (counting the current one)?"""
        return self.n_updates <= self.config.critic_warmup_updates

    def actor_turn(self) -> bool:
        return super().actor_turn() and not self.warming_up()
