"""K seeds' networks stacked into one: every tensor gets a leading member axis K.

Member k of a stacked network is the network of seed k, with nothing shared: its weights
are ``weight[k]``, it reads its inputs ``x[k]`` and writes its outputs ``y[k]``. So with
the losses summed over the members, L = L_1 + ... + L_K, the gradient with respect to
member k's weights is dL/dtheta_k = dL_k/dtheta_k, member k's own gradient; and since
Adam, weight decay and the Polyak update are elementwise, one optimiser step over the
stacked tensors is K optimiser steps, one per seed. K seeds then cost one update's worth
of framework overhead (the Python, autograd and kernel launches a 64/64 network spends
most of its update on) instead of K.

Shapes: K members, B rows per member. ``StackedActor``: [K, B, obs_dim] -> [K, B, act_dim];
``StackedCritic``: ([K, B, obs_dim], [K, B, act_dim]) -> [K, B]. Both are built from K
plain ``parts.Actor`` / ``parts.Critic`` (each initialised from its own seed's generator)
and mirror their layers one for one, so ``member_state_dict(stacked, k)`` is a state dict
that ``Actor.load_state_dict`` / ``Critic.load_state_dict`` takes, and back.

Bitwise. The kernels below are chosen so that member k computes exactly the numbers its
plain network computes alone: with K = 1 each layer calls the plain network's function
(``F.linear``, ``F.layer_norm``, ``F.batch_norm``) on member 0, so a one-seed stacked
network is bitwise the plain one; with K > 1, ``StackedLinear`` documents where a batched
kernel is bitwise (measured: ``tests/test_stacked.py``) and falls back to the plain
function per member where none is.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from revo_lite.ddpg.parts import Actor, Critic


class StackedLinear(nn.Module):
    """K affine layers  y_k = x_k W_k^T + b_k,  k = 1..K, in one.

    ``weight`` [K, out, in] and ``bias`` [K, out] are member k's ``nn.Linear`` weight and
    bias at index k; input [K, B, in] -> output [K, B, out].

    Which kernel (the same sums, in the order that makes member k bitwise ``F.linear`` on
    member k alone; measured with MKL on this project's CPUs, ``tests/test_stacked.py``):

    * K = 1: ``F.linear`` itself.
    * out > 1: one ``torch.baddbmm`` of x W^T (MKL's batched matrix product sums as its
      single ``F.linear`` does, forward and backward, for every B >= 8, and forward for
      B = 1, the rows of acting).
    * out = 1 (the output layer of the critic, and of a one-action actor): one
      ``torch.baddbmm`` of W x^T, the layout in which a one-column product is summed as
      ``F.linear`` sums it, for B >= 8. With a single row too (B = 1: acting) ``F.linear``
      computes a dot product that no batched kernel reproduces: there, ``F.linear`` per
      member (K small calls, no gradient).
    """

    def __init__(self, layers: list[nn.Linear]) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.stack([layer.weight.detach() for layer in layers]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach() for layer in layers]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        members, rows, out = self.weight.shape[0], x.shape[1], self.weight.shape[1]
        if members == 1:
            return F.linear(x.squeeze(0), self.weight.squeeze(0), self.bias.squeeze(0))[None]
        if out == 1 and rows == 1:
            return torch.stack([F.linear(*m) for m in zip(x, self.weight, self.bias, strict=True)])
        if out == 1:  # (W x^T + b)^T
            wx = torch.baddbmm(self.bias.unsqueeze(2), self.weight, x.transpose(1, 2))
            return wx.transpose(1, 2)
        return torch.baddbmm(self.bias.unsqueeze(1), x, self.weight.transpose(1, 2))


class StackedLayerNorm(nn.Module):
    """K ``nn.LayerNorm`` over the last axis, each with its own gain and bias [K, n]
    (``F.layer_norm`` per member: no preset uses layer norm, so no batched kernel here)."""

    def __init__(self, layers: list[nn.LayerNorm]) -> None:
        super().__init__()
        self.normalized_shape, self.eps = layers[0].normalized_shape, layers[0].eps
        self.weight = nn.Parameter(torch.stack([layer.weight.detach() for layer in layers]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach() for layer in layers]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        members = zip(x, self.weight, self.bias, strict=True)
        return torch.stack([F.layer_norm(xk, self.normalized_shape, w, b, self.eps)
                            for xk, w, b in members])  # fmt: skip


class StackedBatchNorm1d(nn.Module):
    """K ``nn.BatchNorm1d``: per member, batch statistics over its B rows while training,
    its own running mean and variance [K, n] otherwise (``F.batch_norm`` per member, as
    ``nn.BatchNorm1d.forward`` calls it; no preset uses batch norm)."""

    def __init__(self, layers: list[nn.BatchNorm1d]) -> None:
        super().__init__()
        first = layers[0]
        if first.momentum is None or not first.track_running_stats or not first.affine:
            raise ValueError("StackedBatchNorm1d: needs affine layers with running stats")
        self.momentum, self.eps = first.momentum, first.eps
        self.weight = nn.Parameter(torch.stack([layer.weight.detach() for layer in layers]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach() for layer in layers]))
        for name in ("running_mean", "running_var", "num_batches_tracked"):
            self.register_buffer(name, torch.stack([getattr(layer, name) for layer in layers]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.training:
            self.num_batches_tracked.add_(1)
        members = zip(x, self.running_mean, self.running_var, self.weight, self.bias, strict=True)
        return torch.stack([F.batch_norm(xk, mean, var, w, b, self.training, self.momentum,
                                         self.eps) for xk, mean, var, w, b in members])  # fmt: skip


def stack_layers(sequentials: list[nn.Sequential]) -> nn.Sequential:
    """One ``nn.Sequential`` whose layer i stacks layer i of every member's sequential.

    Layers without parameters (ReLU, Tanh) act elementwise, so they apply to the stacked
    tensor as they are."""
    stacked: list[nn.Module] = []
    for layers in zip(*sequentials, strict=True):
        first = layers[0]
        if isinstance(first, nn.Linear):
            stacked.append(StackedLinear(list(layers)))
        elif isinstance(first, nn.LayerNorm):
            stacked.append(StackedLayerNorm(list(layers)))
        elif isinstance(first, nn.BatchNorm1d):
            stacked.append(StackedBatchNorm1d(list(layers)))
        elif isinstance(first, nn.ReLU | nn.Tanh):
            stacked.append(first)
        else:
            raise ValueError(f"stack_layers: no stacked version of {type(first).__name__}")
    return nn.Sequential(*stacked)


class StackedActor(nn.Module):
    """K actors mu_k(s | theta_mu_k): [K, B, obs_dim] -> unit actions [K, B, act_dim]."""

    def __init__(self, actors: list[Actor]) -> None:
        super().__init__()
        self.members = len(actors)
        self.net = stack_layers([actor.net for actor in actors])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class StackedCritic(nn.Module):
    """K critics Q_k(s, a | theta_Q_k): ([K, B, obs_dim], [K, B, act_dim]) -> [K, B].

    Member k is ``parts.Critic``: the observation through the obs-only layers, the action
    joined to their output, then the joint layers."""

    def __init__(self, critics: list[Critic]) -> None:
        super().__init__()
        self.members = len(critics)
        self.obs_net = stack_layers([critic.obs_net for critic in critics])
        self.joint_net = stack_layers([critic.joint_net for critic in critics])

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        h = self.obs_net(obs)
        q = self.joint_net(torch.cat([h, act], dim=-1))  # [K, B, 1]
        return q.squeeze(-1)  # [K, B]


def member_state_dict(stacked: nn.Module, k: int) -> dict[str, torch.Tensor]:
    """Member k of a stacked network as the state dict of its plain network (copies)."""
    return {name: tensor[k].clone() for name, tensor in stacked.state_dict().items()}


@torch.no_grad()
def load_member_state_dict(stacked: nn.Module, k: int, state: dict[str, torch.Tensor]) -> None:
    """Set member k of a stacked network to a plain network's ``state``."""
    own = stacked.state_dict()
    if set(own) != set(state):
        raise ValueError(f"state has keys {sorted(state)}, the stacked network {sorted(own)}")
    for name, tensor in own.items():
        if tensor[k].shape != state[name].shape:
            raise ValueError(f"{name}: shape {tuple(state[name].shape)}, member has "
                             f"{tuple(tensor[k].shape)}")  # fmt: skip
        tensor[k].copy_(state[name])
