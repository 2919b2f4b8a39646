"""Candidates for the `quick` preset (issue 12: REVO+A >= 1.02x VOD at <= 1 % failures on
its own 200 new episodes, in <= 10 min on a 2-core machine).

A candidate is the quick preset (2 seeds, 3 methods, 200 final episodes, the short Fig. 7
and Fig. 8 experiments) with a stronger learner and a longer budget. This script times a
whole `reproduce` with it, as `revo-lite reproduce --preset quick` would run, and prints
the summary:

    python benchmarks/quick_candidates.py n3_roll_20k runs/quick_candidates

Logs of the runs so far: benchmarks/ablation_results/quick_candidates/.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from revo_lite import experiments
from revo_lite.experiments import ExperimentConfig


def _candidate(learner: ExperimentConfig, updates: int, every: int, paths: int):
    return replace(
        ExperimentConfig.smoke(),  # (the quick preset when the candidates were defined)
        preset="quick_candidate",
        ddpg=learner.ddpg,
        env=learner.env,
        updates=updates,
        eval_every=every,
        eval_paths=paths,
    )


CANDIDATES = {
    # the full runs' learner (n-step returns, averaged actor, discount 0.95) and the roll
    # state; selection on 100 paths instead of 30 (30 paths pass a 3 % policy ~40 % of the time)
    "n3_roll_20k": lambda: _candidate(ExperimentConfig.gamma95_avg_n3_roll(), 20_000, 2_500, 100),
    "n3_roll_30k": lambda: _candidate(ExperimentConfig.gamma95_avg_n3_roll(), 30_000, 2_500, 100),
    # selection on 300 paths: the smallest of 100/200/300/400 on which VOD itself passes the
    # <= 1 % rule (it rolls on 2/3/3/3 of them), so a pick need not be safer than VOD
    "n3_roll_25k_sel300": lambda: _candidate(
        ExperimentConfig.gamma95_avg_n3_roll(), 25_000, 2_500, 300
    ),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("candidate", choices=sorted(CANDIDATES))
    ap.add_argument("out", help="parent folder; the run goes to OUT/CANDIDATE")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    cfg = CANDIDATES[args.candidate]()
    start = time.perf_counter()
    out = experiments.reproduce(f"{args.out}/{args.candidate}", cfg, jobs=args.jobs, progress=False)
    print(f"wall {time.perf_counter() - start:.0f} s")
    print((out / "summary.md").read_text())


if __name__ == "__main__":
    main()
