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
# # Lesson 2 — VOD: the time-optimal velocity profile by direct computation
#
# **Prerequisites.** Lesson 1 (curvature, load transfer, the roll limit); kinematics with
# constant acceleration ($v^2 = v_0^2 + 2 a s$); what a linear program is. Python with
# numpy and matplotlib.
#
# **Learning goals.** After this lesson you can
# 1. build the velocity limit curve from the vehicle's constraints and say which binds;
# 2. compute the time-optimal profile with the forward/backward bang-bang passes, and
#    check it against a linear program;
# 3. use it as a receding-horizon controller (VOD) and explain why stopping at the end of
#    a 25 m horizon costs speed;
# 4. reproduce the paper's Fig. 2 and Fig. 7 (scaled-up VOD fails).
#
# **Exercises** for this lesson: 2 (the velocity limit curve) and 3 (VOD's backward pass)
# in [`exercises/exercises.ipynb`](exercises/exercises.ipynb).
#
# VOD is the paper's model-based baseline (after Shiller & Lu 1992; Velenis & Tsiotras
# 2008); lessons 3-4 teach a learner to beat it. Set `REVO_LITE_QUICK=1` to run the
# lesson in well under a minute.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import linprog

from revo_lite import EnvConfig, VehicleParams, evaluate
from revo_lite.core import palette
from revo_lite.figures.plots import vod_factor_figure
from revo_lite.figures.vod_plots import fig2_points, velocity_profile_figure
from revo_lite.sim.paths import Path
from revo_lite.sim.random_paths import random_path
from revo_lite.vod import (
    VODConfig,
    limit_terms,
    optimal_velocity_profile,
    velocity_limit_curve,
)

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"
palette.use()  # the course's colour-blind-safe colours, a line style per colour
params = VehicleParams()

# %% [markdown]
# ## 1. The velocity limit curve
#
# VOD assumes a *quasi-static* vehicle moving exactly on the path: every state is a steady
# state. The body does roll - by its steady roll angle $G_\phi a_y$, with the suspension's
# roll gradient $G_\phi$ of lesson 1 - but without the transient overshoot (about 25 %)
# and without the tracking error of pure pursuit; the rollover row below is the rigid-body
# tip-over of lesson 1. At curvature $\kappa$ the lateral acceleration is
# $a_y = v^2|\kappa|$, and each constraint caps the speed:
#
# | constraint | condition | limit |
# |---|---|---|
# | sliding | $a_y \le \mu g$ | $\sqrt{\mu g/\lvert\kappa\rvert}$ |
# | rollover | $a_y \le g t/(2h)$ | $\sqrt{g t/(2h\lvert\kappa\rvert)}$ |
# | roll limit | $G_\phi a_y \le \alpha_{max}$ | $\sqrt{\alpha_{max}/(G_\phi\lvert\kappa\rvert)}$ |
# | speed | | $v_{max}$ |

# %% mystnb={"image": {"alt": "Speed limit against curvature from -0.1 to 0.1 per metre, one line per constraint: sliding highest, rollover below it, the 4 degree roll limit lowest in every curve, and the constant 30 m/s speed limit. The limit curve, a thick grey band, is their minimum: the roll limit in curves, 30 m/s near zero curvature."}}
kappa = np.linspace(-0.1, 0.1, 401)
terms = limit_terms(kappa, params)
for name, v in terms.items():
    if np.isfinite(v).any():
        plt.plot(kappa, np.minimum(v, 60), label=name)
plt.plot(kappa, velocity_limit_curve(kappa, params), color="k", ls="-", lw=5, alpha=0.3,
         label="limit curve (the lowest)")  # fmt: skip
plt.ylim(0, 60)
plt.xlabel("curvature [1/m]")
plt.ylabel("speed limit [m/s]")
plt.legend()
plt.show()

