"""The learning-curve criteria of docs/results.md's targets, over seeds, per checkpoint.

REVO+A's curve "never falls far below VOD": at every checkpoint the median over seeds
of its speed / VOD is >= 0.97 and its median failure rate <= 5 % (on the protocol's 100
evaluation paths). Give the metrics.csv files of one method, one per seed, or an ablation
arm's CSV (benchmarks/studies/ablation_learners.py) and the method:

    python -m benchmarks.studies.curve_criteria runs/NAME/runs/revo+a_seed*/metrics.csv
    python -m benchmarks.studies.curve_criteria benchmarks/studies/ablation_results/gamma95_avg.csv

A checkpoint where every path failed has no speed (NaN); it counts as below 0.97.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def read_runs(files: list[Path], method: str) -> list[list[dict]]:
    """The checkpoint rows of each run: one metrics.csv per run, or one arm CSV holding
    every seed's rows (column `seed`), of which those of `method`."""
    tables = [list(csv.DictReader(f.open(newline=""))) for f in files]
    if len(tables) == 1 and tables[0] and "seed" in tables[0][0]:
        by_seed: dict[str, list[dict]] = {}
        for r in tables[0]:
            if r["method"] == method:
                by_seed.setdefault(r["seed"], []).append(r)
        return list(by_seed.values())
    return tables


def curves(runs: list[list[dict]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(updates, speed (seeds, checkpoints), failure rate (seeds, checkpoints))."""
    n = min(len(r) for r in runs)  # unfinished runs: the checkpoints all seeds have
    updates = np.array([int(r["updates"]) for r in runs[0][:n]])
    speed = np.array([[float(r["norm_speed"]) for r in run[:n]] for run in runs])
    fail = np.array([[float(r["failure_rate"]) for r in run[:n]] for run in runs])
    return updates, speed, fail


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("metrics", type=Path, nargs="+", help="metrics.csv files, one per seed")
    ap.add_argument("--method", default="revo+a", help="the method, for an arm's CSV")
    ap.add_argument("--min-speed", type=float, default=0.97)
    ap.add_argument("--max-failure", type=float, default=0.05)
    args = ap.parse_args()
    runs = read_runs(args.metrics, args.method)
    updates, speed, fail = curves(runs)
    med_speed = np.median(np.nan_to_num(speed, nan=0.0), axis=0)
    med_fail = np.median(fail, axis=0)
    print(f"{len(runs)} seeds, {len(updates)} checkpoints")
    print("| updates | median speed / VOD | median failures | min-max failures |")
    print("|---|---|---|---|")
    for u, s, f, lo, hi in zip(updates, med_speed, med_fail, fail.min(0), fail.max(0), strict=True):
        flag = " **" if s < args.min_speed or f > args.max_failure + 1e-9 else ""
        print(f"| {u} | {s:.3f} | {f:.0%}{flag} | {lo:.0%}-{hi:.0%} |")
    slow = int(np.sum(med_speed < args.min_speed))
    risky = int(np.sum(med_fail > args.max_failure + 1e-9))
    print(
        f"median speed < {args.min_speed}: {slow} of {len(updates)} checkpoints; "
        f"median failures > {args.max_failure:.0%}: {risky} of {len(updates)}"
    )


if __name__ == "__main__":
    main()
