"""Tests of the agent classes and the factory: make_agent / load_agent pick the one class a
config's fields switch on, each variant is a plain picklable class, and a variant with its
fields off is DDPG bitwise."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
import torch
from ddpg_helpers import TINY, pendulum

from revo_lite.ddpg import DDPG, agent_class, load_agent, make_agent, train
from revo_lite.ddpg.extensions import (
    TD3,
    AnnealedNoiseDDPG,
    DDPGLagrangian,
    PrioritizedDDPG,
    ResidualDDPG,
)

# One config per class make_agent can build (and the options every class shares).
VARIANTS = {
    "ddpg": (TINY, DDPG),
    "ddpg_n3_avg": (dataclasses.replace(TINY, n_step=3, policy_average_tau=0.01), DDPG),
    "critic_layer_norm": (dataclasses.replace(TINY, critic_layer_norm=True), DDPG),
    "td3": (TINY.with_td3(), TD3),
    "twin_only": (dataclasses.replace(TINY, twin_critics=True), TD3),
    "delay_only": (dataclasses.replace(TINY, policy_delay=2), TD3),
    "lagrangian_n3_avg": (
        dataclasses.replace(TINY, cost_budget=0.01, n_step=3, policy_average_tau=0.01),
        DDPGLagrangian,
    ),
    "prioritized_n3_avg": (
        dataclasses.replace(TINY, replay_alpha=0.6, n_step=3, policy_average_tau=0.01),
        PrioritizedDDPG,
    ),
    "actor_l2": (dataclasses.replace(TINY, actor_action_l2=0.1), ResidualDDPG),
    "l2_and_warmup": (
        dataclasses.replace(TINY, actor_action_l2=0.1, critic_warmup_updates=5),
        ResidualDDPG,
    ),
    "noise_anneal": (dataclasses.replace(TINY, noise_decay_updates=50), AnnealedNoiseDDPG),
}


def boxed(cfg, cls=None):
    """An agent for 3-D observations and one action in [-1, 1]: of ``cls`` or make_agent's."""
    low, high = -np.ones(1), np.ones(1)
    if cls is not None:
        return cls(3, low, high, cfg, seed=0)
    return make_agent(cfg, seed=0, obs_dim=3, action_low=low, action_high=high)


def same_state(a: DDPG, b: DDPG) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    flat_a = {k: v for k, v in _flatten(sa)}
    flat_b = {k: v for k, v in _flatten(sb)}
    if flat_a.keys() != flat_b.keys():
        return False
    for k, x in flat_a.items():
        y = flat_b[k]
        if isinstance(x, torch.Tensor):
            if not (x.shape == y.shape and ((x == y) | (x.isnan() & y.isnan())).all()):
                return False
        elif not (x == y or (isinstance(x, float) and np.isnan(x) and np.isnan(y))):
            return False
    return True


def _flatten(x, prefix=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _flatten(v, f"{prefix}{k}.")
    else:
        yield prefix, x


@pytest.mark.parametrize("name", VARIANTS)
def test_make_agent_builds_the_class_the_config_switches_on(name):
    cfg, cls = VARIANTS[name]
    assert agent_class(cfg) is cls
    assert type(boxed(cfg)) is cls


def test_a_combination_of_variants_is_refused_in_one_line_naming_both():
    both = dataclasses.replace(TINY.with_td3(), cost_budget=0.01)
    with pytest.raises(ValueError, match="TD3 .* and DDPG-Lagrangian .*: no agent here combines"):
        agent_class(both)
    with pytest.raises(ValueError, match="no agent here combines"):
        make_agent(dataclasses.replace(TINY, replay_alpha=0.6, actor_action_l2=0.1), pendulum(),
                   seed=0)  # fmt: skip


def test_ddpg_refuses_a_config_of_a_variant_instead_of_silently_running_plain_ddpg():
    with pytest.raises(ValueError, match="DDPG cannot run this config: it needs TD3"):
        boxed(TINY.with_td3(), DDPG)
    with pytest.raises(ValueError, match="ResidualDDPG cannot run this config: it needs TD3"):
        boxed(TINY.with_td3(), ResidualDDPG)
    with pytest.raises(ValueError, match="needs DDPGConfig.cost_budget"):
        boxed(TINY, DDPGLagrangian)


def test_td3_with_a_plain_config_is_ddpg_bitwise():
    """TD3's hooks with its three remedies off change nothing: 200 updates of TD3(TINY) and
    DDPG(TINY) from one seed end with the same networks, optimisers and RNG state."""
    env = pendulum()
    td3 = TD3.from_env(env, TINY, seed=3)
    plain = DDPG.from_env(env, TINY, seed=3)
    train(pendulum(), td3, 200)
    train(pendulum(), plain, 200)
    assert type(td3) is TD3 and same_state(td3, plain)


@pytest.mark.parametrize("name", VARIANTS)
def test_every_agent_pickles_and_its_copy_learns_the_same(name):
    cfg, cls = VARIANTS[name]
    agent = make_agent(cfg, pendulum(), seed=1)
    train(pendulum(), agent, 20)
    copy = pickle.loads(pickle.dumps(agent))
    assert type(copy) is cls and same_state(agent, copy)
    for a in (agent, copy):
        a.update()
    assert same_state(agent, copy)


@pytest.mark.parametrize("name", ["td3", "lagrangian_n3_avg", "prioritized_n3_avg"])
def test_load_agent_gives_back_the_saved_class_and_state(name, tmp_path):
    cfg, cls = VARIANTS[name]
    agent = make_agent(cfg, pendulum(), seed=2)
    train(pendulum(), agent, 30)
    agent.save(tmp_path / "a.pt")
    loaded = load_agent(tmp_path / "a.pt", expect_config=cfg)
    assert type(loaded) is cls and same_state(agent, loaded)
