"""Simulator speed: vehicle-steps per second for N vehicles, both roll engines.

A vehicle-step is one internal step (0.02 s by default) of one vehicle,
including pure pursuit, path projection and failure checks (the full closed
loop of `DrivingSim`); a control step (0.2 s) is 10 of them. Medians over repeats.

    python -m benchmarks.speed.bench_simulator [--n 1 10 100 1000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.random_paths import random_path


def control_steps_per_second(n: int, engine: str, steps: int) -> tuple[float, int]:
    """(control steps per second, internal steps per control step)."""
    rng = np.random.default_rng(0)
    sim = DrivingSim([random_path(rng) for _ in range(n)], roll_engine=engine)
    sim.reset(speed=8.0)
    tau = np.zeros(n)
    t0 = time.perf_counter()
    for k in range(steps):
        tau[:] = 0.3 * np.sin(0.2 * k)
        sim.step(tau)
    return steps / (time.perf_counter() - t0), sim.substeps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[1, 10, 100, 1000])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"{'engine':10s} {'N':>5s} {'control steps/s':>16s} {'vehicle-steps/s':>16s}")
    for engine in ("analytic", "pymunk"):
        for n in args.n:
            steps = max(5, int(200 / n)) if engine == "analytic" else max(3, int(40 / n))
            runs = [control_steps_per_second(n, engine, steps) for _ in range(args.repeats)]
            rate, substeps = statistics.median(r[0] for r in runs), runs[0][1]
            print(f"{engine:10s} {n:5d} {rate:16.1f} {rate * n * substeps:16.0f}")


if __name__ == "__main__":
    main()
