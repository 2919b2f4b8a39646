"""[15]'s target update: walking the modules per tensor (before) vs one `_foreach` call on
tensor lists collected once (DDPG.update now), side by side in one process.

    python benchmarks/bench_target_update.py [--updates 500] [--rounds 5]

For the small nets of the quick preset (64/64, with the averaged actor: three target
updates per update) and the paper's 400/300 (two): whole `DDPG.update_from_batch` calls
on one fixed random minibatch, the two versions alternately on two copies of the same
agent, `--rounds` times; medians. "before" re-creates the code before the change: the
tensor pairs collected from the modules at every use, and ``mul_`` then ``add_`` per
tensor (not re-created: the critic frozen through its cached parameter list in [14], a
smaller part of the change). The script also checks that both copies end bitwise equal
(the change must not move a single number).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import torch
from bench_training_overhead import random_batch  # (a sibling script: benchmarks/ is on sys.path)

from revo_lite import experiments
from revo_lite.ddpg import DDPG
from revo_lite.ddpg import agent as agent_module
from revo_lite.ddpg.parts import Batch, tracked_tensors
from revo_lite.ddpg.training import flush_denormals
from revo_lite.env.methods import make_env

ONLINE = {  # target network -> the online network it tracks
    "critic_targ": "critic",
    "critic2_targ": "critic2",
    "actor_targ": "actor",
    "actor_avg": "actor",
}


class Rewalked(dict):
    """The agent's tracking table, but collected from the modules at every use (before)."""

    def __init__(self, agent: DDPG) -> None:
        super().__init__()
        self.agent = agent

    def __getitem__(self, target: str):
        agent = self.agent
        return tracked_tensors(getattr(agent, target), getattr(agent, ONLINE[target]))


@torch.no_grad()
def per_tensor(targets: list, sources: list, tau: float) -> None:
    for p_targ, p in zip(targets, sources, strict=True):
        p_targ.mul_(1.0 - tau).add_(p, alpha=tau)


def ms_per_update(agent: DDPG, batch: Batch, updates: int, before: bool) -> float:
    fast_update, fast_tracking = agent_module.polyak_update, agent.tracking
    if before:
        agent_module.polyak_update, agent.tracking = per_tensor, Rewalked(agent)
    try:
        t0 = time.perf_counter()
        for _ in range(updates):
            agent.update_from_batch(batch)
        return (time.perf_counter() - t0) / updates * 1e3
    finally:
        agent_module.polyak_update, agent.tracking = fast_update, fast_tracking


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    print(f"{args.updates} updates per timing, {args.rounds} rounds alternating, 1 thread")
    print("| networks | before [ms / update] | after [ms / update] | after / before |")
    print("|---|---|---|---|")
    for preset in ("quick", "paper"):
        cfg = experiments.ExperimentConfig.preset_named(preset)
        env = make_env("revo+a", cfg.env)
        agents = {"before": DDPG.from_env(env, cfg.ddpg, seed=0)}
        # (a deep copy's tracking lists name the copy's tensors: deepcopy keeps identities)
        agents["after"] = copy.deepcopy(agents["before"])
        batch = random_batch(cfg.ddpg.batch_size, env.observation_space.shape[0])
        times = {"before": [], "after": []}
        with flush_denormals():
            for _ in range(args.rounds):
                for name, agent in agents.items():
                    times[name].append(ms_per_update(agent, batch, args.updates, name == "before"))
        for name in [n for n in agents["before"].saved if not n.endswith("_opt")]:
            a, b = (getattr(agents[k], name).state_dict() for k in ("before", "after"))
            assert all(torch.equal(a[key], b[key]) for key in a), f"{name} differs"
        before, after = (statistics.median(times[k]) for k in ("before", "after"))
        nets = "x".join(map(str, cfg.ddpg.hidden_sizes))
        print(f"| {preset} ({nets}) | {before:.3f} | {after:.3f} | {after / before:.2f} |")
    print("both versions end bitwise equal (checked)")


if __name__ == "__main__":
    main()
