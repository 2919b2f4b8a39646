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

The S seeds of a method train together (`train_runs`): one agent of S seeds, whose vehicles
step together and whose networks are updated at once, each seed giving the numbers it
gives alone, in its own run directory. A killed run loses at most the work since its last
checkpoint: `train_runs` resumes from latest.pt (from previous.pt if latest.pt is damaged)
and drops metrics rows newer than it; finished steps are skipped when re-run.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path as FsPath

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from revo_lite.core.files import (
    REMEDIES,
    RunFileError,
    atomic_torch_save,
    atomic_write_text,
    write_json,
)
from revo_lite.core.progress import progress_bar
from revo_lite.ddpg import DDPG, make_agent, stack_agents, train_seeds
from revo_lite.ddpg.training import use_torch_threads
from revo_lite.env import (
    check_method,
    evaluate,
    evaluation_paths,
    make_env,
)
from revo_lite.experiments.batch_train import train_batched
from revo_lite.experiments.checkpoints import load_checkpoint, load_checkpoint_at, save_checkpoint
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


def policy_fn(agent: DDPG, member: int = 0):
    """The deterministic policy obs (B, d) -> actions (B, 1) used in evaluations: seed
    `member`'s (``DDPG.member_policy``)."""
    return agent.member_policy(member)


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


class RunsFailed(RuntimeError):
    """Some runs of a group failed (``runs``: their names, e.g. "revo+a seed 2"), the others
    finished."""

    def __init__(self, runs: list[str], message: str) -> None:
        super().__init__(runs, message)  # (both in args: the error survives pickling)
        self.runs, self.message = runs, message

    def __str__(self) -> str:
        return self.message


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
    """Train one method/seed with checkpoints + evaluations every `eval_every` updates
    (`train_runs` with one seed); returns the metrics rows."""
    return train_runs([run_dir], method, [seed], cfg, vod_avg_speed, paths, progress, position)[0]


def train_runs(
    run_dirs: list[FsPath],
    method: str,
    seeds: list[int],
    cfg: ExperimentConfig,
    vod_avg_speed: float,
    paths: list[Path],
    progress: bool = False,
    position: int = 0,
) -> list[list[dict]]:
    """Train the seeds `seeds` of one method together, seed k in `run_dirs[k]`, with
    checkpoints + evaluations every `eval_every` updates; returns each seed's metrics rows.

    The K seeds are one agent (``ddpg.make_agent(..., seed=seeds)``) trained by
    ``ddpg.train_seeds`` on K vehicles stepping together: each seed gives the numbers it
    gives trained alone (tests/test_seeds.py), and its run directory gets exactly the files
    of a run of its own: metrics.csv, policies/, latest.pt and previous.pt (seed k's own
    checkpoint, which a one-seed run resumes from too), done. A run resumes from its newest
    checkpoint that loads (`load_checkpoint`); the seeds of a group continue together from
    the newest checkpoint all of them have (a run killed while the group was checkpointing
    has the newer one in some seeds only); finished runs are skipped. With `cfg.n_envs` > 1
    (N vehicles per seed) each seed trains on its own (`train_batched`).
    """
    check_method(method)
    run_dirs = [FsPath(d) for d in run_dirs]
    folders = dict(zip(seeds, run_dirs, strict=True))
    env = make_env(method, cfg.env)
    obs_dim = env.observation_space.shape[0]
    rows, agents, failed = {}, {}, {}
    for seed, folder in folders.items():
        (folder / "policies").mkdir(parents=True, exist_ok=True)
        try:
            if (folder / "done").exists():
                rows[seed] = read_metrics(folder / "metrics.csv")
            else:
                agents[seed] = resume_point(folder, cfg, obs_dim)
        except RunFileError as exc:  # this seed's files: the group trains without it
            failed[seed] = exc
    # The seeds to train, grouped by the update count they continue from (one group unless
    # the group was killed mid-checkpoint and no older checkpoint evens it out).
    for group in resume_groups(agents, folders, cfg, obs_dim):
        found = [agents[seed] for seed in group]
        rows |= _train_group([folders[s] for s in group], method, group, found, cfg, env,
                             vod_avg_speed, paths, progress, position)  # fmt: skip
    if failed:
        if len(seeds) == 1:
            raise failed[seeds[0]]
        raise RunsFailed([f"{method} seed {s}" for s in failed],
                         "; ".join(str(exc) for exc in failed.values()))  # fmt: skip
    return [rows[seed] for seed in seeds]


