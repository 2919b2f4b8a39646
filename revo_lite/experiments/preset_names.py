"""The names of the experiment presets; `ExperimentConfig` (revo_lite.experiments.config)
builds each one (`ExperimentConfig.preset_named`) and documents it.

A module of its own that imports nothing, so that `revo-lite --help` lists the presets
without importing the learner (torch). `ExperimentConfig.PRESETS` is this tuple; a test
checks that every name here is a preset and every preset is named here.
"""

PRESETS = (
    "paper", "quick", "smoke",
    "gamma95", "gamma95_avg", "gamma95_avg_n3", "gamma95_avg_n3_roll",
    "identified_prior", "identified_prior_paper_obs",
)  # fmt: skip
