# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Lesson 4 — Prior knowledge: REVO, REVO+A, REVO+F
#
# **Learning goals.** After this lesson you can
# 1. set up the paper's three learners on the vehicle environment:
#    REVO ($\tau = \pi(s)$), REVO+A ($\tau = \mathrm{clip}(\tau_{VOD} + k\,\pi(s))$, authority $k = 2$) and
#    REVO+F ($s = \{\tau_{VOD}, v, P_s\}$);
# 2. read learning curves normalised by VOD (the paper's Fig. 5/6);
# 3. compare velocity profiles on one path (Fig. 4) and watch learning on a single path
#    (Fig. 9);
# 4. animate the vehicle driving.
#
# Training here is short. For the real numbers run `revo-lite reproduce --preset quick`
# (minutes) or `--preset paper` (hours) and point `REVO_LITE_RUN` at its folder: this
# notebook then plots those results instead.

# %%
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import HTML
from matplotlib.animation import FuncAnimation

from revo_lite import experiments, make_env
from revo_lite.env.methods import VODPolicy, evaluate, evaluation_paths
from revo_lite.experiments import plots
from revo_lite.experiments.report import learning_curves

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"
RUN = os.environ.get("REVO_LITE_RUN")

# %% [markdown]
# ## 1. The three stacks
#
# REVO+A starts as VOD: its actor's last layer is initialised near zero, so the correction
# is ~0. REVO+F sees VOD's action as one more observation.

# %%
for method in ("revo", "revo+a", "revo+f"):
    env = make_env(method)
    print(f"{method:7s} observation {env.observation_space.shape}, action {env.action_space}")
env = make_env("revo+a")
obs, info = env.reset(seed=0)
print("tau_VOD at the start:", info["tau_vod"])

# %% [markdown]
# ## 2. Train briefly, evaluate against VOD
#
# Every checkpoint the policy drives a fixed set of evaluation paths without exploration;
# its average velocity over the successful episodes is divided by VOD's on the same
# paths.

# %%
cfg = experiments.ExperimentConfig.quick()
if QUICK:
    cfg = replace(
        cfg,
        updates=300,
        eval_every=100,
        eval_paths=3,
        seeds=(0,),
        ddpg=replace(cfg.ddpg, warmup_steps=100),
        single_path_episodes=(1, 2, 3, 4),
    )
else:
    cfg = replace(
        cfg,
        updates=4000,
        eval_every=1000,
        eval_paths=20,
        seeds=(0,),
        single_path_episodes=(2, 10, 20, 40),
    )
out = Path(RUN) if RUN else Path(tempfile.mkdtemp(prefix="revo_lite_lesson4_"))
if not RUN:
    paths = evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
    experiments.write_json(
        out / "config.json", {"config": cfg.to_dict(), "version": "", "git_commit": ""}
    )
    vod = experiments.vod_baseline(out, cfg, paths)
    for method in cfg.methods:
        experiments.train_run(
            out / "runs" / f"{method}_seed0", method, 0, cfg, vod["avg_speed"], paths, progress=True
        )
else:
    from revo_lite.experiments.runner import load_config

    cfg = load_config(out)
speed = learning_curves(out, cfg, "norm_speed")
fails = learning_curves(out, cfg, "failure_rate")
plots.learning_curve_figure(speed, "norm_speed", "average velocity / VOD's", 1.0)
plt.show()
plots.learning_curve_figure(
    {m: (u, 100 * v) for m, (u, v) in fails.items()}, "failure_rate", "failure rate [%]", None
)
plt.show()

# %% [markdown]
# ## 3. One path, two profiles (Fig. 4)

# %%
rows = experiments.read_metrics(out / "runs" / "revo+a_seed0" / "metrics.csv")
best = experiments.best_checkpoint({0: rows})
example = experiments.example_profiles(out, cfg, best)
plots.example_profile_figure(example)
plt.show()

# %% [markdown]
# ## 4. Learning on a single path (Fig. 9)
#
# The paper trains REVO and REVO+F on one fixed path and looks at the training episodes:
# REVO+F soon imitates VOD through its extra feature, REVO takes longer.

# %%
if RUN and (out / "single_path.json").exists():
    single = experiments.read_json(out / "single_path.json")
else:
    single = {m: experiments.single_path_experiment(cfg, m) for m in ("revo", "revo+f")}
    single["vod"] = experiments.single_path_vod(cfg)
plots.single_path_figure(single, cfg.single_path_episodes)
plt.show()

# %% [markdown]
# ## 5. Watch VOD drive
#
# `render_mode="rgb_array"` draws a frame with matplotlib (no display needed); a
# `FuncAnimation` turns the frames into an animation (`to_jshtml`, no ffmpeg).

# %%
env = make_env("vod", render_mode="rgb_array")
policy = VODPolicy(env)
obs, _ = env.reset(seed=1)
frames = []
for _ in range(15 if QUICK else 100):
    frames.append(env.render())
    obs, r, term, trunc, _ = env.step(policy(obs))
    if term or trunc:
        break