def resume_point(folder: FsPath, cfg: ExperimentConfig, obs_dim: int):
    """The agent of a run's newest checkpoint that loads (None: none yet), after checking
    that its metrics.csv can go on from there."""
    agent = load_checkpoint(folder, cfg.ddpg, obs_dim)
    rows = read_metrics(folder / "metrics.csv")
    if agent is not None and agent.n_updates > 0 and not rows:
        # A trained checkpoint without its evaluations: going on would label the trained
        # policy "0 updates" and overwrite policy_000000.pt with it.
        raise RunFileError(
            f"{folder / 'metrics.csv'} is missing or empty but {folder} holds a checkpoint at "
            f"{agent.n_updates} updates; {REMEDIES['metrics.csv']}"
        )
    return agent


def resume_groups(agents: dict, folders: dict, cfg: ExperimentConfig, obs_dim: int) -> list:
    """The unfinished seeds (the keys of `agents`: seed -> its newest checkpoint's agent, or
    None) grouped by the update count they continue from. Seeds whose newest checkpoint is
    ahead of the others' try their previous one (`load_checkpoint_at`); `agents` is updated
    with the checkpoints chosen. Seeds without a checkpoint start at 0."""
    counts = {seed: 0 if agent is None else agent.n_updates for seed, agent in agents.items()}
    if not counts:
        return []
    common = min(counts.values())
    for seed, count in counts.items():
        if count > common:
            earlier = load_checkpoint_at(folders[seed], common, cfg.ddpg, obs_dim)
            if earlier is not None:
                agents[seed], counts[seed] = earlier, common
    groups: dict[int, list[int]] = {}
    for seed, count in counts.items():
        groups.setdefault(count, []).append(seed)
    return [groups[count] for count in sorted(groups)]


def _train_group(
    run_dirs: list[FsPath],
    method: str,
    seeds: list[int],
    found: list,
    cfg: ExperimentConfig,
    env,
    vod_avg_speed: float,
    paths: list[Path],
    progress: bool,
    position: int,
) -> dict[int, list[dict]]:
    """`train_runs` for seeds that continue from the same update count (`found`: each one's
    checkpoint's agent, or None for a fresh start). A checkpoint at 0 updates is a fresh
    agent (nothing has happened yet), so such a group starts fresh."""
    # The learner's torch threads from the first evaluation on (train() sets them too, but
    # only later): with torch's default of one thread per core, the products of a K-seed
    # batch are split across threads unlike a seed's own, and the untrained policies' scores
    # at 0 updates were no longer bitwise each seed's alone (a 2-core machine, 8e-11 m/s).
    use_torch_threads(cfg.ddpg)
    if any(a is None or a.n_updates == 0 for a in found):
        agent = make_agent(cfg.ddpg, env, seed=tuple(seeds))
    else:
        agent = stack_agents(found)
    # Rows newer than the checkpoint belong to work that is lost: drop, then redo them.
    rows = {}
    for seed, folder in zip(seeds, run_dirs, strict=True):
        rows[seed] = [r for r in read_metrics(folder / "metrics.csv")
                      if r["updates"] <= agent.n_updates]  # fmt: skip
    names = ", ".join(map(str, seeds))
    bar = progress_bar(
        total=cfg.updates,
        initial=agent.n_updates,
        desc=f"{method:7s} seed{'s' if len(seeds) > 1 else ''} {names}",
        unit="upd",
        disable=not progress,
        position=position,
        leave=position == 0,
    )

    def save(members: list[int], n_updates: int) -> None:
        """The checkpoint of the seeds `members`: their evaluations (at once), then per seed
        its policy file, its metrics row and (last: a crash before this redoes the
        checkpoint) its latest.pt."""
        results = evaluate_seeds(agent, method, paths, cfg.env)
        for k in members:
            seed, folder = seeds[k], run_dirs[k]
            # "actor" is the policy evaluated here (the averaged actor, if the config has one)
            atomic_torch_save(agent.policy_state_dict(k),
                              folder / "policies" / f"policy_{n_updates:06d}.pt")  # fmt: skip
            rows[seed].append({"updates": n_updates, **summarise(results[k], vod_avg_speed)})
            write_metrics(folder / "metrics.csv", rows[seed])
            save_checkpoint(agent, folder, member=k)

    def checkpoint(agent: DDPG, n_updates: int) -> None:
        save(list(range(len(seeds))), n_updates)
        bar.update(n_updates - bar.n)
        last = rows[seeds[0]][-1]
        bar.set_postfix(norm_speed=f"{last['norm_speed']:.3f}", fail=f"{last['failure_rate']:.0%}")

    untrained = [k for k, seed in enumerate(seeds) if not rows[seed]]
    if untrained:  # the untrained policies, at 0 updates
        save(untrained, 0)
    if cfg.n_envs == 1:  # the seeds' vehicles step together, one env each
        envs = seed_envs(method, cfg, len(seeds))
        train_seeds(
            envs, agent, cfg.updates, callback=checkpoint, eval_every=cfg.eval_every,
            warmup_policy=warmup_policy(method),
        )  # fmt: skip
    else:  # N vehicles of one seed at once through the batch-first simulator
        if len(seeds) > 1:
            raise ValueError(f"n_envs = {cfg.n_envs} vehicles per seed: train one seed at a time")
        train_batched(
            agent, method, cfg.env, cfg.n_envs, cfg.updates, callback=checkpoint,
            eval_every=cfg.eval_every, warmup_policy=warmup_policy(method),
        )  # fmt: skip
    bar.close()
    for folder in run_dirs:
        atomic_write_text(folder / "done", f"{agent.n_updates}\n")
    return rows


