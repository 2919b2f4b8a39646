"""Orchestration of the experiments: one training run, or the whole paper (`reproduce`).

`reproduce` runs the training of each method, its seeds together, as an independent job
(`revo_lite.experiments.jobs`) on a backend (`revo_lite.experiments.backends`: local
worker processes, `--jobs`, default = cores; or Ray tasks), with Fig. 8's single-path
learners queued behind them, then the further experiments, then the report. Each step
writes its own files and is skipped when they exist, so an interrupted `reproduce
--resume` continues where it stopped, whichever backend ran it.
"""

from __future__ import annotations

import os
from pathlib import Path as FsPath

from revo_lite.core.files import atomic_write_text, read_json, write_json
from revo_lite.core.progress import progress_bar
from revo_lite.experiments.backends import LocalBackend, run_jobs
from revo_lite.experiments.checkpoints import best_checkpoints
from revo_lite.experiments.config import ExperimentConfig
from revo_lite.experiments.further import (
    example_profiles,
    final_evaluation,
    single_path_vod,
    vod_factor_experiment,
)
from revo_lite.experiments.jobs import SinglePathJob, TrainJob, pending_train_jobs
from revo_lite.experiments.protocol import eval_paths, selection_bound, vod_baseline
from revo_lite.experiments.report import write_report
from revo_lite.experiments.rundir import open_run_dir, single_path_file

# The learners of Fig. 8's single-path experiment (VOD is its third curve).
SINGLE_PATH_LEARNERS = ("revo", "revo+f")


def open_run(out: FsPath, cfg: ExperimentConfig, resume: bool):
    """`out` held for writing the experiment `cfg` (`rundir.open_run_dir`)."""
    return open_run_dir(out, cfg.to_dict(), resume, parse=ExperimentConfig.from_dict)


def train_single(
    out: FsPath, method: str, seed: int, cfg: ExperimentConfig, resume: bool, progress: bool
) -> list[dict]:
    """`revo-lite train`: one method and seed in `out` (its own run directory)."""
    with open_run(out, cfg, resume):
        (rows,) = TrainJob(str(out), method, (seed,), progress=progress).run()
        atomic_write_text(FsPath(out) / "done", "train\n")
    return rows


def reproduce(
    out: FsPath,
    cfg: ExperimentConfig,
    jobs: int | None = None,
    resume: bool = False,
    progress: bool = True,
    backend=None,
) -> FsPath:
    """Everything of the paper's "Experimental Results" into `out`, then the report.

    The training runs and Fig. 8's two learners run on `backend` (default: `jobs` local
    worker processes, `jobs` defaulting to the number of cores); the files do not depend
    on which."""
    out = FsPath(out)
    if backend is None:
        backend = LocalBackend(jobs or os.cpu_count() or 1)
    with open_run(out, cfg, resume), backend.session():
        _reproduce(out, cfg, backend, progress)
    return out


def _reproduce(out: FsPath, cfg: ExperimentConfig, backend, progress: bool) -> None:
    """The steps of `reproduce`, in the run directory it holds."""
    vod_baseline(out, cfg, eval_paths(cfg))  # once, before the workers need it
    inner = progress and backend.one_at_a_time
    # Fig. 8's single-path learners need nothing of the training runs: queued behind them,
    # they run on the core that the last training job leaves idle (3 methods on 2 cores).
    # Each keeps its result in its own file at once, so a failed training job loses none.
    done = (out / "single_path.json").exists()
    learners = [] if done else [m for m in SINGLE_PATH_LEARNERS if m in cfg.methods]
    single = [SinglePathJob(str(out), m) for m in learners if not single_path_file(out, m).exists()]
    run_jobs(backend, [*pending_train_jobs(out, cfg, progress=inner), *single], progress, "jobs")

    steps = progress_bar(total=4, desc="further experiments", disable=not progress)
    if not (out / "vod_factors.json").exists():
        write_json(out / "vod_factors.json", vod_factor_experiment(cfg))
    steps.update()
    if not done:
        results = {m: read_json(single_path_file(out, m)) for m in learners}
        results["vod"] = single_path_vod(cfg)
        write_json(out / "single_path.json", results)
    for method in SINGLE_PATH_LEARNERS:  # gathered: single_path.json is the result now
        single_path_file(out, method).unlink(missing_ok=True)  # (also after a stop cut it short)
    steps.update()
    best = best_checkpoints(out, cfg.methods, cfg.seeds, selection_bound(out, cfg))
    if not (out / "final.json").exists():
        write_json(out / "final.json", final_evaluation(out, cfg, best))
    steps.update()
    if not (out / "example.json").exists():
        write_json(out / "example.json", example_profiles(out, cfg, best.get("revo+a")))
    steps.update()
    steps.close()
    atomic_write_text(out / "done", "reproduce\n")
    write_report(out)