fig, ax = plt.subplots(figsize=(8, 6))
ax.axis("off")
image = ax.imshow(frames[0])
anim = FuncAnimation(fig, lambda i: [image.set_data(frames[i])], frames=len(frames), interval=200)
plt.close(fig)
HTML(anim.to_jshtml())

# %% [markdown]
# ## 6. A trained REVO+A that beats VOD (shipped with the package)
#
# `revo_lite.pretrained("revo+a")` is a REVO+A policy trained for 55,000 updates with the
# `gamma95` preset (the paper's protocol, small networks, discount $\gamma = 0.95$). On 1000
# fresh paths it drives 3.7 % faster than VOD at 0.1 % failures (VOD: 0.6 %).
#
# *Where* does it win? VOD plans to stop at the end of its 24 m look-ahead. Braking at
# $a_{max} = 6.5$ m/s$^2$, that caps it on a straight at
# $$v = \sqrt{2\,a_{max}\,d} = \sqrt{2 \cdot 6.5 \cdot 24} \approx 17.7 \text{ m/s}.$$
# The learner has seen many paths and "knows" the road rarely ends: the random paths'
# curvature can only grow at 0.002 1/m$^2$, so a curve beyond the look-ahead will come into
# view in time. So on straights it holds more speed than VOD (in the closed loop VOD cruises
# at about 16.5 m/s, a little below the cap), and in curves it drives much like VOD. The
# plot shows both along one path; the table groups the speeds by the path's curvature
# under the vehicle (on 200 paths: straights 16.95 vs 15.42 m/s, sharp curves 7.83 vs
# 7.87 m/s).

# %%
import revo_lite  # noqa: E402

trained = revo_lite.pretrained("revo+a")
env_cfg = trained.env_config
test_paths = evaluation_paths(20 if QUICK else 200, seed=123, config=env_cfg)
ours = evaluate(trained, "revo+a", test_paths, env_cfg, record=True)
vod = evaluate(None, "vod", test_paths, env_cfg, record=True)
ratio = ours["avg_speed"][ours["success"]].mean() / vod["avg_speed"][vod["success"]].mean()
print(
    f"trained REVO+A vs VOD on {len(test_paths)} new paths: {ratio:.3f}x the speed, "
    f"failures {1 - ours['success'].mean():.1%} vs {1 - vod['success'].mean():.1%}"
)

fig, ax = plt.subplots(figsize=(9, 3.5))
ax.plot(vod["s_trace"][0], vod["speed_trace"][0], label="VOD")
ax.plot(ours["s_trace"][0], ours["speed_trace"][0], label="REVO+A (trained)")
kappa = np.abs(test_paths[0].curvature)
ax2 = ax.twinx()
ax2.fill_between(test_paths[0].s, kappa, color="grey", alpha=0.2)
ax2.set_ylabel("|curvature| [1/m]")
ax2.set_ylim(0, 4 * kappa.max())
ax.axhline(17.7, ls=":", c="k", lw=0.8, label="VOD's cap sqrt(2 a_max 24 m)")
ax.set_xlim(0, max(np.nanmax(vod["s_trace"][0]), np.nanmax(ours["s_trace"][0])))
ax.set_xlabel("distance along the path [m]")
ax.set_ylabel("speed [m/s]")
ax.legend(loc="lower right")
ax.set_title("one path: on the straight the learner holds more speed than VOD")
plt.show()


# %%
# Speed by road type: curvature of the path under the vehicle, every step of every
# successful episode.
def speed_by_curvature(res, paths):
    rows = []
    for i in np.flatnonzero(res["success"]):
        s, v = res["s_trace"][i], res["speed_trace"][i]
        ok = np.isfinite(s)
        k = np.interp(s[ok], paths[i].s, np.abs(paths[i].curvature))
        rows.append(np.c_[k, v[ok]])
    return np.concatenate(rows)


bins = [(0, 0.004, "straight"), (0.004, 0.02, "gentle"), (0.02, 0.05, "medium"), (0.05, 1, "sharp")]
for name, res in (("VOD", vod), ("REVO+A", ours)):
    kv = speed_by_curvature(res, test_paths)
    means = [kv[(kv[:, 0] >= lo) & (kv[:, 0] < hi), 1].mean() for lo, hi, _ in bins]
    print(f"{name:7s}", "  ".join(f"{b[2]} {m:5.2f} m/s" for b, m in zip(bins, means, strict=True)))

# %% [markdown]
# ## 7. What to take away
#
# * REVO+A is as good as VOD at update 0 — it starts from prior knowledge.
# * REVO starts from nothing and needs many updates (the paper: ~40k) to reach VOD.
# * In revo_lite's simulator VOD plans with a 30 % lateral margin and stops at the end of
#   its look-ahead, so a learner has room to be faster — and room to fail. Compare the
#   failure curves above.
# * A trained REVO+A uses part of that room (+3.7 %, mostly on straights). The paper's
#   +10 % is not reached here; docs/results.md, section 4, measures why.

# %%
res = evaluate(None, "vod", evaluation_paths(5, 0))
print("VOD on 5 new paths:", np.round(res["avg_speed"], 2), "m/s")