# %% [markdown]
# With $\mu = 5$ sliding never binds; the 4° roll limit does, far below rigid tip-over.
# (The roll-limit row is revo_lite's: the paper's VOD models a rigid body, whose limits are
# sliding, rollover and contact. revo_lite's vehicle has a suspension, so VOD here also
# keeps the steady roll $G_\phi a_y$ under the task's 4° - without it the plan would allow
# lateral accelerations up to the rigid tip-over's, at which the body rolls far past 4°.)
#
# ## 2. Forward and backward passes
#
# With $b = v^2$, constant acceleration $a$ over a segment $ds$ changes $b$ by $2a\,ds$.
# The time-optimal profile is the largest $b$ that is (i) below the limit, (ii) reachable
# from the start accelerating at most $a_{acc}$, (iii) able to brake at most $a_{brk}$:
#
# * **backward**: $b^B_{N} = v_{end}^2$, $\;b^B_i = \min(v_{lim,i}^2,\; b^B_{i+1} + 2a_{brk}ds_i)$
# * **forward**: $b_0 = v_0^2$, $\;b_{i+1} = \min(b^B_{i+1},\; b_i + 2a_{acc}ds_i)$

# %% mystnb={"image": {"alt": "Two panels over a 200 m path. (a) The velocity limit curve and, dashed below it, the backward pass, which brakes ahead of the sharp curve from about 80 to 150 m and to a stop at 200 m; shading marks what braking cuts. (b) The backward pass again and the forward pass, the optimal profile: it accelerates from rest, rides the limit of a gentle first curve at about 19 m/s, peaks at about 24 m/s, holds 12 m/s through the sharp curve, peaks again at about 22 m/s and brakes to a stop."}}
path = Path(random_path(np.random.default_rng(5)).points[:201])
v_lim, binding = velocity_limit_curve(path.curvature, params, return_binding=True)
a = params.max_accel_mps2
b_back = v_lim**2
b_back[-1] = 0.0
for i in range(len(b_back) - 2, -1, -1):
    b_back[i] = min(b_back[i], b_back[i + 1] + 2 * a * 1.0)
b_fwd = np.empty_like(b_back)
b_fwd[0] = 0.0
for i in range(len(b_fwd) - 1):
    b_fwd[i + 1] = min(b_back[i + 1], b_fwd[i] + 2 * a * 1.0)
# Two panels, so that no curve hides another: (a) what braking alone allows, (b) what
# accelerating from rest then keeps of it.
blue, vermillion = palette.COLOURS["blue"], palette.COLOURS["vermillion"]
fig, (ax_b, ax_f) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, constrained_layout=True)
ax_b.plot(path.s, v_lim, color="k", ls="-", lw=1, label="limit curve $v_{lim}$")
ax_b.plot(path.s, np.sqrt(b_back), color=blue, ls="--", lw=2,
          label="backward pass: max braking to a stop at the end")  # fmt: skip
ax_b.fill_between(path.s, np.sqrt(b_back), v_lim, where=np.sqrt(b_back) < v_lim - 1e-9,
                  color=blue, alpha=0.15, label="cut by braking for what comes")  # fmt: skip
ax_b.set_ylabel("speed [m/s]")
ax_b.set_title("(a) backward pass")
ax_f.plot(path.s, np.sqrt(b_back), color=blue, lw=1, ls="--", label="backward pass (from a)")
ax_f.plot(path.s, np.sqrt(b_fwd), color=vermillion, ls="-", lw=2,
          label="forward pass = optimal profile")  # fmt: skip
ax_f.fill_between(path.s, np.sqrt(b_fwd), np.sqrt(b_back), where=np.sqrt(b_fwd) < np.sqrt(b_back) - 1e-9,
                  color=vermillion, alpha=0.15, hatch="//", label="cut by accelerating from rest")  # fmt: skip
ax_f.set_xlabel("arc length s [m]")
ax_f.set_ylabel("speed [m/s]")
ax_f.set_title("(b) forward pass")
for ax in (ax_b, ax_f):
    ax.set_ylim(0, 32)
    ax.legend(fontsize=9, loc="upper right")
plt.show()
assert np.allclose(np.sqrt(b_fwd), optimal_velocity_profile(v_lim, 1.0, 0.0))

# %% [markdown]
# **Check with an independent solver.** The same problem is a linear program in $b$:
# maximise $\sum b_i$ subject to the limit and the acceleration bounds.

# %%
n = len(v_lim)
A, rhs = [], []
for i in range(n - 1):
    row = np.zeros(n)
    row[i + 1], row[i] = 1, -1
    A += [row, -row]
    rhs += [2 * a, 2 * a]
