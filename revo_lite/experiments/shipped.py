"""Trained policies shipped with the package: watch a learner beat VOD without training.

    policy = revo_lite.pretrained("revo+a")
    paths = revo_lite.evaluation_paths(300, seed=1)
    res = revo_lite.evaluate(policy, "revo+a", paths, policy.env_config)

Each file in ``revo_lite/shipped/`` holds the actor of one checkpoint and the
``ExperimentConfig`` it was trained with (so the policy runs on the environment it knows:
for REVO+A the authority k matters). Only the actor is kept: acting needs nothing else.

Shipped (docs/results.md, section 4.5, has how they were chosen and measured):

* ``"revo+a"``: preset ``gamma95``, seed 0, 55,000 updates - the paper's best-checkpoint
  rule over 5 seeds (fastest with <= 1 % failures on the protocol's 100 paths).
  On 1000 fresh paths (seed 777,000): 1.037x VOD's average speed at 0.1 % failures (VOD:
  0.6 %), Welch p = 9e-12.
* ``"revo+f"``: preset ``gamma95``, seed 0, 65,000 updates (the rule's pick of seed 0).
  On the same 1000 paths: 1.021x VOD at 0.2 % failures, p = 3e-5.

REVO is not shipped: its fastest checkpoints (1.03-1.06x VOD, 3 of 4 seeds) fail on
1.1-2.8 % of the 1000 paths, so they are no safe example.
"""

from __future__ import annotations

import json
from pathlib import Path as FsPath

import numpy as np
import torch

from revo_lite.core.files import atomic_torch_save, load_torch
from revo_lite.ddpg import Actor
from revo_lite.env import EnvConfig, check_method, make_env
from revo_lite.experiments.protocol import ExperimentConfig

FOLDER = FsPath(__file__).parent.parent / "shipped"
FILES = {"revo+a": "revo_a_gamma95_seed0_55000.pt", "revo+f": "revo_f_gamma95_seed0_65000.pt"}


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
    """Write the actor of checkpoint `updates` of `run_dir` (a training run directory
    with config.json) in the shipped format (how the files in shipped/ were made)."""
    run_dir = FsPath(run_dir)
    config = json.loads((run_dir / "config.json").read_text())
    config = config.get("config", config)  # a `train` run dir wraps it, the ablations don't
    weights = torch.load(run_dir / "policies" / f"policy_{updates:06d}.pt", weights_only=True)
    source = source or f"preset {config.get('preset')}, {run_dir.name}, {updates} updates"
    atomic_torch_save({"config": config, "actor": weights["actor"], "source": source}, target)