def evaluate_seeds(agent: DDPG, method: str, paths: list[Path], config) -> list[dict]:
    """`evaluate` of every seed's deterministic policy on `paths`, each result exactly the
    one of the seed's own evaluation: for 8 paths or more in one batch of K x P vehicles
    (one simulator step and one forward of the stacked actors for all K; bitwise each
    seed's batch of P: the simulator's batch form is elementwise, and so are the stacked
    networks for B >= 8 rows, ``ddpg/stacked.py``), for fewer seed by seed."""
    k, n = agent.n_members, len(paths)
    if k == 1 or n < 8:
        return [evaluate(policy_fn(agent, m), method, paths, config) for m in range(k)]
    res = evaluate(agent.seeds_policy(), method, list(paths) * k, config)
    return [{key: value[m * n : (m + 1) * n] for key, value in res.items()} for m in range(k)]


def seed_envs(method: str, cfg: ExperimentConfig, k: int) -> SyncVectorEnv:
    """One env of `method` per seed, stepped together (``train_seeds``' vector env).

    Each is the env a run of one seed steps (`make_env`: one vehicle, the simulator's scalar
    form), so that each seed gives the numbers it gives alone, bitwise. The batch-first
    vector env (`env.VelocityControlVectorEnv`, one simulator for all K) steps K >= 6
    vehicles faster, but its numpy arctan2, tan and hypot differ from the scalar form's
    `math` in the last bit (revo_lite/sim/single.py), so its seeds drift from their lone
    runs (benchmarks/studies/k_seeds_equality.py, docs/benchmarks.md)."""
    make = functools.partial(make_env, method, cfg.env)
    return SyncVectorEnv([make] * k, autoreset_mode=AutoresetMode.DISABLED)


def selection_bound(out: FsPath, cfg: ExperimentConfig) -> float:
    """The failure rate a best checkpoint may have under `cfg.selection_rule` (see there);
    "vod" reads VOD's rate on the evaluation paths from `out`/vod_eval.json."""
    if cfg.selection_rule == "absolute":
        return 0.01
    return max(0.01, read_vod_eval(FsPath(out) / "vod_eval.json")["failure_rate"])


def eval_paths(cfg: ExperimentConfig) -> list[Path]:
    """The fixed evaluation paths of every checkpoint."""
    return evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
