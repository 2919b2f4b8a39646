"""The building blocks of DDPG: networks, exploration noise, pure helpers (the replay
buffer is ``replay.py``).

Everything here is small and independent, so it can be read, tested and changed on its own.
``agent.py`` puts the pieces together (the agent and its update), ``training.py`` runs them.

Shapes: B = batch size, obs_dim / act_dim = observation / action dimension. Actions here are
always *unit* actions in [-1, 1]^act_dim (see ``revo_lite.ddpg.config``).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

# ----------------------------------------------------------------------------- pure helpers


def critic_target(
    reward: torch.Tensor,
    terminated: torch.Tensor,
    next_q: torch.Tensor,
    gamma: float | torch.Tensor,
) -> torch.Tensor:
    """Bellman target  y = r + gamma * (1 - terminated) * Q'(s', mu'(s')).

    ``gamma`` may be a tensor of the same shape: gamma^m per row for m-step returns.

    ``terminated`` is 1.0 only when the episode *ended by itself* (failure, goal): the value
    of s' is then 0. A time-limit *truncation* is not an end of the task, so it must keep
    bootstrapping (terminated = 0 there); treating it as terminal teaches the critic that
    the world ends at the time limit, which it cannot see in the observation.

    All three tensors must have the same shape, normally [B]. We check it because
    ``r[B] + q[B, 1]`` silently broadcasts to [B, B] and training quietly fails.
    """
    if not (reward.shape == terminated.shape == next_q.shape):
        raise ValueError(
            f"shape mismatch: reward {tuple(reward.shape)}, terminated "
            f"{tuple(terminated.shape)}, next_q {tuple(next_q.shape)}"
        )
    return reward + gamma * (1.0 - terminated) * next_q


def tracked_tensors(target_net: nn.Module, net: nn.Module) -> tuple[list, list]:
    """The tensors a target network tracks, paired with its online network's: all parameters
    and the floating-point buffers (batch norm's running mean / var)."""
    targets, sources = list(target_net.parameters()), list(net.parameters())
    for b_targ, b in zip(target_net.buffers(), net.buffers(), strict=True):
        if b_targ.is_floating_point():
            targets.append(b_targ)
            sources.append(b)
    if len(targets) != len(sources):
        raise ValueError(f"{len(targets)} target tensors for {len(sources)} tensors")
    return targets, sources


@torch.no_grad()
def polyak_update(targets: list, sources: list, tau: float) -> None:
    """theta' <- tau * theta + (1 - tau) * theta' for each pair of `tracked_tensors`.

    The same two operations per tensor as ``p_targ.mul_(1 - tau).add_(p, alpha=tau)``, so
    bitwise the same numbers, in one call for all tensors: torch's multi-tensor `_foreach`
    ops, which torch.optim uses too.
    """
    torch._foreach_mul_(targets, 1.0 - tau)
    torch._foreach_add_(targets, sources, alpha=tau)


def soft_update(target_net: nn.Module, net: nn.Module, tau: float) -> None:
    """Polyak averaging, in place:  theta' <- tau * theta + (1 - tau) * theta'.

    Floating-point buffers (batch-norm running mean / var) are averaged the same way, so a
    target network with batch norm follows its online network too. (The agent collects the
    `tracked_tensors` of its networks once and calls `polyak_update` on them: no walk over
    the modules at every update.)
    """
    polyak_update(*tracked_tensors(target_net, net), tau)


# --------------------------------------------------------------------------------- networks


def _init_uniform(layer: nn.Linear, bound: float, generator: torch.Generator) -> None:
    """Weights and biases ~ U(-bound, bound), drawn from ``generator`` (reproducible)."""
    nn.init.uniform_(layer.weight, -bound, bound, generator=generator)
    nn.init.uniform_(layer.bias, -bound, bound, generator=generator)


def _hidden_layers(
    sizes: list[int], batch_norm: bool, generator: torch.Generator, layer_norm: bool = False
) -> list:
    """[Linear, (BatchNorm | LayerNorm), ReLU] per hidden layer, initialised U(+-1/sqrt(fan_in))."""
    layers: list[nn.Module] = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        linear = nn.Linear(fan_in, fan_out)
        _init_uniform(linear, 1.0 / math.sqrt(fan_in), generator)
        layers.append(linear)
        if batch_norm:
            layers.append(nn.BatchNorm1d(fan_out))
        elif layer_norm:
            layers.append(nn.LayerNorm(fan_out))
        layers.append(nn.ReLU())
    return layers


def _output_layer(fan_in: int, fan_out: int, final_init: float | None, generator) -> nn.Linear:
    """Final layer, U(+-final_init): initial actions and Q values near zero (paper).

    ``final_init=None`` gives U(+-1/sqrt(fan_in)) like the other layers (PyTorch's default).
    """
    linear = nn.Linear(fan_in, fan_out)
    bound = final_init if final_init is not None else 1.0 / math.sqrt(fan_in)
    _init_uniform(linear, bound, generator)
    return linear


class Actor(nn.Module):
    """Deterministic policy  mu(s | theta_mu): [B, obs_dim] -> unit actions [B, act_dim]."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden_sizes: tuple[int, ...],
        batch_norm: bool,
        final_layer_init: float | None,
        generator: torch.Generator,
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = [nn.BatchNorm1d(obs_dim)] if batch_norm else []
        layers += _hidden_layers([obs_dim, *hidden_sizes], batch_norm, generator)
        layers.append(_output_layer(hidden_sizes[-1], act_dim, final_layer_init, generator))
        layers.append(nn.Tanh())  # bounded output: unit actions in [-1, 1]
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """[B, obs_dim] -> [B, act_dim]; leading axes are one batch: an agent of one seed
        passes its [1, B, obs_dim] (``stacked.py``), and batch norm needs [B, n]."""
        batch = obs.shape[:-1]
        return self.net(obs.reshape(-1, obs.shape[-1])).reshape(*batch, -1)


class Critic(nn.Module):
    """Action value  Q(s, a | theta_Q): ([B, obs_dim], [B, act_dim]) -> [B]  (not [B, 1]).

    The observation passes through the first ``action_layer - 1`` hidden layers alone; the
    action is concatenated to the input of hidden layer ``action_layer``. The paper uses
    action_layer = 2 ("actions were not included until the 2nd hidden layer of Q");
    action_layer = 1 is plain concatenation at the input (SB3, most libraries). Batch norm,
    if on, is only used on the obs-only part, as in the paper. ``layer_norm`` normalises
    every hidden layer of the critic instead (Ball et al. 2023, "Efficient Online
    Reinforcement Learning with Offline Data", arXiv:2302.02948: it bounds Q's growth
    away from the data, where a deterministic actor goes looking for over-estimates).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden_sizes: tuple[int, ...],
        action_layer: int,
        batch_norm: bool,
        final_layer_init: float | None,
        generator: torch.Generator,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        obs_sizes = [obs_dim, *hidden_sizes[: action_layer - 1]]
        obs_layers: list[nn.Module] = [nn.BatchNorm1d(obs_dim)] if batch_norm else []
        obs_layers += _hidden_layers(obs_sizes, batch_norm, generator, layer_norm)
        self.obs_net = nn.Sequential(*obs_layers)  # empty (identity) when action_layer == 1

        joint_sizes = [obs_sizes[-1] + act_dim, *hidden_sizes[action_layer - 1 :]]
        joint_layers = _hidden_layers(joint_sizes, False, generator, layer_norm)
        joint_layers.append(_output_layer(joint_sizes[-1], 1, final_layer_init, generator))
        self.joint_net = nn.Sequential(*joint_layers)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        batch = obs.shape[:-1]  # [B], or one seed's [1, B] (as in ``Actor.forward``)
        h = self.obs_net(obs.reshape(-1, obs.shape[-1]))
        q = self.joint_net(torch.cat([h, act.reshape(-1, act.shape[-1])], dim=-1))  # [B, 1]
        return q.reshape(batch)  # [B]: one value per transition, like the rewards


# ---------------------------------------------------------------------------------- noise


class OUNoise:
    """Ornstein-Uhlenbeck process N_t, one independent coordinate per action dimension.

    Euler-Maruyama discretisation of dx = theta (mu - x) dt + sigma dW:

        x_{t+1} = x_t + theta (mu - x_t) dt + sigma sqrt(dt) eps_t,   eps_t ~ N(0, I)

    i.e. an AR(1) process with coefficient phi = 1 - theta dt. Its stationary variance is
    sigma^2 dt / (1 - phi^2) = sigma^2 / (theta (2 - theta dt)). For dt = 1 (one env step,
    our default) the stationary std is sigma / sqrt(theta (2 - theta)) = 0.380 for the paper's
    theta = 0.15, sigma = 0.2; the continuous-time value sigma / sqrt(2 theta) = 0.365 is the
    dt -> 0 limit. ``reset`` puts x back at mu (start of every episode, as in the paper).
    """

    def __init__(
        self,
        size: int,
        rng: np.random.Generator,
        theta: float = 0.15,
        sigma: float = 0.2,
        dt: float = 1.0,
        mu: float = 0.0,
    ) -> None:
        self.size, self.rng = size, rng
        self.theta, self.sigma, self.dt, self.mu = theta, sigma, dt, mu
        self.reset()

    def reset(self) -> None:
        self.x = np.full(self.size, self.mu, dtype=np.float64)

    def sample(self) -> np.ndarray:
        eps = self.rng.standard_normal(self.size)
        self.x = self.x + self.theta * (self.mu - self.x) * self.dt
        self.x = self.x + self.sigma * math.sqrt(self.dt) * eps
        return self.x.copy()

    def stationary_std(self) -> float:
        """sigma / sqrt(theta (2 - theta dt)): the exact std of the discretised process."""
        return self.sigma / math.sqrt(self.theta * (2.0 - self.theta * self.dt))

    def state_dict(self) -> dict:
        return {"x": torch.from_numpy(self.x.copy())}

    def load_state_dict(self, state: dict) -> None:
        self.x = state["x"].numpy().copy()


class GaussianNoise:
    """Uncorrelated exploration noise N_t ~ N(0, sigma^2 I) (TD3, RL Zoo). No state."""

    def __init__(self, size: int, rng: np.random.Generator, sigma: float = 0.1) -> None:
        self.size, self.rng, self.sigma = size, rng, sigma

    def reset(self) -> None:
        pass  # nothing to reset: every sample is independent

    def sample(self) -> np.ndarray:
        return self.sigma * self.rng.standard_normal(self.size)

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass
