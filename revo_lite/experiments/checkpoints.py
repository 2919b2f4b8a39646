"""Checkpoints of a training run: saving them, resuming from one, and the best one.

A training run's folder (`rundir.run_dir`) holds latest.pt (the full resumable state of
the agent: networks, optimisers, buffer, generators), previous.pt (the checkpoint before
it) and policies/policy_<updates>.pt (the weights evaluated at each checkpoint). The best
checkpoint is picked from metrics.csv (`revo_lite.experiments.metrics`) by the protocol's
rule: the fastest among those that fail on few enough evaluation paths
(`protocol.selection_bound`).
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.files import LINK_TEMP_NAME, RunFileError
from revo_lite.ddpg import DDPG, load_agent
from revo_lite.experiments.metrics import read_metrics
from revo_lite.experiments.rundir import run_dir

CHECKPOINTS = ("latest.pt", "previous.pt")  # newest first


def save_checkpoint(agent: DDPG, run_dir: FsPath, member: int = 0) -> None:
    """Write latest.pt (of seed `member` of a K-seed agent: a one-seed agent's checkpoint),
    keeping the checkpoint before it as previous.pt.

    A file can be damaged after it was written (a disk error, a copy cut short); then the
    run resumes from previous.pt. The old latest.pt becomes previous.pt through a hard
    link made *before* the new latest.pt replaces it, so at every instant latest.pt is a
    complete checkpoint (file systems without hard links get a copy instead)."""
    latest, previous = FsPath(run_dir) / CHECKPOINTS[0], FsPath(run_dir) / CHECKPOINTS[1]
    if latest.exists():
        link = previous.with_name(LINK_TEMP_NAME)  # a temp file: see core.files
        link.unlink(missing_ok=True)
        try:
            os.link(latest, link)
        except OSError:
            shutil.copyfile(latest, link)
        os.replace(link, previous)
    agent.save(latest, member=member)


def load_checkpoint(
    run_dir: FsPath, expect_config=None, expect_obs_dim: int | None = None
) -> DDPG | None:
    """The newest checkpoint of `run_dir` that loads; None if there is none yet.

    A damaged latest.pt is renamed latest.pt.damaged (kept for inspection; the next
    checkpoint must not turn it into previous.pt) and the run resumes from previous.pt,
    with a warning on stderr. If no checkpoint loads, a RunFileError says what to do."""
    damaged = []
    for name in CHECKPOINTS:
        path = FsPath(run_dir) / name
        if not path.exists():
            continue
        try:
            agent = load_agent(path, expect_config, expect_obs_dim)
        except RunFileError as exc:
            damaged.append((path, exc))
            continue
        for bad, exc in damaged:
            os.replace(bad, bad.with_name(bad.name + ".damaged"))
            print(
                f"revo-lite: warning: {exc}; resuming from {path.name} "
                f"({agent.n_updates} updates) instead, {bad.name} kept as {bad.name}.damaged",
                file=sys.stderr,
            )
        return agent
    if damaged:
        problems = "; ".join(exc.problem for _, exc in damaged)
        names = " and ".join(p.name for p, _ in damaged)
        raise RunFileError(
            f"no checkpoint in {run_dir} loads ({problems}); delete {names} and run again "
            "with --resume to train this run from the start"
        )
    return None


def load_checkpoint_at(
    run_dir: FsPath, n_updates: int, expect_config=None, expect_obs_dim: int | None = None
) -> DDPG | None:
    """The checkpoint of `run_dir` at exactly `n_updates` updates that loads (latest.pt or
    previous.pt), or None: what a seed of a group continues from when the group was killed
    while it wrote its checkpoints (`protocol.train_runs`)."""
    for name in CHECKPOINTS:
        path = FsPath(run_dir) / name
        if path.exists():
            try:
                agent = load_agent(path, expect_config, expect_obs_dim)
            except RunFileError:
                continue
            if agent.n_updates == n_updates:
                return agent
    return None


def best_checkpoint(rows_by_seed: dict[int, list[dict]], max_failure: float = 0.01):
    """(seed, updates) with the highest normalised speed among checkpoints failing on at most
    `max_failure` of the evaluation paths (the least-failing ones if none qualifies)."""
    cands = [(s, r) for s, rows in rows_by_seed.items() for r in rows]
    lowest = min(r["failure_rate"] for _, r in cands)
    # 1e-9 of slack: a rate is stored as 1 - successes / n, and 1 - 99/100 is
    # 0.010000000000000009 in floats, which would exclude exactly 1 % from "<= 1 %".
    bound = max(max_failure, lowest) + 1e-9
    allowed = [(s, r) for s, r in cands if r["failure_rate"] <= bound]
    s, r = max(allowed, key=lambda sr: (np.nan_to_num(sr[1]["norm_speed"]), -sr[1]["updates"]))
    return s, r["updates"]


def best_checkpoints(
    out: FsPath, methods, seeds, max_failure: float = 0.01
) -> dict[str, tuple[int, int]]:
    """method -> (seed, updates) of `best_checkpoint` over the runs of `out` that have
    metrics (methods without any are left out); `max_failure` as there (the protocol's:
    `protocol.selection_bound`)."""
    best = {}
    for method in methods:
        rows = {s: read_metrics(run_dir(out, method, s) / "metrics.csv") for s in seeds}
        rows = {s: r for s, r in rows.items() if r}
        if rows:
            best[method] = best_checkpoint(rows, max_failure)
    return best
