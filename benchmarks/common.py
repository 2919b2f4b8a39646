"""What the benchmark scripts share: the machine a result depends on, and update timing.

    python -m benchmarks.common        # date, commit, CPU, cores and library versions

`make bench` prints this header above the output of every script in benchmarks/speed/.
The timing helpers (`bare_updates`, `training_run`) are imported by the speed scripts as
``from benchmarks.common import ...``; run them from the repository root with
``python -m benchmarks.speed.NAME``.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import tempfile
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from revo_lite import experiments
from revo_lite.ddpg import DDPG, make_agent
from revo_lite.ddpg.replay import Batch, stack_batches
from revo_lite.ddpg.training import flush_denormals
from revo_lite.env.closed_loop import evaluation_paths
from revo_lite.env.environment import VelocityControlEnv
from revo_lite.env.methods import make_env
from revo_lite.experiments import protocol  # where train_run looks up evaluate

PACKAGES = ("numpy", "torch", "pymunk", "gymnasium", "toppra", "stable-baselines3")


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


class Timed:
    """Wrap a function and accumulate the time spent in it. `Timed(f).function` is a
    plain function, so it also works as a method when set on a class."""

    def __init__(self, fn, clock=time.perf_counter):
        self.fn, self.seconds, self.calls = fn, 0.0, 0

        def function(*args, **kwargs):
            t0 = clock()
            out = fn(*args, **kwargs)
            self.seconds += clock() - t0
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
    cfg: experiments.ExperimentConfig,
    method: str,
    updates: int,
    clock=time.perf_counter,
    seeds: tuple[int, ...] = (0,),
) -> float:
    """Seconds (of `clock`) for `updates` updates on a fixed random minibatch (of each seed,
    for an agent of several `seeds`: one update for all of them)."""
    env = make_env(method, cfg.env)
    agent = make_agent(cfg.ddpg, env, seed=seeds if len(seeds) > 1 else seeds[0])
    obs_dim = env.observation_space.shape[0]
    batch = stack_batches([random_batch(cfg.ddpg.batch_size, obs_dim, k) for k in seeds])
    # As inside `train` (ddpg.training.flush_denormals): without it the fixed minibatch's
    # weights decay into denormals and the "bare" math runs 3-5x slower than in a run.
    with flush_denormals():
        t0 = clock()
        for _ in range(updates):
            agent.update(batch)
        return clock() - t0


def training_run(
    cfg: experiments.ExperimentConfig, method: str, seeds: tuple[int, ...] = (0,), clock=None
) -> dict[str, float]:
    """Seconds of one `train_run` (of `train_runs`, for several `seeds` trained together):
    total, and in evaluations, DDPG.update and env steps (of `clock`, default wall time)."""
    clock = clock or time.perf_counter
    paths = evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
    vod = experiments.summarise(protocol.evaluate(None, "vod", paths, cfg.env))
    # Timed wrappers where train_run looks them up (restored afterwards).
    timed = {
        "eval": (protocol, "evaluate", Timed(protocol.evaluate, clock)),
        "update": (DDPG, "update", Timed(DDPG.update, clock)),
        "env": (VelocityControlEnv, "step", Timed(VelocityControlEnv.step, clock)),
    }
    for owner, name, wrapper in timed.values():
        setattr(owner, name, wrapper.function)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            folders = [Path(tmp) / f"run{seed}" for seed in seeds]
            t0 = clock()
            experiments.train_runs(folders, method, list(seeds), cfg, vod["avg_speed"], paths)
            total = clock() - t0
    finally:
        for owner, name, wrapper in timed.values():
            setattr(owner, name, wrapper.fn)
    out = {k: w.seconds for k, (_, _, w) in timed.items()}
    # The evaluations step their own batched simulator, not VelocityControlEnv.step. VOD's
    # plan for the state a step returns runs inside that step (its tau_VOD), so it is in
    # "env"; the wrappers that use it (REVO+A's sum, REVO+F's feature) and the resets (with
    # their own plan) are in "rest".
    return {"total": total, "n_eval": timed["eval"][2].calls, **out}


def main() -> None:
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "."],
            capture_output=True,
            text=True,
        )
        commit += " (uncommitted changes)" if dirty.stdout.strip() else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    now = datetime.datetime.now(datetime.timezone.utc)
    print(f"date             : {now:%Y-%m-%d %H:%M} UTC")
    print(f"commit           : {commit}")
    print(f"machine          : {cpu_model()}, {os.cpu_count()} cores, {platform.system()}")
    print(f"python           : {platform.python_version()}")
    for name in PACKAGES:
        try:
            print(f"{name:17s}: {version(name)}")
        except PackageNotFoundError:
            print(f"{name:17s}: not installed")


if __name__ == "__main__":
    main()
