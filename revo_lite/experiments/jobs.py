"""The independent jobs of an experiment: what one worker runs, wherever it runs.

`reproduce` and `sweep` are, for the most part, many training runs that know nothing of
each other: one (method, seed) each, in a run directory that already holds its
config.json and vod_eval.json. A job here is the *description* of one such piece of work
(`TrainJob`: the run directory, the method, the seed; `SinglePathJob`: one learner on the
single fixed path of Fig. 8), small enough to be sent to another process or another
machine; `run_job` does it there. Everything a job needs beyond its description it reads
from the run directory, and everything it produces it writes there, through the same
`train_run` as `revo-lite train`. So a job gives the same files, byte for byte, in a local
worker process and in a Ray task on another node: the result does not depend on where it
ran, only on the config and the seed (tests/test_ray.py checks it).

What a job sends back is a short report (`JobReport`) for the progress line; results
are never carried in it. The backends that dispatch jobs are in
`revo_lite.experiments.backends`.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from pathlib import Path as FsPath

from revo_lite.core.files import RunFileError
from revo_lite.experiments.config import ExperimentConfig, load_config
from revo_lite.experiments.further import single_path_experiment
from revo_lite.experiments.protocol import eval_paths, train_run, vod_baseline
from revo_lite.experiments.rundir import run_dir


@dataclass(frozen=True)
class JobReport:
    """What a finished job tells the driver: the line it prints, and where it ran."""

    line: str  # e.g. "revo+a seed 1: 6000 updates, 1.004 x VOD, 0.0 % failures"
    host: str  # the machine that ran it
    seconds: float  # its wall time there


@dataclass(frozen=True)
class TrainJob:
    """One training run (`train_run`) of `method` and `seed` in the run directory `out`.

    `label` names the run directory in progress lines (a sweep's setting; "" for
    `reproduce`). `progress` draws the run's own bar (only when jobs run one at a time)."""

    out: str
    method: str
    seed: int
    label: str = ""
    progress: bool = False

    @property
    def name(self) -> str:
        return f"{self.label + ': ' if self.label else ''}{self.method} seed {self.seed}"

    def run(self) -> list[dict]:
        """Train (or continue) the run; returns its metrics rows."""
        cfg = visible_config(self.out)
        paths = eval_paths(cfg)
        vod = vod_baseline(self.out, cfg, paths)  # written by the driver, read here
        rows = train_run(
            run_dir(self.out, self.method, self.seed),
            self.method,
            self.seed,
            cfg,
            vod["avg_speed"],
            paths,
            progress=self.progress,
        )
        return rows

    @staticmethod
    def describe(rows: list[dict]) -> str:
        last = rows[-1]
        return (
            f"{last['updates']} updates, {last['norm_speed']:.3f} x VOD, "
            f"{last['failure_rate']:.1%} failures"
        )


@dataclass(frozen=True)
class SinglePathJob:
    """`single_path_experiment` of one learner (Fig. 8); its result goes back to the driver,
    which writes single_path.json (a few kilobytes)."""

    out: str
    method: str

    @property
    def name(self) -> str:
        return f"{self.method} on the single path"

    def run(self) -> dict:
        return single_path_experiment(visible_config(self.out), self.method)

    @staticmethod
    def describe(result: dict) -> str:
        return f"{len(result)} training episodes recorded"


def visible_config(out: str) -> ExperimentConfig:
    """The config of run directory `out`, as a worker sees it. A worker on another machine
    sees it only if the run directory is on storage that every node mounts at the same
    path (book/ray.md, "Storage: a shared run directory"); the error says so."""
    if not (FsPath(out) / "config.json").exists():
        raise RunFileError(
            f"{out}/config.json is not visible on {socket.gethostname()}: every node of a "
            "Ray cluster must see the run directory at the same path (a shared folder, "
            "see book/ray.md)"
        )
    return load_config(out)


def run_job(job: TrainJob | SinglePathJob):
    """Run `job` where this is called (a worker); returns (its result, a `JobReport`)."""
    start = time.perf_counter()
    result = job.run()
    line = f"{job.name}: {job.describe(result)}"
    return result, JobReport(line, socket.gethostname(), time.perf_counter() - start)


def pending_train_jobs(
    out: FsPath, cfg: ExperimentConfig, label: str = "", progress: bool = False
) -> list[TrainJob]:
    """The training runs of `cfg` in `out` that are not finished, seed by seed."""
    return [
        TrainJob(str(out), m, s, label, progress)
        for s in cfg.seeds
        for m in cfg.methods
        if not (run_dir(out, m, s) / "done").exists()
    ]
