"""The native vector env vs Gymnasium's SyncVectorEnv over the single env, side by side.

    python -m benchmarks.speed.bench_vector_env [--num-envs 64] [--steps 100] [--rounds 3]
                                          [--methods revo revo+a revo+f]

Both are built by ``gym.make_vec("revo_lite/VelocityControl-v0", num_envs, ...)``, once
with ``vectorization_mode="vector_entry_point"`` (`revo_lite.env.vector`: one batch-first
simulator for all sub-environments) and once with ``"sync"`` (num_envs single envs with
the method's wrapper, stepped one after another), with the same seed, the same actions
(uniform in [-1, 1], as ``action_space.sample()``) and NEXT_STEP autoreset for both.
Counted are sub-environment control steps, without the autoreset steps (as
``gymnasium.utils.performance.benchmark_vector_step`` counts); a control step is 10
vehicle-steps (internal steps of 0.02 s). The two are timed alternately, ``--rounds``
times, and the medians are compared; the first step of each (lazy set-up) is not timed.

Target: native >= 20x the vehicle-steps per second of sync at num_envs = 64.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import revo_lite  # noqa: F401  (registers the environment)
from revo_lite.env import REVOActionWrapper, REVOFeatureWrapper

ID = "revo_lite/VelocityControl-v0"
WRAPPERS = {"revo": (), "revo+a": (REVOActionWrapper,), "revo+f": (REVOFeatureWrapper,)}


def make(mode: str, method: str, n: int) -> gym.vector.VectorEnv:
    if mode == "native":
        return gym.make_vec(ID, n, vectorization_mode="vector_entry_point", method=method)
    return gym.make_vec(ID, n, vectorization_mode="sync", wrappers=WRAPPERS[method])


def steps_per_second(envs: gym.vector.VectorEnv, steps: int, seed: int) -> float:
    """Sub-environment control steps per second over `steps` vector steps."""
    rng = np.random.default_rng(seed)
    acts = rng.uniform(-1.0, 1.0, (steps + 1, envs.num_envs, 1)).astype(np.float32)
    envs.reset(seed=seed)
    _, _, term, trunc, _ = envs.step(acts[0])  # untimed: lazy set-up
    previous_done = term | trunc
    counted = 0
    t0 = time.perf_counter()
    for a in acts[1:]:
        _, _, term, trunc, _ = envs.step(a)
        counted += envs.num_envs - int(previous_done.sum())  # autoreset steps do not count
        previous_done = term | trunc
    return counted / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=100, help="vector steps per timed run")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--methods", nargs="+", default=["revo", "revo+a"], choices=WRAPPERS)
    args = parser.parse_args()
    n = args.num_envs
    print(f"num_envs = {n}, {args.steps} vector steps per run, {args.rounds} rounds alternating")
    print("| method | native vehicle-steps/s | sync vehicle-steps/s | native / sync |")
    print("|---|---|---|---|")
    for method in args.methods:
        envs = {mode: make(mode, method, n) for mode in ("native", "sync")}
        cfg = envs["native"].unwrapped.config
        substeps = round(cfg.control_dt_s / cfg.internal_dt_s)  # vehicle-steps per control step
        rates = {mode: [] for mode in envs}
        for r in range(args.rounds):
            for mode, env in envs.items():  # alternately, so that machine noise hits both
                rates[mode].append(steps_per_second(env, args.steps, seed=r))
        native, sync = (statistics.median(rates[m]) * substeps for m in ("native", "sync"))
        print(f"| {method} | {native:,.0f} | {sync:,.0f} | {native / sync:.1f}x |")
        for env in envs.values():
            env.close()
    print("target: native >= 20x sync at num_envs = 64")


if __name__ == "__main__":
    main()
