"""Annealed exploration on DDPG (``DDPGConfig.noise_decay_updates``, ``noise_sigma_final``;
off in every preset, the ablation arms ``gamma95_anneal`` and ``gamma95_avg_anneal`` use it).

[8]'s noise N_t is scaled so that its sigma falls linearly from ``noise_sigma`` to
``noise_sigma_final`` over the first ``noise_decay_updates`` updates, then stays there. The
critic learns the value of the policy that *explores*; the less it explores late in
training, the closer that is to the deterministic policy being evaluated ("greedy in the
limit": Singh, Jaakkola, Littman & Szepesvari 2000).
"""

from __future__ import annotations

import numpy as np

from revo_lite.ddpg.agent import DDPG


class AnnealedNoiseDDPG(DDPG):
    """DDPG whose exploration noise is annealed (``noise_decay_updates`` > 0)."""

    variant = "annealed_noise"

    def noise_scale(self) -> float:
        """Exploration noise multiplier now: 1, or the linear anneal of noise_decay_updates."""
        cfg = self.config
        if cfg.noise_decay_updates == 0 or cfg.noise_sigma == 0:
            return 1.0
        done = min(1.0, self.n_updates / cfg.noise_decay_updates)
        sigma_now = cfg.noise_sigma + done * (cfg.noise_sigma_final - cfg.noise_sigma)
        return sigma_now / cfg.noise_sigma

    def exploration_noise(self, n: int | None, member: int = 0) -> np.ndarray:
        noise = super().exploration_noise(n, member)
        if self.config.noise_decay_updates > 0:
            noise = noise * self.noise_scale()
        return noise
