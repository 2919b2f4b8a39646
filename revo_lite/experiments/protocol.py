"""The paper's protocol: step 1, training with periodic evaluation, summarised against VOD.

Protocol (paper, "Experiment Protocol"):

1. Train a method (REVO, REVO+A, REVO+F) with DDPG until N policy updates
   (paper: 90,000; two updates per env step). Every K updates (paper: 5,000)
   and before training, save the networks and evaluate the policy without
   exploration on a fixed set of M random paths (paper: 100). VOD runs on the
   same paths. Repeat for S seeds (paper: 5).
2. Per checkpoint: average velocity over the *successful* episodes, normalised
   by VOD's on the same paths (the paper's y-axis); failure rate and reasons.
3. Further experiments: (a) VOD scaled by 1.00-1.25 (Fig. 7); (b) the best
   checkpoint of each method on 1000 new episodes against VOD, Welch t-test;
   (c) training on a single fixed path, REVO vs REVO+F profiles at chosen
   episodes (Fig. 8); (d) an example path with VOD's and REVO+A's profiles and
   the limit curve (Fig. 4). These are in `revo_lite.experiments.further`.

What to run (methods, seeds, updates, paths, the learner and the environment):
`revo_lite.experiments.config`. The layout of a run directory: `revo_lite.experiments.rundir`.

A killed run loses at most the work since its last checkpoint: `train_run`
resumes from latest.pt (from previous.pt if latest.pt is damaged) and drops
metrics rows newer than it; finished steps are skipped when re-run.
"""

from __future__ import annotations

import json
from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.files import (
    REMEDIES,
    RunFileError,
    atomic_torch_save,
    atomic_write_text,
    write_json,
)
from revo_lite.core.progress import progress_bar
from revo_lite.ddpg import DDPG, make_agent, train
from revo_lite.env import check_method, evaluate, evaluation_paths, make_env
from revo_lite.experiments.batch_train import train_batched
from revo_lite.experiments.checkpoints import load_checkpoint, save_checkpoint
from revo_lite.experiments.config import ExperimentConfig
from revo_lite.experiments.metrics import read_metrics, read_vod_eval, write_metrics
from revo_lite.sim import Path

# ---------------------------------------------------------------------------
# Summaries of evaluations
# ---------------------------------------------------------------------------


def summarise(res: dict, vod_avg_speed: float | None = None) -> dict:
    """Average speed over successful episodes, its ratio to VOD's, failure rate and reasons."""
    ok = res["success"]
    avg = float(np.mean(res["avg_speed"][ok])) if ok.any() else float("nan")
    reasons = {str(r): int(np.sum(res["failure"] == r)) for r in sorted(set(res["failure"])) if r}
    return {
        "avg_speed": avg,
        "norm_speed": avg / vod_avg_speed if vod_avg_speed else float("nan"),
        "failure_rate": float(1.0 - ok.mean()),
        "failures": json.dumps(reasons, sort_keys=True),
        "return": float(np.mean(res["return"])),
    }


def policy_fn(agent: DDPG):
    """The deterministic policy obs (B, d) -> actions (B, 1) used in evaluations."""
    return lambda obs: agent.act(obs, explore=False)


def vod_baseline(out: FsPath, cfg: ExperimentConfig, paths: list[Path]) -> dict:
    """The baseline VOD (`ExperimentConfig.baseline_env`) on the evaluation paths, cached in
    vod_eval.json."""
    target = FsPath(out) / "vod_eval.json"
    if target.exists():
        return read_vod_eval(target)
    res = summarise(evaluate(None, "vod", paths, cfg.baseline_env()))
    write_json(target, res)
    return res


# ---------------------------------------------------------------------------
# 1. Training with periodic evaluation
# ---------------------------------------------------------------------------


def warmup_policy(method: str):
    """Prior-only warm-up for REVO+A (a zero correction: pure VOD); random for the others."""
    if method != "revo+a":
        return None
    return lambda obs: np.zeros(np.shape(obs)[:-1] + (1,), np.float32)  # one obs or a batch


