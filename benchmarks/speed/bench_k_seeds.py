"""K seeds in one update: one single-seed ``DDPG.update()`` against one update of K seeds'
stacked networks (revo_lite/ddpg/stacked.py), side by side in one process.

    python -m benchmarks.speed.bench_k_seeds [--ks 1 5 15] [--n 200] [--repeats 7]

The learner of `gamma95_avg_n3_roll` (64/64 networks, batch 64, 3-step returns, the
Polyak-averaged evaluation actor), REVO+A's observation (53 numbers), each seed's buffer
filled with the same 20,000 random transitions in episodes of 200 steps. Both sides sample
their minibatches from their seeds' buffers with their seeds' generators, as in training.

``StackedUpdate`` is the update of ``DDPG.update`` (lines [11]-[15]; with ``n_step``'s
sampling and ``policy_average_tau``'s average) written once for K seeds: the minibatches
stacked [K, B, ...], the losses summed over the seeds (each the mean over its B rows), one
fused Adam per network over the stacked tensors. Before timing, the script checks that
its members after 30 updates are bitwise the K seeds updated one by one.

Timing: `--repeats` rounds, alternating; each round times `--n` updates of each side;
medians of the mean time per update. "per seed-update" is the stacked update's time / K.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np
import torch

from revo_lite import experiments
from revo_lite.ddpg import DDPG
from revo_lite.ddpg.agent import adam_step, set_requires_grad
from revo_lite.ddpg.parts import critic_target, polyak_update, tracked_tensors
from revo_lite.ddpg.replay import Batch
from revo_lite.ddpg.stacked import StackedActor, StackedCritic, member_state_dict
from revo_lite.ddpg.training import flush_denormals

PRESET, OBS_DIM, TRANSITIONS, EPISODE = "gamma95_avg_n3_roll", 53, 20_000, 200


def filled_agent(seed: int) -> DDPG:
    """A seed's agent with the preset's learner and the same random transitions stored."""
    cfg = experiments.ExperimentConfig.preset_named(PRESET).ddpg
    high = np.ones(1, np.float32)
    agent = DDPG(OBS_DIM, -high, high, dataclasses.replace(cfg, torch_threads=1), seed=seed)
    rng = np.random.default_rng(12345)
    for t in range(TRANSITIONS):
        agent.buffer.add(rng.uniform(-1, 1, OBS_DIM), rng.uniform(-1, 1, 1), rng.normal(),
                         rng.uniform(-1, 1, OBS_DIM), False, (t + 1) % EPISODE == 0)  # fmt: skip
    return agent


class StackedUpdate:
    """Lines [11]-[15] of ``DDPG.update`` for the K seeds of ``agents`` at once.

    The networks start as the agents' (member k = agent k); each seed keeps its own buffer
    and generator for [11]. The agents' own networks are not touched.
    """

    def __init__(self, agents: list[DDPG]) -> None:
        self.agents, cfg = agents, agents[0].config
        self.cfg = cfg
        self.actor = StackedActor([a.actor for a in agents])
        self.critic = StackedCritic([a.critic for a in agents])
        self.actor_targ = StackedActor([a.actor_targ for a in agents]).requires_grad_(False)
        self.critic_targ = StackedCritic([a.critic_targ for a in agents]).requires_grad_(False)
        self.actor_avg = StackedActor([a.actor_avg for a in agents]).requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(
            self.critic.parameters(), cfg.critic_lr, weight_decay=cfg.critic_weight_decay,
            fused=True,
        )  # fmt: skip
        self.critic_params = list(self.critic.parameters())
        self.tracking = [
            (*tracked_tensors(self.critic_targ, self.critic), cfg.tau),
            (*tracked_tensors(self.actor_targ, self.actor), cfg.tau),
            (*tracked_tensors(self.actor_avg, self.actor), cfg.policy_average_tau),
        ]

    def sample(self) -> Batch:
        """[11] per seed, from its buffer with its generator; stacked [K, B, ...]."""
        batches = [a.sample() for a in self.agents]
        return Batch(*(None if x[0] is None else torch.from_numpy(np.stack(x))
                       for x in zip(*batches, strict=True)))  # fmt: skip

    def update(self) -> dict[str, list[float]]:
        t = self.sample()
        with torch.no_grad():  # [12] y = r + gamma^m (1 - terminated) Q'(s', mu'(s'))
            next_q = self.critic_targ(t.next_obs, self.actor_targ(t.next_obs))
            y = critic_target(t.reward, t.terminated, next_q, t.discount)
        q = self.critic(t.obs, t.act)  # [13] sum over seeds of each seed's mean squared error
        critic_loss = ((q - y) ** 2).mean(dim=-1)
        adam_step(self.critic_opt, critic_loss.sum())
        set_requires_grad(self.critic_params, False)  # [14] sum of -mean Q(s, mu(s)) per seed
        actor_loss = -self.critic(t.obs, self.actor(t.obs)).mean(dim=-1)
        adam_step(self.actor_opt, actor_loss.sum())
        set_requires_grad(self.critic_params, True)
        for targets, sources, tau in self.tracking:  # [15] and mu_avg
            polyak_update(targets, sources, tau)
        return {"critic_loss": critic_loss.tolist(), "actor_loss": actor_loss.tolist()}


def check_bitwise(k: int, updates: int = 30) -> bool:
    """Member k of the stacked update after `updates` updates == seed k updated alone."""
    alone = [filled_agent(seed) for seed in range(k)]
    stacked = StackedUpdate([filled_agent(seed) for seed in range(k)])
    with flush_denormals():
        for _ in range(updates):
            stacked.update()
            for agent in alone:
                agent.update()
    pairs = [(stacked.actor, "actor"), (stacked.critic, "critic"), (stacked.actor_avg, "actor_avg")]
    return all(
        torch.equal(tensor, getattr(agent, name).state_dict()[key])
        for net, name in pairs
        for m, agent in enumerate(alone)
        for key, tensor in member_state_dict(net, m).items()
    )


def ms_per_update(update, n: int) -> float:
    with flush_denormals():
        t0 = time.perf_counter()
        for _ in range(n):
            update()
        return (time.perf_counter() - t0) / n * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 5, 15])
    parser.add_argument("--n", type=int, default=200, help="updates per timing")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)

    print(f"{PRESET}'s learner, obs {OBS_DIM}, batch 64, 64/64 networks, 1 torch thread")
    for k in args.ks:
        print(f"K = {k:2d}: members after 30 updates bitwise the seeds alone: {check_bitwise(k)}")
    single = filled_agent(0)
    stacked = {k: StackedUpdate([filled_agent(seed) for seed in range(k)]) for k in args.ks}
    for side in (single, *stacked.values()):  # warm-up: allocator, Adam state
        ms_per_update(side.update, 20)
    times: dict = {"single": [], **{k: [] for k in args.ks}}
    for _ in range(args.repeats):
        times["single"].append(ms_per_update(single.update, args.n))
        for k in args.ks:
            times[k].append(ms_per_update(stacked[k].update, args.n))
    one = statistics.median(times["single"])
    print(f"\none single-seed DDPG.update(): {one:.2f} ms (median of {args.repeats} x {args.n})")
    print(
        "| K | one stacked update [ms] | per seed-update [ms] | update vs one single-seed"
        " update | single-seed vs stacked, per seed-update |"
    )
    print("|---|---|---|---|---|")
    for k in args.ks:
        ms = statistics.median(times[k])
        print(f"| {k} | {ms:.2f} | {ms / k:.2f} | {ms / one:.2f}x | {one / (ms / k):.1f}x |")


if __name__ == "__main__":
    main()
