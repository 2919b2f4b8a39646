"""TD3's three remedies on DDPG (Fujimoto, van Hoof, Meger 2018, arXiv:1802.09477, Sec. 4-5).

Each is a ``DDPGConfig`` field, all off in every preset (the ablation arms ``td3`` and
``td3_p1`` and examples/sweep_remedies.json switch them on); ``DDPGConfig.with_td3()``
switches on all three. Each overrides the hook of ``agent.DDPG`` where it acts:

* clipped double Q (``twin_critics``): a second critic Q_2 with its own target, trained on
  the same target y (the loss of [13] is the sum of the two), and [12]'s
      y = r + gamma (1 - terminated) min(Q_1'(s', a'), Q_2'(s', a')).
  Over-estimated values drive a deterministic actor towards the actions they are
  over-estimated for (for the vehicle: too fast before a curve); the minimum of two
  critics' targets errs the other way. [14] uses Q_1 only.
* target policy smoothing (``target_noise`` sigma, ``target_noise_clip`` c): [12]'s
      a' = clip(mu'(s') + clip(eps, -c, c), -1, 1),   eps ~ N(0, sigma^2),
  so that the critic cannot fit narrow peaks of Q that the actor would exploit.
* delayed policy updates (``policy_delay`` d): [14] and [15] only every d-th update, so the
  actor moves on a critic whose error has had time to shrink.
"""

from __future__ import annotations

import numpy as np
import torch

from revo_lite.ddpg.agent import DDPG, critic_adam, target_copy
from revo_lite.ddpg.parts import polyak_update, tracked_tensors
from revo_lite.ddpg.replay import Batch
from revo_lite.ddpg.stacked import load_network_state, network_state


class TD3(DDPG):
    """DDPG with TD3's remedies, those of its config that are on: with all three off (a
    plain config) it is DDPG, bitwise, as SB3's ``DDPG`` is its ``TD3`` with them off."""

    variant = "td3"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.config.twin_critics:  # [1]-[2] for Q_2; one Adam for both (their loss is a sum)
            self.critic2 = self.new_critic()
            self.critic2_targ = target_copy(self.critic2)
            self.critic2_tracked = tracked_tensors(self.critic2_targ, self.critic2)
            self.critic_opt = critic_adam(self.config, self.critic, self.critic2)

    def learners(self) -> list[torch.nn.Module]:
        twin = [self.critic2] if self.config.twin_critics else []
        return [*super().learners(), *twin]

    def target_action(self, next_obs: torch.Tensor) -> torch.Tensor:
        """Target policy smoothing: clipped noise from each seed's generator on mu'(s')."""
        next_act = super().target_action(next_obs)
        cfg = self.config
        if cfg.target_noise > 0:
            shape = tuple(next_act.shape[1:])  # [B, act_dim] of each seed
            eps = np.stack([m.rng.normal(0.0, cfg.target_noise, shape) for m in self.members])
            eps = np.clip(eps, -cfg.target_noise_clip, cfg.target_noise_clip)
            next_act = (next_act + torch.from_numpy(eps.astype(np.float32))).clamp(-1, 1)
        return next_act

    def target_q(self, next_obs: torch.Tensor, next_act: torch.Tensor) -> torch.Tensor:
        """Clipped double Q: the smaller of the two target critics' values."""
        next_q = super().target_q(next_obs, next_act)
        if self.config.twin_critics:
            next_q = torch.minimum(next_q, self.critic2_targ(next_obs, next_act))
        return next_q

    def compute_loss_q(self, t: Batch, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Both critics regress on the same y: L = L_1 + L_2."""
        loss, q = super().compute_loss_q(t, y)
        if self.config.twin_critics:
            loss = loss + ((self.critic2(t.obs, t.act) - y) ** 2).mean(dim=-1)
        return loss, q

    def actor_turn(self) -> bool:
        """Delayed policy updates: the actor and the targets move every policy_delay-th update."""
        return super().actor_turn() and self.n_updates % self.config.policy_delay == 0

    def update_targets(self, actor_turn: bool) -> None:
        """[15], and Q_2' follows Q_2 like Q' follows Q."""
        super().update_targets(actor_turn)
        if actor_turn and self.config.twin_critics:
            polyak_update(*self.critic2_tracked, self.config.tau)

    def member_state_dict(self, k: int) -> dict:
        state = super().member_state_dict(k)
        if self.config.twin_critics:
            state["critic2"] = network_state(self.critic2, k)
            state["critic2_targ"] = network_state(self.critic2_targ, k)
        return state

    def load_member_state_dict(self, k: int, state: dict) -> None:
        super().load_member_state_dict(k, state)
        if self.config.twin_critics:
            load_network_state(self.critic2, k, state["critic2"])
            load_network_state(self.critic2_targ, k, state["critic2_targ"])
