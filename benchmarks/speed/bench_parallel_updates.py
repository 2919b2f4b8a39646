"""Does `--jobs 2` double the update throughput on this machine? Bare DDPG updates in one
process alone vs in two processes at once, side by side.

    python -m benchmarks.speed.bench_parallel_updates [--updates 3000] [--rounds 3]

Each job is `benchmarks.common.bare_updates` (the network math of `--updates`
updates on a fixed random minibatch, one torch thread, denormals flushed as in `train`)
in a fresh process. "1 job": one such process alone; "2 jobs": two started together (as
`reproduce --jobs 2` runs two training runs). Alternating, `--rounds` times; medians of
the wall time per update of each process's update loop (what a protocol's wall time is
made of). speed-up = 2 x (1-job time) / (2-job time): 2.0 if the two cores add up, 1.0
if two jobs are no faster than one.
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics

import torch

from benchmarks.common import bare_updates
from revo_lite import experiments


def job(preset: str, updates: int, out) -> None:
    torch.set_num_threads(1)
    cfg = experiments.ExperimentConfig.preset_named(preset)
    out.put(bare_updates(cfg, "revo+a", updates) / updates * 1e3)


def ms_per_update(preset: str, updates: int, jobs: int) -> list[float]:
    ctx = multiprocessing.get_context("spawn")
    out = ctx.Queue()
    procs = [ctx.Process(target=job, args=(preset, updates, out)) for _ in range(jobs)]
    for p in procs:
        p.start()
    times = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--presets", nargs="+", default=["paper", "quick"])
    args = ap.parse_args()
    print(f"{args.updates} bare updates per job, {args.rounds} rounds alternating")
    print("| networks | 1 job [ms / update] | 2 jobs [ms / update, each] | speed-up of 2 jobs |")
    print("|---|---|---|---|")
    for preset in args.presets:
        one, two = [], []
        for _ in range(args.rounds):
            one += ms_per_update(preset, args.updates, 1)
            two += ms_per_update(preset, args.updates, 2)
        a, b = statistics.median(one), statistics.median(two)
        hidden = experiments.ExperimentConfig.preset_named(preset).ddpg.hidden_sizes
        nets = "x".join(map(str, hidden))
        print(f"| {preset} ({nets}) | {a:.2f} | {b:.2f} | {2 * a / b:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
