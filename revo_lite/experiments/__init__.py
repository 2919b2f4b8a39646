"""The paper's experiments ("Experimental Results"): protocol, run directories, report.

Read in this order:

* `config`: `ExperimentConfig`, one experiment (methods, seeds, updates, evaluation
  paths, the learner and the environment), with the presets.
* `protocol`: step 1 of the protocol, training with a checkpoint and an evaluation every
  `eval_every` updates (`train_run`), summarised against VOD's speed on the same paths.
* `batch_train`: the same training on N vehicles at once (`ExperimentConfig.n_envs`).
* `further`: the further experiments (Fig. 4, 7, 8 and the final t-test).
* `rundir`: run directories - layout, lock, config.json.
* `metrics`: a training run's metrics.csv, one row per checkpoint.
* `checkpoints`: saving, resuming from and choosing a checkpoint (the best-checkpoint rule).
* `jobs`: the independent jobs (one training run each) that `reproduce` and `sweep`
  hand out, and what a worker does with one.
* `backends`: where jobs run - local worker processes, or Ray tasks on one machine or a
  cluster (`run_jobs`: progress lines and failures, the same for both).
* `runner`: `train_single` (`revo-lite train`) and `reproduce` (everything, in parallel).
* `sweep`: settings x methods x seeds from a sweep file, and the table of their best
  checkpoints (`revo-lite sweep`).
* `report`: figures (drawn by `revo_lite.figures`) and summary.md from the saved results.
* `shipped`: the trained policies shipped with the package (`revo_lite.pretrained`) and
  the results of their full run (`shipped_results`).

The files and errors of a run directory below it (`read_json`, `write_json`,
`RunFileError`) are revo_lite.core's.
"""

from revo_lite.experiments.backends import (
    BACKENDS,
    BackendUnavailable,
    JobsFailed,
    LocalBackend,
    MissingExtraError,
    RayBackend,
    make_backend,
    run_jobs,
)
from revo_lite.experiments.batch_train import train_batched
from revo_lite.experiments.checkpoints import (
    best_checkpoint,
    best_checkpoints,
    load_checkpoint,
    save_checkpoint,
)
from revo_lite.experiments.config import (
    LEARNERS,
    SEED_MAX,
    SELECTION_RULES,
    ExperimentConfig,
    load_config,
)
from revo_lite.experiments.further import (
    FixedPath,
    example_profiles,
    final_evaluation,
    load_policy,
    single_path_experiment,
    single_path_vod,
    vod_factor_experiment,
)
from revo_lite.experiments.jobs import SinglePathJob, TrainJob, pending_train_jobs, run_job
from revo_lite.experiments.metrics import read_metrics, write_metrics
from revo_lite.experiments.protocol import (
    eval_paths,
    policy_fn,
    selection_bound,
    summarise,
    train_run,
    vod_baseline,
    warmup_policy,
)
from revo_lite.experiments.report import learning_curves, unfinished_note, write_report
from revo_lite.experiments.rundir import check_run_dir, open_run_dir, run_dir, run_lock
from revo_lite.experiments.runner import open_run, reproduce, train_single
from revo_lite.experiments.shipped import (
    PretrainedPolicy,
    load_shipped,
    pretrained,
    shipped_results,
)
from revo_lite.experiments.sweep import SweepConfig, load_sweep, sweep, sweep_rows

__all__ = [
    "BACKENDS",
    "BackendUnavailable",
    "LEARNERS",
    "SEED_MAX",
    "SELECTION_RULES",
    "ExperimentConfig",
    "FixedPath",
    "JobsFailed",
    "LocalBackend",
    "MissingExtraError",
    "PretrainedPolicy",
    "RayBackend",
    "SinglePathJob",
    "SweepConfig",
    "TrainJob",
    "best_checkpoint",
    "best_checkpoints",
    "check_run_dir",
    "eval_paths",
    "example_profiles",
    "final_evaluation",
    "learning_curves",
    "load_checkpoint",
    "load_config",
    "load_policy",
    "load_shipped",
    "load_sweep",
    "make_backend",
    "open_run",
    "open_run_dir",
    "pending_train_jobs",
    "policy_fn",
    "pretrained",
    "read_metrics",
    "reproduce",
    "run_dir",
    "run_job",
    "run_jobs",
    "run_lock",
    "save_checkpoint",
    "selection_bound",
    "shipped_results",
    "single_path_experiment",
    "single_path_vod",
    "summarise",
    "sweep",
    "sweep_rows",
    "train_batched",
    "train_run",
    "train_single",
    "unfinished_note",
    "vod_baseline",
    "vod_factor_experiment",
    "warmup_policy",
    "write_metrics",
    "write_report",
]
