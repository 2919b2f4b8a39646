"""DDPG-Lagrangian: failures as the constraint of a constrained MDP (Altman 1999).

Maximise J_r subject to J_c <= d (``DDPGConfig.cost_budget``), where J_c = E[sum_t c_t] is
the expected cost per episode and c_t = 1 on the step that fails, else 0. For revo_lite's
envs c_t is exactly the ``terminated`` flag (an episode ends by itself only on a failure),
so the replay buffer stores nothing new. Lagrangian relaxation,
max_mu min_{lambda >= 0} J_r - lambda (J_c - d) (Ray, Achiam & Amodei 2019; OmniSafe's
DDPGLag, Ji et al. 2024, is the off-policy pattern), as short differences from
``agent.DDPG``, each a hook it overrides:

* [1]-[2]: a cost critic Q_c(s, a) (the critic's architecture), its target Q_c' and Adam;
* [3], [11]: the buffer (``CostReplayBuffer``) adds the (n-step) cost return C to every
  minibatch;
* [12]-[13]: Q_c learns y_c = C + gamma (1 - terminated) Q_c'(s', a') like the critic,
  with [12]'s a' (``after_critic_step``);
* [14]: the actor minimises -(Q(s, mu(s)) - lambda Q_c(s, mu(s))) / (1 + lambda)
  (``actor_objective``);
* [15]: Q_c' tracks Q_c like Q' tracks Q;
* after every training episode lambda >= 0 follows the recent failure rate against d
  (``PIDLagrangian``; Stooke, Achiam & Abbeel 2020, arXiv:2007.03964).

The training episodes explore, so the budget is on the *exploring* policy's failures; the
deterministic policy that is evaluated fails less. No preset uses it; the ablation arms
``lag_n3_roll``, ``lag_i_n3_roll``, ``lag03_n3_roll`` and ``idvod_lag_n3_roll`` do
(docs/results.md, "Ablations"). The config's fields: ``cost_budget`` d, ``lagrangian_init``,
``lagrangian_kp`` / ``_ki`` / ``_kd`` (the PID gains) and ``lagrangian_window``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import torch

from revo_lite.core.files import DamagedContent
from revo_lite.ddpg.agent import DDPG, adam_step, critic_adam, set_requires_grad, target_copy
from revo_lite.ddpg.parts import critic_target, polyak_update, tracked_tensors
from revo_lite.ddpg.replay import Batch, NStepReplayBuffer
from revo_lite.ddpg.stacked import (
    load_network_state,
    load_optimizer_state,
    network_state,
    optimizer_state,
)


class CostReplayBuffer(NStepReplayBuffer):
    """``NStepReplayBuffer`` whose minibatches also carry the cost return

        C_t = c_t + gamma c_{t+1} + ... + gamma^(m-1) c_{t+m-1}

    over the same m <= n steps as the reward return (n = 1: C_t = c_t), with the failure
    indicator c_t = terminated_t as the cost of a step: revo_lite's episodes end by
    themselves only on a failure, so the buffer stores nothing new (a task with other
    costs would store c_t next to r_t). Summing the costs draws no random numbers: the
    rest of the batch is the n-step batch."""

    def rows(self, idx: np.ndarray) -> Batch:
        cost, _, _ = self.discounted_sum(self.terminated, idx)
        return super().rows(idx)._replace(cost=cost)


class PIDLagrangian:
    """The Lagrange multiplier lambda >= 0 of the constraint J_c <= d (DDPG-Lagrangian).

    ``update(episode_cost)`` after every training episode: J_c is the mean cost of the last
    ``window`` episodes (for revo_lite: their failure rate), and with e = J_c - d

        I <- max(0, I + ki e),   D = max(0, J_c - J_c,prev),   lambda = max(0, kp e + I + kd D)

    (Stooke, Achiam & Abbeel 2020, arXiv:2007.03964, Algorithm 2). With kp = kd = 0 it is
    the plain projected gradient ascent on the Lagrangian, lambda <- max(0, lambda + ki e),
    an integral controller: it keeps rising as long as the cost is above budget and
    overshoots. The proportional term reacts to the error now, the derivative term to a
    rising cost; I is clipped at 0 so that it cannot wind up below zero. ``history`` keeps
    (n_updates, J_c, lambda) after every update, for the curve.
    """

    def __init__(
        self, budget: float, kp: float, ki: float, kd: float, init: float, window: int
    ) -> None:
        self.budget, self.kp, self.ki, self.kd = budget, kp, ki, kd
        self.costs: deque = deque(maxlen=window)  # costs of the last `window` episodes
        self.integral = init  # I
        self.prev_cost: float | None = None  # J_c at the previous update (for D)
        self.value = init  # lambda
        self.history: list[tuple[int, float, float]] = []

    def update(self, episode_cost: float, n_updates: int = 0) -> float:
        """One controller step after an episode with total cost ``episode_cost``; lambda."""
        self.costs.append(float(episode_cost))
        j_c = float(np.mean(self.costs))
        error = j_c - self.budget
        self.integral = max(0.0, self.integral + self.ki * error)
        rise = 0.0 if self.prev_cost is None else max(0.0, j_c - self.prev_cost)
        self.prev_cost = j_c
        self.value = max(0.0, self.kp * error + self.integral + self.kd * rise)
        self.history.append((int(n_updates), j_c, self.value))
        return self.value

    def state_dict(self) -> dict:
        return {
            "costs": list(self.costs),
            "integral": self.integral,
            "prev_cost": self.prev_cost,
            "value": self.value,
            "history": torch.tensor(self.history, dtype=torch.float64).reshape(-1, 3),
        }

    def load_state_dict(self, state: dict) -> None:
        """The inverse of ``state_dict``, checked (`DamagedContent` if not): lambda and I are
        finite and >= 0 (the controller's max(0, .) keeps them so), the recent episode costs
        and J_c,prev too. A NaN or infinite lambda made every action NaN; a negative one,
        or a NaN integral, silently changed the results."""
        saved = {"multiplier lambda": state["value"], "multiplier's integral I": state["integral"]}
        if state["prev_cost"] is not None:
            saved["multiplier's previous J_c"] = state["prev_cost"]
        saved |= {f"multiplier's episode cost {i}": c for i, c in enumerate(state["costs"])}
        for name, x in saved.items():
            number = isinstance(x, float | int) and not isinstance(x, bool)
            if not (number and math.isfinite(x) and x >= 0):
                raise DamagedContent(f"its Lagrange {name} must be a finite number >= 0, got {x!r}")
        self.costs.clear()
        self.costs.extend(state["costs"])
        self.integral, self.prev_cost = state["integral"], state["prev_cost"]
        self.value = state["value"]
        self.history = [(int(u), j, v) for u, j, v in state["history"].tolist()]


class DDPGLagrangian(DDPG):
    """DDPG with a cost critic and a Lagrange multiplier (``config.cost_budget`` set)."""

    variant = "lagrangian"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        cfg = self.config
        if cfg.cost_budget is None:
            raise ValueError("DDPGLagrangian needs DDPGConfig.cost_budget (failures allowed "
                             "per training episode)")  # fmt: skip
        # [1]-[2] the cost critic Q_c(s, a | theta_C) and its target Q_c' <- Q_c
        self.cost_critic = self.new_critic()
        self.cost_critic_targ = target_copy(self.cost_critic)
        self.cost_critic_tracked = tracked_tensors(self.cost_critic_targ, self.cost_critic)
        self.cost_critic_opt = critic_adam(cfg, self.cost_critic)
        self.cost_critic_params = list(self.cost_critic.parameters())  # frozen in [14]
        self.multipliers = [  # one per seed: each follows its own seed's failures
            PIDLagrangian(cfg.cost_budget, cfg.lagrangian_kp, cfg.lagrangian_ki,
                          cfg.lagrangian_kd, cfg.lagrangian_init, cfg.lagrangian_window)
            for _ in self.seeds
        ]  # fmt: skip

    @property
    def multiplier(self) -> PIDLagrangian:
        """A one-seed agent's multiplier (``multipliers[k]``: seed k's)."""
        self.only_member()
        return self.multipliers[0]

    def make_buffer(self) -> CostReplayBuffer:
        """[3], with the cost return C of every transition (n-step like the reward's)."""
        cfg = self.config
        return CostReplayBuffer(self.obs_dim, self.act_dim, cfg.buffer_size, cfg.n_step,
                                cfg.gamma)  # fmt: skip

    def learners(self) -> list[torch.nn.Module]:
        return [*super().learners(), self.cost_critic]

    def after_critic_step(
        self, t: Batch, next_act: torch.Tensor, y: torch.Tensor, q: torch.Tensor
    ) -> dict[str, float]:
        """[12]-[13] for the cost critic, with [12]'s a' = mu'(s') and gamma (gamma^m):

            y_c = C + gamma^m (1 - terminated) Q_c'(s', a'),   L_c = 1/N sum_i (y_c - Q_c(s, a))^2

        C is the (m-step) cost return, c_t = 1 on the failing step (``Batch.cost``). One
        cost critic even with twin reward critics: a minimum of two cost estimates would be
        optimistic about the failures."""
        info = super().after_critic_step(t, next_act, y, q)
        if t.cost is None:
            raise ValueError("DDPG-Lagrangian needs a batch with costs (CostReplayBuffer)")
        with torch.no_grad():
            next_qc = self.cost_critic_targ(t.next_obs, next_act)
            y_c = critic_target(t.cost, t.terminated, next_qc, t.discount)
        loss = ((self.cost_critic(t.obs, t.act) - y_c) ** 2).mean(dim=-1)  # [K], as the critic's
        adam_step(self.cost_critic_opt, loss.sum())
        values = [m.value for m in self.multipliers]
        return {**info, "cost_critic_loss": loss.tolist(), "multiplier": values}

    def actor_objective(self, obs: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
        """[14]'s objective of the Lagrangian: (Q(s, mu(s)) - lambda Q_c(s, mu(s))) / (1 + lambda).

        Dividing by 1 + lambda (as OmniSafe's DDPGLag does) keeps the gradient's size that of
        a mix of grad Q and grad Q_c, whatever lambda is: Adam's second-moment estimate
        adapts over ~1000 updates, so a fast rise of lambda would otherwise give steps
        several times the learning rate. Only the weighting of the two critics changes;
        lambda -> infinity means "only reduce failures". The cost critic, like the reward
        critic, only passes the gradient through."""
        lam, scale = self.multiplier_values()
        set_requires_grad(self.cost_critic_params, False)
        objective = (super().actor_objective(obs, mu) - lam * self.cost_critic(obs, mu)) / scale
        set_requires_grad(self.cost_critic_params, True)
        return objective

    def multiplier_values(self):
        """(lambda, 1 + lambda): of one seed as Python floats; of K seeds as float32 [K, 1],
        each seed's lambda on its rows (1 + lambda summed in double, as for one seed)."""
        if self.n_members == 1:
            lam = self.multipliers[0].value
            return lam, 1.0 + lam
        values = [[m.value] for m in self.multipliers]
        scales = [[1.0 + m.value] for m in self.multipliers]
        return torch.tensor(values, dtype=torch.float32), torch.tensor(scales, dtype=torch.float32)

    def update_targets(self, actor_turn: bool) -> None:
        """[15], and Q_c' follows Q_c like Q' follows Q."""
        super().update_targets(actor_turn)
        if actor_turn:
            polyak_update(*self.cost_critic_tracked, self.config.tau)

    def update_multiplier(self, episode_cost: float, member: int = 0) -> None:
        """After a training episode of seed ``member`` with cost ``episode_cost`` (for
        revo_lite: 1 if it failed, else 0): one step of that seed's lambda controller."""
        self.multipliers[member].update(episode_cost, self.n_updates)

    def member_state_dict(self, k: int) -> dict:
        return {
            **super().member_state_dict(k),
            "cost_critic": network_state(self.cost_critic, k),
            "cost_critic_targ": network_state(self.cost_critic_targ, k),
            "cost_critic_opt": optimizer_state(self.cost_critic_opt, k, self.n_members),
            "lagrangian": self.multipliers[k].state_dict(),
        }

    def load_member_state_dict(self, k: int, state: dict) -> None:
        super().load_member_state_dict(k, state)
        load_network_state(self.cost_critic, k, state["cost_critic"])
        load_network_state(self.cost_critic_targ, k, state["cost_critic_targ"])
        load_optimizer_state(self.cost_critic_opt, k, self.n_members, state["cost_critic_opt"])
        self.multipliers[k].load_state_dict(state["lagrangian"])
