"""The paper's VOD against the identified VOD (`VODConfig.identified`), and each of its two
changes alone, on 1000 fresh paths.

* ``paper``: ``VODConfig()`` (flat 30 % lateral margin, the plan stops at the end of P_s);
* ``beyond only``: the paper's VOD whose plan ends at the speed that stops within 20 m
  beyond P_s (``beyond_horizon_m = 20``);
* ``a_safe only``: the paper's VOD with the identified speed-dependent lateral limit in
  place of the flat margin (``lateral_limit_mps2``, ``lateral_margin = 0``);
* ``identified``: both.

Each through ``revo_lite.evaluate(None, "vod", paths, env_config)``. Per variant: the mean
avg_speed over its successful episodes divided by the paper VOD's, the failure rate (and
reasons), and the speed by the path's curvature at the vehicle (|kappa| bins, speed
averaged over the control steps of successful episodes whose position falls in the bin;
the share of driving time in each bin alongside).

    python -m benchmarks.studies.room_identified_vod [--paths 1000] [--seed 840000]
        [--runs RUN_DIR:UPDATES ...]

``--runs`` adds learner checkpoints (training run directories of
benchmarks/studies/ablation_learners.py, ``<method>_seed<s>``), each on its own env config and
normalised by the paper VOD on the same paths: where each candidate gains, by curvature.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import revo_lite
from revo_lite import experiments
from revo_lite.env import EnvConfig
from revo_lite.experiments.rundir import training_run_config
from revo_lite.vod import VODConfig

BINS = (0.0, 0.005, 0.02, 0.05, 0.1)  # |kappa| [1/m]; the last bin includes 0.1


def variants() -> dict[str, VODConfig]:
    ident = VODConfig.identified()
    paper = VODConfig()
    return {
        "paper": paper,
        "beyond only": replace(paper, beyond_horizon_m=ident.beyond_horizon_m),
        "a_safe only": replace(
            paper, lateral_margin=0.0, lateral_limit_mps2=ident.lateral_limit_mps2
        ),
        "identified": ident,
    }


def curvature_at_vehicle(paths, s_trace: np.ndarray) -> np.ndarray:
    """|kappa| of each path at the vehicle's progress s (B, T+1) (NaN where s is)."""
    out = np.full(s_trace.shape, np.nan)
    for i, path in enumerate(paths):
        s = s_trace[i]
        ok = np.isfinite(s)
        out[i, ok] = np.interp(s[ok], path.s, np.abs(path.curvature))
    return out


def measure(paths, env: EnvConfig, method: str = "vod", policy=None) -> dict:
    res = revo_lite.evaluate(policy, method, paths, env, record=True)
    ok = res["success"]
    kappa = curvature_at_vehicle(paths, res["s_trace"])[ok, :-1]  # state at each step's start
    speed = res["speed_trace"][ok, :-1]
    alive = np.isfinite(speed) & np.isfinite(kappa)
    bins = []
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        upper = kappa <= hi if hi == BINS[-1] else kappa < hi
        sel = alive & (kappa >= lo) & upper
        bins.append(
            {
                "bin": f"{lo}-{hi}",
                "speed": float(np.mean(speed[sel])) if sel.any() else float("nan"),
                "time_share": float(sel.sum() / alive.sum()),
            }
        )
    reasons = {str(r): int(np.sum(res["failure"] == r)) for r in set(res["failure"]) if r}
    return {
        "avg_speed": float(np.mean(res["avg_speed"][ok])),
        "failure_rate": float(1.0 - ok.mean()),
        "failures": reasons,
        "bins": bins,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--paths", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=840_000)
    ap.add_argument("--json", help="also write the results to this file")
    ap.add_argument("--runs", nargs="*", default=[], metavar="RUN_DIR:UPDATES")
    args = ap.parse_args()
    base = EnvConfig()
    t0 = time.perf_counter()
    paths = revo_lite.evaluation_paths(args.paths, args.seed, base)
    results = {name: measure(paths, replace(base, vod=vod)) for name, vod in variants().items()}
    for spec in args.runs:
        run, updates = spec.rsplit(":", 1)
        run = Path(run)
        cfg = experiments.ExperimentConfig.from_dict(training_run_config(run))
        method = run.name.split("_seed")[0]
        agent = experiments.load_policy(run, method, int(updates), cfg)
        name = f"{run.parent.name} {run.name} @ {updates}"
        results[name] = measure(paths, cfg.env, method, experiments.policy_fn(agent))
    ref = results["paper"]["avg_speed"]
    print(f"{args.paths} paths, seed {args.seed}\n")
    head = " | ".join(f"|kappa| {b['bin']}" for b in results["paper"]["bins"])
    print(f"| VOD | speed vs paper VOD | failures | {head} |")
    print("|---|---|---|" + "---|" * len(BINS[:-1]))
    for name, r in results.items():
        r["speed_vs_paper"] = r["avg_speed"] / ref
        cells = " | ".join(f"{b['speed']:.1f} m/s ({b['time_share']:.0%})" for b in r["bins"])
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items()))
        print(
            f"| {name} | {r['speed_vs_paper']:.3f}x ({r['avg_speed']:.2f} m/s) "
            f"| {r['failure_rate']:.1%} {fails} | {cells} |"
        )
    print(f"\nwall time {time.perf_counter() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
