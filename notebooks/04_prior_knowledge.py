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
# # Lesson 4 — Prior knowledge: REVO, REVO+A, REVO+F against VOD
#
# **Prerequisites.** Lesson 2 (VOD: the velocity limit curve, the forward/backward passes)
# and lesson 3 (DDPG: actor, critic, replay, the update). Python with numpy and
# matplotlib.
#
# **Learning goals.** After this lesson you can
# 1. state the vehicle task as an MDP and write down the paper's three learners and VOD
#    with their equations;
# 2. read the learning curves of the paper's protocol (Fig. 5 and 6), including the
#    checkpoints where a curve's number means little;
# 3. say what of the paper was reproduced here and what was not, with the numbers;
# 4. explain with an equation *where* a trained learner beats VOD (straights vs curves)
#    and see it on one path (Fig. 4) and in an animation of both driving;
# 5. run a small training run yourself with the calls `revo-lite reproduce` makes.
#
# **Exercise** for this lesson: 7 (the REVO+A action) in
# [`exercises/exercises.ipynb`](exercises/exercises.ipynb).
#
# The results shown are those of a full run of the paper's protocol (5 seeds x 3 methods x
# 90,000 updates, `revo-lite reproduce --preset gamma95_avg_n3_roll`, 1 h 08 min on 2
# cores), shipped with the package: nothing here trains for long. (`gamma95_avg_n3_roll`:
# the small networks of the smoke preset, discount 0.95, an averaged evaluation actor,
# 3-step returns, and the roll state in the observation; docs/results.md, section 6, says
# why each.) Set `REVO_LITE_QUICK=1` to run
# the lesson in under a minute (fewer paths, a shorter animation, a smaller run).
#
# ## 1. The task and the four controllers
#
# **The MDP.** One episode is 100 control steps of $\Delta t = 0.2$ s (20 s) on a new
# random path, steered by pure pursuit (lesson 1).
# * *State* $s = \{v, P_s\}$: the speed and the next 25 path points, 1 m apart, in the
#   vehicle's frame (scaled: $v / v_{max}$ and coordinates / 24 m). The run shown here
#   adds the roll angle and rate, $\varphi / \alpha_{max}$ and
#   $\dot\varphi\,\Delta t / \alpha_{max}$ (`EnvConfig(observe_roll=True)`): the body's
#   roll is a spring-damper that keeps swinging after a bend (lesson 1), and without it
#   two states with the same speed and look-ahead, one about to roll over and one not,
#   look alike to the agent. The paper's state has no roll; VOD does not use it.
# * *Action* $\tau \in [-1, 1]$: the throttle ($\tau > 0$) or brake ($\tau < 0$) as a
#   fraction of the maximum wheel force.
# * *Reward* $r = 0.2\, v / v_{max}$ per step while stable, $r = -1$ when the vehicle
#   fails (roll beyond 4°, sliding, a wheel lifting off or more than 2 m off the path;
#   the episode *terminates*), and $-0.2$ when it stands still. The 20 s limit
#   *truncates* the episode (lesson 3: it still bootstraps).
#
# **The controllers.** VOD computes $\tau_{VOD}(s) \in [-1, 1]$ from the model (lesson 2):
# the fastest profile under its planning limit over the look-ahead that can stop at its
# end, executed as $\tau_{VOD} = a_0 / a_{max}$. DDPG learns an actor $\mu(s) \in [-1, 1]$
# (lesson 3). The executed $\tau$ is, for
#
# * **VOD**: $\tau = \tau_{VOD}(s)$;
# * **REVO** (no prior): $\tau = \mu(s)$;
# * **REVO+A** (prior in the *action*): $\tau = \mathrm{clip}(\tau_{VOD}(s) + k\,\mu(s),
#   -1, 1)$ with the authority $k$ = `EnvConfig.revo_a_authority` $= 2$. An actor that
#   outputs 0 drives exactly like VOD. With $k = 2$ the sum reaches every actuator value
#   from every $\tau_{VOD}$; with the paper's literal $k = 1$ the agent could not
#   accelerate where VOD brakes fully (revo_lite's reading of the paper's unbounded sum);
# * **REVO+F** (prior as a *feature*): $\tau = \mu(s, \tau_{VOD}(s))$, the observation
#   extended by VOD's action, executed as it is.
#
# `make_env(method)` builds each as Gymnasium wrappers around one environment.

# %%
import os
from dataclasses import replace
from tempfile import TemporaryDirectory

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import HTML, display
from matplotlib.animation import FuncAnimation

import revo_lite
from revo_lite import EnvConfig, evaluate, evaluation_paths, experiments, make_env
from revo_lite.core import palette, read_json
from revo_lite.experiments.further import example_profile_data
from revo_lite.figures import plots

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"
palette.use()  # the course's colour-blind-safe colours, a line style per colour

