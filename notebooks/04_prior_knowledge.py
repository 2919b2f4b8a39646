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
# 1. write down the paper's three learners on the vehicle environment and build them;
# 2. run the paper's protocol with the same calls `revo-lite reproduce` makes, and read
#    its learning curves normalised by VOD (Fig. 5/6);
# 3. compare velocity profiles on one path (Fig. 4) and watch learning on a single path
#    (Fig. 8);
# 4. animate the vehicle and measure where a trained learner beats VOD.
#
# ## 1. Three ways to use a prior controller
#
# VOD computes an action $\tau_{VOD}(s) \in [-1, 1]$ from the model (lesson 02). DDPG
# learns an actor $\mu(s)$ with outputs in $[-1, 1]$ (lesson 03). The executed
# throttle/brake $\tau$ is, for
#
# * **REVO** (no prior): $\tau = \mu(s)$, with the observation $s = \{v, P_s\}$;
# * **REVO+A** (prior in the *action*): $\tau = \mathrm{clip}(\tau_{VOD} + k\,\mu(s), -1, 1)$
#   with the authority $k$ = `EnvConfig.revo_a_authority` $= 2$. An actor that outputs 0
#   drives exactly like VOD; with $k = 2$ the sum reaches every actuator value from every
#   $\tau_{VOD}$ (with the paper's literal $k = 1$ the agent could not accelerate where VOD
#   brakes fully);
# * **REVO+F** (prior as a *feature*): $\tau = \mu(s, \tau_{VOD})$, the observation
#   extended by VOD's action, executed as it is.
#
# `make_env(method)` builds each stack as Gymnasium wrappers around one environment.

# %%
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import HTML
from matplotlib.animation import FuncAnimation

import revo_lite
from revo_lite import EnvConfig, evaluate, evaluation_paths, experiments, make_env
from revo_lite.env import VODPolicy
from revo_lite.experiments import plots

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"
RUN = os.environ.get("REVO_LITE_RUN")  # a finished `revo-lite reproduce` folder, if any

print("REVO+A authority k =", EnvConfig().revo_a_authority)
for method in ("revo", "revo+a", "revo+f"):
    env = make_env(method)
    print(f"{method:7s} observation {env.observation_space.shape}, action {env.action_space}")
env = make_env("revo+a")
obs, info = env.reset(seed=0)
print("tau_VOD at the start:", info["tau_vod"])

# %% [markdown]
# ## 2. The protocol, as `revo-lite reproduce` runs it
#
# `experiments.reproduce(out, cfg)` is exactly what the command does, step by step
# (each writes its files into the run directory `out`):
#
# 1. `vod_baseline`: VOD on the fixed evaluation paths (`eval_paths(cfg)`);
# 2. `train_run` for every method and seed: a checkpoint and an evaluation without
#    exploration every `eval_every` updates, as rows of `metrics.csv`;
# 3. the further experiments: `vod_factor_experiment` (Fig. 7), `single_path_experiment`
#    (Fig. 8), `best_checkpoints` and `final_evaluation` (the t-test),
#    `example_profiles` (Fig. 4);
# 4. `write_report`: figures and summary.md (`revo-lite report`).
#
# Here the run is tiny (one seed, a few hundred updates), so the learners barely move
# from where they start. Set `REVO_LITE_RUN` to a finished run's folder (e.g. after
# `revo-lite reproduce --preset quick --out runs/quick`) and the same cells show it.

# %%
cfg = experiments.ExperimentConfig.quick()
if QUICK:
    cfg = replace(
        cfg,
        seeds=(0,),
        updates=300,
        eval_every=100,
        eval_paths=3,
        ddpg=replace(cfg.ddpg, warmup_steps=100),
        vod_factors=(1.0, 1.1, 1.2),
        vod_factor_paths=5,
        final_episodes=5,
        single_path_episodes=(1, 2, 3, 4),
    )
else:
    cfg = replace(cfg, seeds=(0,), updates=4000, eval_paths=20, final_episodes=100)
if RUN:
    out = Path(RUN)
    cfg = experiments.load_config(out)
else:
    out = Path(tempfile.mkdtemp(prefix="revo_lite_lesson4_")) / "run"
    experiments.reproduce(out, cfg, jobs=1, progress=not QUICK)
print(open(out / "summary.md").read())

# %% [markdown]
# ## 3. Learning curves (Fig. 5 and 6)
#
# Each point is one checkpoint: the average velocity over the *successful* evaluation
# episodes divided by VOD's on the same paths (top), and the share of episodes that
# failed (bottom), mean and spread over the seeds. Read them together: a curve above 1 is
# only worth something if its failure rate stays near VOD's line. REVO+A starts at 1 with
# VOD's failure rate (its actor starts near 0, so it *is* VOD); REVO and REVO+F start
# from a random actor and must first learn to drive at all, which shows as a low speed
# ratio or many failures in the first checkpoints.

