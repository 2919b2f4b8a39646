"""N copies of the environment as one Gymnasium vector environment, on the batch-first simulator.

``gym.make_vec("revo_lite/VelocityControl-v0", num_envs=64)`` (or with
``vectorization_mode="vector_entry_point"``) builds `VelocityControlVectorEnv`:
64 vehicles on 64 paths, stepped together by one `DrivingSim` (one numpy call
covers all vehicles) instead of 64 single environments stepped one after the other,
as ``vectorization_mode="sync"`` (`gymnasium.vector.SyncVectorEnv`) does. The closed
loop is `MethodBatch`, the one the batched evaluation and training use.

**Sub-environment i is the single environment** (`VelocityControlEnv`, with the
method's wrapper): the same spaces, rewards, ``terminated`` / ``truncated`` rules and
info, the same paths from the same seed, and the same numbers to float round-off
(tested against ``SyncVectorEnv``, step by step, across autoresets):

* ``reset(seed=s)`` seeds sub-environment i with s + i (a list gives one seed each, as
  in ``SyncVectorEnv``); every sub-environment then draws its random paths from its own
  generator, episode after episode. ``options={"path": ...}`` gives that path to every
  sub-environment reset; ``options={"reset_mask": mask}`` (bool (num_envs,)) resets only
  those.
* ``method`` (a keyword of ``make_vec``): "revo" and "vod" give the plain environment
  (a VOD policy reads ``info["tau_vod"]``), "revo+a" executes
  clip(tau_VOD + k a, -1, 1), "revo+f" appends tau_VOD to the observation - the stacks
  of `make_env`. ``config`` and keyword overrides as for ``gym.make``.
* Spaces: ``single_observation_space`` / ``single_action_space`` are the single
  environment's (Box (51,) or (52,) for REVO+F; Box (1,) in [-1, 1]);
  ``observation_space`` and ``action_space`` are their batches (num_envs, ...).
* Infos are Gymnasium's vector form, a dict of arrays (num_envs,) with a bool mask
  ``_key`` per key saying which sub-environments reported it: ``speed``, ``distance``,
  ``roll_deg``, ``deviation``, ``tau_vod`` always; ``failure`` (names; None elsewhere),
  ``avg_speed`` and ``path_end`` where an episode ended.

**Autoreset** (``autoreset_mode``, stated in ``metadata["autoreset_mode"]``;
https://farama.org/Vector-Autoreset-Mode):

* ``AutoresetMode.NEXT_STEP`` (the default, as ``SyncVectorEnv``): the step that ends
  an episode returns its last observation; the *next* step resets that sub-environment
  and returns its first observation with reward 0, ``terminated = truncated = False``
  and the reset info; its action is ignored. A learner must not store that step as a
  transition (the one after a done).
* ``AutoresetMode.SAME_STEP``: the step that ends an episode resets it at once and
  returns the new episode's first observation; the last observation and info of the
  old one are in ``info["final_obs"]`` (an object array, None elsewhere) and
  ``info["final_info"]`` (a dict of arrays with masks). What SB3's VecEnv expects
  (`revo_lite.env.sb3`).
* ``AutoresetMode.DISABLED``: nothing is reset by ``step``; reset ended
  sub-environments with ``reset(options={"reset_mask": done})``. Stepping one that
  has ended raises RuntimeError, like the single environment.

Rendering (``render_mode="rgb_array"``): ``render()`` returns one frame per
sub-environment, as ``SyncVectorEnv`` does.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from revo_lite.core.checks import real_array
from revo_lite.env.closed_loop import MethodBatch
from revo_lite.env.environment import (
    EnvConfig,
    VelocityControlEnv,
    episode_path,
    is_path_end,
    is_terminated,
    is_truncated,
    make_config,
    observation_space,
)
from revo_lite.env.methods import check_method, feature_observation_space


class VelocityControlVectorEnv(gym.vector.VectorEnv):
    """`num_envs` copies of `VelocityControlEnv` (with `method`'s stack) stepped as one
    batch; see the module docstring for seeding, autoreset and infos."""

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,  # the default; an instance states its own
        "render_modes": VelocityControlEnv.metadata["render_modes"],
        "render_fps": VelocityControlEnv.metadata["render_fps"],
    }

    def __init__(
        self,
        num_envs: int = 1,
        method: str = "revo",
        config: EnvConfig | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **overrides,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self.method = check_method(method)
        self.config = make_config(config, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = num_envs
        obs_space = observation_space(self.config)
        if method == "revo+f":
            obs_space = feature_observation_space(obs_space)
        self.single_observation_space = obs_space
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(obs_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._seeds: list[int | None] = [None] * num_envs
        self._batch: MethodBatch | None = None  # built at the first reset (it needs paths)
        self._steps = np.zeros(num_envs, dtype=int)  # control steps of the current episodes
        # Ended at the last step (terminated or truncated): NEXT_STEP resets these at the next
        # step, DISABLED refuses to step them.
        self._ended = np.zeros(num_envs, dtype=bool)
        self._renderers: dict[int, object] = {}

    # ------------------------------------------------------------------
    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-environments' generators (as ``SyncVectorEnv.np_random``)."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        for i in range(self.num_envs):
            self._rng(i)
        return tuple(self._seeds)

    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:  # unseeded: a random seed, as gym.Env.np_random does
            self._rngs[i], self._seeds[i] = seeding.np_random()
        return self._rngs[i]

    @property
    def batch(self) -> MethodBatch:
        """The closed loop underneath (its ``sim`` is the simulator of all sub-envs)."""
        if self._batch is None:
            raise RuntimeError("call reset() before step()")
        return self._batch

    # ------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, int) and not isinstance(seed, bool):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int or a list of {n} seeds, got {seed!r}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            rows = np.arange(n)
        else:
            rows = np.flatnonzero(self._check_reset_mask(mask))
            if self._batch is None:
                raise RuntimeError("the first reset() resets every sub-environment: no reset_mask")
        for i in rows.tolist():
            if seeds[i] is not None:  # as gym.Env.reset(seed=...): a new generator
                self._rngs[i], self._seeds[i] = seeding.np_random(seeds[i])
        paths = [episode_path(self._rng(i), options, self.config) for i in rows.tolist()]
        if self._batch is None:  # the simulator is built once, on the first paths
            self._batch = MethodBatch(self._loop_method, paths, self.config, compute_tau_vod=True)
            obs = self._batch.reset()
        elif mask is None:
            obs = self._batch.reset(paths)
        else:
            self._batch.restart(paths, rows)
            obs = self._batch.observe(rows)
        self._steps[rows] = 0
        self._ended[rows] = False
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[rows] = True
        return obs, vector_info(self._state_values(), mask)

    @property
    def _loop_method(self) -> str:
        # "vod" as a vector env is the plain env (as `make_env`): the agent's action is executed.
        return "revo" if self.method == "vod" else self.method

    def _check_reset_mask(self, mask) -> np.ndarray:
        if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_):
            raise TypeError(f"options['reset_mask'] must be a numpy bool array, got {mask!r}")
        if mask.shape != (self.num_envs,) or not mask.any():
            raise ValueError(
                f"options['reset_mask'] must have shape ({self.num_envs},) and a True value, "
                f"got {mask}"
            )
        return mask

    def step(self, actions):
        batch, cfg, n = self.batch, self.config, self.num_envs
        a = real_array("actions", actions)
        if a.size != n:
            raise ValueError(f"actions must hold {n} values (shape ({n}, 1)), got shape {a.shape}")
        if self.autoreset_mode is AutoresetMode.DISABLED and self._ended.any():
            raise RuntimeError(
                f"sub-environments {np.flatnonzero(self._ended).tolist()} have ended (autoreset "
                "is disabled); reset them with reset(options={'reset_mask': ...}) first"
            )
        # NEXT_STEP: the sub-envs that ended at the last step are reset by this one. Their
        # actions are ignored (not even checked: SyncVectorEnv never passes them on); their
        # vehicles are driven once more at tau = 0 with all the others (one batch step), then
        # put back at a start.
        restart = self._ended.copy() if self.autoreset_mode is AutoresetMode.NEXT_STEP else None
        stepped = np.ones(n, dtype=bool) if restart is None else ~restart
        a = np.where(stepped, a.reshape(n), 0.0)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be finite, got {a}")
        r, failure = batch.advance(a[:, None])
        self._steps[stepped] += 1
        sim = batch.sim
        # The single env's rules, for the sub-environments that stepped.
        terminated = is_terminated(failure) & stepped
        path_end = is_path_end(terminated, sim.reached_end) & stepped
        truncated = is_truncated(terminated, sim.reached_end, self._steps, cfg) & stepped
        ended = terminated | truncated
        rewards = np.where(stepped, r, 0.0)
        elapsed = np.maximum(self._steps, 1) * cfg.control_dt_s  # (>= 1 step where it is read)
        end_info = {
            **vector_info({"failure": failure}, terminated),
            **vector_info({"avg_speed": sim.distance / elapsed, "path_end": path_end}, ended),
        }
        if restart is not None and restart.any():
            self._restart(np.flatnonzero(restart))
        obs = batch.observe()
        values = self._state_values()
        infos = vector_info(values, np.ones(n, dtype=bool))
        if self.autoreset_mode is AutoresetMode.SAME_STEP and ended.any():
            rows = np.flatnonzero(ended)
            final_obs = np.full(n, None, dtype=object)
            for i in rows.tolist():
                final_obs[i] = obs[i]
            infos["final_obs"], infos["_final_obs"] = final_obs, ended.copy()
            infos["final_info"] = {**vector_info(values, ended), **end_info}
            infos["_final_info"] = ended.copy()
            self._restart(rows)
            obs = batch.observe(rows)
            infos.update(vector_info(self._state_values(), np.ones(n, dtype=bool)))
        else:
            infos.update(end_info)
            self._ended = ended  # SAME_STEP: none stays ended
        return obs, rewards, terminated, truncated, infos

    def _restart(self, rows: np.ndarray) -> None:
        """New episodes for the sub-environments `rows` (new paths from their generators)."""
        paths = [episode_path(self._rng(i), None, self.config) for i in rows.tolist()]
        self.batch.restart(paths, rows)
        self._steps[rows] = 0

    def _state_values(self) -> dict[str, np.ndarray]:
        """What the single env's info reports on every step and reset, for all rows."""
        sim = self.batch.sim
        return {
            "speed": sim.vehicle.vx,
            "distance": sim.distance,
            "roll_deg": np.degrees(sim.vehicle.roll),
            "deviation": sim.deviation,
            "tau_vod": self.batch.tau_vod,
        }

    # ------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from revo_lite.env.render import EnvRenderer

        frames = []
        for i in range(self.num_envs):
            if i not in self._renderers:
                self._renderers[i] = EnvRenderer(self.config)
            time_s = self._steps[i] * self.config.control_dt_s
            frames.append(self._renderers[i].draw(self.batch.sim, i, time_s))
        return tuple(frames)

    def close_extras(self, **kwargs) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()


def vector_info(values: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """Gymnasium's vector form of the infos of the sub-environments where `mask` is True:
    per key the values there (zeros elsewhere, None for objects) and the mask as
    ``_key``; no keys at all if no sub-environment reports them. Exactly what
    ``VectorEnv._add_info`` builds from single-env infos (float64 for floats, bool, object
    for strings), so that the two compare equal."""
    if not mask.any():
        return {}
    out = {}
    for key, value in values.items():
        value = np.asarray(value)
        if value.dtype == object:
            array = np.full(len(mask), None, dtype=object)
        else:
            array = np.zeros(len(mask), dtype=bool if value.dtype == np.bool_ else np.float64)
        array[mask] = value[mask]
        out[key], out[f"_{key}"] = array, mask.copy()
    return out


__all__ = ["VelocityControlVectorEnv", "vector_info"]
