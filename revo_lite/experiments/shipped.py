"""Trained policies shipped with the package: watch a learner beat VOD without training.

    policy = revo_lite.pretrained("revo+a")
    paths = revo_lite.evaluation_paths(300, seed=1, config=policy.env_config)
    res = revo_lite.evaluate(policy, "revo+a", paths, policy.env_config)

Each file in ``revo_lite/shipped/`` holds the actor of one checkpoint and the
``ExperimentConfig`` it was trained with (so the policy runs on the environment it knows:
for REVO+A the authority k matters). Only the actor is kept: acting needs nothing else.

Shipped policies are safe examples: the paper's best-checkpoint rule (fastest with <= 1 %
failures on the protocol's 100 paths, over 5 seeds), kept only if it also fails on <= 1 %
of 1000 new episodes (the run's own; for a sweep, which has none, a fresh set fixed before
it). All three come from the `gamma95_avg_n3_roll`
protocol (docs/results.md, section 2), whose observation includes the roll state
(`EnvConfig.observe_roll`): evaluate them on ``policy.env_config``, not on the default
EnvConfig. REVO and REVO+A are picks of the protocol run to 270,000 updates (`revo-lite
sweep benchmarks/studies/sweep_270k.json`), each of which beat the 90k pick of `revo-lite
reproduce --preset gamma95_avg_n3_roll` on a fresh set fixed before that run; REVO+F is
the pick of the 90k protocol run with each method's seeds trained together
(`shipped_results("gamma95_avg_n3_roll_batched")`; REVO+F's 270k pick failed on 2.0 % of
the 270k run's fresh set, seed 1,003,000), which beat the pick of the run that trained one
seed at a time on a fresh set fixed before the check.

* ``"revo+a"``: seed 3, 265,000 updates: on 1000 fresh paths (seed 1,003,000, fixed before
  the 270k run) 1.112x VOD's average speed at 0.4 % failures (VOD 0.6 %), Welch p = 3e-76;
  the 90k pick it replaced, 1.076x at 0.1 % on the same set.
* ``"revo+f"``: seed 3, 90,000 updates: 1.093x at 0.2 % on the run's 1000 new episodes,
  1.094x at 0.2 % on 1000 fresh paths (seed 1,004,000; VOD 0.2 %), p = 1e-61; the pick it
  replaced, 1.055x at 0.0 % on the same set.
* ``"revo"``: seed 4, 240,000 updates: on the seed-1,003,000 set 1.124x at 0.1 %, p = 6e-96;
  the 90k pick it replaced, 1.065x at 0.0 % on the same set.

* ``pretrained(method, observation="paper")``: the same protocol's picks at the paper's
  observation {v, P_s} (`observe_roll` off), from `revo-lite reproduce --preset
  gamma95_avg_n3`. REVO+A: seed 2, 70,000 updates; REVO+F: seed 2, 60,000 updates. REVO's
  pick of that run failed on 1.1 % of the 1000 new episodes, so no REVO is shipped at the
  paper's observation.

* ``pretrained(method, prior="identified")``: the stacks over the identified VOD (their
  ``env_config`` holds `VODConfig.identified()`), from `revo-lite reproduce --preset
  identified_prior` (docs/results.md, section 5); their speeds are still divided by the
  paper VOD's. ``"revo+a"``: seed 4, 85,000 updates, 1.130x at 0.0 % on the run's 1000 new
  episodes, 1.128x at 0.0 % on 1000 fresh paths (seed 913,000, fixed before the run; VOD
  0.3 %). ``"revo+f"``: seed 2, 90,000 updates, 1.105x at 0.6 %, 1.103x at 0.5 % on the
  fresh set. REVO uses no prior, so it has no stack of this kind: that run's REVO pick
  (1.063x on the fresh set) is no faster than the one shipped above (1.064x).

``pretrained(method)`` without ``observation`` gives the faster of the two observations
shipped for that method (`OBSERVATIONS` lists them fastest first). Their measured speeds and
failure rates are in docs/results.md; `shipped_policies()` lists every file.

Retired picks, slower than the policy `pretrained` gives for their key, stay shipped and
load by file name, so that a lesson or an answer written against one still runs:
``load_shipped("revo_a_identified_prior_seed1_70000.pt")`` is REVO+A over the identified
VOD from ablation arm ``idvod_n3_roll``, seed 1, 70,000 updates (1.121x at 0.1 % on the
seed-913,000 set); ``load_shipped("revo_gamma95_avg_n3_roll_seed3_90000.pt")`` and
``load_shipped("revo_a_gamma95_avg_n3_roll_seed3_65000.pt")`` are REVO's and REVO+A's
picks within 90,000 updates (REVO seed 3: 1.064x at 0.0 % on the run's 1000 new episodes,
1.064x on the seed-707,000 set; REVO+A seed 3, 65,000 updates: 1.075x at 0.4 % on the
run's episodes, 1.076x at 0.5 % on the seed-707,000 set), and
``load_shipped("revo_f_gamma95_avg_n3_roll_seed1_90000.pt")`` REVO+F's pick of the run
that trained one seed at a time (1.054x at 0.2 % on its 1000 new episodes, 1.055x at 0.0 %
on the seed-707,000 set).

The results of the full run they come from are shipped too, without the checkpoints
(``shipped_results()``: config.json, every metrics.csv, the further experiments'
JSON files, summary.md), so that lesson 04 shows the paper's figures without training:

    out = revo_lite.experiments.shipped_results()
    cfg = revo_lite.experiments.load_config(out)
    speed = revo_lite.experiments.learning_curves(out, cfg, "norm_speed")

The results of the `gamma95_avg` and `gamma95_avg_n3` runs (without the roll state) and of
the `identified_prior` run are shipped too: ``shipped_results("gamma95_avg")``,
``shipped_results("gamma95_avg_n3")``, ``shipped_results("identified_prior")``.
"""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np
import torch