print("REVO+A authority k =", EnvConfig().revo_a_authority)
for method in ("revo", "revo+a", "revo+f"):
    env = make_env(method, observe_roll=True)  # as in the shipped run
    print(f"{method:7s} observation {env.observation_space.shape}, action {env.action_space}")
env = make_env("revo+a")
obs, info = env.reset(seed=0)
print("tau_VOD at the start:", info["tau_vod"])

# %% [markdown]
# ## 2. The paper's protocol, run in full (Fig. 5 and 6)
#
# Every 5,000 updates each learner's policy is saved and evaluated without exploration on
# the same 100 random paths, VOD too. Each point is one checkpoint: the average velocity
# over the *successful* episodes divided by VOD's on the same paths (Fig. 5), and the
# share of episodes that failed (Fig. 6), mean and $\pm 1$ std over the 5 seeds.
#
# Read the two together. A speed point is only worth something if its failure rate
# stays near VOD's line: where most episodes fail, the speed is that of the few that
# survived (drawn **hollow**: REVO+F reads 0.98 at 5,000 updates while failing on 77 %
# of the paths, REVO's 0.85 there is the one survivor of one seed). A hollow point has no
# error bar: its seeds' speeds are a handful of survivors each (REVO at 10,000 updates:
# 0.98, 1.00, 0.17, 0.95 and none), a spread of luck, not of the policy. Where every
# episode of every seed failed there is no speed at all (an **x** on the bottom axis;
# none in this run). REVO+A starts at 1 with VOD's failure rate (its actor
# starts near 0, so it *is* VOD); REVO and REVO+F start from a random actor and first
# have to learn to drive at all.

# %% mystnb={"image": {"alt": "The paper's Fig. 5 from the shipped full run: average velocity relative to VOD's against policy updates, 0 to 90,000, mean over 5 seeds with plus-minus one standard deviation bars (none on the hollow points), the y axis from 0.7 to 1.1. REVO+A (dash-dot) starts at 1.0 and rises steadily to about 1.06; REVO+F (dotted) starts hollow at 0.98 at 5,000 updates, where most episodes failed, and climbs to about 1.05; REVO (dashed) has hollow points at 0.85 and 0.77 at 5,000 and 10,000 updates, then a bar of about plus-minus 0.04 from 15,000 on, reaches VOD's level (solid line at 1.0) by about 55,000 and ends at about 1.05."}}
run = experiments.shipped_results()  # the full run (read-only)
cfg = experiments.load_config(run)
print(f"preset {cfg.preset}: seeds {cfg.seeds}, {cfg.updates} updates, {cfg.eval_paths} paths")
speed = experiments.learning_curves(run, cfg, "norm_speed")
fails = experiments.learning_curves(run, cfg, "failure_rate")
for method, (_, values) in speed.items():
    print(f"{method}: {values.shape[0]} seeds x {values.shape[1]} checkpoints")
vod_eval = read_json(run / "vod_eval.json")
# Fig. 5 from 0.7 up (REVO's 0.77 at 10k is the lowest point after 0; both learners without
# the prior start near 0); an error bar past the axis would be cut and marked there
fig5, fig6 = plots.training_figures(speed, fails, vod_eval["failure_rate"], speed_ylim=(0.7, 1.1))
fig5.axes[0].set_title("Fig. 5: average velocity during training, relative to VOD")
fig6.axes[0].set_title("Fig. 6: failure rate during training")
plt.close(fig6)  # shown in the next cell, with its own description
plt.show()
updates_axis = speed["revo"][0]
print(f"mean over seeds: speed / VOD's (failure rate); VOD fails on {vod_eval['failure_rate']:.0%}")
print("updates " + "".join(f"{m:>16s}" for m in speed))
for k in (5_000, 10_000, 30_000, 40_000, 55_000, 90_000):
    j = int(np.flatnonzero(updates_axis == k)[0])
    cells = [
        f"{np.nanmean(speed[m][1][:, j]):.2f} ({np.mean(fails[m][1][:, j]):4.0%})" for m in speed
    ]
    print(f"{k:7d} " + "".join(f"{c:>16s}" for c in cells))

# %% mystnb={"image": {"alt": "The paper's Fig. 6 from the shipped full run: failure rate in percent against policy updates, mean over 5 seeds with plus-minus one standard deviation bars, and VOD's rate of about 2 % as a solid line. REVO (dashed) fails on nearly every path at 5,000 updates and on 85 % at 10,000, then falls to about 0 by 30,000 and stays there; REVO+F (dotted) peaks at about 77 % at 5,000 and drops to a few per cent by 15,000; REVO+A (dash-dot) stays between about 2 and 7 % throughout."}}
display(fig6)

# %% [markdown]
# (Fig. 5 is cut at 0.7: REVO and REVO+F start near 0. REVO's hollow points at 5k and
# 10k are a few survivors; it reaches VOD's failure rate by 30,000 updates and VOD's
# speed by about 55,000. Fig. 6 shows the failures: at 90,000 updates REVO+A and REVO+F
# fail on 5.4 % and 3.0 % of these 100 paths (means over the 5 seeds), REVO on 0.2 %.)
#
# **Best checkpoints on 1000 new episodes.** revo_lite's reading of the paper's rule (the
# paper asks for "high velocity and low failure rates") picks, per method, the fastest
# checkpoint over all seeds that fails on at most 1 % of the 100 paths, and drives it on
# 1000 paths no checkpoint saw; a Welch t-test compares its speeds with VOD's (the paper
# used Student's t-test; Welch's does not assume that the two speed samples have equal
# variances).

# %%
final = read_json(run / "final.json")
vod_speed = final["vod"]["avg_speed"]
print(f"{final['episodes']} new episodes")
print(f"{'method':8s} {'pick':>16s} {'speed':>10s} {'vs VOD':>7s} {'failures':>9s}  p (Welch)")
for method in ("vod", "revo", "revo+a", "revo+f"):
    row = final[method]
    pick = "-" if method == "vod" else f"seed {row['seed']}, {row['updates'] // 1000}k"
    p = f"{row['p_value']:.0e}" if "p_value" in row else "-"
    print(
        f"{method:8s} {pick:>16s} {row['avg_speed']:7.2f} m/s {row['avg_speed'] / vod_speed:7.3f}"
        f" {row['failure_rate']:9.1%}  {p}"
    )

# %% [markdown]
# ## 3. What was reproduced, and what was not
#
# | the paper's finding | here |
# |---|---|
# | REVO+A is as good as VOD from the start | **reproduced**: 1.000 at 0 updates; its median over seeds stays $\ge$ 0.99 at every checkpoint, its median failure rate $\le$ 5 % |
# | REVO needs ~40k updates to reach VOD | **roughly**: REVO is at VOD's failure rate by 30k, at 0.98 of its speed at 40k and at 1.00 by 50-55k (mean over seeds) |
# | REVO+F imitates VOD on a single path (Fig. 8) | **reproduced** (section 5 below) |
# | VOD scaled up by 5-20 % fails more and more (Fig. 7) | **reproduced**, steeper than the paper's (lesson 2) |
# | the learners end ~10 % faster than VOD with < 1 % failures | **mostly**: 5-8 % faster, at fewer failures than VOD: REVO+A 1.075x at 0.4 %, REVO 1.064x at 0.0 %, REVO+F 1.054x at 0.2 % (VOD 0.9 %); a second run of the same configuration (its seeds trained together) picked a REVO+F at 1.093x at 0.2 % |
#
# Why not the paper's 10 %? Not for want of room: the identified VOD of section 8, which
# sees only the paper's state, drives 1.102x VOD at 0.2 % failures (docs/results.md,
# section 3). The learners over the paper's VOD take part of it: 1.04x without the roll
# state, 1.075x with it (1.093x for the second run's REVO+F), and checkpoints at 1.08x exist, but at 10-15 % failures. The paper's reward does not ask
# for < 1 % failures: a penalty of $-1$ plus the lost rest of an episode costs less than
# what 2-3 % more speed earns over many episodes, so the return prefers policies that
# fail on a few per cent of the paths; the learners drift there late in training (Fig. 6),
# and the best-checkpoint rule keeps the picks safe. What got the learners this far, one
# change at a time with 3 seeds each: a shorter discount (0.95), an averaged evaluation
# actor, 3-step returns, and the roll state; docs/results.md, section 6, has every remedy
# that was tried, including those that did not help. (The earlier runs, without the roll
# state, are shipped too: `experiments.shipped_results("gamma95_avg_n3")` reached 1.042x.)
# The paper's 90,000 updates are the other limit: run to 270,000, REVO keeps climbing and
# reaches 1.124x at 0.1 % failures on fresh paths, taking the straights at 17.9 m/s, faster
# than any learner over the paper's VOD in 90k, and REVO+A 1.112x at 0.4 % (docs/results.md,
# section 2; `revo_lite.pretrained("revo")` and `pretrained("revo+a")` are those picks, and
# `experiments.shipped_results("gamma95_avg_n3_roll_270k")` holds their curves).
#
# (The `paper` preset, Lillicrap's DDPG settings, is not the way to "the real numbers":
# with them the actor saturates at full throttle or brake within a few thousand updates
# here; docs/results.md, section 2.)
#
# ## 4. Where the learner wins: one path (Fig. 4) and an equation
#
# VOD plans to stop at the end of its $d = 24$ m look-ahead. Braking at $a_{max} = F_{max}
# / m$ = 21 kN / 3200 kg = 6.56 m/s$^2$ it could stop from $\sqrt{2\,a_{max}\,d} = 17.7$
# m/s, and there it brakes fully. But it keeps each action for $\Delta t = 0.2$ s before
# it plans again, and covers $v\,\Delta t$ of the look-ahead meanwhile, so it only
# accelerates while
#
# $$v^2 \le 2\,a_{max}\,(d - v\,\Delta t),$$
#
# that is, solving the quadratic for $v$,
#
# $$v \le -a_{max}\Delta t + \sqrt{(a_{max}\Delta t)^2 + 2\,a_{max}\,d} \approx 16.5
# \text{ m/s}$$
#
# (the cell below prints it from the parameters), the speed at which it cruises on every
# straight (the flat stretches of VOD's solid line below). A
# learner that has seen many paths "knows" the road rarely ends: the random paths'
# curvature can only grow at 0.002 1/m$^2$, so a curve beyond the look-ahead comes into
# view in time to brake. So on straights it holds more speed than VOD. In curves VOD
# plans at one flat margin below the roll limit (lesson 2); the learner, which sees the
# roll, finds where that margin is wider than needed, and gains there too.
#
# Below: the shipped REVO+A (`revo_lite.pretrained("revo+a")`, the rule's pick of this
# protocol run to 270,000 updates, which beat this run's pick on fresh paths) and VOD on
# the first evaluation path (the paper's Fig. 4), then both on new paths,
# with every step grouped by the curvature under the vehicle. Read the bars with the
# cruise-speed cap in mind: on straights VOD is held at about 16.5 m/s by its look-ahead,
# and that is where the learner gains most (the brackets on REVO+A's bars give its gain in
# each group, on these paths); in curves it gains less, by braking later into them and
# carrying more speed through, as in Fig. 4 at about 220 m. Most of the distance is driven
# on straights and gentle curves.

