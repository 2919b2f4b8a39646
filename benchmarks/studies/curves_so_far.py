"""The learning curves and the protocol's picks of a run that is still training.

    python -m benchmarks.studies.curves_so_far OUT [--within UPDATES] > curves.md

OUT is a run directory of `revo-lite reproduce` or one setting of `revo-lite sweep`
(OUT/settings/NAME). Unlike `revo-lite report`, this only reads: it takes no lock, so it
can look at a run while its workers write to it (a metrics.csv line is appended whole, so
a half-written file is one checkpoint short, not damaged). It prints the curves of
`revo-lite report` (mean +- std over seeds at every checkpoint) and, per method, the
protocol's pick so far (`checkpoints.best_checkpoint` under the preset's selection rule),
the same pick among checkpoints at most --within updates (default 90,000, the paper's
budget) and where each seed is now. Used for benchmarks/studies/sweep_270k_curves.md.
"""

from __future__ import annotations

import argparse
import datetime
from pathlib import Path

from revo_lite.experiments.checkpoints import best_checkpoint
from revo_lite.experiments.config import load_config
from revo_lite.experiments.metrics import read_metrics
from revo_lite.experiments.protocol import selection_bound
from revo_lite.experiments.report import summary_markdown
from revo_lite.experiments.rundir import run_dir


def picks_markdown(out: Path, cfg, within: int) -> str:
    bound = selection_bound(out, cfg)
    lines = [
        f"The rule's pick so far (the fastest checkpoint failing on at most {100 * bound:.0f} % "
        f"of the {cfg.eval_paths} paths) and the pick among checkpoints at most {within:,} "
        "updates, of the same runs:",
        "",
        f"| method | seeds at | pick so far | speed / VOD | failures "
        f"| pick within {within // 1000}k | speed / VOD | failures |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for method in cfg.methods:
        rows = {s: read_metrics(run_dir(out, method, s) / "metrics.csv") for s in cfg.seeds}
        rows = {s: r for s, r in rows.items() if r}
        if not rows:
            lines.append(f"| {method} | not started | | | | | | |")
            continue
        cells = [method, ", ".join(f"{r[-1]['updates']:,}" for r in rows.values())]
        early = {s: [x for x in r if x["updates"] <= within] for s, r in rows.items()}
        for subset in (rows, early):
            seed, updates = best_checkpoint(subset, bound)
            row = next(r for r in subset[seed] if r["updates"] == updates)
            cells += [
                f"seed {seed} at {updates:,}",
                f"{row['norm_speed']:.3f}x",
                f"{100 * row['failure_rate']:.1f} %",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--within", type=int, default=90_000)
    args = parser.parse_args()
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    cfg = load_config(args.out)
    curves = summary_markdown(args.out, cfg)
    print(f"Snapshot of {now}.\n\n{curves}\n{picks_markdown(args.out, cfg, args.within)}")


if __name__ == "__main__":
    main()
