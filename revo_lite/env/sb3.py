"""Stable-Baselines3's VecEnv interface over the native vector environment.

SB3 (not a dependency of revo_lite; ``pip install stable-baselines3``, or the ``dev`` or
``bench`` extra) trains on its own `VecEnv` type, not on Gymnasium's `VectorEnv`, and with its
own autoreset convention: ``step`` returns (obs, rewards, dones, infos) with
dones = terminated | truncated, every done sub-environment already reset (obs is the
first observation of its next episode), a list of one info dict per sub-environment,
and for a done one ``infos[i]["terminal_observation"]`` (its last observation) and
``infos[i]["TimeLimit.truncated"]`` (the episode was cut, not terminated: bootstrap).
That is Gymnasium's SAME_STEP autoreset in another layout, so the adapter runs the
vector env in that mode and only rearranges what it returns::

    from stable_baselines3 import DDPG
    from stable_baselines3.common.vec_env import VecMonitor
    from revo_lite.env.sb3 import sb3_vec_env

    venv = VecMonitor(sb3_vec_env(num_envs=8, method="revo+a"))  # episode stats in the logs
    model = DDPG("MlpPolicy", venv, seed=0).learn(10_000)

`SB3Adapter` holds that conversion and needs no SB3 (it is tested without it);
`sb3_vec_env` makes it an instance of SB3's `VecEnv` (importing SB3 there), which is
what SB3's algorithms check for. The sub-environments exist only as rows of one
simulator, so ``get_attr`` answers for all of them from the vector env, ``env_method``
calls a method of the vector env, and ``env_is_wrapped`` is False (no Gymnasium
wrapper, e.g. no `Monitor`: use SB3's `VecMonitor` on top, as above).
"""

from __future__ import annotations

from functools import cache

import numpy as np
from gymnasium.vector import AutoresetMode

from revo_lite.env.vector import VelocityControlVectorEnv


class SB3Adapter:
    """The SB3 VecEnv methods over a `VelocityControlVectorEnv` in SAME_STEP mode."""

    def __init__(self, env: VelocityControlVectorEnv) -> None:
        if env.metadata["autoreset_mode"] is not AutoresetMode.SAME_STEP:
            raise ValueError(
                "SB3 expects the same-step autoreset: build the vector env with "
                "autoreset_mode=AutoresetMode.SAME_STEP (sb3_vec_env does)"
            )
        self.env = env
        self.num_envs = env.num_envs
        self.observation_space = env.single_observation_space
        self.action_space = env.single_action_space
        self.reset_infos: list[dict] = [{} for _ in range(env.num_envs)]
        self._seeds: list[int | None] = [None] * env.num_envs
        self._options: list[dict] = [{} for _ in range(env.num_envs)]
        self._actions: np.ndarray | None = None

    # --- SB3's VecEnv interface ----------------------------------------
    def reset(self) -> np.ndarray:
        """Reset every sub-environment with the seeds of ``seed()`` (then forgotten, as
        in SB3's DummyVecEnv) and the options of ``set_options()``, which must be the
        same for all (the vector env takes one options dict)."""
        options = self._options[0]
        if any(o != options for o in self._options):
            raise ValueError("the options must be the same for every sub-environment")
        obs, infos = self.env.reset(seed=list(self._seeds), options=options or None)
        self.reset_infos = split_infos(infos, self.num_envs)
        self._seeds = [None] * self.num_envs
        self._options = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        return (obs, *to_sb3(rewards, terminated, truncated, infos, self.reset_infos))

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self.env, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        if len(self._indices(indices)) != self.num_envs:
            raise ValueError("the sub-environments share one simulator: set an attribute for all")
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        result = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> list:
        frames = self.env.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def seed(self, seed: int | None = None) -> list[int | None]:
        """The seeds of the next reset: seed + i for sub-environment i (SB3's rule)."""
        if seed is None:
            seed = int(np.random.default_rng().integers(2**32 - 1))
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def set_options(self, options: dict | list[dict] | None = None) -> None:
        options = options or {}
        self._options = list(options) if isinstance(options, list) else [options] * self.num_envs

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


def split_infos(infos: dict, n: int) -> list[dict]:
    """Gymnasium's vector infos (dict of arrays with ``_key`` masks) as one dict per
    sub-environment, holding the keys its mask marks."""
    out = [{} for _ in range(n)]
    for key, value in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        for i in np.flatnonzero(infos[f"_{key}"]).tolist():
            out[i][key] = value[i]
    return out


def to_sb3(rewards, terminated, truncated, infos: dict, reset_infos: list[dict]):
    """(rewards float32, dones, SB3's list of infos) of one SAME_STEP vector step; a done
    sub-environment's info is its last step's (``final_info``) with
    ``terminal_observation`` and ``TimeLimit.truncated``, its reset info goes into
    `reset_infos` (SB3 keeps it there)."""
    n = len(rewards)
    dones = np.logical_or(terminated, truncated)
    step_infos = split_infos(infos, n)
    if dones.any():
        finals = split_infos(infos["final_info"], n)
        for i in np.flatnonzero(dones).tolist():
            reset_infos[i] = step_infos[i]
            step_infos[i] = {
                **finals[i],
                "terminal_observation": infos["final_obs"][i],
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
            }
    return np.asarray(rewards, dtype=np.float32), dones, step_infos


@cache
def _sb3_class() -> type:
    try:
        from stable_baselines3.common.vec_env import VecEnv
    except ImportError as e:  # not a dependency of revo_lite
        raise ImportError(
            "sb3_vec_env needs stable-baselines3: pip install stable-baselines3"
        ) from e

    class SB3VecEnv(SB3Adapter, VecEnv):
        """The adapter as an SB3 `VecEnv` (SB3's algorithms check for that type)."""

        def __init__(self, env: VelocityControlVectorEnv) -> None:
            SB3Adapter.__init__(self, env)
            # (sets num_envs, the spaces, reset_infos, the seeds and the render mode again)
            VecEnv.__init__(self, env.num_envs, self.observation_space, self.action_space)

    return SB3VecEnv


def sb3_vec_env(
    env: VelocityControlVectorEnv | None = None, **make_kwargs
) -> SB3Adapter:  # an instance of stable_baselines3's VecEnv as well
    """SB3's VecEnv over `env`, or over ``VelocityControlVectorEnv(autoreset_mode=SAME_STEP,
    **make_kwargs)`` (e.g. ``num_envs=8, method="revo+a"``). Needs stable-baselines3."""
    cls = _sb3_class()
    if env is None:
        env = VelocityControlVectorEnv(autoreset_mode=AutoresetMode.SAME_STEP, **make_kwargs)
    return cls(env)
