"""The paper's experiments ("Experimental Results"), as functions that write a run directory.

Protocol (paper, "Experiment Protocol"):

1. Train a method (REVO, REVO+A, REVO+F) with DDPG until N policy updates
   (paper: 90,000; two updates per env step). Every K updates (paper: 5,000)
   and before training, save the networks and evaluate the policy without
   exploration on a fixed set of M random paths (paper: 100). VOD runs on the
   same paths. Repeat for S seeds (paper: 5).
2. Per checkpoint: average velocity over the *successful* episodes, normalised
   by VOD's on the same paths (the paper's y-axis); failure rate and reasons.
3. Further experiments: (a) VOD scaled by 1.00-1.25 (Fig. 8); (b) the best
   checkpoint of each method on 1000 new episodes against VOD, Welch t-test;
   (c) training on a single fixed path, REVO vs REVO+F profiles at chosen
   episodes (Fig. 9); (d) an example path with VOD's and REVO+A's profiles and
   the limit curve (Fig. 4).

Layout of a run directory (all files written atomically: temp file + rename)::

    config.json            ExperimentConfig + package version + git commit
    .lock                  held by the process writing the directory (runfiles.run_lock)
    vod_eval.json          VOD on the evaluation paths
    runs/<method>_seed<s>/ metrics.csv, latest.pt (full resumable state) and
                           previous.pt (the checkpoint before it),
                           policies/policy_<updates>.pt (actor + critic weights)
    vod_factors.json, final.json, single_path.json, example.json
    figures/*.png, summary.md   (revo_lite.experiments.report)
    done                   written last: the run is finished

A killed run loses at most the work since its last checkpoint: `train_run`
resumes from latest.pt (from previous.pt if latest.pt is damaged) and drops
metrics rows newer than it; finished steps are skipped when re-run.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path as FsPath

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from revo_lite.core.files import (  # noqa: F401  (re-exported: the run-directory helpers)
    REMEDIES,
    RunFileError,
    atomic_torch_save,
    atomic_write_text,
    load_torch,
    open_run_dir,
    prepare_dir,
    read_json,
    read_metrics,
    write_json,
    write_metrics,
)
from revo_lite.ddpg import DDPG, DDPGConfig, train
from revo_lite.env.environment import EnvConfig
from revo_lite.env.methods import check_method, evaluate, evaluation_paths, make_env
from revo_lite.experiments.batch_train import train_batched
from revo_lite.sim.paths import Path
from revo_lite.vod import VODConfig, velocity_limit_curve

LEARNERS = ("revo", "revo+a", "revo+f")
SEED_MAX = 2**64 - 1  # numpy.random.default_rng and torch.Generator.manual_seed accept 0..2**64-1


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: which methods, how long, how it is evaluated."""

    preset: str = "paper"  # name of the preset this came from
    methods: tuple[str, ...] = LEARNERS  # learners to train
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)  # training repetitions (paper: 5)
    updates: int = 90_000  # policy updates per training run (paper: 90,000)
    eval_every: int = 5_000  # updates between checkpoints (paper: 5,000)
    eval_paths: int = 100  # evaluation paths per checkpoint (paper: 100)
    eval_seed: int = 10_000  # seed of the fixed evaluation paths
    ddpg: DDPGConfig = field(default_factory=DDPGConfig.paper)  # the learner
    env: EnvConfig = field(default_factory=EnvConfig)  # the environment
    vod_factors: tuple[float, ...] = (1.00, 1.05, 1.10, 1.15, 1.20, 1.25)  # Fig. 8
    vod_factor_paths: int = 200  # paths per VOD factor (paper: 100)
    final_episodes: int = 1000  # new episodes for the best checkpoints (paper: 1000)
    final_seed: int = 20_000  # seed of those episodes
    single_path_episodes: tuple[int, ...] = (5, 155, 205, 405)  # Fig. 9 snapshots
    single_path_seed: int = 7  # seed of the single fixed path
    # Vehicles driven at once while training (revo_lite.experiments.batch_train): 1 = one env, the
    # paper's schedule; N > 1 gives N transitions per step of the batch, so N times the
    # experience for the same number of updates (a remedy, see docs/results.md).
    n_envs: int = 1

    def __post_init__(self) -> None:
        for m in self.methods:
            if m not in LEARNERS:
                raise ValueError(f"unknown method {m!r}; valid methods: {', '.join(LEARNERS)}")
        for name in ("updates", "eval_every", "eval_paths", "vod_factor_paths", "final_episodes"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.updates % self.eval_every:
            raise ValueError("updates must be a multiple of eval_every")
        if not self.seeds:
            raise ValueError("need at least one seed")
        if not (isinstance(self.n_envs, int) and self.n_envs >= 1):
            raise ValueError(f"n_envs must be an int >= 1, got {self.n_envs!r}")
        for s in self.seeds:  # the range numpy's and torch's generators accept
            if not (isinstance(s, int | np.integer) and 0 <= s <= SEED_MAX):
                raise ValueError(f"a seed must be an integer from 0 to 2**64 - 1, got {s!r}")

    @classmethod
    def paper(cls) -> ExperimentConfig:
        return cls()

    @classmethod
    def quick(cls) -> ExperimentConfig:
        """The same story on a 2-core CPU in minutes: fewer updates, seeds, paths; small nets."""
        return cls(
            preset="quick",
            seeds=(0, 1),
            updates=6_000,
            eval_every=1_000,
            eval_paths=30,
            # DDPGConfig.quick() with the paper's two updates per step and actor lr 1e-4: with
            # 1e-3 the REVO+A actor ran past the roll limit (55-70 % failures at 6k updates,
            # vs 0 % with 1e-4; one seed, 20 paths).
            ddpg=replace(DDPGConfig.quick(), updates_per_step=2, warmup_steps=500, actor_lr=1e-4),
            vod_factor_paths=100,
            final_episodes=200,
            single_path_episodes=(2, 10, 20, 40),
        )

    @classmethod
    def gamma95(cls) -> ExperimentConfig:
        """The paper's protocol (90k updates, 5 seeds, checkpoints every 5k on 100 paths)
        with the quick preset's DDPG and a discount of 0.95 instead of 0.99.

        Why 0.95: with 0.99 the critic's error against the returns the policy really gets
        was ~50x the value it assigned to the agent's correction (rms ~1 against ~0.02;
        docs/results.md, section 4.4); with 0.95 (a 4 s horizon instead of 20 s: enough
        to brake for any curve in the look-ahead) its rms error fell to ~0.2 on Q ~ 2, and
        REVO+A learned to cruise above VOD's 17.7 m/s on straights. Measured (REVO+A, 5
        seeds, docs/results.md section 4.5): best checkpoints 1.001-1.038x VOD (median
        1.036x) at 0.3-3.7 % failures (median 1.0 %) on 300 held-out paths; on 1000 fresh
        paths the rule's pick reaches 1.037x at 0.1 % failures, Welch p = 9e-12. REVO+F
        (4 seeds) 1.018-1.031x, at <= 1 % failures in 2 of 4; REVO up to 1.06x but at
        1-3 % failures.
        The paper's 1.05-1.10x at < 1 % is not reached.
        """
        quick = cls.quick().ddpg
        return cls(preset="gamma95", ddpg=replace(quick, gamma=0.95))

    PRESETS = ("paper", "quick", "gamma95")

    @classmethod
    def preset_named(cls, name: str) -> ExperimentConfig:
        if name not in cls.PRESETS:
            raise ValueError(f"unknown preset {name!r}; valid presets: {', '.join(cls.PRESETS)}")
        return getattr(cls, name)()

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, d: dict) -> ExperimentConfig:
        """Inverse of `to_dict` (tuples restored; nested env config rebuilt)."""
        from revo_lite.sim.params import VehicleParams
        from revo_lite.sim.paths import PathConfig
        from revo_lite.sim.pursuit import PursuitConfig

        d = dict(d)
        e = dict(d.pop("env"))
        env = EnvConfig(
            params=VehicleParams(**e.pop("params")),
            path=PathConfig(**e.pop("path")),
            pursuit=PursuitConfig(**e.pop("pursuit")),
            vod=VODConfig(**e.pop("vod")),
            **e,
        )
        ddpg = dict(d.pop("ddpg"))
        ddpg["hidden_sizes"] = tuple(ddpg["hidden_sizes"])
        tuples = ("methods", "seeds", "vod_factors", "single_path_episodes")
        d = {k: tuple(v) if k in tuples else v for k, v in d.items()}
        return cls(ddpg=DDPGConfig(**ddpg), env=env, **d)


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
    """VOD on the evaluation paths, cached in vod_eval.json."""
    target = FsPath(out) / "vod_eval.json"
    if target.exists():
        return read_json(target, keys=("avg_speed", "failure_rate"))
    res = summarise(evaluate(None, "vod", paths, cfg.env))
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
    ddpg_cfg = replace(cfg.ddpg, eval_every=cfg.eval_every)
    env = make_env(method, cfg.env)
    agent = load_checkpoint(run_dir) or DDPG.from_env(env, ddpg_cfg, seed=seed)
    # Rows newer than the checkpoint belong to work that is lost: drop, then redo them.
    rows = [r for r in read_metrics(metrics_file) if r["updates"] <= agent.n_updates]
    if agent.n_updates > 0 and not rows:
        # A trained checkpoint without its evaluations: going on would label the trained
        # policy "0 updates" and overwrite policy_000000.pt with it.
        raise RunFileError(
            f"{metrics_file} is missing or empty but {run_dir} holds a checkpoint at "
            f"{agent.n_updates} updates; {REMEDIES['metrics.csv']}"
        )

    bar = tqdm(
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
        train(env, agent, cfg.updates, callback=checkpoint, warmup_policy=warmup_policy(method))
    else:  # N vehicles at once through the batch-first simulator
        train_batched(
            agent, method, cfg.env, cfg.n_envs, cfg.updates, callback=checkpoint,
            warmup_policy=warmup_policy(method),
        )  # fmt: skip
    bar.close()
    atomic_write_text(run_dir / "done", f"{agent.n_updates}\n")
    return rows


CHECKPOINTS = ("latest.pt", "previous.pt")  # newest first


def save_checkpoint(agent: DDPG, run_dir: FsPath) -> None:
    """Write latest.pt, keeping the checkpoint before it as previous.pt.

    A file can be damaged after it was written (a disk error, a copy cut short); then the
    run resumes from previous.pt. The old latest.pt becomes previous.pt through a hard
    link made *before* the new latest.pt replaces it, so at every instant latest.pt is a
    complete checkpoint (file systems without hard links get a copy instead)."""
    latest, previous = FsPath(run_dir) / CHECKPOINTS[0], FsPath(run_dir) / CHECKPOINTS[1]
    if latest.exists():
        link = previous.with_name(f".{previous.name}-link.tmp")  # a temp file: see runfiles
        link.unlink(missing_ok=True)
        try:
            os.link(latest, link)
        except OSError:
            shutil.copyfile(latest, link)
        os.replace(link, previous)
    agent.save(latest)


def load_checkpoint(run_dir: FsPath) -> DDPG | None:
    """The newest checkpoint of `run_dir` that loads; None if there is none yet.

    A damaged latest.pt is renamed latest.pt.damaged (kept for inspection; the next
    checkpoint must not turn it into previous.pt) and the run resumes from previous.pt,
    with a warning on stderr. If no checkpoint loads, a RunFileError says what to do."""
    damaged = []
    for name in CHECKPOINTS:
        path = FsPath(run_dir) / name
        if not path.exists():
            continue
        try:
            agent = DDPG.load(path)
        except RunFileError as exc:
            damaged.append((path, exc))
            continue
        for bad, exc in damaged:
            os.replace(bad, bad.with_name(bad.name + ".damaged"))
            print(
                f"revo-lite: warning: {exc}; resuming from {path.name} "
                f"({agent.n_updates} updates) instead, {bad.name} kept as {bad.name}.damaged",
                file=sys.stderr,
            )
        return agent
    if damaged:
        problems = "; ".join(exc.problem for _, exc in damaged)
        names = " and ".join(p.name for p, _ in damaged)
        raise RunFileError(
            f"no checkpoint in {run_dir} loads ({problems}); delete {names} and run again "
            "with --resume to train this run from the start"
        )
    return None


def load_policy(run_dir: FsPath, method: str, updates: int, cfg: ExperimentConfig) -> DDPG:
    """A DDPG agent with the networks saved at `updates` (for evaluation only)."""
    env = make_env(method, cfg.env)
    agent = DDPG.from_env(env, replace(cfg.ddpg, buffer_size=cfg.ddpg.batch_size), seed=0)

    def use(weights: dict) -> DDPG:
        agent.policy_actor.load_state_dict(weights["actor"])
        agent.critic.load_state_dict(weights["critic"])
        return agent

    return load_torch(FsPath(run_dir) / "policies" / f"policy_{updates:06d}.pt", use)


# ---------------------------------------------------------------------------
# 3. The further experiments
# ---------------------------------------------------------------------------


def vod_factor_experiment(cfg: ExperimentConfig) -> list[dict]:
    """(a) Fig. 8: VOD with its velocity scaled by each factor, on the same paths."""
    paths = evaluation_paths(cfg.vod_factor_paths, cfg.eval_seed + 1, cfg.env)
    rows = []
    for f in cfg.vod_factors:
        env_cfg = replace(cfg.env, vod=replace(cfg.env.vod, speed_factor=f))
        rows.append({"factor": f, **summarise(evaluate(None, "vod", paths, env_cfg))})
    return rows


def best_checkpoint(rows_by_seed: dict[int, list[dict]], max_failure: float = 0.01):
    """(seed, updates) with the highest normalised speed among checkpoints failing on at most
    `max_failure` of the evaluation paths (the least-failing ones if none qualifies)."""
    cands = [(s, r) for s, rows in rows_by_seed.items() for r in rows]
    lowest = min(r["failure_rate"] for _, r in cands)
    # 1e-9 of slack: a rate is stored as 1 - successes / n, and 1 - 99/100 is
    # 0.010000000000000009 in floats, which would exclude exactly 1 % from "<= 1 %".
    bound = max(max_failure, lowest) + 1e-9
    allowed = [(s, r) for s, r in cands if r["failure_rate"] <= bound]
    s, r = max(allowed, key=lambda sr: (np.nan_to_num(sr[1]["norm_speed"]), -sr[1]["updates"]))
    return s, r["updates"]


def final_evaluation(out: FsPath, cfg: ExperimentConfig, best: dict) -> dict:
    """(b) Best checkpoints on `final_episodes` new paths vs VOD, with Welch's t-test."""
    from scipy.stats import ttest_ind

    # Load every policy first: a damaged file fails before minutes of evaluation.
    agents = {
        method: load_policy(FsPath(out) / "runs" / f"{method}_seed{seed}", method, updates, cfg)
        for method, (seed, updates) in best.items()
    }
    paths = evaluation_paths(cfg.final_episodes, cfg.final_seed, cfg.env)
    vod = evaluate(None, "vod", paths, cfg.env)
    vod_ok = vod["avg_speed"][vod["success"]]
    result = {"episodes": cfg.final_episodes, "vod": summarise(vod)}
    for method, (seed, updates) in best.items():
        agent = agents[method]
        res = evaluate(policy_fn(agent), method, paths, cfg.env)
        ok = res["avg_speed"][res["success"]]
        test = ttest_ind(ok, vod_ok, equal_var=False) if len(ok) > 1 else None
        result[method] = {
            "seed": seed,
            "updates": updates,
            **summarise(res, float(np.mean(vod_ok))),
            "t_statistic": float(test.statistic) if test else float("nan"),
            "p_value": float(test.pvalue) if test else float("nan"),
        }
    return result


class FixedPath(gym.Wrapper):
    """Every reset drives the same path (the paper's single-path experiment), and the
    speed profile of every episode is recorded (distance [m], speed [m/s])."""

    def __init__(self, env: gym.Env, path: Path) -> None:
        super().__init__(env)
        self.fixed_path = path
        self.episodes: list[tuple[list[float], list[float]]] = []

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options={"path": self.fixed_path})
        self.episodes.append(([info["distance"]], [info["speed"]]))
        return obs, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        self.episodes[-1][0].append(info["distance"])
        self.episodes[-1][1].append(info["speed"])
        return obs, r, term, trunc, info