# %% mystnb={"image": {"alt": "The paper's Fig. 4. Top: an evaluation path that loops around and crosses itself, with its start. Bottom: speed against distance along the path for VOD (solid) and the shipped REVO+A (dash-dot), under the velocity limit without margin (dotted grey) and VOD's planning limit (dashed grey), with VOD's cruise speed of 16.5 m/s as a dotted line. On the straights VOD stays flat at 16.5 m/s while REVO+A drives at about 19-22 m/s; in the long curve from about 60 to 140 m both hold about 10 m/s, REVO+A slightly faster."}}
trained = revo_lite.pretrained("revo+a")
env_cfg = trained.env_config
example = example_profile_data(evaluation_paths(1, cfg.eval_seed, env_cfg)[0], env_cfg, trained)
fig = plots.example_profile_figure(example)
a_max, d, dt = env_cfg.params.max_accel_mps2, env_cfg.horizon_length_m, env_cfg.control_dt_s
v_cruise = -a_max * dt + np.sqrt((a_max * dt) ** 2 + 2 * a_max * d)
ax = fig.axes[1]
ax.axhline(v_cruise, ls=":", color=palette.METHOD_STYLE["vod"]["color"], lw=1.5,
           label=f"VOD's cruise on a straight, {v_cruise:.1f} m/s")  # fmt: skip
ax.legend(fontsize=9, loc="lower center", ncol=2)
plt.show()

# %% mystnb={"image": {"alt": "Bar chart of mean speed by road type, straight, gentle, medium and sharp curvature, for VOD (hatched bars) and the shipped REVO+A (black bars), each labelled with its value and REVO+A's gain in per cent. The speeds fall from about 15-19 m/s on straight and gentle roads to about 8-9 m/s in sharp curves; REVO+A is faster in every group, most on the straights."}}
test_paths = evaluation_paths(30 if QUICK else 200, seed=123, config=env_cfg)
ours = evaluate(trained, "revo+a", test_paths, env_cfg, record=True)
vod = evaluate(None, "vod", test_paths, env_cfg, record=True)
ratio = ours["avg_speed"][ours["success"]].mean() / vod["avg_speed"][vod["success"]].mean()
print(
    f"shipped REVO+A vs VOD on {len(test_paths)} new paths: {ratio:.3f}x the speed, "
    f"failures {1 - ours['success'].mean():.1%} vs {1 - vod['success'].mean():.1%}"
)


def speed_by_curvature(res, paths, bins):
    """Mean speed of every step of every successful episode, by |curvature| under the CoM."""
    rows = []
    for i in np.flatnonzero(res["success"]):
        s, v = res["s_trace"][i], res["speed_trace"][i]
        ok = np.isfinite(s)
        rows.append(np.c_[np.interp(s[ok], paths[i].s, np.abs(paths[i].curvature)), v[ok]])
    kv = np.concatenate(rows)
    return [kv[(kv[:, 0] >= lo) & (kv[:, 0] < hi), 1].mean() for lo, hi, _ in bins]


