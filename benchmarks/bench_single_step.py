"""One single-vehicle env step against two paper-preset updates, before and after a change.

    python benchmarks/bench_single_step.py [--before 65ee04f] [--rounds 3] [--out FILE]

The code at git revision `--before` (default 65ee04f, the last commit before the scalar
single-vehicle step of `revo_lite.sim.single`; exported with `git archive` into a
temporary directory) and the working tree are timed alternately, each in a fresh child process of
this script (`--child`), `--rounds` times; the table gives medians. Each child measures,
with one torch thread:

* one env step of ``make_env(method)`` for REVO, REVO+A and REVO+F (uniform random
  actions; the resets every <= 100 steps, with their random paths, included, as in training);
* two ``DDPG.update_from_batch`` calls of the paper preset on a fixed random minibatch (what
  follows every env step in a paper-preset training run);
* the simulator alone at N = 1 and N = 100 (vehicle-steps/s, `bench_simulator.py`'s loop),
  to show that the batch path did not change.

Times are CPU seconds of the child (`time.process_time`), not wall time: on the shared
2-core machine a deprioritised process waits for the CPU most of the time, and waiting is
not what is measured here. For a single-threaded process on an idle machine the two agree.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("revo", "revo+a", "revo+f")
ENV_STEPS, UPDATES = 300, 100


def child() -> dict[str, float]:
    """The measurements of one child process (imports the revo_lite on its path)."""
    import numpy as np
    import torch
    from bench_training_overhead import bare_updates  # (this directory is on sys.path)

    from revo_lite import experiments
    from revo_lite.env.methods import make_env
    from revo_lite.sim import random_path  # (where old and new code both have it)
    from revo_lite.sim.drive import DrivingSim

    torch.set_num_threads(1)
    torch.set_flush_denormal(True)  # as train() does
    clock = time.process_time
    out = {}
    for method in METHODS:
        env = make_env(method)
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        t0 = clock()
        for _ in range(ENV_STEPS):
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            if terminated or truncated:
                env.reset()
        out[f"env_step_ms {method}"] = (clock() - t0) / ENV_STEPS * 1e3
    # (bench_training_overhead's bare updates: the paper preset on a fixed random minibatch)
    cfg = experiments.ExperimentConfig.paper()
    out["two_updates_ms"] = 2 * bare_updates(cfg, "revo+a", UPDATES, clock) / UPDATES * 1e3
    for n_vehicles, steps in ((1, 100), (100, 30)):
        rng = np.random.default_rng(0)
        sim = DrivingSim([random_path(rng) for _ in range(n_vehicles)])
        sim.reset(speed=8.0)
        t0 = clock()
        for k in range(steps):
            sim.step(np.full(n_vehicles, 0.3 * np.sin(0.2 * k)))
        rate = steps * sim.substeps * n_vehicles / (clock() - t0)
        out[f"vehicle_steps_per_s N={n_vehicles}"] = rate
    return out


def export(revision: str, into: Path) -> None:
    """`git archive` of revo_lite/ at `revision`, unpacked into `into`."""
    tar = subprocess.run(
        ["git", "archive", revision, "revo_lite"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=BytesIO(tar)) as archive:
        archive.extractall(into, filter="data")


def run_child(code_root: Path) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(code_root), OMP_NUM_THREADS="1", TQDM_DISABLE="1")
    done = subprocess.run(
        [sys.executable, __file__, "--child"], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="65ee04f", help="git revision to compare against")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, help="also write the table to this file")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child()))
        return
    runs: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        export(args.before, Path(tmp))
        for _ in range(args.rounds):  # alternately, so that drifts of the machine hit both
            runs["before"].append(run_child(Path(tmp)))
            runs["after"].append(run_child(ROOT))
    med = {k: {key: statistics.median(r[key] for r in v) for key in v[0]} for k, v in runs.items()}
    lines = [
        f"before = {args.before}, after = working tree; medians of {args.rounds} alternating "
        "child runs; CPU time",
        f"{'figure':34s} {'before':>10s} {'after':>10s} {'after/before':>12s}",
    ]
    for key in med["before"]:
        b, a = med["before"][key], med["after"][key]
        lines.append(f"{key:34s} {b:10.3f} {a:10.3f} {a / b:12.3f}")
    for method in METHODS:
        key = f"env_step_ms {method}"
        # The ratio within each child run (same process, same minute), then its median.
        b, a = (statistics.median(r[key] / r["two_updates_ms"] for r in runs[k]) for k in runs)
        lines.append(f"{'env step / two updates ' + method:34s} {b:10.3f} {a:10.3f} {a / b:12.3f}")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
