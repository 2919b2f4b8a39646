"""K seeds' networks stacked into one (revo_lite/ddpg/stacked.py): member k computes
bitwise what seed k's plain network computes alone, forward and backward; one fused Adam
and one Polyak update over the stacked tensors are K of them, bitwise.

The shapes are the presets': observations of 51-54 numbers (the path's curvature look-ahead
and the speed, + VOD's tau for REVO+F, + roll angle and rate with observe_roll), one action,
64/64 hidden layers, the action at the critic's first (the small DDPG) or second layer (the
paper), minibatches of 64, and single rows when acting.
"""

import math

import pytest
import torch

from revo_lite.ddpg.parts import Actor, Critic
from revo_lite.ddpg.stacked import (
    StackedActor,
    StackedCritic,
    load_member_state_dict,
    member_state_dict,
)

HIDDEN = (64, 64)
OBS_DIMS = (51, 53, 54)  # REVO at the paper's observation, REVO with roll, REVO+F with roll


def actors(k: int, obs_dim: int, batch_norm: bool = False) -> list[Actor]:
    return [Actor(obs_dim, 1, HIDDEN, batch_norm, 3e-3, torch.Generator().manual_seed(seed))
            for seed in range(k)]  # fmt: skip


def critics(k: int, obs_dim: int, action_layer: int, norm: str = "") -> list[Critic]:
    return [Critic(obs_dim, 1, HIDDEN, action_layer, norm == "batch", 3e-3,
                   torch.Generator().manual_seed(seed), norm == "layer")
            for seed in range(k)]  # fmt: skip


def random_rows(k: int, rows: int, dim: int, seed: int) -> torch.Tensor:
    return torch.rand(k, rows, dim, generator=torch.Generator().manual_seed(seed)) * 2 - 1


def gradients(net: torch.nn.Module) -> list[torch.Tensor]:
    return [p.grad for p in net.parameters()]


def assert_members_equal(stacked: torch.nn.Module, plain: list[torch.nn.Module]) -> None:
    for k, net in enumerate(plain):
        for (name, s), p in zip(member_state_dict(stacked, k).items(),
                                net.state_dict().values(), strict=True):  # fmt: skip
            assert torch.equal(s, p), (k, name, (s - p).abs().max())


@pytest.mark.parametrize("k", [1, 2, 5, 15])
@pytest.mark.parametrize("obs_dim", OBS_DIMS)
def test_stacked_members_start_as_the_seeds_plain_networks(k, obs_dim):
    assert_members_equal(StackedActor(actors(k, obs_dim)), actors(k, obs_dim))
    assert_members_equal(StackedCritic(critics(k, obs_dim, 1)), critics(k, obs_dim, 1))


@pytest.mark.parametrize("k", [1, 2, 5, 15])
@pytest.mark.parametrize("obs_dim", OBS_DIMS)
@pytest.mark.parametrize("rows", [1, 64, 256])
def test_member_k_of_a_stacked_actor_is_bitwise_seed_k_alone_forward_and_backward(k, obs_dim, rows):
    plain = actors(k, obs_dim)
    stacked = StackedActor(actors(k, obs_dim))
    obs = random_rows(k, rows, obs_dim, seed=1)
    out = stacked(obs)
    for m, actor in enumerate(plain):
        assert torch.equal(out[m], actor(obs[m])), (m, (out[m] - actor(obs[m])).abs().max())
    if rows == 1:
        return  # acting: no gradient
    upstream = random_rows(k, rows, 1, seed=2)
    out.backward(upstream)
    for m, actor in enumerate(plain):
        actor(obs[m]).backward(upstream[m])
        for g_stacked, g in zip(gradients(stacked), gradients(actor), strict=True):
            assert torch.equal(g_stacked[m], g), (m, (g_stacked[m] - g).abs().max())


@pytest.mark.parametrize("k", [1, 2, 5, 15])
@pytest.mark.parametrize("obs_dim", OBS_DIMS)
@pytest.mark.parametrize("action_layer", [1, 2])
@pytest.mark.parametrize("rows", [64, 256])
def test_member_k_of_a_stacked_critic_is_bitwise_seed_k_alone_forward_and_backward(
    k, obs_dim, action_layer, rows
):
    """Also the gradient with respect to the action, through which the actor learns."""
    plain = critics(k, obs_dim, action_layer)
    stacked = StackedCritic(critics(k, obs_dim, action_layer))
    obs = random_rows(k, rows, obs_dim, seed=1)
    act = random_rows(k, rows, 1, seed=2).requires_grad_(True)
    q = stacked(obs, act)
    assert q.shape == (k, rows)
    upstream = random_rows(k, rows, 1, seed=3).squeeze(-1)
    q.backward(upstream)
    for m, critic in enumerate(plain):
        act_m = act[m].detach().clone().requires_grad_(True)
        q_m = critic(obs[m], act_m)
        assert torch.equal(q[m], q_m), (m, (q[m] - q_m).abs().max())
        q_m.backward(upstream[m])
        assert torch.equal(act.grad[m], act_m.grad), (m, (act.grad[m] - act_m.grad).abs().max())
        for g_stacked, g in zip(gradients(stacked), gradients(critic), strict=True):
            assert torch.equal(g_stacked[m], g), (m, (g_stacked[m] - g).abs().max())


