"""Re-apply the best-checkpoint rule to finished ablation runs (after the rule's 1 % fix).

    python benchmarks/reselect_ablation.py RUNS_DIR

For every ``<arm>/<method>_seed<s>/`` with ablation.json and its policies, picks the
best checkpoint again with `experiments.best_checkpoint` and, where the pick changed,
re-evaluates it on the held-out paths of benchmarks/ablation_learners.py and rewrites
ablation.json (the old pick is kept under "previous_pick").
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from revo_lite import experiments
from revo_lite.env.closed_loop import evaluate, evaluation_paths

sys.path.insert(0, str(Path(__file__).parent))
from ablation_learners import HELD_OUT_PATHS, HELD_OUT_SEED  # noqa: E402


def main() -> None:
    for f in sorted(Path(sys.argv[1]).glob("*/*/ablation.json")):
        run = f.parent
        r = json.loads(f.read_text())
        rows = experiments.read_metrics(run / "metrics.csv")
        _, updates = experiments.best_checkpoint({r["seed"]: rows})
        if updates == r["best_updates"]:
            continue
        cfg = experiments.ExperimentConfig.from_dict(json.loads((run / "config.json").read_text()))
        held = evaluation_paths(HELD_OUT_PATHS, HELD_OUT_SEED, cfg.env)
        vod = evaluate(None, "vod", held, cfg.env)
        agent = experiments.load_policy(run, r["method"], updates, cfg)
        res = evaluate(experiments.policy_fn(agent), r["method"], held, cfg.env)
        vod_speed = float(np.mean(vod["avg_speed"][vod["success"]]))
        r["previous_pick"] = {"best_updates": r["best_updates"], "held_out": r["held_out"]}
        r["best_updates"] = updates
        r["best_on_selection"] = next(x for x in rows if x["updates"] == updates)
        r["held_out"] = experiments.summarise(res, vod_speed)
        experiments.write_json(f, r)
        old, new = r["previous_pick"]["held_out"], r["held_out"]
        print(
            f"{run}: {r['previous_pick']['best_updates']} -> {updates} updates; held-out "
            f"{old['norm_speed']:.3f} ({old['failure_rate']:.1%}) -> "
            f"{new['norm_speed']:.3f} ({new['failure_rate']:.1%})",
            flush=True,
        )


if __name__ == "__main__":
    main()
