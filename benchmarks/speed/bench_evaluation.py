"""One checkpoint evaluation of a K-seed run, this tree against another commit's, side by side.

    python -m benchmarks.speed.bench_evaluation [--against REF] [--seeds 5] [--paths 300]
        [--rounds 5]

What a training run does at every checkpoint (`protocol.evaluate_seeds`): the K seeds'
deterministic REVO+A policies (`quick`'s learner, untrained) driven on `--paths` paths of
the protocol's evaluation set at once, K x P vehicles in one batch-first simulator. Each
measurement is a fresh process (one torch thread) that imports revo_lite from the tree it
measures, evaluates once untimed (imports, allocation) and then times one evaluation in
CPU seconds. With `--against REF` (a commit, e.g. HEAD~1) it checks REF out into a
temporary git worktree and alternates the two trees `--rounds` times, so that a drift of
the machine's speed hits both alike; it also checks that both evaluations gave the same
numbers. Medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def measure(seeds: int, n_paths: int) -> None:
    """(In the measured tree's process.) Print the CPU seconds of one evaluation and a
    digest of its results, as JSON."""
    import hashlib
    import time

    import numpy as np
    import torch

    from benchmarks.common import evaluation_paths
    from revo_lite import experiments
    from revo_lite.ddpg import make_agent
    from revo_lite.experiments import protocol

    torch.set_num_threads(1)
    cfg = experiments.ExperimentConfig.preset_named("quick")
    paths = evaluation_paths(n_paths, cfg.eval_seed, cfg.env)
    high = np.ones(1, np.float32)
    agent = make_agent(cfg.ddpg, seed=tuple(range(seeds)), obs_dim=53, action_low=-high,
                       action_high=high)  # fmt: skip
    protocol.evaluate_seeds(agent, "revo+a", paths, cfg.env)  # untimed: warm-up
    t0 = time.process_time()
    results = protocol.evaluate_seeds(agent, "revo+a", paths, cfg.env)
    seconds = time.process_time() - t0
    digest = hashlib.sha256()
    for result in results:
        for key in sorted(result):
            digest.update(np.asarray(result[key]).astype(str).tobytes())
    import revo_lite

    print(
        json.dumps(
            {"seconds": seconds, "digest": digest.hexdigest(), "revo_lite": revo_lite.__file__}
        )
    )


def run_in(tree: Path, seeds: int, n_paths: int) -> dict:
    """One measurement in a fresh process that imports revo_lite from `tree`."""
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, __file__, "--measure", "--seeds", str(seeds), "--paths", str(n_paths)]
    out = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", help="a commit to compare with (checked out in a worktree)")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--paths", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        measure(args.seeds, args.paths)
        return
    print(f"one evaluation of {args.seeds} seeds x {args.paths} paths (REVO+A, untrained), "
          f"CPU s, median of {args.rounds}; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")  # fmt: skip
    trees = {"this tree": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        if args.against:
            other = Path(tmp) / "against"
            subprocess.run(["git", "worktree", "add", "--detach", str(other), args.against],
                           cwd=ROOT, check=True, capture_output=True)  # fmt: skip
            trees[args.against] = other
        try:
            runs: dict[str, list[dict]] = {name: [] for name in trees}
            for _ in range(args.rounds):
                for name, tree in trees.items():
                    runs[name].append(run_in(tree, args.seeds, args.paths))
        finally:
            if args.against:
                subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT,
                               check=False, capture_output=True)  # fmt: skip
    median = {name: statistics.median(r["seconds"] for r in rs) for name, rs in runs.items()}
    for name, seconds in median.items():
        print(f"{name:>12s}: {seconds:.2f} s  (revo_lite from {runs[name][0]['revo_lite']})")
    if args.against:
        same = {r["digest"] for rs in runs.values() for r in rs}
        print(f"{args.against} / this tree: {median[args.against] / median['this tree']:.2f}x; "
              f"the same results: {len(same) == 1}")  # fmt: skip


if __name__ == "__main__":
    main()