from revo_lite.core.files import atomic_torch_save, load_torch
from revo_lite.ddpg import Actor
from revo_lite.env import EnvConfig, check_method, make_env
from revo_lite.experiments.config import ExperimentConfig
from revo_lite.experiments.rundir import training_run_config

FOLDER = FsPath(__file__).parent.parent / "shipped"
PRIORS = ("paper", "identified")
# "roll": the paper's state {v, P_s} plus the roll angle and rate (`EnvConfig.observe_roll`);
# "paper": {v, P_s}. Fastest first: `pretrained(method)` takes the first one shipped.
OBSERVATIONS = ("roll", "paper")
# (method, prior, observation) -> file. REVO+A over the identified VOD (`VODConfig.identified()`)
# is a stack of its own, so a name of its own: `pretrained("revo+a", prior="identified")`.
FILES = {
    ("revo", "paper", "roll"): "revo_gamma95_avg_n3_roll_seed4_240000.pt",
    ("revo+a", "paper", "roll"): "revo_a_gamma95_avg_n3_roll_seed3_265000.pt",
    ("revo+f", "paper", "roll"): "revo_f_gamma95_avg_n3_roll_seed3_90000.pt",
    ("revo+a", "paper", "paper"): "revo_a_gamma95_avg_n3_seed2_70000.pt",
    ("revo+f", "paper", "paper"): "revo_f_gamma95_avg_n3_seed2_60000.pt",
    ("revo+a", "identified", "roll"): "revo_a_identified_prior_seed4_85000.pt",
    ("revo+f", "identified", "roll"): "revo_f_identified_prior_seed2_90000.pt",
}
# Retired picks, slower than FILES' policy for their key: file -> (method, prior, observation).
RETIRED = {
    "revo_a_identified_prior_seed1_70000.pt": ("revo+a", "identified", "roll"),
    "revo_gamma95_avg_n3_roll_seed3_90000.pt": ("revo", "paper", "roll"),
    "revo_a_gamma95_avg_n3_roll_seed3_65000.pt": ("revo+a", "paper", "roll"),
    "revo_f_gamma95_avg_n3_roll_seed1_90000.pt": ("revo+f", "paper", "roll"),
}


