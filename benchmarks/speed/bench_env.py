"""Environment speed: single-env steps per second (both roll engines), and one
checkpoint evaluation (100 episodes x 100 steps, VOD) through the batched path
vs a plain loop over single environments.

    python -m benchmarks.speed.bench_env [--episodes 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from revo_lite import EnvConfig, evaluate, evaluation_paths, make_env


def env_steps_per_second(engine: str, steps: int) -> float:
    env = make_env("revo", EnvConfig(roll_engine=engine))
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.uniform(-0.3, 0.6, 1).astype(np.float32))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def loop_evaluation(paths) -> float:
    env = make_env("vod")

    def policy(obs):  # VOD: the env computes tau_VOD for the state it returned
        return np.array([env.unwrapped.tau_vod])

    t0 = time.perf_counter()
    for path in paths:
        obs, _ = env.reset(options={"path": path})
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(policy(obs))
            done = term or trunc
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    for engine, steps in (("analytic", 300), ("pymunk", 100)):
        print(f"single env, {engine:8s} engine: {env_steps_per_second(engine, steps):7.1f} steps/s")
    paths = evaluation_paths(args.episodes, seed=0)
    t0 = time.perf_counter()
    res = evaluate(None, "vod", paths)
    batched = time.perf_counter() - t0
    looped = loop_evaluation(paths[:10]) * args.episodes / 10
    print(f"evaluation of {args.episodes} episodes x 100 steps (VOD, analytic):")
    print(f"  batched : {batched:6.2f} s   ({res['success'].mean():.0%} success)")
    print(f"  loop    : {looped:6.2f} s   (10 episodes timed, scaled)  -> {looped / batched:.1f}x")


if __name__ == "__main__":
    main()
