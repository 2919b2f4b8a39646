"""The course's figures (matplotlib, Agg-safe), a layer of their own below the experiments:
they need only `revo_lite.core`, `revo_lite.sim` and `revo_lite.vod`, so a lesson that draws
them (01, 02) never imports the learner or torch.

* `plots`: the experiments' figures (the paper's Fig. 4-8, sweeps) and `save`.
* `vod_plots`: one drive (path, speed, roll, wheel loads) and the paper's Fig. 2 (the limit
  curve, the optimal profile, its points B-E).

Import the module you need (`from revo_lite.figures.plots import save`): this front imports
nothing, so `import revo_lite.figures` does not import matplotlib either.
"""