bounds = [(0, 0)] + [(0, v**2) for v in v_lim[1:-1]] + [(0, 0)]
lp = linprog(-np.ones(n), A_ub=np.array(A), b_ub=rhs, bounds=bounds, method="highs")
print("max |v_passes - v_LP| =", np.max(np.abs(np.sqrt(b_fwd) - np.sqrt(np.maximum(lp.x, 0)))))

# %% [markdown]
# ## 3. The paper's Fig. 2
#
# How to read it, with the paper's points B-E (its sec. IV, marked on both panels by
# `fig2_points`): the optimal profile starts at rest (the initial boundary condition) and
# accelerates as hard as it can - here riding the limit curve of a first, gentle curve on
# the way - until **B**, where it meets the backward pass of the first sharp curve and
# starts to brake; it decelerates so as never to cross the velocity limit curve and meets
# it at **C**, in that curve; it rides the limit through the curve, accelerates again
# after it, and from **D** decelerates to the final boundary condition, a stop at the end
# point **E**. (In the paper's figure D lies in a second sharp curve; on this path the
# final braking starts on the straight after the curve.) The controller of section 4
# uses only the profile's first step: its action is the initial acceleration,
# normalised, $\tau = a_0 / a_{max} \in [-1, 1]$.

# %% mystnb={"image": {"alt": "The paper's Fig. 2. Top: the 200 m path with its start (filled circle), its end (open square) and the points B, C, D and E. Bottom: the velocity limit curve (black) and the optimal velocity profile (red) against arc length, with the binding constraint shaded: the roll limit in the curves, v_max on the straights. The profile accelerates from rest to B at 64 m, brakes until it meets the limit curve at C at about 91 m, rides it through the sharp curve at 12 m/s, accelerates again and from D at about 163 m brakes to a stop at E, 200 m."}}
fig = velocity_profile_figure(path, v_lim, np.sqrt(b_fwd), binding)
plt.show()
for letter, i in fig2_points(v_lim, np.sqrt(b_fwd)).items():
    print(
        f"{letter}: s = {path.s[i]:5.1f} m, v = {np.sqrt(b_fwd[i]):4.1f} m/s, limit set by {binding[i]}"
    )

# %% [markdown]
# ## 4. VOD as a receding-horizon controller
#
# Every 0.2 s VOD recomputes the profile over the look-ahead $P_s$ (25 points, 1 m apart)
# from the current speed to **zero** at its end, and commands the profile's initial
# acceleration. Stopping within 24 m caps the speed at $\sqrt{2 a \cdot 24}$ = 17.7 m/s
# even on a straight - the price of not knowing the path beyond $P_s$. (It even cruises
# a little below, at about 16.5 m/s: it holds each action for 0.2 s, during which the
# vehicle eats into its look-ahead; lesson 4 derives the number.) revo_lite's VOD
# also plans with 70 % of the lateral limits (a documented margin for roll overshoot and
# tracking, see `VODConfig`).
#
# `evaluate(policy, method, paths, config)` drives one vehicle on each path at once for
# one 20 s episode; for method "vod" the policy is VOD itself (None). Everything that
# varies is a field of the `EnvConfig`: here the number of points in $P_s$.

# %%
look_ahead_m = 24.0  # 25 points, 1 m apart: the last is 24 m ahead
print(f"stopping within {look_ahead_m:.0f} m caps the speed at "
      f"{np.sqrt(2 * a * look_ahead_m):.1f} m/s (a_max = {a:.2f} m/s^2)")  # fmt: skip
n_paths = 20 if QUICK else 100
rng = np.random.default_rng(0)
paths = [random_path(rng) for _ in range(n_paths)]
for horizon in (25, 50):
    res = evaluate(None, "vod", paths, EnvConfig(params=params, horizon_points=horizon))
    ok = res["failure"] == ""
    print(
        f"horizon {horizon:3d} points: average speed {res['avg_speed'][ok].mean():5.2f} m/s, "
        f"failures {1 - ok.mean():.0%}"
    )

# %% [markdown]
# A longer horizon drives faster — and fails more: the 30 % margin was set for the paper's
# 25-point horizon, whose stop-at-the-end requirement also keeps the speed down on gentle
# curves. Prior knowledge and its assumptions come as a package.
#
# *70 % of the limits, and yet not conservative?* Both hold, and section 5 shows why. The
# 70 % is not safety slack on top of the real limit: the quasi-static model over-estimates
# what the real vehicle can do, because on a fast curve entry the body overshoots its
# steady roll by about 25 % (lesson 1) and pure pursuit turns tighter than the path
# (+13-15 % lateral acceleration). With the margin, the plan sits at the dynamic vehicle's
# real limit - which is why scaling it up by a few percent already fails.
#
# ## 5. Near optimality of VOD (the paper's Fig. 7)
#
# Scale VOD's velocity limit up by a factor: if VOD were conservative, the vehicle would
# still be fine. It is not: failures rise quickly.

