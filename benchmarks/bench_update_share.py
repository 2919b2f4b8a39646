"""How much of a training run is update math, for several n_envs (issue 15).

    python benchmarks/bench_update_share.py [--preset quick] [--updates 10000]
                                            [--n-envs 1 4 8 16] [--methods revo+a]

For each n_envs and method: one `experiments.train_run` of the preset, shortened to
`--updates` updates with the preset's own checkpoint interval and evaluation paths (the
quick preset: an evaluation of 300 paths every 2,500 updates), in this process, with
`DDPG.update` and the checkpoint evaluations timed inside it. Prints the run's wall time
and the share of it spent in the updates (the network math plus minibatch sampling),
with and without the evaluations. Issue 15's target: with the best n_envs, a quick-preset
training run spends >= 80 % of its time in the update math. (The quick preset's 3-step
returns need one trajectory at a time in the buffer, so for it only n_envs = 1 runs;
`--preset smoke` shows what n_envs does without them.)
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import torch
from bench_training_overhead import Timed  # (a sibling script: benchmarks/ is on sys.path)

from revo_lite import experiments
from revo_lite.ddpg import DDPG
from revo_lite.env.methods import evaluation_paths
from revo_lite.experiments import protocol  # where train_run looks up evaluate


def timed_run(cfg: experiments.ExperimentConfig, method: str) -> dict[str, float]:
    """Seconds of one train_run: total, in DDPG.update and in the checkpoint evaluations."""
    paths = evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
    vod = experiments.summarise(protocol.evaluate(None, "vod", paths, cfg.env))
    timers = {"update": (DDPG, "update"), "eval": (protocol, "evaluate")}
    wrapped = {k: Timed(getattr(owner, name)) for k, (owner, name) in timers.items()}
    for k, (owner, name) in timers.items():
        setattr(owner, name, wrapped[k].function)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            experiments.train_run(Path(tmp) / "run", method, 0, cfg, vod["avg_speed"], paths)
            total = time.perf_counter() - t0
    finally:
        for k, (owner, name) in timers.items():
            setattr(owner, name, wrapped[k].fn)
    return {"total": total, **{k: w.seconds for k, w in wrapped.items()}}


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
                r = timed_run(cfg, method)
            except ValueError as err:  # e.g. n-step returns (quick) need n_envs = 1
                print(f"| {method} | {n} | not possible: {err} | | | | | |", flush=True)
                continue
            rest = r["total"] - r["update"] - r["eval"]
            print(f"| {method} | {n} | {r['total']:.1f} | {r['update']:.1f} | {r['eval']:.1f} "
                  f"| {rest:.1f} | {r['update'] / r['total']:.0%} "
                  f"| {r['update'] / (r['total'] - r['eval']):.0%} |", flush=True)  # fmt: skip
    print("target (issue 15): updates / wall >= 80 % with the best n_envs, quick preset")


if __name__ == "__main__":
    main()
