"""Redraw docs/figures/ from the data the repository keeps, with today's figure code.

    python docs/figures/regenerate.py            # from the repository root

* The four shipped full runs (`revo_lite/shipped/results/<preset>/`): each is copied to a
  temporary folder and `revo-lite report` (`experiments.write_report`) draws its Fig. 5-8
  there. Fig. 4 needs the run's example.json, which the shipped results leave out: it is
  recomputed as `reproduce` does (`experiments.further.example_profiles`: the first
  evaluation path, the run's REVO+A pick) where that pick ships as a policy
  (`gamma95_avg_n3_roll`, `identified_prior`).
* `gamma95`, run by the ablation harness: its Fig. 5 and 6 from every checkpoint in
  `benchmarks/studies/ablation_results/gamma95_90k.csv`, with VOD's failure rate on the same
  100 selection paths recomputed.

The `smoke`, `quick` and `paper` folders, and `gamma95_avg`'s Fig. 4, come from runs whose
data the repository does not keep: they are left as they are.
"""

from __future__ import annotations

import csv
import shutil
import sys
from collections import defaultdict
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ROOT / "docs" / "figures"


def redraw_shipped_run(preset: str) -> list[str]:
    """Fig. 4-8 of the shipped run `preset` into docs/figures/<preset>/; the names drawn."""
    from revo_lite import evaluation_paths
    from revo_lite.core import write_json
    from revo_lite.experiments import load_config, shipped_results, write_report
    from revo_lite.experiments.further import example_profile_data
    from revo_lite.experiments.shipped import FILES, load_shipped

    with TemporaryDirectory(prefix=f"figures_{preset}_") as tmp:
        run = Path(tmp) / preset
        shutil.copytree(shipped_results(preset), run)
        cfg = load_config(run)
        pick = read_pick(run, "revo+a")
        shipped = [f for f in FILES.values() if f.startswith(f"revo_a_{preset}_seed")]
        if f"revo_a_{preset}_seed{pick[0]}_{pick[1]}.pt" in shipped:  # the pick ships
            policy = load_shipped(f"revo_a_{preset}_seed{pick[0]}_{pick[1]}.pt")
            path = evaluation_paths(1, cfg.eval_seed, cfg.env)[0]
            write_json(run / "example.json",
                       example_profile_data(path, cfg.env, policy, cfg.baseline_env()))  # fmt: skip
        write_report(run)
        drawn = sorted(p.name for p in (run / "figures").glob("*.png"))
        (FIGURES / preset).mkdir(exist_ok=True)
        for name in drawn:
            shutil.copyfile(run / "figures" / name, FIGURES / preset / name)
    return drawn


def read_pick(run: Path, method: str) -> tuple[int, int]:
    """(seed, updates) of `method`'s best checkpoint in the run's final.json."""
    from revo_lite.core import read_json

    row = read_json(run / "final.json")[method]
    return row["seed"], row["updates"]


def redraw_gamma95() -> list[str]:
    """Fig. 5 and 6 of the `gamma95` preset, from the ablation harness's checkpoints."""
    from revo_lite import evaluate
    from revo_lite.experiments import ExperimentConfig, eval_paths
    from revo_lite.figures import plots

    rows = defaultdict(dict)  # (method, seed) -> {updates: (norm_speed, failure_rate)}
    csv_file = ROOT / "benchmarks" / "studies" / "ablation_results" / "gamma95_90k.csv"
    with open(csv_file, newline="") as f:
        for r in csv.DictReader(f):
            speed = float(r["norm_speed"]) if r["norm_speed"] else np.nan
            rows[r["method"], int(r["seed"])][int(r["updates"])] = (speed, float(r["failure_rate"]))
    speed, fails = {}, {}
    for method in ("revo", "revo+a", "revo+f"):
        seeds = sorted(s for m, s in rows if m == method)
        updates = np.array(sorted(rows[method, seeds[0]]))
        table = np.array([[rows[method, s][u] for u in updates] for s in seeds])  # (S, C, 2)
        speed[method], fails[method] = (updates, table[..., 0]), (updates, table[..., 1])
    cfg = ExperimentConfig.gamma95()
    vod = evaluate(None, "vod", eval_paths(cfg), cfg.baseline_env())
    fig5, fig6 = plots.training_figures(speed, fails, float(np.mean(~vod["success"])))
    fig5.axes[0].set_title("preset gamma95 on the 100 selection paths")
    fig6.axes[0].set_title("preset gamma95 on the 100 selection paths")
    plots.save(fig5, FIGURES / "gamma95" / "fig5_velocity.png")
    plots.save(fig6, FIGURES / "gamma95" / "fig6_failures.png")
    return ["fig5_velocity.png", "fig6_failures.png"]


def main() -> int:
    import torch

    torch.set_num_threads(1)
    for preset in ("gamma95_avg", "gamma95_avg_n3", "gamma95_avg_n3_roll", "identified_prior"):
        print(f"{preset}: {', '.join(redraw_shipped_run(preset))}", flush=True)
    print(f"gamma95: {', '.join(redraw_gamma95())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
