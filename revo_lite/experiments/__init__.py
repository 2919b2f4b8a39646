"""The paper's experiments ("Experimental Results"): protocol, run directories, report.

Read in this order:

* `protocol`: `ExperimentConfig` (with the presets) and step 1 of the protocol, training
  with a checkpoint and an evaluation every `eval_every` updates (`train_run`).
* `batch_train`: the same training on N vehicles at once (`ExperimentConfig.n_envs`).
* `further`: the further experiments (Fig. 4, 7, 8 and the final t-test).
* `rundir`: run directories - layout, locks, metrics.csv, checkpoints, the best-checkpoint
  rule.
* `runner`: `train_single` (`revo-lite train`) and `reproduce` (everything, in parallel).
* `report`, `plots`: figures and summary.md from the saved results.
* `shipped`: the trained policies shipped with the package (`revo_lite.pretrained`) and
  the results of their full run (`shipped_results`).
"""

from revo_lite.core.files import RunFileError, read_json, write_json
from revo_lite.experiments.batch_train import train_batched
from revo_lite.experiments.further import (
    FixedPath,
    example_profiles,
    final_evaluation,
    load_policy,
    single_path_experiment,
    single_path_vod,
    vod_factor_experiment,
)
from revo_lite.experiments.protocol import (
    LEARNERS,
    SEED_MAX,
    SELECTION_RULES,
    ExperimentConfig,
    eval_paths,
    load_config,
    policy_fn,
    selection_bound,
    summarise,
    train_run,
    vod_baseline,
    warmup_policy,
)
from revo_lite.experiments.report import learning_curves, unfinished_note, write_report
from revo_lite.experiments.rundir import (
    best_checkpoint,
    best_checkpoints,
    check_run_dir,
    load_checkpoint,
    open_run_dir,
    prepare_dir,
    read_metrics,
    run_dir,
    run_lock,
    save_checkpoint,
    write_metrics,
)
from revo_lite.experiments.runner import open_run, reproduce, train_single
from revo_lite.experiments.shipped import PretrainedPolicy, pretrained, shipped_results

__all__ = [
    "LEARNERS",
    "SEED_MAX",
    "SELECTION_RULES",
    "ExperimentConfig",
    "FixedPath",
    "PretrainedPolicy",
    "RunFileError",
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
    "open_run",
    "open_run_dir",
    "policy_fn",
    "prepare_dir",
    "pretrained",
    "read_json",
    "read_metrics",
    "reproduce",
    "run_dir",
    "run_lock",
    "save_checkpoint",
    "selection_bound",
    "shipped_results",
    "single_path_experiment",
    "single_path_vod",
    "summarise",
    "train_batched",
    "train_run",
    "train_single",
    "unfinished_note",
    "vod_baseline",
    "vod_factor_experiment",
    "warmup_policy",
    "write_json",
    "write_metrics",
    "write_report",
]
