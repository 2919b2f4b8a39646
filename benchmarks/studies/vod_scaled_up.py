"""VOD: time per control call, and the closed-loop envelope (the paper's Fig. 7 numbers).

    python -m benchmarks.studies.vod_scaled_up [--paths 200] [--seed 2024]

Prints microseconds per VOD call on a 25-point horizon (single observation and
a batch of 100), next to the time of one simulator control step, then the
failure rate and average speed of VOD scaled by 1.00 ... 1.25 on random paths.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from revo_lite.env import EnvConfig, evaluate
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.random_paths import random_path
from revo_lite.vod import VODConfig, VODController

FACTORS = (1.00, 1.05, 1.10, 1.15, 1.20, 1.25)


def time_call(fn, repeats: int = 7, number: int = 200) -> float:
    """Median seconds per call."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def timings() -> None:
    rng = np.random.default_rng(0)
    paths = [random_path(rng) for _ in range(100)]
    sim = DrivingSim(paths)
    sim.reset(speed=10.0)
    la = sim.lookahead()
    speed = np.full(100, 10.0)
    vod = VODController()
    single = time_call(lambda: vod(10.0, la[0]))
    batch = time_call(lambda: vod(speed, la), number=50)
    one = DrivingSim(paths[:1])
    one.reset(speed=10.0)
    sim_step = time_call(lambda: one.step(0.0), number=20)
    print(f"VOD call, single 25-point horizon : {single * 1e6:8.1f} us")
    each = batch / 100 * 1e6
    print(f"VOD call, batch of 100            : {batch * 1e6:8.1f} us ({each:.1f} us each)")
    print(f"simulator control step (N = 1)    : {sim_step * 1e6:8.1f} us")


def envelope(n_paths: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    paths = [random_path(rng) for _ in range(n_paths)]
    print(f"\nVOD scaled by a speed factor, {n_paths} random paths, 100 steps of 0.2 s")
    print(f"{'factor':>6s} {'failures':>9s} {'avg speed (ok) [m/s]':>21s}  reasons")
    for f in FACTORS:
        res = evaluate(None, "vod", paths, EnvConfig(vod=VODConfig(speed_factor=f)))
        ok = res["failure"] == ""
        reasons = {r: int(np.sum(res["failure"] == r)) for r in set(res["failure"]) if r}
        print(f"{f:6.2f} {1 - ok.mean():9.1%} {res['avg_speed'][ok].mean():21.2f}  {reasons}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paths", type=int, default=200)
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args()
    timings()
    envelope(args.paths, args.seed)


if __name__ == "__main__":
    main()
