"""The independent jobs of an experiment: what one worker runs, wherever it runs.

`reproduce` and `sweep` are, for the most part, many training runs that know nothing of
each other: one (method, seed) each, in a run directory that already holds its
config.json and vod_eval.json. The runs of one method differ only in their seed, and the
seeds of one method train together, as one agent of K seeds (`protocol.train_runs`: K
seeds in about the time of one or two). A job here is the *description* of one such piece
of work (`TrainJob`: the run directory, the method, its seeds; `SinglePathJob`: one
learner on the single fixed path of Fig. 8), small enough to be sent to another process or
another machine; `run_job` does it there. Everything a job needs beyond its description it reads
from the run directory, and everything it produces it writes there, through the same
`train_runs` as `revo-lite train`. So a job gives the same files, byte for byte, in a local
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

from revo_lite.core.files import RunFileError, write_json
from revo_lite.experiments.config import ExperimentConfig, load_config
from revo_lite.experiments.further import single_path_experiment
from revo_lite.experiments.protocol import RunsFailed, eval_paths, train_runs, vod_baseline
from revo_lite.experiments.rundir import run_dir, single_path_file


@dataclass(frozen=True)
class JobReport:
    """What a finished job tells the driver: the line it prints, and where it ran."""

    line: str  # e.g. "revo+a seed 1: 6000 updates, 1.004 x VOD, 0.0 % failures"
    host: str  # the machine that ran it
    seconds: float  # its wall time there


def run_name(label: str, method: str, seeds) -> str:
    """ "revo+a seed 0", "revo+a seeds 0, 1, 2", a sweep's setting first."""
    seeds = tuple(seeds)
    numbers = ", ".join(map(str, seeds))
    return f"{label + ': ' if label else ''}{method} seed{'s' if len(seeds) > 1 else ''} {numbers}"


@dataclass(frozen=True)
class TrainJob:
    """The training runs (`train_runs`) of `method` and the seeds `seeds` in the run
    directory `out`, trained together (one job per method: its seeds are one agent).

    `label` names the run directory in progress lines (a sweep's setting; "" for
    `reproduce`). `progress` draws the run's own bar (only when jobs run one at a time)."""

    out: str
    method: str
    seeds: tuple[int, ...]
    label: str = ""
    progress: bool = False

    @property
    def name(self) -> str:
        return run_name(self.label, self.method, self.seeds)

    def run(self) -> list[list[dict]]:
        """Train (or continue) the runs; returns each seed's metrics rows. If some seeds'
        files are damaged, the others train and `RunsFailed` names those runs."""
        cfg = visible_config(self.out)
        paths = eval_paths(cfg)
        vod = vod_baseline(self.out, cfg, paths)  # written by the driver, read here
        try:
            return train_runs(
                [run_dir(self.out, self.method, seed) for seed in self.seeds],
                self.method,
                list(self.seeds),
                cfg,
                vod["avg_speed"],
                paths,
                progress=self.progress,
            )
        except RunsFailed as exc:  # the sweep's setting in front of the runs' names
            prefix = f"{self.label}: " if self.label else ""
            raise RunsFailed([prefix + run for run in exc.runs], exc.message) from None

    @staticmethod
    def describe(rows: list[list[dict]]) -> str:
        last = [seed_rows[-1] for seed_rows in rows]
        return "; ".join(
            f"{r['updates']} updates, {r['norm_speed']:.3f} x VOD, {r['failure_rate']:.1%} failures"
            for r in last
        )


@dataclass(frozen=True)
class SinglePathJob:
    """`single_path_experiment` of one learner (Fig. 8), written to its own file
    (`rundir.single_path_file`) as soon as it is done: the single-path jobs queue behind
    the training jobs, and a training job that fails beside them does not lose them
    (`reproduce --resume` skips a learner whose file is there)."""

    out: str
    method: str

    @property
    def name(self) -> str:
        return f"{self.method} on the single path"

    def run(self) -> dict:
        result = single_path_experiment(visible_config(self.out), self.method)
        write_json(single_path_file(self.out, self.method), result)
        return result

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
    """The training runs of `cfg` in `out` that are not finished: one job per method, of
    its unfinished seeds (one job per seed if each seed drives N vehicles, `n_envs` > 1)."""
    jobs = []
    for method in cfg.methods:
        seeds = tuple(s for s in cfg.seeds if not (run_dir(out, method, s) / "done").exists())
        groups = [(s,) for s in seeds] if cfg.n_envs > 1 else [seeds] if seeds else []
        jobs += [TrainJob(str(out), method, group, label, progress) for group in groups]
    return jobs