bins = [(0, 0.004, "straight"), (0.004, 0.02, "gentle"), (0.02, 0.05, "medium"), (0.05, 1, "sharp")]
by_type = {name: speed_by_curvature(res, test_paths, bins) for name, res in (("VOD", vod), ("REVO+A", ours))}  # fmt: skip
fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
x = np.arange(len(bins))
gain = np.array(by_type["REVO+A"]) / np.array(by_type["VOD"]) - 1
for j, (name, means) in enumerate(by_type.items()):
    style = palette.METHOD_STYLE[name.lower()]
    bars = ax.bar(x + 0.4 * j - 0.2, means, 0.4, label=name, color=style["color"],
                  hatch=["//", ""][j], edgecolor="white")  # fmt: skip
    labels = [
        f"{m:.1f}" if name == "VOD" else f"{m:.1f} ({g:+.0%})"
        for m, g in zip(means, gain, strict=True)
    ]
    ax.bar_label(bars, labels=labels, fontsize=9)
ax.set_xticks(x, [f"{b[2]}\n|kappa| {b[0]}-{b[1]} 1/m" for b in bins], fontsize=9)
ax.set_ylabel("mean speed [m/s]")
ax.margins(y=0.12)  # room for the bar labels
ax.set_title(f"mean speed by road type, {len(test_paths)} new paths (REVO+A's gain in brackets)")
ax.legend(loc="upper right")
plt.show()

# %% [markdown]
# ## 5. Learning on a single path (Fig. 8)
#
# The paper trains REVO and REVO+F on one fixed path and looks at the training episodes
# themselves (exploration on) at episodes 5, 155, 205 and 405, against VOD's profile
# (solid). Each row is one episode, REVO on the left, REVO+F on the right (the paper has
# the two methods as rows). Episode 5 is not learning yet: it is the last of
# the 500 random warm-up steps (`DDPGConfig.warmup_steps`, five episodes of 100 steps)
# that fill the replay buffer before the first update, and REVO and REVO+F, seeded alike,
# drive the same uniformly random throttle there: their two traces are bitwise identical.
# On random throttle and brake both wander at 8-12 m/s and cover 164 m of the path in the
# 20 s without failing (the paper's episode 5 differs: both accelerate until they roll
# over). From the first update on they part: REVO+F sees $\tau_{VOD}$ and by episode 155
# copies VOD's profile closely (with the exploration noise on top), while REVO by then is
# slower than VOD on the straights (about 13-15 against 16.5 m/s) and about as fast in the
# curves, and by episode 405 overshoots VOD on the straights.

# %% mystnb={"image": {"alt": "The paper's Fig. 8: a grid of 8 panels, speed against distance on one path, one row per training episode (5, 155, 205 and 405), REVO on the left and REVO+F on the right, each with VOD's profile (solid) for comparison. At episode 5, the last of the random warm-up, the two rows show the same trace: 8-12 m/s, 164 m covered. From episode 155 on REVO+F (dotted) follows VOD's profile closely with some noise on top; REVO (dashed) is slower than VOD on the straights at episodes 155 and 205 and overshoots it at episode 405."}}
single = read_json(run / "single_path.json")
plots.single_path_figure(single, cfg.single_path_episodes)
plt.show()

# %% [markdown]
# ## 6. Watch them drive: REVO+A and VOD side by side
#
# Both vehicles start together on the same path; each frame is five control steps (1 s). The
# learner pulls ahead on the straights and both slow down to about the same speed in the
# curves. (`FuncAnimation` draws the frames with matplotlib, `to_jshtml` embeds them in
# the notebook: no ffmpeg needed.)

# %% mystnb={"image": {"alt": "An animation in two panels: on the left the path seen from above with VOD (square) and REVO+A (circle) moving along it; on the right both vehicles' speed against time. REVO+A pulls ahead on the straights; in the curves both slow to about the same speed."}}
path = test_paths[0]
steps = 40 if QUICK else 100
every = 5  # one frame per second keeps the notebook under 2 MB (each frame is a PNG in it)
fig, (ax_map, ax_v) = plt.subplots(1, 2, figsize=(8, 3.4), dpi=80, constrained_layout=True)
ax_map.plot(*path.points.T, color=palette.GREY, ls="-", lw=4, alpha=0.6, label="path")
ax_map.set_aspect("equal", adjustable="datalim")
ax_map.set_xlabel("x [m]")
ax_map.set_ylabel("y [m]")
ax_v.set_xlim(0, steps * env_cfg.control_dt_s)
ax_v.set_ylim(0, 25)
ax_v.set_xlabel("time [s]")
ax_v.set_ylabel("speed [m/s]")
t = np.arange(steps + 1) * env_cfg.control_dt_s
drawn = {}
for name, res, marker in (("VOD", vod, "s"), ("REVO+A", ours, "o")):
    style = palette.METHOD_STYLE[name.lower()]
    (dot,) = ax_map.plot([], [], marker, ms=9, color=style["color"], label=name)
    (line,) = ax_v.plot([], [], color=style["color"], ls=style["ls"], lw=2, label=name)
    drawn[name] = (res, dot, line)
