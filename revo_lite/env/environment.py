"""The paper's learning problem as a Gymnasium environment.

Sections "Problem Statement", "Time Optimal Velocity Control using
Reinforcement Learning" and "Settings" of the paper:

* **action** tau in [-1, 1]: throttle (tau > 0) or brake (tau < 0), a fraction of
  the 21 kN wheel force; steering is pure pursuit (not learned).
* **state** s = {v, P_s}: the speed and the look-ahead segment P_s of 25 path
  points 1 m apart from the closest path point, in the vehicle frame. Scaled
  to order 1 for the networks::

      obs = [v / v_max,  x_1 / H, y_1 / H, ..., x_K / H, y_K / H]     (1 + 2K,)

  with H = (K - 1) * spacing (24 m), clipped to the declared bounds
  [0, 1] x [-2, 2]^(2K) (the points lie within H + d_err of the vehicle).

  Option ``EnvConfig.observe_roll`` (off by default and in the paper) appends the roll
  state, in units of the roll limit alpha_max::

      obs += [phi / alpha_max,  phi' dt / alpha_max]                      (+2)

  (phi' dt: how far the roll moves in one control step dt at its current rate). Why:
  the vehicle's roll is a second-order system (`revo_lite.sim.roll`), so {v, P_s} is
  not a Markov state of the task - two vehicles with the same speed and look-ahead can be
  one leaning 1 deg and one 3.5 deg and still swinging out of an S-bend, and only the
  second rolls over. Without (phi, phi') the task is partially observable (Sutton &
  Barto 2018, Sec. 17.3; Kaelbling, Littman & Cassandra 1998), and the failures near the
  speed frontier are exactly such roll overshoots (docs/results.md, section 6).
* **reward** (paper, "Settings")::

      r = -1              the state is not stable (episode terminates)
      r = 0.2 v / v_max   stable and moving
      r = -0.2            v = 0 (|v| < 0.01 m/s here)

  "Not stable": roll beyond alpha_max, deviation beyond d_max, wheel lift-off
  or sliding (`revo_lite.sim.drive`).
* **episode** 100 control steps of 0.2 s (20 s), ended by truncation; a new
  random path every episode, from the environment's own `np_random`.

How an episode ends (Gymnasium's convention: ``terminated`` for a terminal state
of the task, ``truncated`` for a cut that is not part of it):

* **failure** -> ``terminated=True``, reward ``reward_unstable``, ``info["failure"]``.
  An unstable state is terminal: nothing follows it, so it does not bootstrap.
* **time limit** (``episode_steps``) -> ``truncated=True``.
* **end of the path** -> ``truncated=True`` with ``info["path_end"] = True`` and the
  ordinary (stable) reward: the control step after which the CoM has passed the
  path's last point. Reaching the end is *not* a failure, and not a terminal state
  either: the paper's task is to drive on, and a path given by
  ``options={"path": ...}`` simply ran out - like a time limit, the value of the
  state beyond it is not zero. The random paths (650 m) are longer than 20 s at
  v_max, so this only happens on shorter custom paths. Beyond its last point a path
  continues as a straight line, for the look-ahead, the steering *and* the deviation
  check alike (`revo_lite.sim.drive`), so the final control step is judged consistently.

`step` applies these as named rules, `is_terminated`, `is_truncated` and `is_path_end`
(with `reward`); every other closed loop of the package (the vector environment, the
evaluation, the batched training) ends its episodes through the same three.

After an end (terminated or truncated) `step` raises RuntimeError until `reset`:
the episode is over, and stepping a failed vehicle on would revive it (positive
rewards after a roll-over). Gymnasium's own environments warn and return
undefined values there; an error is the clearer lesson.

Custom paths (``options={"path": points or Path}``) must be drivable: sharper
than the vehicle's minimum turning radius L / tan(delta_max) anywhere and
`reset` raises ValueError naming it.

`info` on every step: speed [m/s], distance travelled [m], roll [deg], path
deviation [m], ``tau_vod`` (the VOD action for the *new* state, which REVO+A and
REVO+F use), ``failure`` (name, on failure) and, when the episode ends,
``avg_speed`` [m/s] = distance / elapsed time and ``path_end`` (bool).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np

from revo_lite.core.checks import (
    ANY_REAL,
    POSITIVE,
    Range,
    check_fields,
    check_instance,
    real_array,
)
from revo_lite.sim import random_paths
from revo_lite.sim.drive import CONTROL_DT_S, DrivingSim, substeps
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import Path
from revo_lite.sim.pursuit import PursuitConfig
from revo_lite.sim.random_paths import PathConfig
from revo_lite.sim.vehicle import ROLL_ENGINES
from revo_lite.vod import VODConfig, VODController

OBS_POINT_BOUND = 2.0  # |scaled point coordinate| <= this (clipped); also the roll features'
ROLL_FEATURES = 2  # phi / alpha_max and phi' dt / alpha_max, with EnvConfig.observe_roll
MAX_SUBSTEPS = 10_000  # simulator steps per control step (the paper's 0.2 s / 0.02 s: 10)


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines the environment (defaults: the paper's settings)."""

    params: VehicleParams = field(default_factory=VehicleParams)  # the vehicle
    roll_engine: str = "analytic"  # "analytic" (default, see book/package.md) or "pymunk"
    horizon_points: int = 25  # K, points in P_s
    horizon_spacing_m: float = 1.0  # distance between the points of P_s [m]
    control_dt_s: float = CONTROL_DT_S  # one environment step [s], also VOD's (`vod_controller`)
    internal_dt_s: float = 0.02  # simulator step inside a control step [s] (see tests)
    episode_steps: int = 100  # steps per episode (20 s), then truncation
    initial_speed_mps: float = 0.0  # speed at the start of every episode [m/s]
    path: PathConfig = field(default_factory=PathConfig)  # random path generator
    pursuit: PursuitConfig = field(default_factory=PursuitConfig)  # steering
    vod: VODConfig = field(default_factory=VODConfig)  # the VOD used for tau_vod
    reward_unstable: float = -1.0  # reward when the state is not stable
    reward_speed_gain: float = 0.2  # k in r = k v / v_max while stable
    reward_stopped: float = -0.2  # reward when v = 0
    stopped_speed_mps: float = 0.01  # |v| below this counts as v = 0 [m/s]
    # REVO+A executes clip(tau_VOD + revo_a_authority * a, -1, 1) for an agent action a in
    # [-1, 1] (revo_lite.env.methods.revo_a_action). 2 lets the sum reach every actuator value
    # from every tau_VOD: revo_lite's reading of the paper's unbounded tau_VOD + tau_REVO.
    revo_a_authority: float = 2.0
    # Append the roll angle and rate to the observation (see the module docstring). Off in
    # the paper, whose state is {v, P_s}.
    observe_roll: bool = False

    def __post_init__(self) -> None:
        # Checked here, at construction, rather than where the simulator first trips over
        # a bad value (an AttributeError from params="car", a NaN reward, ...).
        for name, cls in (
            ("params", VehicleParams),
            ("path", PathConfig),
            ("pursuit", PursuitConfig),
            ("vod", VODConfig),
        ):
            check_instance(f"EnvConfig.{name}", getattr(self, name), cls)
        if not isinstance(self.roll_engine, str) or self.roll_engine not in ROLL_ENGINES:
            raise ValueError(
                f"EnvConfig.roll_engine must be one of {ROLL_ENGINES}, got {self.roll_engine!r}"
            )
        check_fields(
            self,
            {
                "horizon_points": Range(3, math.inf, integer=True),
                "horizon_spacing_m": POSITIVE,
                "control_dt_s": POSITIVE,
                "internal_dt_s": POSITIVE,
                "episode_steps": Range(1, math.inf, integer=True),
                "initial_speed_mps": Range(0.0, self.params.v_max_mps),
                "reward_unstable": ANY_REAL,
                "reward_speed_gain": ANY_REAL,
                "reward_stopped": ANY_REAL,
                "stopped_speed_mps": POSITIVE,
                "revo_a_authority": Range(0.0, 2.0, low_open=True),
            },
        )
        if not isinstance(self.observe_roll, bool):
            raise ValueError(
                f"EnvConfig.observe_roll must be True or False, got {self.observe_roll!r}"
            )
        n_sub = substeps(self.control_dt_s, self.internal_dt_s)  # a whole number, or ValueError
        if n_sub > MAX_SUBSTEPS:  # EnvConfig(control_dt_s=1e9) would never return from step
            raise ValueError(
                f"EnvConfig.control_dt_s / internal_dt_s = {n_sub} simulator steps per control "
                f"step, more than {MAX_SUBSTEPS}: a control step of {self.control_dt_s} s?"
            )

    @property
    def horizon_length_m(self) -> float:
        return (self.horizon_points - 1) * self.horizon_spacing_m

    @property
    def obs_dim(self) -> int:
        return 1 + 2 * self.horizon_points + (ROLL_FEATURES if self.observe_roll else 0)

    def random_path(self, rng: np.random.Generator) -> Path:
        """A random path of this environment, drawn from `rng`: the generator `path`, no
        sharper than the vehicle `params` can turn."""
        return random_paths.random_path(
            rng, config=self.path, min_turn_radius_m=self.params.min_turn_radius_m
        )


