"""Shared by the tests that run `reproduce` end to end."""

from __future__ import annotations

from dataclasses import replace

from revo_lite import experiments

SMOKE = experiments.ExperimentConfig.smoke()
# The smallest protocol with every step: REVO+A and REVO+F (Fig. 8's single-path job runs on
# the backend too), one seed, 300 updates, evaluations on 2 paths.
TINY_PROTOCOL = replace(
    SMOKE,
    methods=("revo+a", "revo+f"),
    seeds=(0,),
    updates=300,
    eval_every=100,
    eval_paths=2,
    vod_factors=(1.0,),
    vod_factor_paths=2,
    final_episodes=2,
    single_path_episodes=(1, 2),
    ddpg=replace(SMOKE.ddpg, warmup_steps=64),
)
