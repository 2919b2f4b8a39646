"""The learning problem: the Gymnasium environment and the paper's four method stacks.

* `revo_lite.env.environment`: `VelocityControlEnv` (``revo_lite/VelocityControl-v0``),
  `EnvConfig`, the observation and the reward.
* `revo_lite.env.methods`: VOD / REVO / REVO+A / REVO+F (`make_env`), the batched
  evaluation on a fixed set of paths (`evaluate`, `evaluation_paths`).
* `revo_lite.env.vector`: `VelocityControlVectorEnv`, the vector environment of every method
  on the batch-first simulator (the vector entry point of ``revo_lite/VelocityControl-v0``).
* `revo_lite.env.render`: rgb_array frames.
"""

from revo_lite.env.environment import EnvConfig, VelocityControlEnv, make_config, observe, reward
from revo_lite.env.methods import (
    ENV_ID,
    METHODS,
    MethodBatch,
    REVOActionWrapper,
    REVOFeatureWrapper,
    VODPolicy,
    check_method,
    evaluate,
    evaluation_paths,
    make_env,
    revo_a_action,
)
from revo_lite.env.vector import VelocityControlVectorEnv

__all__ = [
    "ENV_ID",
    "METHODS",
    "EnvConfig",
    "MethodBatch",
    "REVOActionWrapper",
    "REVOFeatureWrapper",
    "VODPolicy",
    "VelocityControlEnv",
    "VelocityControlVectorEnv",
    "check_method",
    "evaluate",
    "evaluation_paths",
    "make_config",
    "make_env",
    "observe",
    "revo_a_action",
    "reward",
]
