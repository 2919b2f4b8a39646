"""VOD's plan for one vehicle: the scalar form (`revo_lite.vod.single`, what `VODController`
runs for one vehicle) against the batch form (`VODController.plan`) on the same inputs.

The inputs are what a training run feeds VOD: the look-ahead P_s and the speed of a REVO+A
env driving random paths. Both forms plan every input in alternating rounds; CPU time of
this process, medians over the rounds. It checks first that both give the same bits.

    python -m benchmarks.speed.bench_vod_single [--rounds 7] [--states 500]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from revo_lite import EnvConfig, make_env


def driven_states(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """n (speed (1,), P_s (1, 25, 2)) pairs that a REVO+A env driving random paths met."""
    env = make_env("revo+a", EnvConfig())
    inner = env.unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    states = []
    while len(states) < n:
        _, _, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, 1).astype(np.float32))
        sim = inner.sim
        states.append((sim.vehicle.vx.copy(), sim.lookahead(25, 1.0)))
        if term or trunc:
            env.reset()
    return states


def per_plan_us(plan, states) -> float:
    t0 = time.process_time()
    for speed, points in states:
        plan(speed, points)
    return (time.process_time() - t0) / len(states) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--states", type=int, default=500)
    args = parser.parse_args()
    vod = make_env("revo+a", EnvConfig()).unwrapped.vod
    states = driven_states(args.states)
    for speed, points in states:
        if vod(speed, points)[0] != vod.plan(speed, points)[0]:
            raise SystemExit("the scalar and the batch form disagree")
    scalar, batch = [], []
    for _ in range(args.rounds):
        scalar.append(per_plan_us(vod, states))
        batch.append(per_plan_us(vod.plan, states))
    s, b = statistics.median(scalar), statistics.median(batch)
    print(f"VOD plan for one vehicle, {len(states)} driven states, {args.rounds} rounds (CPU):")
    print(f"  scalar form (VODController(...)(v, P_s)) : {s:7.1f} us")
    print(f"  batch form  (VODController.plan)         : {b:7.1f} us  -> {b / s:.2f}x")


if __name__ == "__main__":
    main()