# above the map, not on it: the vehicles start wherever the path does
ax_map.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False)
ax_v.legend(loc="lower right")


def frame(i):
    for res, dot, line in drawn.values():
        dot.set_data([res["x_trace"][0, i]], [res["y_trace"][0, i]])  # NaN once it ended
        line.set_data(t[: i + 1], res["speed_trace"][0, : i + 1])
    distance = {n: np.nanmax(r["s_trace"][0, : i + 1]) for n, (r, _, _) in drawn.items()}
    ax_v.set_title(f"t = {t[i]:.1f} s: REVO+A {distance['REVO+A'] - distance['VOD']:+.1f} m ahead")
    return [artist for _, dot, line in drawn.values() for artist in (dot, line)]


frame(0)
fig.canvas.draw()  # lay the figure out once, at its first frame: the frames only move data,
fig.set_layout_engine("none")  # and laying out each of them again costs time, changes nothing
anim = FuncAnimation(fig, frame, frames=range(0, steps + 1, every), interval=300)
plt.close(fig)
HTML(anim.to_jshtml(default_mode="once"))

# %% [markdown]
# ## 7. Run it yourself: the protocol's calls
#
# `revo-lite reproduce --preset gamma95_avg_n3_roll --jobs 2` is `experiments.reproduce(out, cfg)`,
# and it runs, each step writing its files into the run directory `out`:
#
# 1. `vod_baseline`: VOD on the fixed evaluation paths (`eval_paths(cfg)`);
# 2. `train_runs` for every method, its seeds together: a checkpoint and an evaluation
#    without exploration every `eval_every` updates, as rows of each seed's `metrics.csv`;
# 3. the further experiments: `vod_factor_experiment` (Fig. 7), `single_path_experiment`
#    (Fig. 8), `best_checkpoints` and `final_evaluation` (the t-test),
#    `example_profiles` (Fig. 4);
# 4. `write_report`: figures and summary.md (`revo-lite report`).
#
# **K seeds in one update.** `train_runs` trains the seeds of one method as one agent
# (`make_agent(config, env, seed=(0, 1, 2))`): its actor and critic are K networks stacked
# into one, every weight with a leading seed axis [K, ...] (`revo_lite/ddpg/stacked.py`).
# One update computes each seed's losses on its own minibatch and takes one Adam step on
# their sum, which is K Adam steps, since the seeds share no weight. Each seed keeps its
# own generator, noise, replay buffer and vehicle, so seed k meets the episodes and
# minibatches it meets alone; for K <= 7 its numbers are bitwise those of its lone run
# (tests/test_seeds.py), while the K seeds pay the Python and autograd overhead of one
# update instead of K, most of what an update of these small networks costs.
#
# Below, steps 1 and 2 alone: three REVO+A seeds trained together for 1,000 updates (a few
# hundred in quick mode), in a temporary folder that is deleted afterwards. This is far
# too short to pass VOD (the full run's REVO+A needs about 20,000 updates for 1.02x), but
# every row is a checkpoint like those of Fig. 5, one per seed, and the mean and standard
# deviation over the seeds are what Fig. 5's points and bars are made of.

# %% mystnb={"image": {"alt": "The average velocity relative to VOD's against updates for the three REVO+A seeds trained together in this cell, one thin line per seed and their mean as a thick dash-dot line, with VOD's level 1.0 as a solid line; every point lies within a few tenths of a per cent of 1.0."}}
small = replace(
    experiments.ExperimentConfig.gamma95_avg_n3_roll(),
    methods=("revo+a",),
    seeds=(0, 1, 2),
    updates=400 if QUICK else 1000,
    eval_every=200 if QUICK else 500,
    eval_paths=8 if QUICK else 20,  # from 8 paths on, all seeds in one batch (fast)
    ddpg=replace(cfg.ddpg, warmup_steps=100 if QUICK else 250),
)
with TemporaryDirectory(prefix="revo_lite_lesson4_") as tmp:
    paths = experiments.eval_paths(small)  # the fixed evaluation paths of every checkpoint
    vod_small = experiments.vod_baseline(tmp, small, paths)  # step 1: VOD on them
    runs = experiments.train_runs(  # step 2: the three seeds, one agent; rows per seed
        [experiments.run_dir(tmp, "revo+a", seed) for seed in small.seeds],
        "revo+a", list(small.seeds), small, vod_small["avg_speed"], paths,
    )  # fmt: skip
