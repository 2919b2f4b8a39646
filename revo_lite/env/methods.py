"""The paper's four methods on one environment, and the shared evaluation.

* **VOD**: the model-based controller as a policy, tau = tau_VOD.
* **REVO**: DDPG on the raw environment, tau = pi(s).
* **REVO+A** (action): the agent learns a correction,
  tau = clip(tau_VOD + k pi(s), -1, 1) with k = ``EnvConfig.revo_a_authority`` (paper,
  "Using Direct Computation ..."); an agent that outputs 0 drives exactly like VOD.
  The paper writes the unbounded sum tau_VOD + tau_REVO; with pi(s) in [-1, 1] and k = 1
  (the literal reading) the agent cannot accelerate once tau_VOD = -1, which on a
  straight happens from 18 m/s on: the room above VOD is out of reach. k = 2 (the
  default) lets the sum reach every actuator value from every tau_VOD.
* **REVO+F** (feature): tau_VOD is appended to the observation,
  s = {tau_VOD, v, P_s}; the agent's output is executed as is.

`make_env(method)` builds the matching Gymnasium stack; `evaluate` runs a
policy on a fixed, seeded set of paths through the batch-first simulator (all
episodes at once, not a loop over environments), so every method is measured
on the same paths and results can be normalised by VOD's, as in the paper.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from revo_lite.env.environment import EnvConfig, check_action, make_config, observe, reward
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.paths import Path
from revo_lite.sim.random_paths import random_path
from revo_lite.vod import VODController

METHODS = ("vod", "revo", "revo+a", "revo+f")
ENV_ID = "revo_lite/VelocityControl-v0"


def check_method(method: str) -> str:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    return method


def revo_a_action(tau_vod, agent_action, authority: float) -> np.ndarray:
    """REVO+A's executed action  tau = clip(tau_VOD + k a, -1, 1),  k = `authority`.

    float64 on purpose: rounding tau_VOD to float32 would make a zero agent drive (very
    slightly) differently from VOD itself.
    """
    a = np.asarray(agent_action, dtype=np.float64).reshape(np.shape(tau_vod))
    return np.clip(tau_vod + authority * a, -1.0, 1.0)


class REVOActionWrapper(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """REVO+A: the executed action is clip(tau_VOD + k a_agent, -1, 1) (`revo_a_action`).

    `RecordConstructorArgs` (as Gymnasium's own wrappers) records how the wrapper was
    built, so `env.spec` can re-create the stack (`check_env`, `gym.make(env.spec)`).
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        super().__init__(env)

    def action(self, action):
        env = self.env.unwrapped
        # The same checks as the other methods' (which reach the env's own), before the sum:
        # an inf would otherwise act as full throttle, "0.5" or True as numbers.
        if getattr(env, "sim", None) is None:
            raise gym.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        agent_action = check_action(action)
        return revo_a_action(np.array([env.tau_vod]), agent_action, env.config.revo_a_authority)


def feature_observation_space(box: gym.spaces.Box) -> gym.spaces.Box:
    """REVO+F's observation space: `box` with tau_VOD in [-1, 1] appended."""
    return gym.spaces.Box(
        np.append(box.low, -1.0).astype(np.float32),
        np.append(box.high, 1.0).astype(np.float32),
        dtype=np.float32,
    )


class REVOFeatureWrapper(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """REVO+F: the observation gains tau_VOD (in [-1, 1]) as its last entry (re-creatable
    from `env.spec`, like `REVOActionWrapper`)."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        super().__init__(env)
        self.observation_space = feature_observation_space(env.observation_space)

    def observation(self, observation):
        tau_vod = np.float32(self.env.unwrapped.tau_vod)
        return np.append(observation, tau_vod).astype(np.float32)


class VODPolicy:
    """VOD as a policy of the environment: reads tau_VOD from the unwrapped env."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env

    def __call__(self, obs) -> np.ndarray:
        return np.array([self.env.unwrapped.tau_vod])


def make_env(
    method: str, config: EnvConfig | None = None, render_mode: str | None = None, **overrides
) -> gym.Env:
    """The environment stack of `method` ("vod" and "revo": the plain env); keyword
    overrides change fields of `config`."""
    check_method(method)
    cfg = make_config(config, **overrides)
    env = gym.make(ENV_ID, config=cfg, render_mode=render_mode)  # it truncates itself
    if method == "revo+a":
        env = REVOActionWrapper(env)
    elif method == "revo+f":
        env = REVOFeatureWrapper(env)
    return env


# ---------------------------------------------------------------------------
# Evaluation on a fixed set of paths
# ---------------------------------------------------------------------------


def evaluation_paths(n: int, seed: int, config: EnvConfig | None = None) -> list[Path]:
    """The fixed evaluation set: path i is drawn from its own generator seeded (seed, i),
    so the first k paths do not depend on n."""
    cfg = config or EnvConfig()
    return [
        random_path(
            np.random.default_rng([seed, i]),
            config=cfg.path,
            min_turn_radius_m=cfg.params.min_turn_radius_m,
        )
        for i in range(n)
    ]


class MethodBatch:
    """B episodes of one method at once, through the batch-first simulator.

    The one closed loop that the batched evaluation, the batched training and the vector
    environment (`revo_lite.env.vector`) share: ``reset(paths)`` puts a vehicle at the
    start of each path and returns the agent's observations (B, obs_dim) (REVO+F: with
    tau_VOD appended); ``step(agent_action)`` turns the agent's actions (B, 1) into
    throttle/brake exactly as the method's environment stack does (`revo_a_action`; None
    for VOD), advances one control step and returns (next observations, rewards (B,),
    failed (B,)). Vehicles that failed or reached their path's end keep being simulated;
    callers mask them out, or restart them.

    ``step`` is ``advance`` (the control step) then ``observe``; a caller that restarts
    some episodes in between (`restart`: new paths for some rows, the other vehicles
    untouched) calls the two itself, so that each state is observed once.
    `compute_tau_vod` (default: every method but REVO, which does not use it) asks for
    tau_VOD at every observation anyway (``self.tau_vod``), as the single environment
    reports it in its info.
    """

    def __init__(
        self,
        method: str,
        paths: list[Path],
        config: EnvConfig | None = None,
        compute_tau_vod: bool | None = None,
    ) -> None:
        self.method = check_method(method)
        self.config = cfg = config or EnvConfig()
        # REVO alone does not use VOD: by default its 25-point solves are skipped there.
        self.compute_tau_vod = method != "revo" if compute_tau_vod is None else compute_tau_vod
        if method != "revo" and not self.compute_tau_vod:
            raise ValueError(f"method {method!r} needs tau_VOD")
        self.vod = VODController(cfg.params, cfg.vod)
        self.sim = DrivingSim(
            paths, cfg.params, cfg.roll_engine, cfg.internal_dt_s, cfg.control_dt_s, cfg.pursuit
        )
        self.tau_vod = None

    def reset(self, paths: list[Path] | None = None) -> np.ndarray:
        """Every vehicle at the start of its path (of `paths`, if given); observations."""
        self.restart(self.sim.paths if paths is None else paths)
        return self.observe()

    def restart(self, paths: list[Path], rows: np.ndarray | None = None) -> None:
        """Put the vehicles `rows` (indices; default all) at the start of `paths`, one path
        each, the others untouched; ValueError for a path the vehicle cannot drive. Call
        `observe` before the next `advance`."""
        for path in paths:
            path.check_min_radius(self.config.params.min_turn_radius_m, self.config.params.d_max_m)
        if paths is not self.sim.paths:  # (`reset()` on the same paths: nothing to restack)
            self.sim.set_paths(paths, rows)
        self.sim.reset(speed=self.config.initial_speed_mps, rows=rows)

    def observe(self, rows: np.ndarray | None = None) -> np.ndarray:
        """The agent's observations (B, obs_dim) of the current state, all computed anew,
        or only those of the vehicles `rows` (the others as last observed); a new array
        either way. Updates ``self.tau_vod`` alike."""
        obs, points = observe(self.sim, self.config, rows)
        vx = self.sim.vehicle.vx if rows is None else self.sim.vehicle.vx[rows]
        tau_vod = self.vod(vx, points) if self.compute_tau_vod else None
        if self.method == "revo+f":
            obs = np.concatenate([obs, tau_vod[:, None].astype(np.float32)], axis=1)
        if rows is not None:
            obs_all = self.obs.copy()
            obs_all[rows] = obs
            obs = obs_all
            if tau_vod is not None:
                tau_all = self.tau_vod.copy()
                tau_all[rows] = tau_vod
                tau_vod = tau_all
        # Never written into afterwards (rows are merged into a copy), so the caller may keep it.
        self.obs, self.tau_vod = obs, tau_vod
        return obs

    def throttle(self, agent_action) -> np.ndarray:
        """tau (B,) of the method for the agent's actions (ignored for VOD)."""
        n = self.sim.n
        if self.method == "vod":
            tau = self.tau_vod
        elif self.method == "revo+a":
            tau = revo_a_action(self.tau_vod, agent_action, self.config.revo_a_authority)
        else:  # revo, revo+f: the agent's action is executed as is
            tau = np.asarray(agent_action, dtype=float).reshape(n)
        if not np.all(np.isfinite(tau)):
            raise ValueError("the policy returned NaN or inf")
        return np.clip(tau, -1.0, 1.0)

    def advance(self, agent_action) -> tuple[np.ndarray, np.ndarray]:
        """One control step of every vehicle, without observing: (rewards (B,), the names
        of the failures of this step (B,), "" where none)."""
        self.tau = self.throttle(agent_action)  # what was executed, kept for `evaluate`'s traces
        failure = self.sim.step(self.tau)
        return reward(self.sim.vehicle.vx, failure != "", self.config), failure

    def step(self, agent_action) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r, failure = self.advance(agent_action)
        return self.observe(), r, failure != ""


# The state traces `evaluate(record=True)` keeps: name -> what of the batch it reads.
TRACES = {
    "speed": lambda sim: sim.vehicle.vx,  # [m/s]
    "s": lambda sim: sim.distance,  # progress along the path since the start [m]
    "x": lambda sim: sim.vehicle.x,  # CoM position [m]
    "y": lambda sim: sim.vehicle.y,
    "roll": lambda sim: sim.vehicle.roll,  # [rad]
    "loads": lambda sim: sim.vehicle.loads,  # wheel loads FL, FR, RL, RR (B, 4) [N]
}


def evaluate(
    policy: Callable[[np.ndarray], np.ndarray] | None,
    method: str,
    paths: list[Path],
    config: EnvConfig | None = None,
    record: bool = False,
) -> dict[str, np.ndarray]:
    """Run `method` with `policy` (obs (B, obs_dim) -> actions (B, 1); None for "vod")
    on every path at once, without exploration, for one episode each.

    This is the package's one closed loop outside the environment: the experiments, the
    demo, lesson 02 and benchmarks/bench_vod.py drive the simulator through it (the
    batched training steps `MethodBatch` itself, between its updates). What varies is
    set in `config` (e.g. ``horizon_points`` for a longer look-ahead, ``vod`` for a scaled
    VOD, ``episode_steps`` for another length); a policy that reads speed and look-ahead
    reads them from the observation (`revo_lite.env.environment.observe`).

    Returns per-episode arrays: ``avg_speed`` [m/s] (distance / elapsed time),
    ``distance`` [m], ``failure`` (name, "" for success), ``success`` (bool),
    ``return`` (sum of rewards), ``steps``, ``path_end`` (the episode ended at the end
    of its path: a success, truncated like in the environment). With `record=True` also
    the state at every step, ``<name>_trace`` (B, T+1) for each name of `TRACES` (loads:
    (B, T+1, 4)), and the executed throttle/brake ``tau_trace`` (B, T); NaN once an
    episode has ended. Episodes end exactly as in `VelocityControlEnv` (failure, time
    limit or path end); paths sharper than the vehicle's minimum turning radius raise
    ValueError, as there.
    """
    check_method(method)
    if method != "vod" and policy is None:
        raise ValueError(f"method {method!r} needs a policy")
    if not isinstance(paths, list | tuple) or not paths:
        raise ValueError(f"evaluate: paths must be a non-empty list of paths, got {paths!r}")
    cfg = config or EnvConfig()
    batch = MethodBatch(method, paths, cfg)
    obs = batch.reset()
    sim, n = batch.sim, batch.sim.n
    alive = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=int)
    distance = np.zeros(n)
    total = np.zeros(n)
    traces = {name: [] for name in (*TRACES, "tau")}

    def record_state(mask: np.ndarray) -> None:
        for name, read in TRACES.items():
            value = read(sim)
            per_row = mask[:, None] if value.ndim == 2 else mask  # loads: (B, 4)
            traces[name].append(np.where(per_row, value, np.nan))

    if record:
        record_state(alive)
    for _ in range(cfg.episode_steps):
        obs, r, failed = batch.step(None if method == "vod" else policy(obs))
        if record:
            traces["tau"].append(np.where(alive, batch.tau, np.nan))
        total[alive] += r[alive]
        distance[alive] = sim.distance[alive]
        steps[alive] += 1
        alive &= ~failed & ~sim.reached_end
        if record:
            record_state(alive)
        if not alive.any():
            break
    out = {
        "avg_speed": distance / (steps * cfg.control_dt_s),
        "distance": distance,
        "failure": sim.failure.copy(),
        "success": sim.failure == "",
        "return": total,
        "steps": steps,
        "path_end": sim.reached_end.copy(),
    }
    if record:
        # (T, B, ...) lists -> (B, T, ...) arrays
        out.update({f"{k}_trace": np.swapaxes(np.array(v), 0, 1) for k, v in traces.items()})
    return out
