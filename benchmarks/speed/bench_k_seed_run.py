"""A training run of K seeds trained together against its bare update math, in one process.

    python -m benchmarks.speed.bench_k_seed_run [--preset gamma95_avg_n3_roll] [--ks 1 5]
        [--method revo+a] [--updates 3000]

For each K: `experiments.train_runs` of the preset's method for `--updates` updates with
its evaluations at 0 and at `--updates` (env steps of K single envs, VOD, the K replay
buffers, exploration noise, metrics, checkpoints) against `--updates` bare updates of the
same K-seed agent (``update`` on one fixed random minibatch per seed: the network math
alone), timed between two bare measurements whose mean is "bare", so that a drift of the
machine's speed hits both sides alike. Times are this process's CPU time (steadier than
wall time on a machine shared with other work; the run is one process).

ratio (run) = run / bare for this short run. ratio (protocol) projects the preset's
protocol (`updates` updates, an evaluation every `eval_every`) from the same measurements:
the run's loop per update over the bare update, with the evaluations of the protocol.
Target (issue 33): at most 1.5x.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import torch

from benchmarks.common import bare_updates, training_run
from revo_lite import experiments


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="gamma95_avg_n3_roll")
    parser.add_argument("--method", default="revo+a")
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 5])
    parser.add_argument("--updates", type=int, default=3000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)  # as train() does, for the bare updates too
    full = experiments.ExperimentConfig.preset_named(args.preset)
    cfg = replace(full, updates=args.updates, eval_every=args.updates)
    n_evals = full.updates // full.eval_every + 1
    print(f"{args.preset}, {args.method}, {args.updates} updates, 1 torch thread, evaluations "
          f"at 0 and {args.updates} on {cfg.eval_paths} paths; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")  # fmt: skip
    print(
        "| K | bare [s CPU] | run [s CPU] | in updates | in env steps | in evaluations | "
        "rest | ratio (run) | ratio (protocol) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    clock = time.process_time
    for k in args.ks:
        seeds = tuple(range(k))
        before = bare_updates(cfg, args.method, args.updates, clock, seeds)
        r = training_run(cfg, args.method, seeds, clock)
        bare = 0.5 * (before + bare_updates(cfg, args.method, args.updates, clock, seeds))
        loop_per_update = (r["total"] - r["eval"]) / args.updates
        per_eval = r["eval"] / r["n_eval"]  # (n_eval counts the K seeds' evaluations)
        protocol = (loop_per_update * full.updates + n_evals * k * per_eval) / (
            bare / args.updates * full.updates
        )
        rest = r["total"] - r["update"] - r["env"] - r["eval"]
        print(f"| {k} | {bare:.1f} | {r['total']:.1f} | {r['update']:.1f} | {r['env']:.1f} | "
              f"{r['eval']:.1f} | {rest:.1f} | {r['total'] / bare:.2f}x | {protocol:.2f}x |",
              flush=True)  # fmt: skip
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
