"""Orchestration of the experiments: one training run, or the whole paper (`reproduce`).

`reproduce` runs every (method, seed) training in parallel worker processes
(`--jobs`, default = cores), then the further experiments, then the report.
Each step writes its own files and is skipped when they exist, so an
interrupted `reproduce --resume` continues where it stopped.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path as FsPath

from revo_lite.core.files import atomic_write_text, write_json
from revo_lite.core.progress import progress_bar
from revo_lite.experiments.further import (
    example_profiles,
    final_evaluation,
    single_path_experiment,
    single_path_vod,
    vod_factor_experiment,
)
from revo_lite.experiments.protocol import (
    ExperimentConfig,
    eval_paths,
    load_config,
    selection_bound,
    train_run,
    vod_baseline,
)
from revo_lite.experiments.report import write_report
from revo_lite.experiments.rundir import best_checkpoints, open_run_dir, run_dir


def open_run(out: FsPath, cfg: ExperimentConfig, resume: bool):
    """`out` held for writing the experiment `cfg` (`rundir.open_run_dir`)."""
    return open_run_dir(out, cfg.to_dict(), resume, parse=ExperimentConfig.from_dict)


def _train_task(out: str, method: str, seed: int, progress: bool, position: int) -> int:
    """One (method, seed) training, in a worker process: reads the config from disk."""
    cfg = load_config(out)
    paths = eval_paths(cfg)
    vod = vod_baseline(out, cfg, paths)
    train_run(
        run_dir(out, method, seed),
        method,
        seed,
        cfg,
        vod["avg_speed"],
        paths,
        progress=progress,
        position=position,
    )
    return seed


def _single_path_task(out: str, method: str) -> tuple[str, dict]:
    return method, single_path_experiment(load_config(out), method)


def train_single(
    out: FsPath, method: str, seed: int, cfg: ExperimentConfig, resume: bool, progress: bool
) -> list[dict]:
    """`revo-lite train`: one method and seed in `out` (its own run directory)."""
    with open_run(out, cfg, resume):
        paths = eval_paths(cfg)
        vod = vod_baseline(out, cfg, paths)
        rows = train_run(
            run_dir(out, method, seed), method, seed, cfg, vod["avg_speed"], paths, progress
        )
        atomic_write_text(FsPath(out) / "done", "train\n")
    return rows


def reproduce(
    out: FsPath,
    cfg: ExperimentConfig,
    jobs: int | None = None,
    resume: bool = False,
    progress: bool = True,
) -> FsPath:
    """Everything of the paper's "Experimental Results" into `out`, then the report."""
    out = FsPath(out)
    with open_run(out, cfg, resume):
        _reproduce(out, cfg, jobs, progress)
    return out


def _reproduce(out: FsPath, cfg: ExperimentConfig, jobs: int | None, progress: bool) -> None:
    """The steps of `reproduce`, in the run directory it holds."""
    jobs = jobs or os.cpu_count() or 1
    vod_baseline(out, cfg, eval_paths(cfg))  # once, before the workers need it

    tasks = [
        (m, s) for s in cfg.seeds for m in cfg.methods if not (run_dir(out, m, s) / "done").exists()
    ]
    if tasks:
        inner = progress and jobs == 1
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(_train_task, str(out), m, s, inner, 0) for m, s in tasks]
            for fut in progress_bar(futures, desc="training runs", disable=not progress or inner):
                fut.result()

    steps = progress_bar(total=4, desc="further experiments", disable=not progress)
    if not (out / "vod_factors.json").exists():
        write_json(out / "vod_factors.json", vod_factor_experiment(cfg))
    steps.update()
    if not (out / "single_path.json").exists():
        methods = [m for m in ("revo", "revo+f") if m in cfg.methods]
        with ProcessPoolExecutor(max_workers=min(jobs, max(1, len(methods)))) as pool:
            results = dict(pool.map(_single_path_task, [str(out)] * len(methods), methods))
        results["vod"] = single_path_vod(cfg)
        write_json(out / "single_path.json", results)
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
