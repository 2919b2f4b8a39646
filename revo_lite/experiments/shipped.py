"""Trained policies shipped with the package: watch a learner beat VOD without training.

    policy = revo_lite.pretrained("revo+a")
    paths = revo_lite.evaluation_paths(300, seed=1)
    res = revo_lite.evaluate(policy, "revo+a", paths, policy.env_config)

Each file in ``revo_lite/shipped/`` holds the actor of one checkpoint and the
``ExperimentConfig`` it was trained with (so the policy runs on the environment it knows:
for REVO+A the authority k matters). Only the actor is kept: acting needs nothing else.

Shipped policies are safe examples: the paper's best-checkpoint rule (fastest with <= 1 %
failures on the protocol's 100 paths, over 5 seeds), kept only if it also fails on <= 1 %
of the run's own 1000 new episodes (docs/results.md, sections 4.5 and 4.6):

* ``"revo+a"``: `revo-lite reproduce --preset gamma95_avg`, seed 3, 65,000 updates. On the
  run's 1000 new episodes 1.040x VOD's average speed at 0.7 % failures (VOD 0.9 %), Welch
  p = 2e-14; on 1000 other fresh paths (seed 555,000) 1.039x at 0.5 % (VOD 0.6 %), on a
  third set (seed 606,000) 1.040x at 1.6 % (VOD 0.9 %): its failure rate is about 1 %.
* ``"revo+f"``: preset ``gamma95``, seed 0, 65,000 updates (the rule's pick of that seed),
  1.021x VOD at 0.2 % failures on 1000 fresh paths (seed 777,000; VOD 0.6 %), p = 3e-5.
  The `gamma95_avg` run's REVO+F pick (seed 1, 85,000: 1.045x) failed on 1.5 % of its
  1000 new episodes, so it is not shipped.

REVO is not shipped: the `gamma95_avg` rule's pick (seed 0, 90,000 updates) drives 1.060x
VOD but fails on 3.2 % of the 1000 episodes.

The results of the full run they come from are shipped too, without the checkpoints
(``shipped_results()``: config.json, every metrics.csv, the further experiments'
JSON files, summary.md), so that lesson 04 shows the paper's figures without training:

    out = revo_lite.experiments.shipped_results()
    cfg = revo_lite.experiments.load_config(out)
    speed = revo_lite.experiments.learning_curves(out, cfg, "norm_speed")
"""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np
import torch

from revo_lite.core.files import atomic_torch_save, load_torch
from revo_lite.ddpg import Actor
from revo_lite.env import EnvConfig, check_method, make_env
from revo_lite.experiments.protocol import ExperimentConfig
from revo_lite.experiments.rundir import training_run_config

FOLDER = FsPath(__file__).parent.parent / "shipped"
FILES = {
    "revo+a": "revo_a_gamma95_avg_seed3_65000.pt",
    "revo+f": "revo_f_gamma95_seed0_65000.pt",
}


RESULTS = FOLDER / "results"
SHIPPED_RUN = "gamma95_avg"  # `revo-lite reproduce --preset gamma95_avg --jobs 2`, at d79ed27


def shipped_results(preset: str = SHIPPED_RUN) -> FsPath:
    """The run directory of the full `reproduce` run shipped with the package (read-only:
    copy it before writing a report into it)."""
    folder = RESULTS / preset
    if not (folder / "config.json").is_file():
        shipped = sorted(p.name for p in RESULTS.iterdir() if (p / "config.json").is_file())
        raise ValueError(f"no shipped results of preset {preset!r}; shipped: {', '.join(shipped)}")
    return folder


class PretrainedPolicy:
    """obs (B, obs_dim) -> agent actions (B, 1), deterministic; use with ``evaluate``."""

    def __init__(self, method: str, actor: Actor, env_config: EnvConfig, source: str) -> None:
        self.method, self.actor, self.env_config, self.source = method, actor, env_config, source

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.actor(torch.as_tensor(np.asarray(obs, np.float32))).numpy()

    def __repr__(self) -> str:
        return f"PretrainedPolicy({self.method!r}, {self.source})"


def pretrained(method: str) -> PretrainedPolicy:
    """The shipped policy of `method` ("revo+a" or "revo+f"), or ValueError naming what is
    shipped."""
    check_method(method)
    if method not in FILES:
        raise ValueError(f"no pretrained policy for {method!r}; shipped: {', '.join(FILES)}")
    saved = load_torch(FOLDER / FILES[method])
    cfg = ExperimentConfig.from_dict(saved["config"])
    env = make_env(method, cfg.env)
    actor = Actor(
        env.observation_space.shape[0], 1, cfg.ddpg.hidden_sizes, cfg.ddpg.batch_norm,
        cfg.ddpg.final_layer_init, torch.Generator().manual_seed(0),
    )  # fmt: skip
    actor.load_state_dict(saved["actor"])
    actor.eval()
    return PretrainedPolicy(method, actor, cfg.env, saved["source"])


def export(run_dir: FsPath, updates: int, target: FsPath, source: str | None = None) -> None:
    """Write the actor of checkpoint `updates` of `run_dir` in the shipped format (how the
    files in shipped/ were made). `run_dir` is a training run directory with its own
    config.json (`train`, the ablations) or OUT/runs/<method>_seed<s> of `reproduce`,
    whose config is OUT/config.json."""
    run_dir = FsPath(run_dir)
    config = training_run_config(run_dir)
    weights = torch.load(run_dir / "policies" / f"policy_{updates:06d}.pt", weights_only=True)
    source = source or f"preset {config.get('preset')}, {run_dir.name}, {updates} updates"
    atomic_torch_save({"config": config, "actor": weights["actor"], "source": source}, target)