def shipped_policies() -> list[dict]:
    """Every shipped policy: method, prior, observation, file, and whether `pretrained`
    gives it (current) or only `load_shipped` by its file name (a retired pick)."""
    current = [(key, f, True) for key, f in FILES.items()]
    retired = [(key, f, False) for f, key in RETIRED.items()]
    return [
        {"method": m, "prior": p, "observation": o, "file": f, "current": now}
        for (m, p, o), f, now in current + retired
    ]


# What to do about a damaged file of the package (not of a run: --resume cannot remake it).
REINSTALL = (
    "reinstall revo-lite (pip install --force-reinstall revo-lite; in a clone of the "
    "repository: git checkout revo_lite/shipped)"
)

RESULTS = FOLDER / "results"
SHIPPED_RUN = "gamma95_avg_n3_roll"  # `revo-lite reproduce --preset gamma95_avg_n3_roll --jobs 2`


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
        self.obs_size = make_env(method, env_config).observation_space.shape[0]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if obs.shape[-1] != self.obs_size:
            # The usual cause: evaluating with the default EnvConfig instead of the one the
            # policy was trained on (e.g. one with observe_roll adds two numbers).
            raise ValueError(
                f"this {self.method} policy takes observations of {self.obs_size} numbers, got "
                f"{obs.shape[-1]}; evaluate it on its own environment: "
                "evaluate(policy, method, paths, policy.env_config)"
            )
        with torch.no_grad():
            return self.actor(torch.as_tensor(obs)).numpy()

    def __repr__(self) -> str:
        return f"PretrainedPolicy({self.method!r}, {self.source})"


def pretrained(
    method: str, prior: str = "paper", observation: str | None = None
) -> PretrainedPolicy:
    """The shipped policy of `method` ("revo", "revo+a" or "revo+f") over the `prior` VOD
    ("paper" or "identified") at `observation` ("roll" or "paper"; None: the fastest
    shipped); ValueError naming what is shipped otherwise."""
    check_method(method)
    if prior not in PRIORS:
        raise ValueError(f"unknown prior {prior!r}; valid: {', '.join(PRIORS)}")
    if observation is not None and observation not in OBSERVATIONS:
        raise ValueError(f"unknown observation {observation!r}; valid: {', '.join(OBSERVATIONS)}")
    wanted = OBSERVATIONS if observation is None else (observation,)
    found = [FILES[method, prior, o] for o in wanted if (method, prior, o) in FILES]
    if not found:
        at = "" if observation is None else f" at the {observation} observation"
        shipped = sorted({m for (m, p, o) in FILES if p == prior and o in wanted})
        raise ValueError(
            f"no pretrained {method!r} policy over the {prior} VOD{at}; "
            f"shipped: {', '.join(shipped)}"
        )
    return load_shipped(found[0])


def load_shipped(file: str) -> PretrainedPolicy:
    """The shipped policy in `file` (a name from `shipped_policies()`, current or retired);
    ValueError naming the shipped files otherwise."""
    methods = {f: key[0] for key, f in FILES.items()} | {f: key[0] for f, key in RETIRED.items()}
    if file not in methods:
        raise ValueError(f"no shipped policy file {file!r}; shipped: {', '.join(sorted(methods))}")
    method = methods[file]

    def policy(saved: dict) -> PretrainedPolicy:  # any failure: the file is damaged
        cfg = ExperimentConfig.from_dict(saved["config"])
        obs_size = make_env(method, cfg.env).observation_space.shape[0]
        actor = Actor(
            obs_size, 1, cfg.ddpg.hidden_sizes, cfg.ddpg.batch_norm,
            cfg.ddpg.final_layer_init, torch.Generator().manual_seed(0),
        )  # fmt: skip
        actor.load_state_dict(saved["actor"])  # RuntimeError on other shapes or names
        actor.eval()
        return PretrainedPolicy(method, actor, cfg.env, str(saved["source"]))

    return load_torch(FOLDER / file, use=policy, fix=REINSTALL)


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
