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
# # Lesson 1 — Vehicle dynamics: paths, pure pursuit, load transfer, roll
#
# **Prerequisites.** Newton's laws for a rigid body (force and moment balance), a first
# course in vehicle dynamics or mechanics helps but is not needed; Python with numpy and
# matplotlib. No reinforcement learning yet.
#
# **Learning goals.** After this lesson you can
# 1. compute the curvature of a path from its points and generate random, drivable paths;
# 2. explain how pure pursuit turns a path into a steering angle;
# 3. derive longitudinal and lateral load transfer and the steady-state roll angle from
#    moment balances;
# 4. compare the hand-coded roll model with a contact simulation (pymunk) and with the
#    closed-form tip-over threshold;
# 5. name the four checks that end an episode (roll, deviation, wheel lift-off, sliding),
#    see the two that occur here (roll, and sliding on ice) and say why the other two
#    rarely do.
#
# **Exercises** for this lesson: 1 (path curvature) and 4 (pure-pursuit steering) in
# [`exercises/exercises.ipynb`](exercises/exercises.ipynb).
#
# Everything here is revo_lite's simulator: a stand-in, written in Python, for the Unity
# simulation of the paper *Deep Reinforcement Learning for Time Optimal Velocity Control
# using Prior Knowledge* (Hartmann, Shiller, Azaria), with the paper's vehicle numbers.
# Set `REVO_LITE_QUICK=1` to run the lesson in well under a minute.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

from revo_lite import VehicleParams
from revo_lite.core import palette
from revo_lite.sim.contact import LEFT_WHEEL, RollPlane
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.params import G
from revo_lite.sim.paths import Path
from revo_lite.sim.random_paths import random_path
from revo_lite.sim.roll import AnalyticRoll, liftoff_accel_suspended, steady_roll_angle
from revo_lite.sim.vehicle import Vehicle

QUICK = os.environ.get("REVO_LITE_QUICK", "0") == "1"
palette.use()  # the course's colour-blind-safe colours, a line style per colour
params = VehicleParams()
print(
    f"roll gradient {params.roll_gradient_deg_per_g:.1f} deg/g, "
    f"tip-over at {params.tipover_accel_mps2:.2f} m/s^2, "
    f"min turning radius {params.min_turn_radius_m:.2f} m"
)

# %% [markdown]
# ## 1. Paths and curvature
#
# A path is a list of points $p_1, \dots, p_N$. Its curvature at $p_i$ is that of the
# circle through $p_{i-1}, p_i, p_{i+1}$ (the *Menger curvature*):
#
# $$\kappa_i = \frac{4\,\mathrm{Area}(p_{i-1}, p_i, p_{i+1})}{|a|\,|b|\,|c|}$$
#
# with the triangle's sides $a, b, c$; its sign says left (+) or right (−). The paper's
# random paths join segments of random length and curvature; ours join them with
# *clothoids* (curvature changing linearly with arc length), so the curvature itself is
# continuous — the way roads are built.

# %% mystnb={"image": {"alt": "Two panels. Left: a random path of about 650 m in the x-y plane, winding through curves to the left and right. Right: its curvature against arc length, straight ramps (clothoids) between stretches of constant curvature, between about -0.05 and +0.05 per metre."}}
path = random_path(np.random.default_rng(3), min_turn_radius_m=params.min_turn_radius_m)
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
ax1.plot(*path.points.T)
ax1.set_aspect("equal")
ax1.set(xlabel="x [m]", ylabel="y [m]", title=f"a random path, {path.length_m:.0f} m")
ax2.plot(path.s, path.curvature)
ax2.set(xlabel="arc length s [m]", ylabel="curvature [1/m]", title="piecewise clothoids")
plt.show()

# %% [markdown]
# ## 2. Pure pursuit
#
# Steering is not learned: pure pursuit aims the rear axle at a point a look-ahead
# distance $L_d$ ahead on the path. The arc through the rear axle, tangent to the heading,
# that reaches that point has curvature $\kappa = 2\sin\alpha / L_d$, where $\alpha$ is the
# angle to the target, and a bicycle follows it with $\delta = \arctan(L\kappa)$.
# revo_lite adds the steady-state steering an *understeering* vehicle needs on top of
# that, $\delta = \arctan(L\kappa) + K_{us} v^2 \kappa$ (`PursuitConfig.understeer_feedforward`,
# on by default; $K_{us}$ is the understeer gradient of section 3). With a speed-dependent
# look-ahead $L_d = L_0 + k_v v$ (3 m + 0.45 s $\cdot v$) the tracking stays calm at speed:
# below, the same path at 8, 12 and 16 m/s.

