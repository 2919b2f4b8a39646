"""The final check of docs/results.md: checkpoints on a fresh path set.

    python -m benchmarks.studies.final_check 1000 RUN_DIR:UPDATES [RUN_DIR:UPDATES ...]
    FINAL_SEED=555000 python -m benchmarks.studies.final_check 1000 RUN_DIR:UPDATES ...

Each set (FINAL_SEED, default 777,000) is fixed before the results it checks are looked
at, and no training or checkpoint selection uses it; the outputs kept next to this script
(final_check_<run>.txt) name their set. RUN_DIR is a
training run directory as written by benchmarks/studies/ablation_learners.py (config.json,
policies/) or by `revo-lite reproduce` (OUT/runs/<method>_seed<s>); its name
``<method>_seed<s>`` gives the method. Prints speed over successful episodes relative to
VOD's on the same paths, failure rates, and Welch's t-test of the two speed samples.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from scipy.stats import ttest_ind

from revo_lite import experiments
from revo_lite.env.closed_loop import evaluate, evaluation_paths
from revo_lite.experiments.rundir import training_run_config

FINAL_SEED = int(os.environ.get("FINAL_SEED", 777_000))


def main() -> None:
    n = int(sys.argv[1])
    print(f"# {n} paths, seed {FINAL_SEED}", flush=True)
    for spec in sys.argv[2:]:
        run, updates = spec.rsplit(":", 1)
        run, updates = Path(run), int(updates)
        cfg = experiments.ExperimentConfig.from_dict(training_run_config(run))
        method = run.name.split("_seed")[0]
        paths = evaluation_paths(n, FINAL_SEED, cfg.env)
        vod = evaluate(None, "vod", paths, cfg.baseline_env())  # the paper VOD, always
        agent = experiments.load_policy(run, method, updates, cfg)
        res = evaluate(experiments.policy_fn(agent), method, paths, cfg.env)
        ours, theirs = res["avg_speed"][res["success"]], vod["avg_speed"][vod["success"]]
        t = ttest_ind(ours, theirs, equal_var=False)
        print(
            f"{run} @ {updates}: {ours.mean() / theirs.mean():.3f}x VOD, failures "
            f"{1 - res['success'].mean():.1%} (VOD {1 - vod['success'].mean():.1%}), "
            f"Welch t {t.statistic:.2f}, p {t.pvalue:.1e}",
            flush=True,
        )


if __name__ == "__main__":
    main()
