"""`ExperimentConfig`: one experiment of the paper's protocol, its presets, its config.json.

One schema for the CLI's presets, sweep files and config.json alike: every field is checked
in `__post_init__` (exact types, finite, in range), so that a bad value is refused with its
field's name before anything is written. `to_dict` is what a run directory's config.json
holds; `from_dict` reads it back (`load_config`).

The presets are the paper's protocol (`paper`), two short ones for trying the pipeline
(`smoke`, `quick`), and a chain of learners, each one change on top of the one before it
(`gamma95` -> `gamma95_avg` -> `gamma95_avg_n3` -> `gamma95_avg_n3_roll` ->
`identified_prior`). What each of them measured: docs/results.md, the section named in
its docstring.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path as FsPath

from revo_lite.core.checks import POSITIVE, SEED_MAX, Range, check_fields, check_instance
from revo_lite.ddpg import DDPGConfig
from revo_lite.env import LEARNERS, EnvConfig
from revo_lite.experiments.preset_names import PRESETS
from revo_lite.experiments.rundir import UnknownFieldsError, read_run_config
from revo_lite.sim import PathConfig, PursuitConfig, VehicleParams
from revo_lite.vod import VODConfig

SELECTION_RULES = ("absolute", "vod")  # ExperimentConfig.selection_rule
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
    # evaluation paths. "absolute": 1 % (revo_lite's reading of the paper's "high velocity
    # and low failure rates"). "vod": max(1 %, VOD's own failure rate on the same paths), so
    # that a pick need not be *safer* than the baseline it is compared with. The final check
    # on new episodes is the same for both.
    selection_rule: str = "absolute"
    # The VOD that speeds are normalised by and compared with (checkpoint evaluations, the
    # final test, Fig. 4, 7, 8): None = env.vod, the prior REVO+A and REVO+F use (every
    # preset of the paper's protocol). Set when the prior is not the paper's VOD (the
    # `identified_prior*` presets: REVO+A over VODConfig.identified(), compared with the
    # paper's VODConfig()), so that "x VOD" keeps meaning the paper's VOD.
    baseline_vod: VODConfig | None = None

    def __post_init__(self) -> None:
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
        updates per step, 500 prior-only warm-up steps and actor lr 1e-4 (with 1e-3 the
        REVO+A actor runs past the roll limit)."""
        return replace(DDPGConfig.quick(), updates_per_step=2, warmup_steps=500, actor_lr=1e-4)

    @classmethod
    def smoke(cls) -> ExperimentConfig:
        """The whole pipeline in minutes on a 2-core CPU: 6,000 updates, 2 seeds, checkpoints
        every 1,000 on 30 paths, the small DDPG. Far too short for a learner to beat VOD;
        for trying the commands, the figures and exercises (docs/results.md section 2)."""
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
        """The paper's two headline learners in one lab session on a 2-core CPU: REVO+A and
        REVO with the `gamma95_avg_n3_roll` learner and environment, all 5 seeds, 50,000
        updates, checkpoints every 2,500.

        The 5 seeds of a method train together (one agent of 5 stacked networks, each seed
        the numbers it gives alone: `protocol.train_runs`), so a method costs about what 3
        seeds cost one at a time: 8.2-12.1 min for the preset on 2 idle cores of an AMD
        EPYC machine with 2.1-3.1 ms single-seed updates (by its speed), 23 min 24 s on one
        with 6.2 ms updates (docs/benchmarks.md). REVO+F, the third learner, is left to
        the full presets: with two methods the two cores each train one.

        Checkpoints are selected on 300 paths of the protocol's set, not 100: on the first
        100, VOD itself rolls on 2, and the young REVO+A fails exactly where VOD does, so
        the <= 1 % rule there asks a pick to be safer than VOD; on 300 (VOD: 3 failures)
        it asks it to be as safe (docs/results.md section 2).
        """
        learner = cls.gamma95_avg_n3_roll()
        return replace(
            cls.smoke(),
            preset="quick",
            methods=("revo", "revo+a"),
            seeds=(0, 1, 2, 3, 4),
            updates=50_000,
            eval_every=2_500,
            eval_paths=300,
            ddpg=learner.ddpg,
            env=learner.env,
        )

    @classmethod
    def gamma95(cls) -> ExperimentConfig:
        """The paper's protocol (90k updates, 5 seeds, checkpoints every 5k on 100 paths)
        with the small DDPG and a discount of 0.95 instead of 0.99.

        Why 0.95: with 0.99 the critic's error against the returns the policy really gets
        dwarfs the value it assigns to the agent's correction (docs/results.md section 6,
        "The discount"); 0.95 is a 4 s horizon instead of 20 s, enough to brake for any
        curve in the look-ahead. Results: docs/results.md sections 2 and 6.
        """
        return cls(preset="gamma95", ddpg=replace(cls.small_ddpg(), gamma=0.95))

    @classmethod
    def gamma95_avg(cls) -> ExperimentConfig:
        """`gamma95` with a Polyak-averaged evaluation actor (DDPGConfig.policy_average_tau
        = 2e-4: an exponential average over about 5,000 updates, the checkpoint interval).

        Exploration and learning are bitwise those of `gamma95` (the average only decides
        which actor is evaluated, checkpointed and shipped). Results: docs/results.md
        sections 2 and 6.
        """
        base = cls.gamma95()
        return replace(base, preset="gamma95_avg", ddpg=replace(base.ddpg, policy_average_tau=2e-4))

    @classmethod
    def gamma95_avg_n3(cls) -> ExperimentConfig:
        """`gamma95_avg` with 3-step returns in the critic's target (DDPGConfig.n_step = 3;
        Sutton & Barto 2018, Sec. 7.1; as in D4PG, Barth-Maron et al. 2018, without an
        off-policy correction). Results: docs/results.md sections 2 and 6.
        """
        base = cls.gamma95_avg()
        return replace(base, preset="gamma95_avg_n3", ddpg=replace(base.ddpg, n_step=3))

    @classmethod
    def gamma95_avg_n3_roll(cls) -> ExperimentConfig:
        """`gamma95_avg_n3` with the roll angle and rate in the observation
        (EnvConfig.observe_roll: without them the task is partially observable, and the
        failures near the speed frontier are roll overshoots the agent cannot see).

        The paper's state has no roll: this is revo_lite's option. Results (the policies
        `revo_lite.pretrained` ships come from its full run): docs/results.md section 2.
        """
        base = cls.gamma95_avg_n3()
        return replace(base, preset="gamma95_avg_n3_roll", env=replace(base.env, observe_roll=True))

    @classmethod
    def identified_prior(cls) -> ExperimentConfig:
        """`gamma95_avg_n3_roll` with REVO+A's prior the identified VOD
        (env.vod = VODConfig.identified(): a speed-dependent lateral limit identified from
        the simulator, and a plan ending at the speed a 20 m straight beyond P_s allows),
        while speeds are still normalised by the paper's VOD (baseline_vod = VODConfig()).

        REVO+F sees the identified tau_VOD too; REVO does not use a prior. Results:
        docs/results.md sections 4 and 5.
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

    PRESETS = PRESETS  # the names (revo_lite.experiments.preset_names: no torch for --help)

    @classmethod
    def preset_named(cls, name: str) -> ExperimentConfig:
        if name not in cls.PRESETS:
            raise ValueError(f"unknown preset {name!r}; valid presets: {', '.join(cls.PRESETS)}")
        return getattr(cls, name)()

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, d: dict) -> ExperimentConfig:
        """Inverse of `to_dict`: tuples restored, the nested configs rebuilt. A field that
        this version does not have (a config.json of an older revo_lite, e.g. the retired
        ``ddpg.eval_every``) is refused with its name (`UnknownFieldsError`), before
        anything is built; a field that is missing takes its default."""
        unknown = unknown_fields(d, cls)
        if unknown:
            raise UnknownFieldsError(", ".join(unknown))
        d = dict(d)
        baseline = d.pop("baseline_vod", None)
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
        return cls(
            ddpg=DDPGConfig.from_dict(ddpg),
            env=env,
            baseline_vod=None if baseline is None else VODConfig(**baseline),
            **d,
        )


# The dataclass of each nested config of ExperimentConfig.to_dict(), by its dotted name.
NESTED = {
    "ddpg": DDPGConfig,
    "env": EnvConfig,
    "env.params": VehicleParams,
    "env.path": PathConfig,
    "env.pursuit": PursuitConfig,
    "env.vod": VODConfig,
    "baseline_vod": VODConfig,
}


def unknown_fields(d: dict, schema: type, where: str = "") -> list[str]:
    """The dotted names of the keys of `d` (and of its nested configs, `NESTED`) that are no
    field of `schema`, e.g. ["ddpg.eval_every", "env.vod.control_dt_s"]."""
    names = {f.name for f in fields(schema)}
    unknown = []
    for key, value in d.items():
        name = f"{where}{key}"
        if key not in names:
            unknown.append(name)
        elif name in NESTED and isinstance(value, dict):
            unknown += unknown_fields(value, NESTED[name], f"{name}.")
    return unknown


def load_config(out: FsPath) -> ExperimentConfig:
    """The ExperimentConfig in `out`/config.json (a RunFileError if it is not one)."""
    return read_run_config(out, ExperimentConfig.from_dict)
