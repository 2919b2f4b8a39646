"""The paper's experiments ("Experimental Results"): protocol, run directories, report.

Read in this order:

* `config`: `ExperimentConfig`, one experiment (methods, seeds, updates, evaluation
  paths, the learner and the environment), with the presets.
* `protocol`: step 1 of the protocol, training with a checkpoint and an evaluation every
  `eval_every` updates (`train_run`), summarised against VOD's speed on the same paths.
* `batch_train`: the same training on N vehicles at once (`ExperimentConfig.n_envs`).
* `further`: the further experiments (Fig. 4, 7, 8 and the final t-test).
* `rundir`: run directories - layout, lock, config.json.
* `metrics`: a training run's metrics.csv, one row per checkpoint, and VOD's vod_eval.json.
* `checkpoints`: saving, resuming from and choosing a checkpoint (the best-checkpoint rule).
* `jobs`: the independent jobs (one training run each) that `reproduce` and `sweep`
  hand out, and what a worker does with one.
* `errors`: what can go wrong when jobs run (`JobsFailed`, `BackendUnavailable`,
  `MissingExtraError`), apart from the backends so that catching them needs no torch.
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

The names below are importable from here (`from revo_lite.experiments import reproduce`), but
each is imported on first use (PEP 562's module `__getattr__`): its module, and what that
imports, only then. `import revo_lite.experiments` imports none of them, so the run
directory (`rundir`) or the preset names (`preset_names`) are read without torch, and the Ray
backend and the sweeps load only for the commands that use them.
"""

import importlib

# Each module and the names it hands on, in the reading order above.
PUBLIC_NAMES = {
    "config": ("LEARNERS", "SEED_MAX", "SELECTION_RULES", "ExperimentConfig", "load_config"),
    "protocol": (
        "RunsFailed",
        "eval_paths",
        "policy_fn",
        "selection_bound",
        "summarise",
        "train_run",
        "train_runs",
        "vod_baseline",
        "warmup_policy",
    ),
    "batch_train": ("train_batched",),
    "further": (
        "FixedPath",
        "example_profiles",
        "final_evaluation",
        "load_policy",
        "single_path_experiment",
        "single_path_vod",
        "vod_factor_experiment",
    ),
    "rundir": ("check_run_dir", "open_run_dir", "run_dir", "run_lock"),
    "metrics": ("read_metrics", "write_metrics"),
    "checkpoints": ("best_checkpoint", "best_checkpoints", "load_checkpoint", "save_checkpoint"),
    "jobs": ("SinglePathJob", "TrainJob", "pending_train_jobs", "run_job"),
    "errors": ("BackendUnavailable", "JobsFailed", "MissingExtraError"),
    "backends": ("BACKENDS", "LocalBackend", "RayBackend", "make_backend", "run_jobs"),
    "runner": ("open_run", "reproduce", "train_single"),
    "sweep": ("SweepConfig", "load_sweep", "sweep", "sweep_rows"),
    "report": ("learning_curves", "unfinished_note", "write_report"),
    "shipped": ("PretrainedPolicy", "load_shipped", "pretrained", "shipped_results"),
}
MODULE_OF = {name: module for module, names in PUBLIC_NAMES.items() for name in names}

__all__ = sorted(MODULE_OF)


def __getattr__(name: str):
    """`revo_lite.experiments.NAME`: imports NAME's module on first use (PEP 562) and keeps
    the value here, so the second use is an ordinary attribute. NAME may be a module too
    (`experiments.shipped`)."""
    if name not in MODULE_OF:  # a handed-on name wins over a module of the same name
        if name in PUBLIC_NAMES:
            return importlib.import_module(f"{__name__}.{name}")
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = MODULE_OF[name]
    imported = importlib.import_module(f"{__name__}.{module}")
    # All of the module's names at once: importing `sweep` (the module) binds the attribute
    # `sweep` here to the module, which the function `sweep` must then replace.
    for public in PUBLIC_NAMES[module]:
        globals()[public] = getattr(imported, public)
    return globals()[name]


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
