"""The final check of docs/results.md: checkpoints on a fresh path set.

    python -m benchmarks.studies.final_check 1000 RUN_DIR:UPDATES [RUN_DIR:UPDATES ...]
    FINAL_SEED=555000 python -m benchmarks.studies.final_check 1000 RUN_DIR:UPDATES ...
    python -m benchmarks.studies.final_check 1000 pretrained:revo+a pretrained:revo+a:identified

Each set (FINAL_SEED, default 777,000) is fixed before the results it checks are looked
at, and no training or checkpoint selection uses it; the outputs kept next to this script
(final_check_<run>.txt) name their set. RUN_DIR is a
training run directory as written by benchmarks/studies/ablation_learners.py (config.json,
policies/) or by `revo-lite reproduce` (OUT/runs/<method>_seed<s>); its name
``<method>_seed<s>`` gives the method. ``pretrained:METHOD[:PRIOR[:OBSERVATION]]`` checks a
shipped policy instead (`revo_lite.pretrained(METHOD, PRIOR, OBSERVATION)`), so that a new
pick and the policy it would replace are driven on the same set. Prints speed over
successful episodes relative to the paper VOD's on the same paths, failure rates, and
Welch's t-test of the two speed samples.
"""

from __future__ import annotations

import os
import sys
from dataclasses import replace
from pathlib import Path

from scipy.stats import ttest_ind

from revo_lite import experiments
from revo_lite.env.closed_loop import evaluate, evaluation_paths
from revo_lite.experiments.rundir import training_run_config
from revo_lite.experiments.shipped import pretrained
from revo_lite.vod import VODConfig

FINAL_SEED = int(os.environ.get("FINAL_SEED", 777_000))


def load(spec: str):
    """(method, policy, its env config, the paper VOD's env config) of RUN_DIR:UPDATES or
    pretrained:METHOD[:PRIOR[:OBSERVATION]]."""
    if spec.startswith("pretrained:"):
        method, *rest = spec.split(":")[1:]
        policy = pretrained(method, *rest)
        return method, policy, policy.env_config, replace(policy.env_config, vod=VODConfig())
    run, updates = spec.rsplit(":", 1)
    run, updates = Path(run), int(updates)
    cfg = experiments.ExperimentConfig.from_dict(training_run_config(run))
    method = run.name.split("_seed")[0]
    agent = experiments.load_policy(run, method, updates, cfg)
    return method, experiments.policy_fn(agent), cfg.env, cfg.baseline_env()


def main() -> None:
    n = int(sys.argv[1])
    print(f"# {n} paths, seed {FINAL_SEED}", flush=True)
    for spec in sys.argv[2:]:
        method, policy, env, baseline_env = load(spec)
        paths = evaluation_paths(n, FINAL_SEED, env)
        vod = evaluate(None, "vod", paths, baseline_env)  # the paper VOD, always
        res = evaluate(policy, method, paths, env)
        ours, theirs = res["avg_speed"][res["success"]], vod["avg_speed"][vod["success"]]
        t = ttest_ind(ours, theirs, equal_var=False)
        print(
            f"{spec}: {ours.mean() / theirs.mean():.3f}x VOD, failures "
            f"{1 - res['success'].mean():.1%} (VOD {1 - vod['success'].mean():.1%}), "
            f"Welch t {t.statistic:.2f}, p {t.pvalue:.1e}",
            flush=True,
        )


if __name__ == "__main__":
    main()
