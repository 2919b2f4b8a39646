"""Learning anchor: revo_lite's DDPG with RL Zoo's Pendulum-v1 configuration.

RL Zoo's DDPG (SB3) on Pendulum-v1 reports -152 +- 94 after 20k env steps; a random policy
scores about -1100 to -1300. We need a median (over seeds) of the mean deterministic
evaluation return over 10 episodes >= -200.

    .venv/bin/python benchmarks/bench_ddpg_pendulum.py                 # 3 seeds, 20k steps
    .venv/bin/python benchmarks/bench_ddpg_pendulum.py --seeds 0 --steps 15000 --jobs 2
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np
import torch

from revo_lite.ddpg import DDPG, DDPGConfig, evaluate, train

ANCHOR = -200.0
EVAL_SEED = 10_000  # evaluation episodes use env seeds 10000..10009, unseen in training


def run_seed(preset: str, seed: int, steps: int, eval_episodes: int) -> dict:
    torch.set_num_threads(1)
    cfg = getattr(DDPGConfig, preset)()
    env = gym.make("Pendulum-v1")
    agent = DDPG.from_env(env, cfg, seed=seed)
    # env steps = warm-up + updates / updates_per_step  =>  updates for `steps` env steps:
    total_updates = max(0, steps - cfg.warmup_steps) * cfg.updates_per_step
    t0 = time.perf_counter()
    history = train(env, agent, total_updates)
    train_s = time.perf_counter() - t0
    returns = evaluate(gym.make("Pendulum-v1"), agent, n_episodes=eval_episodes, seed=EVAL_SEED)
    return {
        "seed": seed,
        "eval_mean": float(np.mean(returns)),
        "eval_std": float(np.std(returns)),
        "train_last10": float(np.mean(history["episode_returns"][-10:])),
        "updates": agent.n_updates,
        "env_steps": agent.train_state.env_steps,
        "train_s": train_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps incl. warm-up")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--preset", default="rl_zoo_pendulum", help="a DDPGConfig preset")
    parser.add_argument("--jobs", type=int, default=1, help="seeds run in parallel (1 thread each)")
    args = parser.parse_args()

    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [
            pool.submit(run_seed, args.preset, s, args.steps, args.eval_episodes)
            for s in args.seeds
        ]
        results = [f.result() for f in futures]
    wall = time.perf_counter() - t0

    print(f"DDPG {args.preset} on Pendulum-v1, {args.steps} env steps, jobs={args.jobs}")
    print(f"{'seed':>4} {'eval mean':>10} {'eval std':>9} {'train last10':>13} "
          f"{'updates':>8} {'env steps':>9} {'train s':>8}")  # fmt: skip
    for r in results:
        print(f"{r['seed']:>4} {r['eval_mean']:>10.1f} {r['eval_std']:>9.1f} "
              f"{r['train_last10']:>13.1f} {r['updates']:>8} {r['env_steps']:>9} "
              f"{r['train_s']:>8.1f}")  # fmt: skip
    median = float(np.median([r["eval_mean"] for r in results]))
    verdict = "PASS" if median >= ANCHOR else "FAIL"
    print(f"median eval return {median:.1f} (anchor >= {ANCHOR:.0f}: {verdict}); "
          f"wall time {wall:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