class _EnoughEpisodes(Exception):
    """Raised by the single-path callback to end training once the last snapshot is driven."""


def single_path_experiment(cfg: ExperimentConfig, method: str, seed: int = 0) -> dict:
    """(c) Train on one fixed path; return the profiles of the chosen training episodes
    (exploration on, as the paper's Fig. 9 shows the learning process)."""
    path = evaluation_paths(1, cfg.single_path_seed, cfg.env)[0]
    env = FixedPath(make_env(method, cfg.env), path)
    wanted = max(cfg.single_path_episodes)
    agent = DDPG.from_env(env, replace(cfg.ddpg, eval_every=cfg.ddpg.updates_per_step), seed=seed)

    def stop_when_done(agent: DDPG, n_updates: int) -> None:
        if len(env.episodes) > wanted:  # episode `wanted` is complete once the next began
            raise _EnoughEpisodes

    # An upper bound: every episode lasts at most episode_steps steps.
    budget = (wanted + 1) * cfg.env.episode_steps * cfg.ddpg.updates_per_step
    try:
        train(env, agent, budget, callback=stop_when_done, warmup_policy=warmup_policy(method))
    except _EnoughEpisodes:
        pass
    return {
        str(k): {"distance": env.episodes[k - 1][0], "speed": env.episodes[k - 1][1]}
        for k in cfg.single_path_episodes
        if k <= len(env.episodes)
    }


