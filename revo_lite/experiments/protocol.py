"""The paper's protocol: `ExperimentConfig` and step 1, training with periodic evaluation.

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

The layout of a run directory: `revo_lite.experiments.rundir`.

A killed run loses at most the work since its last checkpoint: `train_run`
resumes from latest.pt (from previous.pt if latest.pt is damaged) and drops
metrics rows newer than it; finished steps are skipped when re-run.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.checks import POSITIVE, Range, check_fields, check_instance
from revo_lite.core.files import (
    REMEDIES,
    RunFileError,
    atomic_torch_save,
    atomic_write_text,
    damaged,
    read_json,
    write_json,
)
from revo_lite.core.progress import progress_bar
from revo_lite.ddpg import DDPG, DDPGConfig, train
from revo_lite.env import EnvConfig, check_method, evaluate, evaluation_paths, make_env
from revo_lite.experiments.batch_train import train_batched
from revo_lite.experiments.rundir import (
    load_checkpoint,
    read_metrics,
    read_run_config,
    save_checkpoint,
    write_metrics,
)
from revo_lite.sim import Path, PathConfig, PursuitConfig, VehicleParams
from revo_lite.vod import VODConfig

LEARNERS = ("revo", "revo+a", "revo+f")
SELECTION_RULES = ("absolute", "vod")  # ExperimentConfig.selection_rule
SEED_MAX = 2**64 - 1  # numpy.random.default_rng and torch.Generator.manual_seed accept 0..2**64-1
SEED = Range(0, SEED_MAX, integer=True)
COUNT = Range(1, math.inf, integer=True)
# Upper bounds that no experiment reaches (the paper: 90,000 updates, 1000 episodes), so that
# a typo (an extra zero or five) is refused instead of allocating or running for days.
MAX_UPDATES, MAX_PATHS, MAX_N_ENVS = 100_000_000, 100_000, 4096
PATHS = Range(1, MAX_PATHS, integer=True)


def _values(name: str, values, allowed: Range, unique: bool = False) -> tuple:
    """`values` as a non-empty tuple, each checked by `allowed` (duplicates refused if
    `unique`: two runs with the same seed would share one folder)."""
    where = f"ExperimentConfig.{name}"
    if not isinstance(values, list | tuple) or not values:
        raise ValueError(f"{where} must be a non-empty list, got {values!r}")
    checked = tuple(allowed.check(f"{where}[{i}]", v) for i, v in enumerate(values))
    if unique and len(set(checked)) < len(checked):
        raise ValueError(f"{where} holds a value twice: {list(checked)}")
    return checked


def _names(name: str, values, valid: tuple[str, ...]) -> tuple[str, ...]:
    """`values` as a non-empty tuple of distinct names out of `valid`."""
    where = f"ExperimentConfig.{name}"
    if not isinstance(values, list | tuple) or not values:
        raise ValueError(f"{where} must be a non-empty list of {', '.join(valid)}, got {values!r}")
    for v in values:
        if not isinstance(v, str) or v not in valid:
            raise ValueError(f"unknown method {v!r} in {where}; valid methods: {', '.join(valid)}")
    if len(set(values)) < len(values):
        raise ValueError(f"{where} names a method twice: {list(values)}")
    return tuple(values)


# Options that were deleted as untested and unused (both were off in every preset). Run
# directories and shipped policies written before still name them, at these values.
RETIRED_OPTIONS = {("vod", "friction_circle"): False, ("pursuit", "course_reference"): False}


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
    vod_factors: tuple[float, ...] = (1.00, 1.05, 1.10, 1.15, 1.20, 1.25)  # Fig. 7
    vod_factor_paths: int = 200  # paths per VOD factor (paper: 100)
    final_episodes: int = 1000  # new episodes for the best checkpoints (paper: 1000)
    final_seed: int = 20_000  # seed of those episodes
    single_path_episodes: tuple[int, ...] = (5, 155, 205, 405)  # Fig. 8 snapshots
    single_path_seed: int = 7  # seed of the single fixed path
    # Vehicles driven at once while training (revo_lite.experiments.batch_train): 1 = one env, the
    # paper's schedule; N > 1 gives N transitions per step of the batch, each followed by
    # ddpg.updates_per_step updates as with one env: the same learning per transition, faster
    # (see batch_train for the policy lag this brings).
    n_envs: int = 1
    # The best-checkpoint rule: the fastest checkpoint failing on at most ... of the
    # evaluation paths. "absolute": 1 % (the learners issue's reading of the paper's "high
    # velocity and low failure rates"). "vod": max(1 %, VOD's own failure rate on the same
    # paths), so that a pick need not be *safer* than the baseline it is compared with (VOD
    # fails on 2 of the paper preset's 100 paths). The final check on new episodes is the
    # same for both.
    selection_rule: str = "absolute"
    # The VOD that speeds are normalised by and compared with (checkpoint evaluations, the
    # final test, Fig. 4, 7, 8): None = env.vod, the prior REVO+A and REVO+F use (every
    # preset of the paper's protocol). Set when the prior is not the paper's VOD (the
    # `identified_prior*` presets: REVO+A over VODConfig.identified(), compared with the
    # paper's VODConfig()), so that "x VOD" keeps meaning the paper's VOD.
    baseline_vod: VODConfig | None = None

    def __post_init__(self) -> None:
        # One schema for the CLI's presets, sweep files and config.json alike: exact types
        # (a bool is not a number, a count is a whole number), finite, in range, so that a
        # bad value is refused with its field's name before anything is written.
        check_instance("ExperimentConfig.ddpg", self.ddpg, DDPGConfig)
        check_instance("ExperimentConfig.env", self.env, EnvConfig)
        check_fields(
            self,
            {
                "updates": Range(1, MAX_UPDATES, integer=True),
                "eval_every": COUNT,
                **dict.fromkeys(("eval_paths", "vod_factor_paths", "final_episodes"), PATHS),
                **dict.fromkeys(("eval_seed", "final_seed", "single_path_seed"), SEED),
                "n_envs": Range(1, MAX_N_ENVS, integer=True),
            },
        )
        if not isinstance(self.preset, str):
            raise ValueError(f"ExperimentConfig.preset must be a name, got {self.preset!r}")
        object.__setattr__(self, "methods", _names("methods", self.methods, LEARNERS))
        object.__setattr__(self, "seeds", _values("seeds", self.seeds, SEED, unique=True))
        object.__setattr__(self, "vod_factors", _values("vod_factors", self.vod_factors, POSITIVE))
        episodes = _values("single_path_episodes", self.single_path_episodes, PATHS)
        object.__setattr__(self, "single_path_episodes", episodes)
        if self.updates % self.eval_every:
            raise ValueError(
                f"ExperimentConfig.updates ({self.updates}) must be a multiple of eval_every "
                f"({self.eval_every})"
            )
        if self.selection_rule not in SELECTION_RULES:
            valid = ", ".join(SELECTION_RULES)
            raise ValueError(f"unknown selection_rule {self.selection_rule!r}; valid: {valid}")
        if self.baseline_vod is not None and not isinstance(self.baseline_vod, VODConfig):
            raise ValueError(f"baseline_vod must be a VODConfig or None, got {self.baseline_vod!r}")

    @classmethod
    def paper(cls) -> ExperimentConfig:
        return cls()

    @staticmethod
    def small_ddpg() -> DDPGConfig:
        """The learner of the `smoke` preset and the base of the `gamma95*` presets (and so of
        `quick`): DDPGConfig.quick() (64/64 nets, Gaussian noise) with the paper's two
        updates per step, 500 prior-only warm-up steps and actor lr 1e-4: with 1e-3 the
        REVO+A actor ran past the roll limit (55-70 % failures at 6k updates, vs 0 % with
        1e-4; one seed, 20 paths)."""
        return replace(DDPGConfig.quick(), updates_per_step=2, warmup_steps=500, actor_lr=1e-4)

    @classmethod
    def smoke(cls) -> ExperimentConfig:
        """The whole pipeline on a 2-core CPU in about 2 minutes: 6,000 updates, 2 seeds,
        checkpoints every 1,000 on 30 paths, the small DDPG. Far too short for a learner to
        beat VOD (docs/results.md section 1); for trying the commands, the figures and
        exercises. It was the `quick` preset until 2026-12-15."""
        return cls(
            preset="smoke",
            seeds=(0, 1),
            updates=6_000,
            eval_every=1_000,
            eval_paths=30,
            ddpg=cls.small_ddpg(),
            vod_factor_paths=100,
            final_episodes=200,
            single_path_episodes=(2, 10, 20, 40),
        )

    @classmethod
    def quick(cls) -> ExperimentConfig:
        """The paper's story on a 2-core CPU in under 10 minutes: the `gamma95_avg_n3_roll`
        learner and environment for 25,000 updates, 2 seeds, checkpoints every 2,500.

        Checkpoints are selected on 300 paths of the protocol's set, not 100: on the first
        100, VOD itself rolls on 2, and the young REVO+A fails exactly where VOD does, so
        the <= 1 % rule there asks a pick to be safer than VOD; on 300 (VOD: 3 failures)
        it asks it to be as safe. Measured (docs/results.md sections 1 and 4.9; 5 min 4 s with
        `--jobs 2` on the idle 2-core machine): REVO+A's pick 1.023x VOD at 1.0 % failures
        on the 200 new episodes (VOD 0.5 %); on a fresh set of 1000 paths 1.023x at 1.4 %
        (VOD 0.4 %).
        """
        learner = cls.gamma95_avg_n3_roll()
        return replace(
            cls.smoke(),
            preset="quick",
            updates=25_000,
            eval_every=2_500,
            eval_paths=300,
            ddpg=learner.ddpg,
            env=learner.env,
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
        return cls(preset="gamma95", ddpg=replace(cls.small_ddpg(), gamma=0.95))

    @classmethod
    def gamma95_avg(cls) -> ExperimentConfig:
        """`gamma95` with a Polyak-averaged evaluation actor (DDPGConfig.policy_average_tau
        = 2e-4: an exponential average over about 5,000 updates, the checkpoint interval).

        Exploration and learning are bitwise those of `gamma95` (the average only decides
        which actor is evaluated, checkpointed and shipped); the online actor swings by
        5-15 % between checkpoints, its average much less. Measured (REVO+A, 3 seeds, 300
        held-out paths; docs/results.md section 4.6): best checkpoints 1.011-1.069x VOD
        (median 1.040x) at 1.0-4.0 % failures (median 1.0 %), against 1.001-1.036x for the
        same seeds' online actors.
        """
        base = cls.gamma95()
        return replace(base, preset="gamma95_avg", ddpg=replace(base.ddpg, policy_average_tau=2e-4))

    @classmethod
    def gamma95_avg_n3(cls) -> ExperimentConfig:
        """`gamma95_avg` with 3-step returns in the critic's target (DDPGConfig.n_step = 3;
        Sutton & Barto 2018, Sec. 7.1; as in D4PG, Barth-Maron et al. 2018, without an
        off-policy correction).

        Measured (REVO+A, 3 seeds, 100 selection paths; docs/results.md section 4.7): the
        median over seeds reaches 1.02x VOD at 20k updates instead of 55k and stays at
        VOD's failure rate (<= 3 %) at every checkpoint, against 7-11 % at three
        checkpoints without; it plateaus lower (1.03-1.04x at 90k against 1.06x).
        """
        base = cls.gamma95_avg()
        return replace(base, preset="gamma95_avg_n3", ddpg=replace(base.ddpg, n_step=3))

    @classmethod
    def gamma95_avg_n3_roll(cls) -> ExperimentConfig:
        """`gamma95_avg_n3` with the roll angle and rate in the observation
        (EnvConfig.observe_roll: without them the task is partially observable, and the
        failures near the speed frontier are roll overshoots the agent cannot see).

        Measured (REVO+A, 3 seeds, 300 held-out paths; docs/results.md section 4.8): best
        checkpoints 0.989-1.055x VOD (median 1.049x) at 0.7-1.7 % failures (median 0.7 %),
        against 0.993-1.042x (median 1.000x) without the roll features. The full protocol
        (5 seeds, `reproduce --jobs 2`, 1 h 08 min): best checkpoints on 1000 new episodes
        REVO+A 1.075x at 0.4 %, REVO 1.064x at 0.0 %, REVO+F 1.054x at 0.2 % (VOD 0.9 %);
        the same on a fresh set. The paper's state has no roll: this is revo_lite's option.
        """
        base = cls.gamma95_avg_n3()
        return replace(base, preset="gamma95_avg_n3_roll", env=replace(base.env, observe_roll=True))

    @classmethod
    def identified_prior(cls) -> ExperimentConfig:
        """`gamma95_avg_n3_roll` with REVO+A's prior the identified VOD
        (env.vod = VODConfig.identified(): a speed-dependent lateral limit identified from
        the simulator, and a plan ending at the speed a 20 m straight beyond P_s allows),
        while speeds are still normalised by the paper's VOD (baseline_vod = VODConfig()).

        The identified VOD alone drives 1.102x the paper VOD at 0.2 % failures on 1000
        fresh paths (benchmarks/studies/room_identified_vod.py). REVO+F sees the identified
        tau_VOD too; REVO does not use a prior.
        """
        base = cls.gamma95_avg_n3_roll()
        return replace(
            base,
            preset="identified_prior",
            env=replace(base.env, vod=VODConfig.identified()),
            baseline_vod=VODConfig(),
        )

    @classmethod
    def identified_prior_paper_obs(cls) -> ExperimentConfig:
        """`identified_prior` at the paper's observation {v, P_s} (observe_roll off): the
        `gamma95_avg_n3` learner over the identified VOD."""
        base = cls.identified_prior()
        return replace(
            base,
            preset="identified_prior_paper_obs",
            env=replace(base.env, observe_roll=False),
        )

    def baseline_env(self) -> EnvConfig:
        """The environment the baseline VOD runs in: env, with baseline_vod if set."""
        if self.baseline_vod is None:
            return self.env
        return replace(self.env, vod=self.baseline_vod)

    PRESETS = (
        "paper", "quick", "smoke",
        "gamma95", "gamma95_avg", "gamma95_avg_n3", "gamma95_avg_n3_roll",
        "identified_prior", "identified_prior_paper_obs",
    )  # fmt: skip

    @classmethod
    def preset_named(cls, name: str) -> ExperimentConfig:
        if name not in cls.PRESETS:
            raise ValueError(f"unknown preset {name!r}; valid presets: {', '.join(cls.PRESETS)}")
        return getattr(cls, name)()

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, d: dict) -> ExperimentConfig:
        """Inverse of `to_dict` (tuples restored; nested env config rebuilt). Options that
        were removed (`RETIRED_OPTIONS`) are accepted at the value every run had; a config
        written before `baseline_vod` existed has none (the baseline is env.vod)."""
        d = dict(d)
        baseline = d.pop("baseline_vod", None)
        e = dict(d.pop("env"))
        e["pursuit"], e["vod"] = dict(e["pursuit"]), dict(e["vod"])
        for (section, name), value in RETIRED_OPTIONS.items():
            if e[section].pop(name, value) != value:
                raise ValueError(f"env.{section}.{name} was removed; only {value} is supported")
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
        return cls(
            ddpg=DDPGConfig.from_dict(ddpg),  # (accepts the retired ddpg.eval_every)
            env=env,
            baseline_vod=None if baseline is None else VODConfig(**baseline),
            **d,
        )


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


def read_vod_eval(path: FsPath) -> dict:
    """vod_eval.json, range-checked: every later speed is divided by its avg_speed (a real
    number > 0, or null where VOD failed on every path), and failure_rate is a rate."""
    path = FsPath(path)
    vod = read_json(path, keys=("avg_speed", "failure_rate"))
    speed, rate = vod["avg_speed"], vod["failure_rate"]
    if speed is not None and not _is_real(speed, 0.0, math.inf, low_open=True):
        raise damaged(path, f"avg_speed {speed!r} is not a speed > 0 m/s")
    if not _is_real(rate, 0.0, 1.0):
        raise damaged(path, f"failure_rate {rate!r} is not a rate in [0, 1]")
    return vod


def _is_real(value, low: float, high: float, low_open: bool = False) -> bool:
    try:
        Range(low, high, low_open=low_open).check("", value)
    except ValueError:
        return False
    return True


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
    agent = load_checkpoint(run_dir, cfg.ddpg, obs_dim) or DDPG.from_env(env, cfg.ddpg, seed=seed)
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


def load_config(out: FsPath) -> ExperimentConfig:
    """The ExperimentConfig in `out`/config.json (a RunFileError if it is not one)."""
    return read_run_config(out, ExperimentConfig.from_dict)


def eval_paths(cfg: ExperimentConfig) -> list[Path]:
    """The fixed evaluation paths of every checkpoint."""
    return evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