# %% mystnb={"image": {"alt": "Two panels. Left: the first 400 points of the path as a wide grey band, with the centre-of-mass tracks at 8, 12 and 16 m/s lying on it. Right: the tracking error against time at the three speeds, one line style each; it grows with speed but stays below about 0.7 m, far from the 2 m limit, and the 16 m/s run ends after about 6 s when the vehicle rolls over."}}
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
ax1.plot(*path.points[:400].T, color=palette.GREY, lw=6, alpha=0.6, label="path")
for speed, (color, ls) in zip((8.0, 12.0, 16.0), palette.CYCLE, strict=False):
    sim = DrivingSim([path], params)
    sim.reset(speed=speed)
    xs, ys, dev = [], [], []
    for _ in range(60):  # 12 s, or until the vehicle fails
        sim.step(np.clip(speed - sim.vehicle.vx, -1, 1))  # hold the speed
        xs.append(sim.vehicle.x[0])
        ys.append(sim.vehicle.y[0])
        dev.append(sim.deviation[0])
        if sim.failure[0]:
            break
    end = f", {sim.failure[0]} at {0.2 * len(dev):.1f} s" if sim.failure[0] else ""
    ax1.plot(xs, ys, color=color, ls=ls, lw=1.8, label=f"CoM at {speed:.0f} m/s")
    t_s = np.arange(1, len(dev) + 1) * 0.2
    ax2.plot(t_s, dev, color=color, ls=ls, lw=1.8,
             label=f"{speed:.0f} m/s: max {max(np.abs(dev)):.2f} m{end}")  # fmt: skip
ax1.set_aspect("equal")
ax1.set(xlabel="x [m]", ylabel="y [m]", title="pure pursuit on the random path")
ax1.legend(fontsize=9)
ax2.set(xlabel="time [s]", ylabel="deviation d_err [m]", title="tracking error (limit 2 m)")
ax2.legend(fontsize=9)
plt.show()

# %% [markdown]
# The tracking error grows with speed but stays far below the 2 m limit at every speed
# the vehicle survives; at 16 m/s it rolls over in the first sharp curve long before its
# tracking error matters. That is why, in this task, speed is limited by roll, not by
# steering.

# %% [markdown]
# ## 3. The planar vehicle
#
# A rigid body with position, yaw $\psi$, body velocities $v_x, v_y$ and yaw rate $r$
# (Rajamani 2012, sec. 2.3):
#
# $$m(\dot v_x - v_y r) = \textstyle\sum F_x,\quad m(\dot v_y + v_x r) = \sum F_y,\quad
# I_z \dot r = a F_{yf} - b F_{yr}.$$
#
# Tyres produce $F_y = -C\alpha$ from their slip angle $\alpha$, limited by the friction
# circle $\sqrt{F_x^2+F_y^2} \le \mu F_z$. In steady cornering the linear bicycle model
# predicts the yaw rate $r = v\delta / (L + K_{us} v^2)$ with the understeer gradient
# $K_{us}$. Let us check the simulator against it.

# %%
rows = []
for v0, delta in [(5.0, 0.1), (10.0, 0.03), (15.0, 0.015), (20.0, 0.01)]:
    veh = Vehicle(params)
    veh.reset(0.0, 0.0, 0.0, v0)
    for _ in range(500):
        veh.step(np.clip(2 * (v0 - veh.vx), -1, 1), delta)
    v = veh.vx[0]
    linear = v * delta / (params.wheelbase_m + params.understeer_gradient_rad_per_mps2 * v**2)
    rows.append((v0, veh.yaw_rate[0], linear))
    print(
        f"v = {v0:4.1f} m/s: yaw rate {veh.yaw_rate[0]:.4f} rad/s, "
        f"linear bicycle {linear:.4f} ({100 * (veh.yaw_rate[0] / linear - 1):+.2f} %)"
    )