# %% mystnb={"image": {"alt": "The paper's Fig. 7: VOD's failure rate in percent against its velocity factor, 1.0 to 1.25. revo_lite's rate (circles and a line) is 0 at 1.0 and rises steeply, to most or all of the paths failing at 1.2 and beyond; the paper's two numbers from its text (open squares: 3 % at 1.05 and about 50 % at 1.20) lie below it."}}
factors = (1.0, 1.05, 1.1, 1.15, 1.2, 1.25)
rates = []
for f in factors:
    res = evaluate(None, "vod", paths, EnvConfig(params=params, vod=VODConfig(speed_factor=f)))
    rates.append(np.mean(res["failure"] != ""))
vod_factor_figure(factors, rates, n_paths)
plt.show()
print("failure rates:", ", ".join(f"{f:.2f}: {r:.0%}" for f, r in zip(factors, rates, strict=True)))

# %% [markdown]
# revo_lite's VOD fails sooner than the paper's (its 1.05 already fails on several
# percent of the paths, the paper's on 3 %): its limits come from the same vehicle model
# the simulator uses, with one margin that puts the plan right at the dynamic vehicle's
# limit, and every random path has several curves driven at that limit. The paper's
# Unity vehicle and its VOD model are not available, so that gap cannot be matched.
#
# ## Summary
#
# * The velocity limit curve is the pointwise minimum of one speed limit per
#   constraint; here the 4° roll limit binds, far below tip-over and sliding.
# * The time-optimal profile under it is bang-bang: a backward pass (brake as hard as
#   needed for everything ahead) and a forward pass (accelerate as hard as possible),
#   and a linear program in $b = v^2$ finds the same profile.
# * VOD is that profile, recomputed every 0.2 s over a 24 m look-ahead that ends at a
#   stop; its action is the first step's acceleration, $\tau = a_0 / a_{max}$.
# * The stop at the end of the look-ahead caps VOD on straights (about 16.5 m/s); its
#   70 % lateral margin puts it at the real vehicle's limit in curves, so scaling it up
#   fails quickly (Fig. 7).
#
# **Check yourself.**
# 1. Why is the profile computed in $b = v^2$ rather than in $v$?
# 2. At which curvature does the roll limit cut the speed to 10 m/s? (Use the table of
#    section 1 and $G_\phi$ from lesson 1.)
# 3. What does the backward pass do at a point where the path's curvature is zero?
# 4. Why does a longer horizon make VOD faster *and* fail more often (section 4)?
#
# **Further reading.** Z. Shiller & H.-H. Lu 1992, *Computation of Path Constrained Time
# Optimal Motions with Dynamic Singularities* (J. Dyn. Sys., Meas., Control): the
# velocity limit curve and the bang-bang passes; E. Velenis & P. Tsiotras 2008,
# *Minimum-Time Travel for a Vehicle with Acceleration Limits* (J. Optim. Theory Appl.);
# H. Pham & Q.-C. Pham 2018, *A New Approach to Time-Optimal Path Parameterization Based
# on Reachability Analysis* (TOPP-RA; `benchmarks/bench_vod_toppra.py` checks VOD against
# it); T. D. Gillespie 1992, *Fundamentals of Vehicle Dynamics* (ch. 6, cornering).
#
# **Homework.** (a) *Margin sweep*: evaluate VOD with
# `EnvConfig(vod=VODConfig(lateral_margin=m))` for m
# from 0.1 to 0.4 on the same 100 paths and plot speed and failure rate against m: where
# is the best safe margin? (b) *Horizon sweep*: 15, 25, 50 and 100 points; explain the
# speeds with the cruise-speed formula of lesson 4. (c) Derive the cruise speed on a
# straight of a VOD that would plan to end at 5 m/s instead of a stop, and say what
# that would risk on the random paths (whose curvature grows at most 0.002 1/m$^2$).
