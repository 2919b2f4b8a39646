"""Where K seeds trained together are not bitwise the seeds trained alone, and by how much.

    python -m benchmarks.studies.k_seeds_equality [--updates 6000] [--cases k15 paper_k2]

Each case trains K seeds of one method together (``train_seeds`` on K vehicles) and each
seed alone (``train`` on its own env), on the vehicle task of the `smoke` preset, and
prints per seed the largest |difference| of any network parameter (actor, critic, their
targets) after 1 update and after ``--updates`` updates (the `smoke` preset's whole run:
6,000), with the first update at which a seed's losses differ. The K vehicles are K
single envs (``protocol.seed_envs``, as ``train_runs`` steps them) unless a case says
"batch".

* ``k5``: the smoke preset's 64/64 learner, K = 5 (where the kernels are bitwise: 0);
* ``k5_batch``: the same on the batch-first vector env (``VelocityControlVectorEnv``, one
  simulator for the 5 vehicles), whose numpy arctan2, tan and hypot differ from the single
  env's scalar form in the last bit (revo_lite/sim/single.py);
* ``k15``: the same, K = 15: fused Adam steps the first multiple of 8 numbers of a tensor
  8 at a time and the rest one by one, and the two paths can round the last bit apart; the
  output layers' biases hold one number per seed, so stacked, 8 or more seeds put some of
  them on the 8-wide path that a seed's own 1-number bias never takes;
* ``paper_k2``: the paper's 400/300 networks (action into the critic's second layer: a
  300 x 401 weight, 120,300 numbers, not a multiple of 8), K = 2.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from revo_lite.ddpg import DDPGConfig, make_agent, train, train_seeds
from revo_lite.env import VelocityControlVectorEnv, make_env
from revo_lite.experiments import ExperimentConfig
from revo_lite.experiments.protocol import seed_envs, warmup_policy

METHOD = "revo+a"
NETWORKS = ("actor", "critic", "actor_targ", "critic_targ")


def cases() -> dict[str, tuple[DDPGConfig, int, bool]]:
    """name -> (learner, K, on the batch-first vector env)."""
    smoke = ExperimentConfig.smoke().ddpg
    paper = dataclasses.replace(DDPGConfig.paper(), buffer_size=100_000, warmup_steps=500)
    return {"k5": (smoke, 5, False), "k5_batch": (smoke, 5, True), "k15": (smoke, 15, False),
            "paper_k2": (paper, 2, False)}  # fmt: skip


def largest_differences(together, alone: list) -> list[float]:
    """Per seed: max |theta_together - theta_alone| over every network parameter."""
    out = []
    for k, agent in enumerate(alone):
        state, own = together.member_state_dict(k), agent.state_dict()
        out.append(max(float((state[n][key] - own[n][key]).abs().max())
                       for n in NETWORKS for key in own[n]))  # fmt: skip
    return out


def first_differing_update(histories: list[dict], alone: list[dict]) -> list[int | None]:
    found = []
    for mine, own in zip(histories, alone, strict=True):
        a, b = np.asarray(mine["critic_loss"]), np.asarray(own["critic_loss"])
        differ = np.flatnonzero(a != b)
        found.append(int(differ[0]) + 1 if differ.size else None)
    return found


def run(config: DDPGConfig, k: int, batch: bool, updates: int) -> None:
    smoke = ExperimentConfig.smoke()
    env_cfg, seeds = smoke.env, tuple(range(k))
    if batch:
        envs = VelocityControlVectorEnv(k, METHOD, env_cfg, autoreset_mode=AutoresetMode.DISABLED)
    else:
        envs = seed_envs(METHOD, smoke, k)
    together = make_agent(config, envs, seed=seeds)
    alone = [make_agent(config, make_env(METHOD, env_cfg), seed=s) for s in seeds]
    envs_alone = [make_env(METHOD, env_cfg) for _ in seeds]
    prior = warmup_policy(METHOD)
    for total in (1, updates):
        histories = train_seeds(envs, together, total, warmup_policy=prior)
        own = [train(e, a, total, warmup_policy=prior) for e, a in zip(envs_alone, alone,
                                                                       strict=True)]  # fmt: skip
        diffs = largest_differences(together, alone)
        first = first_differing_update(histories, own)
        print(f"  after {total:5d} updates: largest |parameter difference| per seed "
              f"{' '.join(f'{d:.1e}' for d in diffs)}; max {max(diffs):.1e}; first update "
              f"whose critic loss differs, per seed: {first}", flush=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=6000)
    parser.add_argument("--cases", nargs="+", default=list(cases()), choices=list(cases()))
    args = parser.parse_args()
    torch.set_num_threads(1)
    for name in args.cases:
        config, k, batch = cases()[name]
        env = "one batch-first vector env" if batch else "one single env per seed"
        print(f"{name}: K = {k}, hidden {config.hidden_sizes}, action at critic layer "
              f"{config.critic_action_layer}, {METHOD} on the smoke preset's task, {env}",
              flush=True)  # fmt: skip
        run(config, k, batch, args.updates)


if __name__ == "__main__":
    main()
