"""Two remedies from residual RL on DDPG, for a learner that corrects a prior controller
(REVO+A: the unit action a = 0 *is* VOD). Each a ``DDPGConfig`` field, off in every preset;
the ablation arms ``actor_l2``, ``critic_warmup`` and ``combo`` (both) use them
(docs/results.md, "Ablations"):

* the prior's L2 term (``actor_action_l2`` c): [14]'s loss becomes

      L_mu = -1/N sum_i Q(s_i, mu(s_i)) + c 1/N sum_i |mu(s_i)|^2,

  which pulls the unit action towards 0 - for REVO+A towards VOD - unless the critic's
  gradient pays for leaving it: a prior-regularised residual, the behaviour-cloning term
  of TD3+BC (Fujimoto & Gu 2021, arXiv:2106.06860) with the prior as the behaviour.
* the critic warm-up (``critic_warmup_updates`` k; Silver et al. 2018, arXiv:1812.06298;
  Johannink et al. 2019, arXiv:1812.03201): for the first k updates [14] and the actor's
  target wait while the critic and its target learn. The actor then starts on a critic that
  already knows the prior's values, instead of following the gradient of a random critic.
"""

from __future__ import annotations

import torch

from revo_lite.ddpg.agent import DDPG
from revo_lite.ddpg.parts import polyak_update


class ResidualDDPG(DDPG):
    """DDPG with the prior's L2 term and / or the critic warm-up (those of its config on)."""

    variant = "residual"

    def compute_loss_pi(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """Stay near a = 0 (for REVO+A: near VOD) unless Q pays for leaving it."""
        loss = super().compute_loss_pi(obs, mu)
        if self.config.actor_action_l2 > 0:
            loss = loss + self.config.actor_action_l2 * (mu**2).mean(dim=(-2, -1))  # per seed
        return loss

    def warming_up(self) -> bool:
        """Within the first critic_warmup_updates updates (counting the current one)?"""
        return self.n_updates <= self.config.critic_warmup_updates

    def actor_turn(self) -> bool:
        return super().actor_turn() and not self.warming_up()

    def update_targets(self, actor_turn: bool) -> None:
        """[15]; in the critic warm-up the critic's target moves too."""
        super().update_targets(actor_turn)
        if self.warming_up():
            polyak_update(*self.critic_tracked, self.config.tau)
