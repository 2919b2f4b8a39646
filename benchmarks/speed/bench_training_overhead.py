"""What the DDPG training loop costs on top of the update math, on the vehicle env.

    python -m benchmarks.speed.bench_training_overhead [--updates 5000]
        [--methods revo revo+a revo+f]

For each method, with the paper preset (`ExperimentConfig.paper()`: DDPG 400/300,
batch 64, two updates per env step, a checkpoint evaluation on 100 paths every
5000 updates):

* bare: `--updates` calls of `DDPG.update(batch)` on one fixed minibatch of
  random tensors - the network math alone (forward, backward, Adam, soft update);
* run:  `experiments.train_run` for `--updates` updates with its evaluations at 0
  and at `--updates` (env steps, VOD, replay buffer, exploration noise, metrics,
  checkpoints), timed in the same process between two bare measurements; bare is
  their mean, so that a drift of the machine's speed hits both sides alike.

ratio (run) = run / bare for this short run. ratio (protocol) projects the paper's
protocol from the same measurements: 90k updates of the run's training loop and
19 evaluations (0, 5k, ..., 90k), over 90k bare updates. Target <= 1.25.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import torch

from benchmarks.common import bare_updates, training_run
from revo_lite import experiments

PAPER_UPDATES, PAPER_EVALS = 90_000, 19


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=5000)
    parser.add_argument("--methods", nargs="+", default=list(experiments.LEARNERS))
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)  # as train() does, for the bare updates too
    cfg = replace(
        experiments.ExperimentConfig.paper(), updates=args.updates, eval_every=args.updates
    )
    print(f"paper preset, {args.updates} updates, 1 torch thread, evaluations at 0 and "
          f"{args.updates} on {cfg.eval_paths} paths")  # fmt: skip
    print(f"{'method':>7} {'bare s':>7} {'run s':>7} {'updates':>8} {'env.step':>8} "
          f"{'evals':>6} {'rest':>6} {'ratio (run)':>11} {'ratio (protocol)':>16}")  # fmt: skip
    for method in args.methods:
        before = bare_updates(cfg, method, args.updates)
        r = training_run(cfg, method)
        bare = 0.5 * (before + bare_updates(cfg, method, args.updates))
        loop_per_update = (r["total"] - r["eval"]) / args.updates
        protocol = (loop_per_update * PAPER_UPDATES + PAPER_EVALS * r["eval"] / r["n_eval"]) / (
            bare / args.updates * PAPER_UPDATES
        )
        rest = r["total"] - r["update"] - r["env"] - r["eval"]
        print(f"{method:>7} {bare:>7.1f} {r['total']:>7.1f} {r['update']:>8.1f} {r['env']:>8.1f} "
              f"{r['eval']:>6.1f} {rest:>6.1f} {r['total'] / bare:>11.2f} "
              f"{protocol:>16.2f}")  # fmt: skip
    print("(updates, env.step, evals, rest: seconds of the run spent there; rest = VOD prior,")
    print(" actor forward + noise, replay buffer, metrics and checkpoints)")


if __name__ == "__main__":
    main()
