"""What the DDPG training loop costs on top of the update math, on the vehicle env.

    python benchmarks/bench_training_overhead.py [--updates 5000] [--methods revo revo+a revo+f]

For each method, with the paper preset (`ExperimentConfig.paper()`: DDPG 400/300,
batch 64, two updates per env step, a checkpoint evaluation on 100 paths every
5000 updates):

* bare: `--updates` calls of `DDPG.update_from_batch` on one fixed minibatch of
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
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from revo_lite import experiments
from revo_lite.ddpg import DDPG
from revo_lite.ddpg.parts import Batch
from revo_lite.ddpg.training import flush_denormals
from revo_lite.env.closed_loop import evaluation_paths
from revo_lite.env.environment import VelocityControlEnv
from revo_lite.env.methods import make_env
from revo_lite.experiments import protocol  # where train_run looks up evaluate

PAPER_UPDATES, PAPER_EVALS = 90_000, 19


class Timed:
    """Wrap a function and accumulate the time spent in it. `Timed(f).function` is a
    plain function, so it also works as a method when set on a class."""

    def __init__(self, fn):
        self.fn, self.seconds, self.calls = fn, 0.0, 0

        def function(*args, **kwargs):
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            self.seconds += time.perf_counter() - t0
            self.calls += 1
            return out

        self.function = function


def random_batch(n: int, obs_dim: int, seed: int = 0) -> Batch:
    """A fixed minibatch of n random transitions (one action), for timing the update math."""
    rng = np.random.default_rng(seed)
    f32 = np.float32
    return Batch(
        rng.uniform(-1, 1, (n, obs_dim)).astype(f32),
        rng.uniform(-1, 1, (n, 1)).astype(f32),
        rng.normal(size=n).astype(f32),
        rng.uniform(-1, 1, (n, obs_dim)).astype(f32),
        np.zeros(n, f32),
    )


def bare_updates(
    cfg: experiments.ExperimentConfig, method: str, updates: int, clock=time.perf_counter
) -> float:
    """Seconds (of `clock`) for `updates` updates on a fixed random minibatch."""
    env = make_env(method, cfg.env)
    agent = DDPG.from_env(env, cfg.ddpg, seed=0)
    batch = random_batch(cfg.ddpg.batch_size, env.observation_space.shape[0])
    # As inside `train` (ddpg.training.flush_denormals): without it the fixed minibatch's
    # weights decay into denormals and the "bare" math runs 3-5x slower than in a run.
    with flush_denormals():
        t0 = clock()
        for _ in range(updates):
            agent.update_from_batch(batch)
        return clock() - t0


def training_run(cfg: experiments.ExperimentConfig, method: str) -> dict[str, float]:
    """Seconds of one `train_run`: total, and in evaluations, DDPG.update and env steps."""
    paths = evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
    vod = experiments.summarise(protocol.evaluate(None, "vod", paths, cfg.env))
    # Timed wrappers where train_run looks them up (restored afterwards).
    timed = {
        "eval": (protocol, "evaluate", Timed(protocol.evaluate)),
        "update": (DDPG, "update", Timed(DDPG.update)),
        "env": (VelocityControlEnv, "step", Timed(VelocityControlEnv.step)),
    }
    for owner, name, wrapper in timed.values():
        setattr(owner, name, wrapper.function)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            experiments.train_run(Path(tmp) / "run", method, 0, cfg, vod["avg_speed"], paths)
            total = time.perf_counter() - t0
    finally:
        for owner, name, wrapper in timed.values():
            setattr(owner, name, wrapper.fn)
    out = {k: w.seconds for k, (_, _, w) in timed.items()}
    # The evaluations step their own batched simulator, not VelocityControlEnv.step; VOD's
    # action (REVO+A) or feature (REVO+F) comes from wrappers around it, so it is in "rest".
    return {"total": total, "n_eval": timed["eval"][2].calls, **out}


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