def train_run(
    run_dir: FsPath,
    method: str,
    seed: int,
    cfg: ExperimentConfig,
    vod_avg_speed: float,
    paths: list[Path],
    progress: bool = False,
    position: int = 0,
) -> list[dict]:
    """Train one method/seed with checkpoints + evaluations every `eval_every` updates.

    Resumes from the newest checkpoint that loads (see `load_checkpoint`); returns the
    metrics rows.
    """
    check_method(method)
    run_dir = FsPath(run_dir)
    (run_dir / "policies").mkdir(parents=True, exist_ok=True)
    metrics_file = run_dir / "metrics.csv"
    if (run_dir / "done").exists():
        return read_metrics(metrics_file)
    env = make_env(method, cfg.env)
    obs_dim = env.observation_space.shape[0]
    agent = load_checkpoint(run_dir, cfg.ddpg, obs_dim) or make_agent(cfg.ddpg, env, seed=seed)
    # Rows newer than the checkpoint belong to work that is lost: drop, then redo them.
    rows = [r for r in read_metrics(metrics_file) if r["updates"] <= agent.n_updates]
    if agent.n_updates > 0 and not rows:
        # A trained checkpoint without its evaluations: going on would label the trained
        # policy "0 updates" and overwrite policy_000000.pt with it.
        raise RunFileError(
            f"{metrics_file} is missing or empty but {run_dir} holds a checkpoint at "
            f"{agent.n_updates} updates; {REMEDIES['metrics.csv']}"
        )

    bar = progress_bar(
        total=cfg.updates,
        initial=agent.n_updates,
        desc=f"{method:7s} seed {seed}",
        unit="upd",
        disable=not progress,
        position=position,
        leave=position == 0,
    )

    def checkpoint(agent: DDPG, n_updates: int) -> None:
        atomic_torch_save(
            # "actor" is the policy evaluated here (the averaged actor, if the config has one)
            {"actor": agent.policy_actor.state_dict(), "critic": agent.critic.state_dict()},
            run_dir / "policies" / f"policy_{n_updates:06d}.pt",
        )
        res = evaluate(policy_fn(agent), method, paths, cfg.env)
        rows.append({"updates": n_updates, **summarise(res, vod_avg_speed)})
        write_metrics(metrics_file, rows)
        save_checkpoint(agent, run_dir)  # last: a crash before this redoes this checkpoint
        bar.update(n_updates - bar.n)
        last = rows[-1]
        bar.set_postfix(norm_speed=f"{last['norm_speed']:.3f}", fail=f"{last['failure_rate']:.0%}")

    if not rows:  # the untrained policy, at 0 updates
        checkpoint(agent, 0)
    if cfg.n_envs == 1:
        train(
            env, agent, cfg.updates, callback=checkpoint, eval_every=cfg.eval_every,
            warmup_policy=warmup_policy(method),
        )  # fmt: skip
    else:  # N vehicles at once through the batch-first simulator
        train_batched(
            agent, method, cfg.env, cfg.n_envs, cfg.updates, callback=checkpoint,
            eval_every=cfg.eval_every, warmup_policy=warmup_policy(method),
        )  # fmt: skip
    bar.close()
    atomic_write_text(run_dir / "done", f"{agent.n_updates}\n")
    return rows


def selection_bound(out: FsPath, cfg: ExperimentConfig) -> float:
    """The failure rate a best checkpoint may have under `cfg.selection_rule` (see there);
    "vod" reads VOD's rate on the evaluation paths from `out`/vod_eval.json."""
    if cfg.selection_rule == "absolute":
        return 0.01
    return max(0.01, read_vod_eval(FsPath(out) / "vod_eval.json")["failure_rate"])


def eval_paths(cfg: ExperimentConfig) -> list[Path]:
    """The fixed evaluation paths of every checkpoint."""
    return evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