# %%
speed = experiments.learning_curves(out, cfg, "norm_speed")
fails = experiments.learning_curves(out, cfg, "failure_rate")
plots.learning_curve_figure(speed, "norm_speed", "average velocity / VOD's", 1.0)
plt.show()
vod_eval = experiments.read_json(out / "vod_eval.json")
plots.learning_curve_figure(
    {m: (u, 100 * v) for m, (u, v) in fails.items()},
    "failure_rate",
    "failure rate [%]",
    100 * vod_eval["failure_rate"],
)
plt.show()

# %% [markdown]
# ## 4. One path, two profiles (Fig. 4)
#
# The best REVO+A checkpoint (the fastest with at most 1 % failures) and VOD on the first
# evaluation path, over the velocity limit curve (dashed: no margin; solid: the limit VOD
# plans with, 30 % below the lateral limits). Where the two profiles coincide the learner
# still drives VOD's action; where REVO+A's lies above, it has learned that it may go
# faster than VOD plans, mostly on straights, where VOD brakes for the end of its 24 m
# look-ahead.

# %%
plots.example_profile_figure(experiments.read_json(out / "example.json"))
plt.show()

# %% [markdown]
# ## 5. Learning on a single path (Fig. 8)
#
# The paper trains REVO and REVO+F on one fixed path and looks at the training episodes
# themselves (exploration on), against VOD's profile (red). Read each row left to right:
# early episodes end early (a failure) or crawl; REVO+F sees $\tau_{VOD}$ and can copy it,
# so its profiles approach VOD's in fewer episodes than REVO's, which must find the
# braking points from the path alone.

# %%
single = experiments.read_json(out / "single_path.json")
plots.single_path_figure(single, cfg.single_path_episodes)
plt.show()

# %% [markdown]
# ## 6. Watch VOD drive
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
# ## 7. A trained REVO+A that beats VOD (shipped with the package)
#
# `revo_lite.pretrained("revo+a")` is a REVO+A policy trained for 55,000 updates with the
# `gamma95` preset (the paper's protocol, small networks, discount $\gamma = 0.95$). On
# 1000 fresh paths it drives about 4 % faster than VOD, at a failure rate no higher than
# VOD's (docs/results.md, section 4.5, has the numbers); the cell below measures it on
# new paths of its own.
#
# *Where* does it win? VOD plans to stop at the end of its 24 m look-ahead. Braking at
# $a_{max} = 6.5$ m/s$^2$, that caps it on a straight at
# $$v = \sqrt{2\,a_{max}\,d} = \sqrt{2 \cdot 6.5 \cdot 24} \approx 17.7 \text{ m/s}.$$
# The learner has seen many paths and "knows" the road rarely ends: the random paths'
# curvature can only grow at 0.002 1/m$^2$, so a curve beyond the look-ahead will come into
# view in time. So on straights it holds more speed than VOD, and in curves it drives much
# like VOD. The plot shows both along one path: the grey band is the path's |curvature|;
# where it is near zero the learner's profile lies above VOD's, which stays under the
# dotted cap, and where the band rises both slow down to about the same speed. The table
# after it groups the speeds of all steps by the curvature under the vehicle: the gain is
# in the "straight" column, not in the curves.

# %%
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
trained_f = revo_lite.pretrained("revo+f")  # the shipped REVO+F, for comparison
theirs = evaluate(trained_f, "revo+f", test_paths, trained_f.env_config)
ratio_f = theirs["avg_speed"][theirs["success"]].mean() / vod["avg_speed"][vod["success"]].mean()
print(f"trained REVO+F: {ratio_f:.3f}x VOD, failures {1 - theirs['success'].mean():.1%}")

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
# ## 8. What to take away
#
# * REVO+A is as good as VOD at update 0 — it starts from prior knowledge.
# * REVO starts from nothing and needs many updates (the paper: ~40k) to reach VOD;
#   REVO+F gets there sooner on one path because it can copy $\tau_{VOD}$.
# * In revo_lite's simulator VOD plans with a 30 % lateral margin and stops at the end of
#   its look-ahead, so a learner has room to be faster — and room to fail. Compare the
#   failure curves above.
# * A trained REVO+A uses part of that room (a few per cent, mostly on straights: the
#   ratio printed in section 7). The paper's +10 % is not reached here; docs/results.md,
#   section 4, measures why.

# %%
res = evaluate(None, "vod", evaluation_paths(5, 0))
print("VOD on 5 new paths:", np.round(res["avg_speed"], 2), "m/s")
