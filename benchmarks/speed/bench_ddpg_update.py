"""Speed of revo_lite's DDPG: the update step, and what the training loop adds on top.

1. Time per network update (and per env step = updates_per_step updates) for each preset,
   with 1 and 2 torch threads, on Pendulum-sized inputs (obs 3, action 1).
2. A steady-state training run on Pendulum-v1 (warm-up = one batch) with the time split into
   network updates, actor forward + noise (act), env.step, and the rest (buffer, bookkeeping).

    python -m benchmarks.speed.bench_ddpg_update
    python -m benchmarks.speed.bench_ddpg_update --presets quick --threads 1 2 --repeats 9
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import gymnasium as gym
import numpy as np
import torch

from revo_lite.ddpg import DDPG, DDPGConfig, make_agent, train

PRESETS = ("quick", "paper", "rl_zoo_pendulum")
LOOP_UPDATES = {"quick": 3000, "paper": 1000, "rl_zoo_pendulum": 600}


def filled_agent(preset: str) -> DDPG:
    """An agent with 10k random Pendulum-shaped transitions in its buffer."""
    high = np.full(1, 2.0, np.float32)  # Pendulum: torque in [-2, 2]
    agent = DDPG(3, -high, high, getattr(DDPGConfig, preset)(), seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10_000):
        obs, next_obs = rng.normal(size=3), rng.normal(size=3)
        agent.buffer.add(obs, rng.uniform(-1, 1, 1), rng.normal(), next_obs, False)
    return agent


def time_updates(preset: str, threads: int, n: int, repeats: int) -> float:
    """Median over `repeats` of the mean seconds per update over `n` updates."""
    torch.set_num_threads(threads)
    torch.set_flush_denormal(True)  # as train() does
    agent = filled_agent(preset)
    for _ in range(20):  # warm-up: allocator, Adam state
        agent.update()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            agent.update()
        times.append((time.perf_counter() - t0) / n)
    return float(np.median(times))


class Timed:
    """Wrap a callable and accumulate the time spent in it."""

    def __init__(self, fn):
        self.fn, self.seconds = fn, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self.fn(*args, **kwargs)
        self.seconds += time.perf_counter() - t0
        return out


def loop_breakdown(preset: str, updates: int) -> dict:
    """Split a steady-state training run into update / act / env.step / rest."""
    cfg = getattr(DDPGConfig, preset)()
    cfg = dataclasses.replace(cfg, warmup_steps=cfg.batch_size, torch_threads=1)
    env = gym.make("Pendulum-v1")
    agent = make_agent(cfg, env, seed=0)
    # Instance attributes shadow the methods: train() calls these timed wrappers.
    agent.update, agent.act = Timed(agent.update), Timed(agent.act)
    env.step = Timed(env.step)
    t0 = time.perf_counter()
    train(env, agent, updates)
    total = time.perf_counter() - t0
    parts = {"update": agent.update.seconds, "act": agent.act.seconds, "env": env.step.seconds}
    parts["rest"] = total - sum(parts.values())
    return {"total": total, "env_steps": agent.train_state.env_steps, **parts}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=list(PRESETS), choices=PRESETS)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--n", type=int, default=200, help="updates per timing repeat")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    print(f"torch {torch.__version__}, default threads {torch.get_num_threads()}")
    print("\n1. update time (median of repeats)")
    print(f"{'preset':>16} {'threads':>7} {'batch':>5} {'ms/update':>9} "
          f"{'upd/step':>8} {'ms/step':>8}")  # fmt: skip
    for preset in args.presets:
        cfg = getattr(DDPGConfig, preset)()
        for threads in args.threads:
            ms = 1e3 * time_updates(preset, threads, args.n, args.repeats)
            print(f"{preset:>16} {threads:>7} {cfg.batch_size:>5} {ms:>9.2f} "
                  f"{cfg.updates_per_step:>8} {ms * cfg.updates_per_step:>8.2f}")  # fmt: skip

    print("\n2. steady-state training run on Pendulum-v1, 1 thread (share of wall time)")
    print(f"{'preset':>16} {'updates':>7} {'steps':>6} {'total s':>7} {'update':>7} "
          f"{'act':>6} {'env':>6} {'rest':>6} {'outside updates':>15}")  # fmt: skip
    for preset in args.presets:
        r = loop_breakdown(preset, LOOP_UPDATES[preset])
        share = {k: 100 * r[k] / r["total"] for k in ("update", "act", "env", "rest")}
        print(f"{preset:>16} {LOOP_UPDATES[preset]:>7} {r['env_steps']:>6} {r['total']:>7.2f} "
              f"{share['update']:>6.1f}% {share['act']:>5.1f}% {share['env']:>5.1f}% "
              f"{share['rest']:>5.1f}% {100 - share['update']:>14.1f}%")  # fmt: skip


if __name__ == "__main__":
    main()
