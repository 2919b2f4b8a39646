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

from tqdm.auto import tqdm

from revo_lite.core.files import read_run_config
from revo_lite.env.methods import evaluation_paths
from revo_lite.experiments import protocol as X


def load_config(out: FsPath) -> X.ExperimentConfig:
    """The ExperimentConfig in `out`/config.json (a RunFileError if it is not one)."""
    return read_run_config(out, X.ExperimentConfig.from_dict)


def open_run(out: FsPath, cfg: X.ExperimentConfig, resume: bool):
    """`out` held for writing the experiment `cfg` (runfiles.open_run_dir)."""
    return X.open_run_dir(out, cfg.to_dict(), resume, parse=X.ExperimentConfig.from_dict)


def eval_paths(cfg: X.ExperimentConfig):
    return evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)


def run_dir(out: FsPath, method: str, seed: int) -> FsPath:
    return FsPath(out) / "runs" / f"{method}_seed{seed}"


def _train_task(out: str, method: str, seed: int, progress: bool, position: int) -> int:
    """One (method, seed) training, in a worker process: reads the config from disk."""
    cfg = load_config(out)
    paths = eval_paths(cfg)
    vod = X.vod_baseline(out, cfg, paths)
    X.train_run(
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
    return method, X.single_path_experiment(load_config(out), method)


def train_single(
    out: FsPath, method: str, seed: int, cfg: X.ExperimentConfig, resume: bool, progress: bool
) -> list[dict]:
    """`revo-lite train`: one method and seed in `out` (its own run directory)."""
    with open_run(out, cfg, resume):
        paths = eval_paths(cfg)
        vod = X.vod_baseline(out, cfg, paths)
        rows = X.train_run(
            run_dir(out, method, seed), method, seed, cfg, vod["avg_speed"], paths, progress
        )
        X.atomic_write_text(FsPath(out) / "done", "train\n")
    return rows


def reproduce(
    out: FsPath,
    cfg: X.ExperimentConfig,
    jobs: int | None = None,
    resume: bool = False,
    progress: bool = True,
) -> FsPath:
    """Everything of the paper's "Experimental Results" into `out`, then the report."""
    out = FsPath(out)
    with open_run(out, cfg, resume):
        _reproduce(out, cfg, jobs, progress)
    return out


def _reproduce(out: FsPath, cfg: X.ExperimentConfig, jobs: int | None, progress: bool) -> None:
    """The steps of `reproduce`, in the run directory it holds."""
    from revo_lite.experiments.report import write_report

    jobs = jobs or os.cpu_count() or 1
    X.vod_baseline(out, cfg, eval_paths(cfg))  # once, before the workers need it

    tasks = [
        (m, s) for s in cfg.seeds for m in cfg.methods if not (run_dir(out, m, s) / "done").exists()
    ]
    if tasks:
        inner = progress and jobs == 1
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(_train_task, str(out), m, s, inner, 0) for m, s in tasks]
            for fut in tqdm(futures, desc="training runs", disable=not progress or inner):
                fut.result()

    steps = tqdm(total=4, desc="further experiments", disable=not progress)
    if not (out / "vod_factors.json").exists():
        X.write_json(out / "vod_factors.json", X.vod_factor_experiment(cfg))
    steps.update()
    if not (out / "single_path.json").exists():
        methods = [m for m in ("revo", "revo+f") if m in cfg.methods]
        with ProcessPoolExecutor(max_workers=min(jobs, max(1, len(methods)))) as pool:
            results = dict(pool.map(_single_path_task, [str(out)] * len(methods), methods))
        results["vod"] = X.single_path_vod(cfg)
        X.write_json(out / "single_path.json", results)
    steps.update()
    best = {
        m: X.best_checkpoint(
            {s: X.read_metrics(run_dir(out, m, s) / "metrics.csv") for s in cfg.seeds}
        )
        for m in cfg.methods
    }
    if not (out / "final.json").exists():
        X.write_json(out / "final.json", X.final_evaluation(out, cfg, best))
    steps.update()
    if not (out / "example.json").exists():
        X.write_json(out / "example.json", X.example_profiles(out, cfg, best.get("revo+a")))
    steps.update()
    steps.close()
    X.atomic_write_text(out / "done", "reproduce\n")
    write_report(out)
