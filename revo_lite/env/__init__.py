"""The learning problem: the Gymnasium environment, the paper's four method stacks and the
closed loop that runs them on a batch of vehicles.

Read in this order:

* `revo_lite.env.environment`: `VelocityControlEnv` (``revo_lite/VelocityControl-v0``),
  `EnvConfig`, the observation and the step's named rules (`reward`, `is_terminated`,
  `is_truncated`, `is_path_end`).
* `revo_lite.env.methods`: VOD / REVO / REVO+A / REVO+F as environment stacks (`make_env`).
* `revo_lite.env.closed_loop`: the same methods for B vehicles at once (`MethodBatch`) and
  the evaluation on a fixed set of paths (`evaluate`, `evaluation_paths`).
* `revo_lite.env.vector`: `VelocityControlVectorEnv`, the vector environment of every method
  on the batch-first simulator (the vector entry point of ``revo_lite/VelocityControl-v0``).
* `revo_lite.env.render`: rgb_array frames.
"""

from revo_lite.env.closed_loop import MethodBatch, evaluate, evaluation_paths
from revo_lite.env.environment import (
    EnvConfig,
    VelocityControlEnv,
    is_path_end,
    is_terminated,
    is_truncated,
    make_config,
    observe,
    reward,
)
from revo_lite.env.methods import (
    ENV_ID,
    LEARNERS,
    METHODS,
    REVOActionWrapper,
    REVOFeatureWrapper,
    agent_observation,
    check_method,
    executed_action,
    make_env,
    revo_a_action,
)
from revo_lite.env.vector import VelocityControlVectorEnv

__all__ = [
    "ENV_ID",
    "LEARNERS",
    "METHODS",
    "EnvConfig",
    "MethodBatch",
    "REVOActionWrapper",
    "REVOFeatureWrapper",
    "VelocityControlEnv",
    "VelocityControlVectorEnv",
    "agent_observation",
    "check_method",
    "evaluate",
    "executed_action",
    "evaluation_paths",
    "is_path_end",
    "is_terminated",
    "is_truncated",
    "make_config",
    "make_env",
    "observe",
    "revo_a_action",
    "reward",
]
