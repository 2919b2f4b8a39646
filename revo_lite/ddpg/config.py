"""DDPG hyper-parameters: one frozen dataclass and three presets.

    DDPGConfig.paper()            Lillicrap et al. 2015 (arXiv:1509.02971), low-dimensional tasks
    DDPGConfig.quick()            small nets that learn fast on a CPU (demos, notebooks, tests)
    DDPGConfig.rl_zoo_pendulum()  RL Zoo's tuned DDPG for Pendulum-v1 (our learning anchor)

Override single fields with ``dataclasses.replace(DDPGConfig.paper(), batch_norm=True)``.
``DDPGConfig()`` equals ``DDPGConfig.paper()``.

Conventions used by all fields:

* Actions are handled in a *unit* space ``[-1, 1]^act_dim``: the actor ends in ``tanh``, the
  critic sees unit actions, exploration noise is added there, and only ``DDPG.act`` maps them
  affinely onto the env's ``Box(low, high)``. So ``noise_sigma = 0.2`` means 10 % of the
  action range, whatever the env's units are (SB3 / RL Zoo do the same).
* "Step" means one environment step; "update" means one gradient step of critic + actor
  followed by the soft target update.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from revo_lite.core.checks import NON_NEGATIVE, POSITIVE, UNIT_INTERVAL, Range, check_fields

NOISE_TYPES = ("ou", "gaussian")
# Retired fields: a saved config (config.json, a checkpoint) may hold them, with these values.
# eval_every, how often train() calls its callback, is train()'s argument (for the runs of
# an experiment: ExperimentConfig.eval_every).
RETIRED_FIELDS = {"eval_every": Range(1, math.inf, integer=True)}
# Sizes no experiment here comes near (the paper: 400-300 nets, a 1e6 buffer), so that a
# typo or a crafted checkpoint is refused before it allocates terabytes.
MAX_WIDTH, MAX_BUFFER = 65_536, 100_000_000


@dataclass(frozen=True)
class DDPGConfig:
    """All DDPG hyper-parameters. Defaults are Lillicrap et al.'s low-dimensional settings."""

    # --- networks -------------------------------------------------------------------------
    hidden_sizes: tuple[int, ...] = (400, 300)  # widths of the ReLU hidden layers (actor & critic)
    critic_action_layer: int = 2  # hidden layer (1-based) the action joins; 1 = with obs at input
    batch_norm: bool = False  # BN on obs input and layers before the action (paper: on; see below)
    final_layer_init: float | None = 3e-3  # output layers ~ U(+-this); None: U(+-1/sqrt(fan_in))
    critic_layer_norm: bool = False  # LayerNorm in the critic's hidden layers (Ball et al. 2023)
    # --- optimisation ---------------------------------------------------------------------
    actor_lr: float = 1e-4  # Adam learning rate of the actor mu(s)
    critic_lr: float = 1e-3  # Adam learning rate of the critic Q(s, a)
    critic_weight_decay: float = 1e-2  # L2 penalty on all critic parameters (Adam weight_decay)
    gamma: float = 0.99  # discount factor in y = r + gamma * (1 - terminated) * Q'(s', mu'(s'))
    tau: float = 1e-3  # soft target update rate: theta' <- tau * theta + (1 - tau) * theta'
    batch_size: int = 64  # transitions per minibatch
    buffer_size: int = 1_000_000  # replay buffer capacity (oldest transitions are overwritten)
    # --- exploration ----------------------------------------------------------------------
    noise: str = "ou"  # "ou" (Ornstein-Uhlenbeck, the paper) or "gaussian" (i.i.d. N(0, sigma^2))
    noise_sigma: float = 0.2  # noise scale in unit-action space (OU sigma or Gaussian std)
    ou_theta: float = 0.15  # OU mean-reversion rate theta (ignored for Gaussian noise)
    ou_dt: float = 1.0  # OU time step dt of the Euler-Maruyama discretisation (one env step)
    noise_decay_updates: int = 0  # noise anneal's length in updates (annealed_noise.py); 0 = off
    noise_sigma_final: float = 0.0  # ... the noise scale it ends at
    # --- TD3 (extensions/td3.py); all off = DDPG ------------------------------------------
    twin_critics: bool = False  # clipped double Q: two critics, the target takes the smaller
    target_noise: float = 0.0  # target policy smoothing: noise std on mu'(s'); 0 = off
    target_noise_clip: float = 0.5  # ... clipped to +-this, in unit-action space (TD3: 0.5)
    policy_delay: int = 1  # actor and targets move every this many updates (TD3: 2)
    # --- residual RL (extensions/residual.py) ---------------------------------------------
    actor_action_l2: float = 0.0  # weight of mean |mu(s)|^2 in the actor's loss; 0 = off
    critic_warmup_updates: int = 0  # the actor waits this many updates; 0 = off
    # --- the options the presets use (replay.NStepReplayBuffer; agent.py) -----------------
    n_step: int = 1  # n-step returns in the critic's target; 1 = off (DDPG)
    policy_average_tau: float = 0.0  # rate of the Polyak-averaged evaluated actor; 0 = off
    # --- DDPG-Lagrangian (extensions/lagrangian.py) ---------------------------------------
    cost_budget: float | None = None  # allowed failures per training episode; None = off
    lagrangian_init: float = 0.0  # the multiplier lambda (and its integral) at the start
    lagrangian_ki: float = 0.1  # PID integral gain (the multiplier's learning rate)
    lagrangian_kp: float = 0.0  # PID proportional gain
    lagrangian_kd: float = 0.0  # PID derivative gain (on rises of the failure rate only)
    lagrangian_window: int = 20  # the failure rate is over the last this many episodes
    # --- prioritised replay (extensions/prioritized.py) -----------------------------------
    replay_alpha: float = 0.0  # priority exponent alpha (Schaul et al.: 0.6); 0 = off
    replay_beta0: float = 0.4  # importance-sampling exponent beta at the start (0.4)
    replay_beta_updates: int = 90_000  # beta rises to 1 over this many updates
    # --- schedule -------------------------------------------------------------------------
    warmup_steps: int = 0  # first env steps with random (or prior) actions and no updates
    updates_per_step: int = 2  # network updates after each env step once warm-up is over
    torch_threads: int | None = 1  # torch.set_num_threads() in train(); None: leave it

    def __post_init__(self) -> None:
        # Validated here, with the package's one style (`revo_lite.core.checks`: exact types,
        # so a bool is not a number and a count is a whole number; finite; in range), so that
        # a typo fails at construction, not an hour into training.
        hidden = self.hidden_sizes
        if not (
            isinstance(hidden, tuple)
            and hidden
            and all(isinstance(h, int) and not isinstance(h, bool) and 0 < h <= MAX_WIDTH
                    for h in hidden)
        ):  # fmt: skip
            raise ValueError(
                f"DDPGConfig.hidden_sizes must be a non-empty tuple of widths in [1, "
                f"{MAX_WIDTH}], got {hidden!r}"
            )
        for name in ("batch_norm", "critic_layer_norm", "twin_critics"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"DDPGConfig.{name} must be True or False, got {getattr(self, name)!r}"
                )
        if self.noise not in NOISE_TYPES:
            raise ValueError(f"DDPGConfig.noise must be one of {NOISE_TYPES}, got {self.noise!r}")
        whole = Range(0, math.inf, integer=True)
        check_fields(
            self,
            {
                "critic_action_layer": Range(1, len(hidden), integer=True),
                **dict.fromkeys(("actor_lr", "critic_lr", "ou_dt"), POSITIVE),
                **dict.fromkeys(
                    (
                        "critic_weight_decay",
                        "noise_sigma",
                        "noise_sigma_final",
                        "target_noise",
                        "target_noise_clip",
                        "actor_action_l2",
                        "lagrangian_init",
                        "lagrangian_ki",
                        "lagrangian_kp",
                        "lagrangian_kd",
                        "replay_alpha",
                    ),
                    NON_NEGATIVE,
                ),  # fmt: skip
                "gamma": UNIT_INTERVAL,
                "tau": Range(0.0, 1.0, low_open=True),
                "policy_average_tau": UNIT_INTERVAL,
                "replay_beta0": UNIT_INTERVAL,
                "batch_size": Range(1, MAX_BUFFER, integer=True),
                "buffer_size": Range(self.batch_size, MAX_BUFFER, integer=True),
                # theta * dt in (0, 2) keeps the discretised OU process x <- (1 - theta dt) x
                # + ... stable (checked below, once ou_dt is known to be a number).
                "ou_theta": POSITIVE,
                "policy_delay": Range(1, math.inf, integer=True),
                **dict.fromkeys(
                    (
                        "critic_warmup_updates",
                        "noise_decay_updates",
                        "warmup_steps",
                        "replay_beta_updates",
                    ),
                    whole,
                ),
                "n_step": Range(1, math.inf, integer=True),
                "updates_per_step": Range(1, math.inf, integer=True),
                "lagrangian_window": Range(1, math.inf, integer=True),
            },
        )
        if self.final_layer_init is not None:
            check_fields(self, {"final_layer_init": POSITIVE})
        if self.cost_budget is not None:
            check_fields(self, {"cost_budget": NON_NEGATIVE})
        if self.torch_threads is not None:
            check_fields(self, {"torch_threads": Range(1, 1024, integer=True)})
        if not 0 < self.ou_theta * self.ou_dt < 2:
            raise ValueError(
                f"DDPGConfig.ou_theta * ou_dt must be in (0, 2), got {self.ou_theta * self.ou_dt}"
            )
        if self.critic_layer_norm and self.batch_norm:
            raise ValueError("DDPGConfig.critic_layer_norm and batch_norm exclude each other")
        if self.cost_budget is not None and (
            self.lagrangian_ki + self.lagrangian_kp + self.lagrangian_kd == 0
        ):
            raise ValueError(
                "DDPGConfig.cost_budget needs a multiplier that can move: lagrangian_ki, _kp "
                "or _kd > 0"
            )

    # ------------------------------------------------------------------------------ presets
    @classmethod
    def paper(cls) -> DDPGConfig:
        """Lillicrap et al. 2015, Sec. 7 "Experiment details", low-dimensional observations.

        400/300 ReLU, tanh output, action into the critic's 2nd hidden layer, Adam with
        lr 1e-4 (actor) / 1e-3 (critic), critic L2 1e-2, gamma 0.99, tau 0.001, batch 64,
        replay 1e6, OU noise theta 0.15 sigma 0.2, output layers U(+-3e-3), the other layers
        U(+-1/sqrt(fan_in)).

        Batch norm: the paper normalised the state input and all actor layers and the critic
        layers before the action input. It is *off* here because most re-implementations
        (e.g. Fujimoto et al. 2018's "our DDPG", SB3) learn as well or better without it on
        low-dimensional observations; switch it on with ``replace(cfg, batch_norm=True)``.

        Schedule (not Lillicrap's): ``updates_per_step=2`` as in the REVO paper (Lillicrap did
        one update per step) and ``warmup_steps=0`` (Lillicrap has no warm-up; updates start
        once the buffer holds one minibatch).
        """
        return cls()

    @classmethod
    def quick(cls) -> DDPGConfig:
        """Small, fast settings for demos, notebooks and tests on a laptop CPU.

        64/64 nets, action at the critic input, lr 1e-3 for both, no weight decay, tau 0.005,
        Gaussian noise (no OU state to reason about), 1000 random warm-up steps, one update
        per step.
        """
        return cls(
            hidden_sizes=(64, 64),
            critic_action_layer=1,
            actor_lr=1e-3,
            critic_lr=1e-3,
            critic_weight_decay=0.0,
            tau=0.005,
            batch_size=64,
            buffer_size=100_000,
            noise="gaussian",
            noise_sigma=0.1,
            warmup_steps=1000,
            updates_per_step=1,
        )

    def with_td3(self, target_noise: float = 0.2, policy_delay: int = 2) -> DDPGConfig:
        """This config with TD3's three remedies switched on (Fujimoto et al. 2018, Sec. 4-5).

        1. Clipped double Q: overestimation of Q drives a deterministic actor towards actions
           whose value is over-estimated (for the vehicle: too fast before a curve); taking
           the minimum of two critics' targets biases the other way.
        2. Target policy smoothing: the target action gets clipped noise, so that the critic
           cannot fit narrow peaks of Q that the actor would exploit.
        3. Delayed policy updates: the actor (and the targets) move every ``policy_delay``
           critic updates, on a critic whose error has had time to shrink.
        """
        return dataclasses.replace(
            self, twin_critics=True, target_noise=target_noise, policy_delay=policy_delay
        )

    @classmethod
    def rl_zoo_pendulum(cls) -> DDPGConfig:
        """RL Zoo's DDPG for Pendulum-v1 (hyperparams/ddpg.yml, SB3 defaults elsewhere).

        gamma 0.98, buffer 200k, learning_starts 10k (random actions, no updates), Gaussian
        noise std 0.1, lr 1e-3 for actor and critic, net_arch [400, 300], train_freq 1,
        gradient_steps 1, batch 256 and tau 0.005 (SB3 DDPG defaults), no weight decay.
        SB3's critic concatenates obs and action at the input (critic_action_layer=1) and uses
        PyTorch's default init, which is U(+-1/sqrt(fan_in)) for every layer
        (final_layer_init=None). RL Zoo runs 20k env steps = 10k warm-up + 10k updates.
        """
        return cls(
            hidden_sizes=(400, 300),
            critic_action_layer=1,
            final_layer_init=None,
            actor_lr=1e-3,
            critic_lr=1e-3,
            critic_weight_decay=0.0,
            gamma=0.98,
            tau=0.005,
            batch_size=256,
            buffer_size=200_000,
            noise="gaussian",
            noise_sigma=0.1,
            warmup_steps=10_000,
            updates_per_step=1,
        )

    def to_dict(self) -> dict:
        """Plain dict of the fields (what a checkpoint and a run's config.json store)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> DDPGConfig:
        """Inverse of ``to_dict`` (``hidden_sizes`` back to a tuple). A field of
        ``RETIRED_FIELDS`` that a saved config still holds must have a value it could have
        had; it is then left out."""
        d = dict(d)
        for name, allowed in RETIRED_FIELDS.items():
            if name in d:
                allowed.check(f"DDPGConfig.{name} (retired)", d.pop(name))
        if isinstance(d.get("hidden_sizes"), list):
            d["hidden_sizes"] = tuple(d["hidden_sizes"])
        return cls(**d)