def single_path_vod(cfg: ExperimentConfig) -> dict:
    """VOD's profile on the single fixed path (the reference line of Fig. 9)."""
    path = evaluation_paths(1, cfg.single_path_seed, cfg.env)[0]
    res = evaluate(None, "vod", [path], cfg.env, record=True)
    return {"distance": res["s_trace"][0].tolist(), "speed": res["speed_trace"][0].tolist()}


def example_profiles(out: FsPath, cfg: ExperimentConfig, best_revo_a) -> dict:
    """(d) Fig. 4: one evaluation path, VOD's and a trained REVO+A's profiles, limit curve."""
    path = evaluation_paths(1, cfg.eval_seed, cfg.env)[0]
    vod = evaluate(None, "vod", [path], cfg.env, record=True)
    data = {
        "path": path.points.tolist(),
        "s": path.s.tolist(),
        "v_limit": velocity_limit_curve(path.curvature, cfg.env.params).tolist(),
        "v_limit_vod": velocity_limit_curve(
            path.curvature, cfg.env.params, lateral_margin=cfg.env.vod.lateral_margin
        ).tolist(),
        "vod": {"s": vod["s_trace"][0].tolist(), "speed": vod["speed_trace"][0].tolist()},
    }
    if best_revo_a is not None:
        seed, updates = best_revo_a
        agent = load_policy(FsPath(out) / "runs" / f"revo+a_seed{seed}", "revo+a", updates, cfg)
        res = evaluate(policy_fn(agent), "revo+a", [path], cfg.env, record=True)
        data["revo+a"] = {"s": res["s_trace"][0].tolist(), "speed": res["speed_trace"][0].tolist()}
    return data