# %% [markdown]
# ## 4. Load transfer and roll
#
# **Longitudinal load transfer.** Take moments about the front contact point of a car
# accelerating at $a_x$ (mass $m$, centre of mass at height $h$, a distance $a$ behind the
# front axle, wheelbase $L$): the inertial force $m a_x$ acts at height $h$, gravity at
# $a$, so $F_{zr} L = m g a + m a_x h$. The rear axle carries
# $\Delta F_z = m a_x h / L$ more than at rest, the front axle the same amount less.
#
# **Lateral load transfer.** The same balance about the outer contact line of a car in a
# turn (track $t$, lateral acceleration $a_y$): for a rigid body
# $\Delta F_z\, t = m a_y h$, i.e. each outer wheel pair gains $m a_y h / t$; the inner
# wheels lift off when that equals their static load $m g/2$, at $a_y = g t / (2h)$.
#
# **Roll.** A real body rolls on its suspension about a roll axis at height $h_r$ (the
# sprung mass $m_s$ with its centre of mass $h' = h_s - h_r$ above it). With a roll
# stiffness $K_\phi$ and damping $c$ the moment balance about the roll axis is
#
# $$I\ddot\phi + c\dot\phi + K_\phi\phi = m_s h'(a_y\cos\phi + g\sin\phi),\qquad
# \phi_{ss} = \frac{m_s h' a_y}{K_\phi - m_s g h'}$$
#
# where the steady roll $\phi_{ss}$ follows with $\ddot\phi = \dot\phi = 0$ and small
# angles ($\cos\phi \approx 1$, $\sin\phi \approx \phi$): gravity's moment
# $m_s g h' \phi$ helps the roll, so the effective stiffness is $K_\phi - m_s g h'$,
# and the outer wheels carry $\Delta F_z\, t = m a_y h + m_s g h' \phi$ more in steady
# state. While the body is still rolling, the roll centre carries only
# $m_s(a_y - h'\ddot\phi)$ instead of $m_s a_y$ (the body lags behind the axle), so at the
# start of a step the load transfer is about 1 kN lower than $m_s a_y$ would give; pymunk,
# which uses no formula, agrees within 18 N over the whole step (`revo_lite/sim/roll.py`,
# eq. (2)). The paper's limit is $|\phi| \le 4°$, reached at 6.53 m/s² in steady state
# with $\cos\phi$ and $\sin\phi$ kept, and at 6.51 m/s² by the linear formula (small
# angles); section 6 prints both.
# Below: a step of 5 m/s² of lateral acceleration in the hand-coded model and in pymunk,
# where a real contact solver computes the wheel loads.

# %% mystnb={"image": {"alt": "Roll angle against time for a 5 m/s^2 step of lateral acceleration. The hand-coded roll model (solid) and pymunk (dashed) almost coincide: both rise to about 3.8 degrees at 0.4 s, overshoot the steady value of about 3.1 degrees (thin black line), swing back and settle within about 1.5 s; the 4 degree limit (dotted) stays just above the peak."}}
from revo_lite.sim.contact import PymunkRoll  # noqa: E402

analytic, contact = AnalyticRoll(params, 1), PymunkRoll(params, 1)
t = np.arange(200) * 0.01
ra, rb = [], []
for _ in t:
    analytic.step(np.array([5.0]), 0.01)
    contact.step(np.array([5.0]), 0.01)
    ra.append(np.degrees(analytic.roll[0]))
    rb.append(np.degrees(contact.roll[0]))
plt.plot(t, ra, label="hand-coded 1-DOF roll model")
plt.plot(t, rb, "--", label="pymunk roll plane")
plt.axhline(np.degrees(steady_roll_angle(params, 5.0)), color="k", lw=0.8, label="steady formula")
plt.axhline(params.alpha_max_deg, color=palette.COLOURS["vermillion"], ls=":", lw=2,
            label="4 deg limit")  # fmt: skip