at = [row["updates"] for row in runs[0]]  # the checkpoints
speeds = np.array([[row["norm_speed"] for row in rows] for rows in runs])  # [seed, checkpoint]
failed = np.array([[row["failure_rate"] for row in rows] for rows in runs])
print(f"REVO+A, seeds {small.seeds}, on {len(paths)} paths (VOD fails on "
      f"{vod_small['failure_rate']:.0%}): speed / VOD's (failures)")  # fmt: skip
print("updates " + "".join(f"{f'seed {s}':>14s}" for s in small.seeds) + "   mean +- std")
for j, n in enumerate(at):
    cells = "".join(f"{v:8.3f} ({f:3.0%})" for v, f in zip(speeds[:, j], failed[:, j], strict=True))
    print(f"{n:7d} {cells}   {speeds[:, j].mean():.3f} +- {speeds[:, j].std():.3f} "
          f"({failed[:, j].mean():.0%} +- {failed[:, j].std():.0%})")  # fmt: skip
fig, ax = plt.subplots(figsize=(6, 3), constrained_layout=True)
# a colour and line style per seed, none of them VOD's or REVO+A's (the mean)
for k, (seed, (colour, ls)) in enumerate(zip(small.seeds, palette.CYCLE[3:], strict=False)):
    ax.plot(at, speeds[k], marker="o", ms=3, lw=1, color=colour, ls=ls, label=f"seed {seed}")
revo_a, vod_style = palette.METHOD_STYLE["revo+a"], palette.METHOD_STYLE["vod"]
ax.plot(at, speeds.mean(axis=0), color=revo_a["color"], ls=revo_a["ls"], lw=2.5, label="mean")
ax.axhline(1.0, color=vod_style["color"], ls=vod_style["ls"], lw=1, label="VOD")
ax.set(xlabel="updates", ylabel="speed / VOD's", title="REVO+A's seeds, trained together")
ax.legend(fontsize=8, loc="best")
plt.show()

# %% [markdown]
# In full mode the three seeds end between 0.998x and 1.000x VOD's speed, and no seed fails
# on any of the 20 paths at any checkpoint: 1,000 updates have hardly moved REVO+A's
# policy from 0, where it *is* VOD, so its seeds have not yet had the time to part. (What
# is evaluated is the averaged actor, $\mu_{avg} \leftarrow \tau_{avg}\mu + (1 -
# \tau_{avg})\mu_{avg}$ with $\tau_{avg}$ = 0.0002 on every update: after 1,000 updates
# its starting weights, the near-zero actor that drives as VOD, still carry
# $(1 - \tau_{avg})^{1000} \approx$ 82 % of it.) The spread of Fig. 5's bars comes later in
# training (and a failure rate on 20 paths moves in steps of 5 %). Homework (c) runs this
# cell with another failure reward.

# %% [markdown]
# ## 8. A better model or more learning?
#
# REVO+A puts prior knowledge into the action. How good must the prior be? Section 4 showed
# where the learner over the paper's VOD gains: on straights, where VOD plans to stop at the
# end of its look-ahead. `VODConfig.identified()` is VOD with that knowledge built in by
# hand: a plan that ends at the speed a 20 m straight beyond the look-ahead allows (the
# random paths cannot sharpen faster), and a lateral limit identified from the simulator's
# own closed-loop roll response at each speed, instead of one flat 30 % margin.
# `revo_lite.pretrained("revo+a", prior="identified")` is REVO+A trained over it, and
# `pretrained("revo+f", prior="identified")` is REVO+F seeing its action: the rule's picks of
# `revo-lite reproduce --preset identified_prior` (the shipped learner's settings, 5 seeds x
# 90,000 updates, 53 min on 2 cores). The cell drives all five on the same new paths, every
# speed divided by the paper's VOD's.

# %%
better = revo_lite.pretrained("revo+a", prior="identified")
better_f = revo_lite.pretrained("revo+f", prior="identified")
drives = {
    "VOD (the paper's)": vod,
    "REVO+A over the paper's VOD": ours,
    "VOD, identified": evaluate(None, "vod", test_paths, better.env_config),
    "REVO+A over the identified VOD": evaluate(better, "revo+a", test_paths, better.env_config),
    "REVO+F seeing the identified VOD": evaluate(
        better_f, "revo+f", test_paths, better_f.env_config
    ),
}
paper_speed = vod["avg_speed"][vod["success"]].mean()
print(f"on {len(test_paths)} new paths, speeds divided by the paper VOD's {paper_speed:.2f} m/s:")
for name, res in drives.items():
    speed = res["avg_speed"][res["success"]].mean() / paper_speed
    print(f"  {name:32s} {speed:.3f}x   failures {1 - res['success'].mean():.1%}")

