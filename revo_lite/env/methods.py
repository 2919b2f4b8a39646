"""The paper's four methods: what each executes and what its agent observes.

This is the one description of the four, used by the single environment's stacks
(`make_env`: Gymnasium wrappers) and by the batch of vehicles
(`revo_lite.env.closed_loop.MethodBatch`) alike: both call `executed_action` and
`agent_observation`.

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

Every method but REVO computes tau_VOD (`uses_tau_vod`); the three but VOD learn
(`LEARNERS`).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from revo_lite.env.environment import EnvConfig, check_action, make_config

METHODS = ("vod", "revo", "revo+a", "revo+f")
LEARNERS = METHODS[1:]  # the three that learn (DDPG); VOD is the model-based baseline
ENV_ID = "revo_lite/VelocityControl-v0"


def check_method(method: str) -> str:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    return method


def uses_tau_vod(method: str) -> bool:
    """Whether `method` needs tau_VOD at each step (all but REVO, which does not use VOD)."""
    return method != "revo"


def executed_action(method: str, tau_vod, agent_action, authority: float) -> np.ndarray:
    """The throttle/brake tau (B,) that `method` executes, from tau_VOD (B,) and the
    agent's actions a (B, 1): VOD tau_VOD (a ignored); REVO and REVO+F a (tau_VOD unused,
    may be None); REVO+A clip(tau_VOD + k a, -1, 1) (`revo_a_action`). float64, like
    tau_VOD."""
    if method == "vod":
        return tau_vod
    if method == "revo+a":
        return revo_a_action(tau_vod, agent_action, authority)
    return np.asarray(agent_action, dtype=np.float64).reshape(-1)


def agent_observation(method: str, observation: np.ndarray, tau_vod) -> np.ndarray:
    """What the agent of `method` observes: the environment's observation ((d,) or (B, d),
    float32), for REVO+F with tau_VOD (scalar or (B,)) appended as the last entry."""
    if method != "revo+f":
        return observation
    tau = np.asarray(tau_vod, dtype=np.float32)[..., None]
    return np.concatenate([observation, tau], axis=-1)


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
        k = env.config.revo_a_authority
        return executed_action("revo+a", np.array([env.tau_vod]), agent_action, k)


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
        return agent_observation("revo+f", observation, self.env.unwrapped.tau_vod)


def make_env(
    method: str, config: EnvConfig | None = None, render_mode: str | None = None, **overrides
) -> gym.Env:
    """The environment stack of `method` ("vod" and "revo": the plain env); keyword
    overrides change fields of `config`."""
    check_method(method)
    cfg = make_config(config, **overrides)
    env = gym.make(ENV_ID, config=cfg, render_mode=render_mode)  # it truncates itself
    if method == "revo+a":  # executed_action's sum, before the env's own step
        env = REVOActionWrapper(env)
    elif method == "revo+f":  # agent_observation's tau_VOD, after it
        env = REVOFeatureWrapper(env)
    return env