plt.ylim(0, 1.15 * params.alpha_max_deg)  # keep the limit line inside the frame
plt.xlabel("time [s]")
plt.ylabel("roll angle [deg]")
plt.title("a 5 m/s^2 step of lateral acceleration")
plt.legend(loc="lower right")
plt.show()
steady = np.degrees(steady_roll_angle(params, 5.0))
print(f"steady roll {steady:.2f} deg, peak {max(ra):.2f} deg: overshoot {max(ra) / steady - 1:.0%}")

# %% [markdown]
# The step overshoots the steady value by about 25 % (damping ratio 0.4): a quick
# change of lateral acceleration can exceed the 4° limit although the steady roll would
# not. This is one reason why the quasi-static VOD of the next lesson needs a margin.
#
# ## 5. Tip-over: contact simulation vs formula
#
# For a rigid body the inner wheels lift off when $a_y = g t / (2h)$ = 11.45 m/s². With
# a suspension the body leans outward and it happens earlier. We ramp up the lateral
# acceleration slowly and read the inner wheel load from pymunk's contact impulses.

# %% mystnb={"image": {"alt": "Inner wheels' load in kN against a slowly rising lateral acceleration. For the rigid body pymunk's load falls in a straight line on top of the rigid formula (dotted) and reaches zero at 11.45 m/s^2 (thin vertical line); with the suspension it falls faster and reaches zero earlier, at about 10.9 m/s^2, next to the suspended formula's 10.81 m/s^2 (dashed vertical line)."}}
rate = 2.0 if QUICK else 0.5  # m/s^2 per second
fig, ax = plt.subplots(figsize=(7, 4))
for rigid, label in [(True, "rigid body"), (False, "with suspension")]:
    plane = RollPlane(params, rigid=rigid)
    a, acc, load = 0.0, [], []
    while plane.load[LEFT_WHEEL] > 0 and a < 14:
        a += rate * plane.dt
        plane.step(a, plane.dt)
        acc.append(a)
        load.append(plane.load[LEFT_WHEEL] / 1000)
    ax.plot(acc, load, label=f"pymunk, {label}: lift-off at {a:.2f} m/s^2")
ay = np.linspace(0, 12, 50)
ax.plot(
    ay,
    (params.mass_kg * G / 2 - params.mass_kg * ay * params.cg_height_m / params.track_m) / 1000,
    "k:",
    label="rigid formula",
)
ax.axvline(
    params.tipover_accel_mps2, color="k", lw=0.8,
    label=f"rigid formula's lift-off {params.tipover_accel_mps2:.2f} m/s^2",
)  # fmt: skip
ax.axvline(
    liftoff_accel_suspended(params),
    color=palette.COLOURS["orange"],
    lw=0.8,
    ls="--",
    label=f"suspended formula {liftoff_accel_suspended(params):.2f} m/s^2",
)
ax.set(xlabel="lateral acceleration [m/s^2]", ylabel="inner wheels' load [kN]", ylim=(0, None))
ax.legend(fontsize=9, loc="lower left")
plt.show()

# %% [markdown]
# ## 6. What makes the vehicle fail
#
# Driving onto a 30 m radius arc at constant speed. In steady state the roll limit (4°)
# is reached near $a_y \approx 6.5$ m/s², long before tip-over; with this abrupt entry
# (no transition curve) the roll overshoot fails sooner: at the cell's 13 m/s (5.6 m/s²)
# already, below the steady limit. On slippery ground
# ($\mu = 0.3$, $\mu g$ = 2.9 m/s²) the tyres slide first. The paper's $\mu = 5$ is not
# a road surface (dry asphalt is about 1): the paper calls it "arbitrarily high", chosen so
# that the tyres never slide and the task is about rollover.
#
# The two other checks rarely bind: wheel lift-off needs more lateral acceleration than
# the roll limit allows (printed below), and a deviation of more than 2 m from the path
# needs a tracking error that pure pursuit keeps far away at every speed the vehicle
# survives (section 2: at most 0.55 m at 12 m/s).
#
# **Warning: know the model's range.** This is a linear-handling, load-transfer and roll
# model, not a limit-handling model: no combined-slip reduction (a tyre gives its full
# linear side force until the friction circle $\mu F_z$ clips the total), no wheel-spin
# degree of freedom (wheels never lock or spin up), no pitch dynamics, rigid tyres. The
# icy case below is only a *steady-cornering* slide at $\mu g$, which the friction circle
# does capture. Braking in a turn at low $\mu$ it gets wrong: CommonRoad's single-track
# and multi-body models show a 2-3x higher yaw rate (brake-in-turn oversteer) and at
# $\mu = 0.8$ a rear-lock spin, where this model stays benign and flags no failure. At the
# paper's $\mu = 5$ none of this binds; do not take the model below $\mu \approx 1$ with
# braking or drive in a turn.