# %% [markdown]
# Read the first four lines as two comparisons. Learning over the paper's VOD (second line)
# against a better model without any learning (third line): on 1000 fresh paths
# (docs/results.md, section 4) the identified VOD alone drives 1.102x at 0.2 % failures,
# more than the learner over the paper's VOD reaches within the paper's 90,000 updates (its
# pick, after 65,000: 1.074x). The shipped learner, trained three times as long (265,000
# updates), passes it (1.112x at 0.4 % on another 1000, section 2). And learning over the
# better model (fourth line) still adds a little on top (1.128x at 0.0 % on another 1000,
# docs/results.md section 5): it starts where the model is and learns the curves. The fifth line is the same better model given as a feature: REVO+F
# over it reaches 1.103x at 0.5 %, against 1.054x and 1.094x with the paper's VOD as its
# feature (the picks of two runs of one configuration; the shipped one is the second), but
# it must first learn to drive, as REVO must. The bet on the straight road
# is a fact about the path generator that a hand-made model states in one line, while the
# learner must find it from rewards; the roll response in curves is where learning earns
# its keep. Both numbers are measured against the paper's VOD, which stays the baseline.

# %% [markdown]
# ## Summary
#
# * The three learners differ only in where VOD enters: nowhere (REVO), in the action
#   (REVO+A: $\tau_{VOD} + k\mu$) or in the observation (REVO+F).
# * Prior knowledge in the action makes learning safe: REVO+A is VOD at update 0 and
#   never far below it; REVO and REVO+F must first learn to drive.
# * The learners beat VOD's speed by 5-8 %, mostly on straights where VOD must be able to
#   stop within its look-ahead, at fewer failures than VOD. The paper's ~10 % is not quite
#   reached here.
# * A speed curve means nothing without its failure curve: survivors-only speeds and
#   all-failed checkpoints are marked in Fig. 5.
# * A better prior beats more learning here: the identified VOD alone drives faster than
#   the learner over the paper's VOD, and a learner over it adds a little more.
#
# **Check yourself.**
# 1. Why does REVO+A with an actor that outputs 0 drive *exactly* like VOD, and why does
#    this need $k \ge 2$ to leave every action reachable?
# 2. VOD's look-ahead were 50 m instead of 24 m. At what speed would it cruise on a
#    straight, and what would that do to the room above VOD?
# 3. A checkpoint drives 1.06x VOD and fails on 3 % of the paths. Does the paper's reward
#    prefer it to VOD? (Compare the lost return of a failure with 6 % more speed.)
# 4. Why is REVO+F's speed at 5,000 updates (0.98) not evidence that it drives well?
# 5. The roll state is not part of the paper's $s$. Why can a critic that sees it learn
#    "brake now" after an S-bend, when one that does not can only learn "brake in every
#    state that looks like this"?
#
# **Further reading.** Hartmann, Shiller, Azaria, *Deep Reinforcement Learning for Time
# Optimal Velocity Control using Prior Knowledge* (the paper, arXiv:1811.11615);
# Silver, Allen, Tenenbaum, Kaelbling 2018, *Residual Policy Learning*
# (arXiv:1812.06298) and Johannink et al. 2019, *Residual Reinforcement Learning for Robot
# Control* (arXiv:1812.03201): REVO+A's idea in robotics; Lillicrap et al. 2015
# (arXiv:1509.02971); Shiller & Lu 1992 (VOD's time-optimal profiles); OpenAI Spinning
# Up, "Deep Deterministic Policy Gradient"; docs/results.md of this package.
#
# **Homework.** (a) Run `revo-lite reproduce --preset quick --out runs/q` (this lesson's
# learner, REVO+A and REVO, 5 seeds trained together as in section 7, 50,000 updates: about
# 8-12 minutes on 2 idle cores of a fast machine) and interpret its summary.md: which of the claims in section 3
# can 50,000 updates show, and which not?
# (docs/results.md, section 2, has one run of it.) Then `--preset smoke` (6,000 updates,
# the small DDPG without the remedies, 2 minutes): what is missing there? (b) Evaluate the shipped REVO+A with VOD's look-ahead
# doubled (`EnvConfig(horizon_points=51)`, for VOD alone: the learner's observation would change): how much of its gain is left?
# (c) Change the failure reward to $-5$ (`EnvConfig(reward_unstable=-5.0)`) in the small
# run of section 7 and compare its failure rates; docs/results.md (section 6) has what
# this did in the full protocol.
