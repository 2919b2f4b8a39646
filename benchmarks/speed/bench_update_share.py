"""How much of a training run is update math, for several n_envs.

    python -m benchmarks.speed.bench_update_share [--preset quick] [--updates 10000]
                                            [--n-envs 1 4 8 16] [--methods revo+a]

For each n_envs and method: one `experiments.train_run` of the preset, shortened to
`--updates` updates with the preset's own checkpoint interval and evaluation paths (the
quick preset: an evaluation of 300 paths every 2,500 updates), in this process, with
`DDPG.update` and the checkpoint evaluations timed inside it
(`benchmarks.common.training_run`). Prints the run's wall time
and the share of it spent in the updates (the network math plus minibatch sampling),
with and without the evaluations. The target: with the best n_envs, a quick-preset
training run spends >= 80 % of its time in the update math. (The quick preset's 3-step
returns need one trajectory at a time in the buffer, so for it only n_envs = 1 runs;
`--preset smoke` shows what n_envs does without them.)
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import torch

from benchmarks.common import training_run
from revo_lite import experiments


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="quick", choices=experiments.ExperimentConfig.PRESETS)
    ap.add_argument("--updates", type=int, default=10_000)
    ap.add_argument("--n-envs", type=int, nargs="+", default=[1, 4, 8, 16])
    ap.add_argument("--methods", nargs="+", default=["revo+a"], choices=experiments.LEARNERS)
    args = ap.parse_args()
    torch.set_num_threads(1)
    base = experiments.ExperimentConfig.preset_named(args.preset)
    every = min(base.eval_every, args.updates)
    print(f"preset {args.preset}, {args.updates} updates, an evaluation of {base.eval_paths} "
          f"paths every {every} (and at 0), 1 torch thread")  # fmt: skip
    print("| method | n_envs | wall s | updates s | evaluations s | rest s "
          "| updates / wall | updates / (wall - evaluations) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for method in args.methods:
        for n in args.n_envs:
            cfg = replace(base, updates=args.updates, eval_every=every, n_envs=n)
            try:
                r = training_run(cfg, method)
            except ValueError as err:  # e.g. n-step returns (quick) need n_envs = 1
                print(f"| {method} | {n} | not possible: {err} | | | | | |", flush=True)
                continue
            rest = r["total"] - r["update"] - r["eval"]
            print(f"| {method} | {n} | {r['total']:.1f} | {r['update']:.1f} | {r['eval']:.1f} "
                  f"| {rest:.1f} | {r['update'] / r['total']:.0%} "
                  f"| {r['update'] / (r['total'] - r['eval']):.0%} |", flush=True)  # fmt: skip
    print("target: updates / wall >= 80 % with the best n_envs, quick preset")


if __name__ == "__main__":
    main()
