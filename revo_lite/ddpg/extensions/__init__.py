"""Variants of DDPG that no preset and no lesson uses, kept for the ablations
(benchmarks/studies/ablation_learners.py; docs/results.md, "Ablations") and sweeps: each a
plain subclass of ``revo_lite.ddpg.agent.DDPG`` that overrides the hooks where it acts and
calls ``super()``. ``revo_lite.ddpg.make_agent(config, ...)`` picks the one a config's
fields switch on (``revo_lite.ddpg.factory.agent_class``).

* ``td3.TD3``: clipped double Q, target policy smoothing, delayed policy updates
  (Fujimoto et al. 2018);
* ``lagrangian.DDPGLagrangian``: failures as a constraint, a cost critic and a
  PID-controlled multiplier (Stooke et al. 2020);
* ``prioritized.PrioritizedDDPG``: prioritised replay (Schaul et al. 2016);
* ``residual.ResidualDDPG``: the prior's L2 term and the critic warm-up of residual RL;
* ``annealed_noise.AnnealedNoiseDDPG``: exploration noise annealed over the updates.
"""

from revo_lite.ddpg.extensions.annealed_noise import AnnealedNoiseDDPG
from revo_lite.ddpg.extensions.lagrangian import CostReplayBuffer, DDPGLagrangian, PIDLagrangian
from revo_lite.ddpg.extensions.prioritized import PrioritizedDDPG, PrioritizedReplayBuffer
from revo_lite.ddpg.extensions.residual import ResidualDDPG
from revo_lite.ddpg.extensions.td3 import TD3

__all__ = [
    "AnnealedNoiseDDPG",
    "CostReplayBuffer",
    "DDPGLagrangian",
    "PIDLagrangian",
    "PrioritizedDDPG",
    "PrioritizedReplayBuffer",
    "ResidualDDPG",
    "TD3",
]