@pytest.mark.parametrize("k", [1, 3])
@pytest.mark.parametrize("norm", ["layer", "batch"])
def test_normalised_critics_stack_bitwise_including_the_running_statistics(k, norm):
    plain = critics(k, 53, 2, norm)
    stacked = StackedCritic(critics(k, 53, 2, norm))
    stacked.train()
    for critic in plain:
        critic.train()
    obs, act = random_rows(k, 64, 53, seed=1), random_rows(k, 64, 1, seed=2)
    q = stacked(obs, act)
    q.backward(torch.ones_like(q))
    for m, critic in enumerate(plain):
        q_m = critic(obs[m], act[m])
        assert torch.equal(q[m], q_m)
        q_m.backward(torch.ones_like(q_m))
        for g_stacked, g in zip(gradients(stacked), gradients(critic), strict=True):
            assert torch.equal(g_stacked[m], g)
    assert_members_equal(stacked, plain)  # the running mean and variance moved alike


def test_a_member_goes_out_to_a_plain_network_and_comes_back():
    stacked = StackedActor(actors(3, 53))
    alone = actors(1, 53)[0]
    alone.load_state_dict(member_state_dict(stacked, 2))
    obs = random_rows(1, 8, 53, seed=4)[0]
    assert torch.equal(alone(obs), stacked(obs.expand(3, 8, 53))[2])
    torch.nn.init.zeros_(alone.net[0].weight)
    load_member_state_dict(stacked, 0, alone.state_dict())
    assert torch.equal(stacked.net[0].weight[0], torch.zeros(64, 53))
    assert not torch.equal(stacked.net[0].weight[1], torch.zeros(64, 53))
    with pytest.raises(ValueError, match="keys"):
        load_member_state_dict(stacked, 0, {"net.0.weight": torch.zeros(64, 53)})


def adam(params, weight_decay: float) -> torch.optim.Adam:
    """The agent's Adam (the critic's: lr 1e-3, its L2 as weight_decay; fused)."""
    return torch.optim.Adam(params, lr=1e-3, weight_decay=weight_decay, fused=True)


@pytest.mark.parametrize("k", [2, 5, 7])
@pytest.mark.parametrize("weight_decay", [0.0, 1e-2])
def test_one_fused_adam_and_polyak_update_over_stacked_tensors_are_k_of_them_bitwise(
    k, weight_decay
):
    """200 steps with gradients from 1e-8 to 10 in size, then the targets' Polyak update
    theta' <- tau theta + (1 - tau) theta' (``parts.polyak_update``'s two foreach ops).

    Up to K = 7: the fused kernel steps the first multiple of 8 numbers of a tensor 8 at a
    time (AVX2) and the rest one by one, and the two paths can round the last bit apart.
    Every tensor of a 64/64 network holds a multiple of 8 numbers except the output
    layers' biases (one number per member): stacked, K of them take the one-by-one path,
    as a seed's own bias does, only while K < 8.
    """
    from revo_lite.ddpg.parts import polyak_update

    gen = torch.Generator().manual_seed(0)
    plain, stacked = actors(k, 53), StackedActor(actors(k, 53))
    opt, opts = (
        adam(stacked.parameters(), weight_decay),
        [adam(a.parameters(), weight_decay) for a in plain],
    )
    targ, targs = StackedActor(actors(k, 53)), actors(k, 53)
    for _ in range(200):
        scale = 10.0 ** torch.randint(-8, 2, (), generator=gen).item()
        for p in stacked.parameters():
            p.grad = torch.randn(p.shape, generator=gen) * scale
        for m, actor in enumerate(plain):
            for p, p_stacked in zip(actor.parameters(), stacked.parameters(), strict=True):
                p.grad = p_stacked.grad[m].clone()
        opt.step()
        for o in opts:
            o.step()
        polyak_update(list(targ.parameters()), list(stacked.parameters()), 5e-3)
        for t, actor in zip(targs, plain, strict=True):
            polyak_update(list(t.parameters()), list(actor.parameters()), 5e-3)
    assert_members_equal(stacked, plain)
    assert_members_equal(targ, targs)
    for m, (actor, o) in enumerate(zip(plain, opts, strict=True)):
        for p, p_stacked in zip(actor.parameters(), stacked.parameters(), strict=True):
            for key in ("exp_avg", "exp_avg_sq"):
                assert torch.equal(opt.state[p_stacked][key][m], o.state[p][key])
    assert math.isfinite(sum(p.sum().item() for p in stacked.parameters()))