def make_config(config: EnvConfig | None = None, **overrides) -> EnvConfig:
    """`config` (default EnvConfig()) with keyword overrides of its fields."""
    config = config or EnvConfig()
    unknown = set(overrides) - set(EnvConfig.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown EnvConfig fields: {sorted(unknown)}")
    return replace(config, **overrides)


def observation_space(config: EnvConfig) -> gym.spaces.Box:
    low = np.full(config.obs_dim, -OBS_POINT_BOUND, dtype=np.float32)
    high = np.full(config.obs_dim, OBS_POINT_BOUND, dtype=np.float32)
    low[0], high[0] = 0.0, 1.0
    return gym.spaces.Box(low, high, dtype=np.float32)


def observe(
    sim: DrivingSim, config: EnvConfig, rows: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(scaled observations (B, obs_dim) float32, raw look-ahead points (B, K, 2)) of all
    vehicles in `sim`, or of the vehicles `rows` (indices). Shared by the environment,
    the vector environment and the batched evaluation."""
    points = sim.lookahead(config.horizon_points, config.horizon_spacing_m, rows)
    vx = sim.vehicle.vx if rows is None else sim.vehicle.vx[rows]
    # Clipped to the bounds of `observation_space` (not read off a new Box: building one
    # every step cost ~35 us, a tenth of a single env step).
    speed = np.clip(vx / config.params.v_max_mps, 0.0, 1.0)
    parts = [points.reshape(len(points), -1) / config.horizon_length_m]
    if config.observe_roll:
        roll = sim.vehicle.roll if rows is None else sim.vehicle.roll[rows]
        rate = sim.vehicle.roll_rate if rows is None else sim.vehicle.roll_rate[rows]
        limit = config.params.alpha_max_rad
        parts += [roll[:, None] / limit, rate[:, None] * config.control_dt_s / limit]
    # Everything after the speed is bounded by +-OBS_POINT_BOUND (points and roll alike).
    rest = np.clip(np.concatenate(parts, axis=1), -OBS_POINT_BOUND, OBS_POINT_BOUND)
    return np.concatenate([speed[:, None], rest], axis=1).astype(np.float32), points


def vod_controller(config: EnvConfig) -> VODController:
    """The VOD of this environment (tau_VOD): its vehicle, its VOD settings, its control step."""
    return VODController(config.params, config.vod, config.control_dt_s)


# ---------------------------------------------------------------------------
# The step's named rules, elementwise over a batch of vehicles: the single environment,
# the vector environment (`revo_lite.env.vector`), the evaluation and the batched training
# (`revo_lite.env.closed_loop`) all reward and end their episodes through these.
# ---------------------------------------------------------------------------


def reward(speed: np.ndarray, failed: np.ndarray, config: EnvConfig) -> np.ndarray:
    """The paper's reward (see the module docstring), elementwise."""
    moving = config.reward_speed_gain * speed / config.params.v_max_mps
    r = np.where(np.abs(speed) < config.stopped_speed_mps, config.reward_stopped, moving)
    return np.where(failed, config.reward_unstable, r)


def is_terminated(failure: np.ndarray) -> np.ndarray:
    """Failure terminates: True where the step's failure (a name, "" for none) is one."""
    return failure != ""


def is_path_end(terminated: np.ndarray, reached_end: np.ndarray) -> np.ndarray:
    """The end of the path: True where the CoM has passed the path's last point (the
    simulator's `reached_end`) in a step that did not fail. It truncates."""
    return ~terminated & reached_end


def is_truncated(
    terminated: np.ndarray, reached_end: np.ndarray, steps: np.ndarray | int, config: EnvConfig
) -> np.ndarray:
    """Path end or step limit truncates: True where a step that did not fail ends the
    episode at its path's end or after `config.episode_steps` control steps."""
    return is_path_end(terminated, reached_end) | (~terminated & (steps >= config.episode_steps))


def check_action(action, size: int = 1) -> np.ndarray:
    """Validate an action (B, 1) or (1,): real (int or float; not complex, str or bool),
    finite and the right shape; clip to [-1, 1]."""
    a = real_array("action", action)
    if a.size != size:
        raise ValueError(f"action must hold {size} value(s) (shape ({size},)), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a.ravel()}")
    return np.clip(a.reshape(size), -1.0, 1.0)


def episode_path(rng: np.random.Generator, options: dict | None, config: EnvConfig) -> Path:
    """The path of a new episode: ``options["path"]`` (points or a `Path`; ValueError if the
    vehicle cannot drive it) or else a random path drawn from `rng`. Shared by the
    environment and the vector environment, so that both draw the same paths."""
    options = options or {}
    if "path" in options:
        given = options["path"]
        path = given if isinstance(given, Path) else Path(given)
        params = config.params
        return path.check_min_radius(params.min_turn_radius_m, params.d_max_m)  # or ValueError
    return config.random_path(rng)


class VelocityControlEnv(gym.Env):
    """One vehicle on one path; see the module docstring for spaces and reward."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides
    ) -> None:
        self.config = make_config(config, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = observation_space(self.config)
        self.vod = vod_controller(self.config)
        self.sim: DrivingSim | None = None
        self._renderer = None

    # ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        cfg = self.config
        path = episode_path(self.np_random, options, cfg)
        if self.sim is None:
            self.sim = DrivingSim(
                [path],
                cfg.params,
                cfg.roll_engine,
                cfg.internal_dt_s,
                cfg.control_dt_s,
                cfg.pursuit,
            )
        else:
            self.sim.set_paths([path])
        self.sim.reset(speed=cfg.initial_speed_mps)
        self.steps = 0
        self._ended = False  # set by the step that ends the episode (see module docstring)
        obs, points = observe(self.sim, cfg)
        self.tau_vod = float(self.vod(self.sim.vehicle.vx, points)[0])
        return obs[0], self._info()

    def step(self, action):
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError(
                "the episode has ended (terminated or truncated); call reset() before step()"
            )
        tau = check_action(action)
        failure = self.sim.step(tau)  # (1,): this step's failure, "" for none
        self.steps += 1
        obs, points = observe(self.sim, self.config)
        self.tau_vod = float(self.vod(self.sim.vehicle.vx, points)[0])
        # The named rules above, for the one vehicle (arrays of one).
        failed, reached_end = is_terminated(failure), self.sim.reached_end
        r = float(reward(self.sim.vehicle.vx, failed, self.config)[0])
        terminated = bool(failed[0])
        truncated = bool(is_truncated(failed, reached_end, self.steps, self.config)[0])
        path_end = bool(is_path_end(failed, reached_end)[0])
        info = self._info()
        if terminated:
            info["failure"] = failure[0]
        if terminated or truncated:
            self._ended = True
            info["avg_speed"] = info["distance"] / (self.steps * self.config.control_dt_s)
            info["path_end"] = path_end
        return obs[0], r, terminated, truncated, info

    def _info(self) -> dict:
        sim = self.sim
        return {
            "speed": float(sim.vehicle.vx[0]),
            "distance": float(sim.distance[0]),
            "roll_deg": float(np.degrees(sim.vehicle.roll[0])),
            "deviation": float(sim.deviation[0]),
            "tau_vod": self.tau_vod,
        }

    @property
    def path(self) -> Path:
        return self.sim.paths[0]

    # ------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self.sim is None:
            raise RuntimeError("call reset() before render()")
        from revo_lite.env.render import EnvRenderer

        if self._renderer is None:
            self._renderer = EnvRenderer(self.config)
        return self._renderer.draw(self.sim)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