# %%
import dataclasses  # noqa: E402

s = np.arange(0.0, 300.0)
arc = Path(np.c_[30 * np.sin(s / 30), 30 * (1 - np.cos(s / 30))])
# steady state of section 4's roll equation at phi = 4 deg, sin and cos kept:
# K phi = m_s h' (a_y cos phi + g sin phi)  =>  a_y = (K phi / (m_s h') - g sin phi) / cos phi
phi = params.alpha_max_rad
a_roll = (params.roll_stiffness_nm_per_rad * phi / (params.sprung_mass_kg * params.roll_arm_m)
          - G * np.sin(phi)) / np.cos(phi)  # fmt: skip
print(
    f"roll limit (4 deg) at {a_roll:.2f} m/s^2 (steady, sin and cos kept), "
    f"{params.alpha_max_rad / params.roll_gradient_rad_per_mps2:.2f} m/s^2 (linear formula); "
    f"inner wheels lift off at {liftoff_accel_suspended(params):.2f} m/s^2 (suspended)"
)
friction_cases = [
    (params, "paper, mu = 5"),
    (dataclasses.replace(params, mu=0.3), "icy, mu = 0.3"),
]
for p, label in friction_cases:
    for v in (10.0, 13.0, 16.0):
        sim = DrivingSim([arc], p)
        sim.reset(speed=v)
        for _ in range(40):
            sim.step(np.clip(v - sim.vehicle.vx, -1, 1))
        print(
            f"{label:14s} v = {v:4.1f} m/s (a_y = {v * v / 30:4.1f} m/s^2): "
            f"{sim.failure[0] or 'stable'}"
        )

# %% [markdown]
# ## Summary
#
# * A path is points; its curvature (Menger) and arc length drive everything else.
# * Pure pursuit steers the rear axle onto an arc through a look-ahead point; its
#   look-ahead grows with speed, and a feed-forward supplies the understeer.
# * Load transfer follows from two moment balances; the roll model adds the suspension,
#   whose step response overshoots its steady roll by about 25 %.
# * The 4° roll limit (6.5 m/s² in steady state) binds long before tip-over; only on
#   slippery ground do the tyres slide first.
#
# **Check yourself.**
# 1. Why does the inner wheels' lift-off come *earlier* with a suspension than for a
#    rigid body?
# 2. A step of lateral acceleration that would give 3.3° of steady roll fails the 4° limit.
#    Which number of the roll model explains it?
# 3. What changes in the lateral load transfer if the centre of mass is 10 % higher?
# 4. Why is $\mu = 5$ a modelling choice and not a road surface?
#
# **Further reading.** R. Rajamani, *Vehicle Dynamics and Control*, 2nd ed. 2012 (ch. 2-3:
# the bicycle model, load transfer); T. D. Gillespie, *Fundamentals of Vehicle Dynamics*
# 1992 (ch. 2: load transfer; ch. 6: steady cornering and the understeer gradient; ch. 7:
# suspensions; ch. 9: rollover, the roll gradient and the tip-over threshold;
# `revo_lite/sim/` cites chapters 2, 6 and 9); J. M. Snider, *Automatic Steering
# Methods for Autonomous Automobile Path Tracking*, CMU-RI-TR-09-08, 2009 (pure pursuit);
# the module docstrings of `revo_lite/sim/` (every equation with its source).
#
# **Homework.** (a) Raise the centre of mass by 0.1 m (`dataclasses.replace(params, ...)`)
# and redo sections 4-6: how far does the roll limit move? (b) Switch the understeer
# feed-forward off (`PursuitConfig(understeer_feedforward=False)`) and measure the tracking
# error at 16 m/s. (c) Find the lowest constant speed at which the 30 m arc of section 6
# fails, to 0.1 m/s, and compare it with the steady-state prediction.
