"""The package's one closed loop outside the environment: B episodes of one method at once.

`MethodBatch` drives B vehicles on B paths through the batch-first simulator and turns
the agent's actions into throttle/brake as the method's environment stack
(`revo_lite.env.methods`) does. Three callers share it: `evaluate` (a policy on a fixed,
seeded set of paths, `evaluation_paths`, all episodes at once, so every method is
measured on the same paths and results can be normalised by VOD's, as in the paper), the
vector environment (`revo_lite.env.vector`) and the batched training
(`revo_lite.experiments.batch_train`). Episodes end by the environment's named rules
(`revo_lite.env.environment.is_terminated`, `is_truncated`, `is_path_end`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from revo_lite.env.environment import (
    EnvConfig,
    is_path_end,
    is_terminated,
    is_truncated,
    observe,
    reward,
    vod_controller,
)
from revo_lite.env.methods import (
    agent_observation,
    check_method,
    executed_action,
    uses_tau_vod,
)
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.paths import Path


def evaluation_paths(n: int, seed: int, config: EnvConfig | None = None) -> list[Path]:
    """The fixed evaluation set: path i is drawn from its own generator seeded (seed, i),
    so the first k paths do not depend on n."""
    cfg = config or EnvConfig()
    return [cfg.random_path(np.random.default_rng([seed, i])) for i in range(n)]


class MethodBatch:
    """B episodes of one method at once, through the batch-first simulator.

    The one closed loop that the batched evaluation, the batched training and the vector
    environment (`revo_lite.env.vector`) share: ``reset(paths)`` puts a vehicle at the
    start of each path and returns the agent's observations (B, obs_dim) (REVO+F: with
    tau_VOD appended); ``step(agent_action)`` turns the agent's actions (B, 1) into
    throttle/brake exactly as the method's environment stack does (both call
    `revo_lite.env.methods.executed_action`, and `agent_observation` for REVO+F's
    tau_VOD; None for VOD), advances one control step and returns (next observations,
    rewards (B,), terminated (B,), by `is_terminated`). Vehicles that failed or reached
    their path's end keep being simulated; callers mask them out, or restart them.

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
        needed = uses_tau_vod(method)
        self.compute_tau_vod = needed if compute_tau_vod is None else compute_tau_vod
        if needed and not self.compute_tau_vod:
            raise ValueError(f"method {method!r} needs tau_VOD")
        self.vod = vod_controller(cfg)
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
        obs = agent_observation(self.method, obs, tau_vod)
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
        """tau (B,) of the method for the agent's actions (ignored for VOD): `executed_action`."""
        k = self.config.revo_a_authority
        tau = executed_action(self.method, self.tau_vod, agent_action, k)
        if np.shape(tau) != (self.sim.n,):
            raise ValueError(
                f"the policy returned actions of shape {np.shape(agent_action)} for "
                f"{self.sim.n} vehicles; expected ({self.sim.n}, 1)"
            )
        if not np.all(np.isfinite(tau)):
            raise ValueError("the policy returned NaN or inf")
        return np.clip(tau, -1.0, 1.0)

    def advance(self, agent_action) -> tuple[np.ndarray, np.ndarray]:
        """One control step of every vehicle, without observing: (rewards (B,), the names
        of the failures of this step (B,), "" where none)."""
        self.tau = self.throttle(agent_action)  # what was executed, kept for `evaluate`'s traces
        failure = self.sim.step(self.tau)
        return reward(self.sim.vehicle.vx, is_terminated(failure), self.config), failure

    def step(self, agent_action) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r, failure = self.advance(agent_action)
        return self.observe(), r, is_terminated(failure)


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
    demo, lesson 02 and benchmarks/studies/vod_scaled_up.py drive the simulator through it (the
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
    episode has ended (the state after a failure or after passing the path's end is NaN
    too; after the last step of the time limit it is kept). Episodes end by the
    environment's rules (`is_terminated`, `is_truncated`: failure, time limit or path
    end); paths sharper than the vehicle's minimum turning radius raise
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
    while alive.any():
        obs, r, terminated = batch.step(None if method == "vod" else policy(obs))
        if record:
            traces["tau"].append(np.where(alive, batch.tau, np.nan))
        total[alive] += r[alive]
        distance[alive] = sim.distance[alive]
        steps[alive] += 1
        if record:  # the new state, unless the step failed or passed the path's end
            record_state(alive & ~terminated & ~is_path_end(terminated, sim.reached_end))
        alive &= ~(terminated | is_truncated(terminated, sim.reached_end, steps, cfg))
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
