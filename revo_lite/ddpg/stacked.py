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

One seed needs no stacking: a plain ``Actor`` maps [1, B, obs_dim] to [1, B, act_dim] (its
``nn.Linear`` layers act on the last axis), so ``stack_networks`` of one network is that
network, and the agent's update runs on it unchanged. ``network_state`` / ``optimizer_state``
and their ``load_`` inverses read and write one member of either kind in the plain format.

Bitwise. The kernels below are chosen so that member k computes exactly the numbers its
plain network computes alone: with K = 1 each layer calls the plain network's function
(``F.linear``, ``F.layer_norm``, ``F.batch_norm``) on member 0, so a one-seed stacked
network is bitwise the plain one; with K > 1, ``StackedLinear`` documents where a batched
kernel is bitwise (measured: ``tests/test_stacked.py``) and falls back to the plain
function per member where none is.
"""

from __future__ import annotations

import copy

import torch
import torch.nn.functional as F
from torch import nn

from revo_lite.ddpg.parts import Actor, Critic


class StackedAffine(torch.autograd.Function):
    """y_k = x_k W_k^T + b_k for every member k, forward and backward in the matrix products
    that ``F.linear`` runs for one member, so that member k's numbers are those of its own
    layer alone (``StackedLinear`` says which and why). With g_k = dL/dy_k:

        dL/dx_k = g_k W_k,     dL/dW_k = g_k^T x_k,     dL/db_k = sum over the rows of g_k

    (autograd's own backward of ``torch.baddbmm`` forms dL/dW_k as (x_k^T g_k)^T: the same
    sums, in another order, a few 1e-6 apart)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, weight)
        return StackedAffine.product(x, weight, bias)

    @staticmethod
    def product(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        """The forward's numbers, without autograd (``StackedLinear`` under no_grad)."""
        rows, out = x.shape[1], weight.shape[1]
        if out == 1 and rows == 1:  # a dot product per member: F.linear's own, member by member
            return torch.stack([F.linear(*m) for m in zip(x, weight, bias, strict=True)])
        if out == 1:  # (W x^T + b)^T
            return torch.baddbmm(bias.unsqueeze(2), weight, x.transpose(1, 2)).transpose(1, 2)
        return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, weight = ctx.saved_tensors
        grad_x = torch.bmm(grad, weight) if ctx.needs_input_grad[0] else None
        grad_weight = torch.bmm(grad.transpose(1, 2), x) if ctx.needs_input_grad[1] else None
        grad_bias = grad.sum(1) if ctx.needs_input_grad[2] else None
        return grad_x, grad_weight, grad_bias


class StackedLinear(nn.Module):
    """K affine layers  y_k = x_k W_k^T + b_k,  k = 1..K, in one.

    ``weight`` [K, out, in] and ``bias`` [K, out] are member k's ``nn.Linear`` weight and
    bias at index k; input [K, B, in] -> output [K, B, out].

    Which kernels (the same sums, in the order that makes member k bitwise ``F.linear`` on
    member k alone; measured with MKL on this project's CPUs, ``tests/test_stacked.py``):

    * K = 1: ``F.linear`` itself.
    * K > 1: ``StackedAffine``. Its forward is one ``torch.baddbmm`` of x W^T for out > 1
      (MKL's batched product sums as its single ``F.linear`` does, for every B >= 8 and
      for B = 1, the rows of acting), and of W x^T for out = 1 (the output layer of the
      critic, and of a one-action actor: the layout in which a one-column product is
      summed as ``F.linear`` sums it, for B >= 8). With a single row too (B = 1, acting)
      ``F.linear`` computes a dot product that no batched kernel reproduces: there,
      ``F.linear`` per member (K small calls). Its backward forms F.linear's products.
      For 2 <= B < 8 rows the results are a few 1e-7 apart from ``F.linear``'s.
    """

    def __init__(self, layers: list[nn.Linear]) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.stack([layer.weight.detach() for layer in layers]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach() for layer in layers]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.weight.shape[0] == 1:
            return F.linear(x.squeeze(0), self.weight.squeeze(0), self.bias.squeeze(0))[None]
        if not torch.is_grad_enabled():  # (targets, acting: no backward, and no autograd's
            return StackedAffine.product(x, self.weight, self.bias)  # ~15 us a call)
        return StackedAffine.apply(x, self.weight, self.bias)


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


def stack_networks(nets: list[Actor] | list[Critic]) -> nn.Module:
    """One network of the members' ``nets`` (evaluation mode): the network itself for one
    member, ``StackedActor`` / ``StackedCritic`` for more."""
    if len(nets) == 1:
        return nets[0]
    stacked = StackedActor(nets) if isinstance(nets[0], Actor) else StackedCritic(nets)
    return stacked.eval()


def network_state(net: nn.Module, k: int) -> dict[str, torch.Tensor]:
    """Member k of a network from ``stack_networks``, as its plain network's state dict."""
    if isinstance(net, StackedActor | StackedCritic):
        return member_state_dict(net, k)
    if k != 0:
        raise ValueError(f"member {k} of a one-member network")
    return net.state_dict()


def load_network_state(net: nn.Module, k: int, state: dict[str, torch.Tensor]) -> None:
    """Set member k of a network from ``stack_networks`` to a plain network's ``state``."""
    if isinstance(net, StackedActor | StackedCritic):
        load_member_state_dict(net, k, state)
    elif k != 0:
        raise ValueError(f"member {k} of a one-member network")
    else:
        net.load_state_dict(state)


def optimizer_state(optimizer: torch.optim.Optimizer, k: int, members: int) -> dict:
    """Member k of an optimizer over the parameters of stacked networks (of ``members``
    members), as the state dict of the same optimizer over that member's plain networks:
    Adam's moments sliced at k, its step count as it is (the members step together)."""
    state = optimizer.state_dict()
    if members == 1:
        return state
    per_param = {
        i: {key: value.clone() if key == "step" else value[k].clone() for key, value in s.items()}
        for i, s in state["state"].items()
    }
    return {"state": per_param, "param_groups": copy.deepcopy(state["param_groups"])}


def load_optimizer_state(optimizer: torch.optim.Optimizer, k: int, members: int, state: dict):
    """Set member k of an optimizer over stacked networks to the plain ``state``
    (``optimizer_state``'s inverse; members not yet set have zero moments)."""
    if members == 1:
        optimizer.load_state_dict(state)
        return
    own = optimizer.state_dict()["state"]
    merged = {}
    for i, s in state["state"].items():
        entry = {key: value.clone() for key, value in own.get(i, {}).items()}
        for key, value in s.items():
            if key == "step":
                entry[key] = value.clone()
                continue
            if key not in entry:
                entry[key] = torch.zeros((members, *value.shape), dtype=value.dtype)
            entry[key][k] = value
        merged[i] = entry
    optimizer.load_state_dict({"state": merged, "param_groups": state["param_groups"]})
