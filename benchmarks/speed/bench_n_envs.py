"""Training on several vehicles at once (ExperimentConfig.n_envs) against one, smoke preset.

    python -m benchmarks.speed.bench_n_envs [OUT] [--n-envs 1 8] [--jobs 2]

Runs `reproduce` with the smoke preset (the quick preset's 3-step
returns need n_envs = 1) once per n_envs value, one after the other, into
OUT/n_envs_<N>, and prints each run's wall time and its best checkpoints on the smoke
preset's new episodes (speed vs VOD, failures). `updates_per_step` counts per stored
transition for every N, so N = 8 sees 8x the vehicles per step of the batch
and the same number of transitions per update as N = 1; what changes is how old the
policy is that collected them (policy lag) and how many paths one batch mixes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from revo_lite import experiments
from revo_lite.core import read_json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", type=Path, nargs="?", help="default: a temporary folder")
    ap.add_argument("--n-envs", type=int, nargs="+", default=[1, 8])
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    if args.out is None:  # (as `make bench` runs it: nothing kept)
        with tempfile.TemporaryDirectory() as folder:
            run(Path(folder), args.n_envs, args.jobs)
    else:
        run(args.out, args.n_envs, args.jobs)


def run(parent: Path, n_envs: list[int], jobs: int) -> None:
    for n in n_envs:
        cfg = replace(experiments.ExperimentConfig.smoke(), n_envs=n)
        start = time.perf_counter()
        out = experiments.reproduce(parent / f"n_envs_{n}", cfg, jobs=jobs, progress=False)
        wall = time.perf_counter() - start
        final = read_json(out / "final.json")
        vod = final["vod"]["avg_speed"]
        picks = "; ".join(
            f"{m} {final[m]['avg_speed'] / vod:.3f}x at {final[m]['failure_rate']:.1%}"
            for m in ("revo+a", "revo+f", "revo")
            if m in final
        )
        print(
            f"n_envs {n}: wall {wall:.0f} s; VOD {final['vod']['failure_rate']:.1%} failures; "
            f"{picks} ({final['episodes']} new episodes)",
            flush=True,
        )


if __name__ == "__main__":
    main()
