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
# # Exercises — write the pieces yourself
#
# Seven exercises, one function each, from the four lessons. Replace
# `raise NotImplementedError` by your code and run the cell below it: the checker calls your
# function on small inputs (a few hand-picked, then random ones), compares with revo_lite's
# reference and prints one verdict.
#
# * `[PASS]`: every case agrees.
# * `[FAIL]`: the first case that does not, with
#   * `call:` the failing call, input in full: paste it into a new cell to reproduce and
#     debug (`check.case("soft_update", 3)` rebuilds the input of case 3 of any exercise),
#   * `expected:` / `got:` the reference's output and yours,
#   * `hint:` what went wrong when your output is the one a common mistake gives (a flipped
#     sign, degrees for radians, ...), else a general hint.
#
# Write each function yourself: revo_lite's own function, imported or called, fails its
# check. When the exercises are graded, an exercise scores its points exactly when its
# checker says `[PASS]`. Grading runs your seven functions and what they use (imports, helper
# functions, constants), not the other cells: define what a function needs at the top of a
# cell, not inside an `if` or a loop.
#
# | exercise | lesson |
# |---|---|
# | 1. curvature, 4. pure pursuit | [Lesson 1 — vehicle dynamics](../01_vehicle_dynamics.ipynb) |
# | 2. velocity limit, 3. backward pass | [Lesson 2 — VOD](../02_vod.ipynb) |
# | 5. critic target, 6. soft update | [Lesson 3 — DDPG](../03_ddpg.ipynb) |
# | 7. REVO+A action | [Lesson 4 — prior knowledge](../04_prior_knowledge.ipynb) |

# %%
import numpy as np  # the verdicts' call lines use np, torch and VehicleParams too
import torch

from revo_lite import VehicleParams
from revo_lite.teaching import exercises as check

# %% [markdown]
# ## 1. Curvature of a polyline ([Lesson 1](../01_vehicle_dynamics.ipynb))
#
# `points` has shape (N, 2). Return the signed Menger curvature at every point:
# $\kappa_i = 2\,(a \times b)/(|a|\,|b|\,|c|)$ with $a = p_i - p_{i-1}$,
# $b = p_{i+1} - p_i$, $c = p_{i+1} - p_{i-1}$ and $a \times b = a_x b_y - a_y b_x$
# ($\kappa > 0$ turning left); the two end points copy their neighbour.


# %%
def curvature(points: np.ndarray) -> np.ndarray:
    raise NotImplementedError


# %%
check.check_curvature(curvature)

# %% [markdown]
# ## 2. The velocity limit curve ([Lesson 2](../02_vod.ipynb))
#
# Return, per curvature, the smallest of $\sqrt{\mu g/|\kappa|}$, $\sqrt{g t/(2h|\kappa|)}$,
# $\sqrt{\alpha_{max}/(G_\phi|\kappa|)}$ and $v_{max}$. Useful: `params.mu`,
# `params.track_m`, `params.cg_height_m`, `params.alpha_max_rad`,
# `params.roll_gradient_rad_per_mps2`, `params.v_max_mps`; g = 9.81.


# %%
def velocity_limit(kappa: np.ndarray, params: VehicleParams) -> np.ndarray:
    raise NotImplementedError


# %%
check.check_velocity_limit(velocity_limit)

# %% [markdown]
# ## 3. VOD's backward pass ([Lesson 2](../02_vod.ipynb))
#
# From the last point backwards: $v_i = \min(v_{lim,i},\ \sqrt{v_{i+1}^2 + 2 a_{brk} ds_i})$,
# starting with $v_{N-1} = v_{lim,N-1}$. `ds` holds the N-1 segment lengths.


# %%
def backward_pass(v_limit: np.ndarray, ds: np.ndarray, a_brake: float) -> np.ndarray:
    raise NotImplementedError


# %%
check.check_backward_pass(backward_pass)

# %% [markdown]
# ## 4. Pure pursuit ([Lesson 1](../01_vehicle_dynamics.ipynb))
#
# Steering angle $\delta = \arctan(2 L \sin\alpha / L_d)$ [rad] for the angle $\alpha$ [rad]
# to the target, the look-ahead distance $L_d$ and the wheelbase $L$.


# %%
def pure_pursuit(alpha: float, lookahead: float, wheelbase: float) -> float:
    raise NotImplementedError


# %%
check.check_pure_pursuit(pure_pursuit)

# %% [markdown]
# ## 5. The DDPG critic target ([Lesson 3](../03_ddpg.ipynb))
#
# Torch tensors of shape (B,): $y = r + \gamma\,(1 - d)\,Q'$, where $d = 1$ says that the
# next state $s'$ has no future. You get two flags (1.0 or 0.0 per row): `terminated`, the
# episode ended by itself (the vehicle failed), and `truncated`, the time limit cut it.
# Which of them is $d$?


# %%
def critic_target(
    reward: torch.Tensor,
    terminated: torch.Tensor,
    truncated: torch.Tensor,
    next_q: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    raise NotImplementedError


# %%
check.check_critic_target(critic_target)

# %% [markdown]
# ## 6. The soft target update ([Lesson 3](../03_ddpg.ipynb))
#
# Update `target_net` in place: $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$ for every
# pair of parameters (hint: `torch.no_grad()`, `zip(target.parameters(), net.parameters())`).


# %%
def soft_update(target_net: torch.nn.Module, net: torch.nn.Module, tau: float) -> None:
    raise NotImplementedError


# %%
check.check_soft_update(soft_update)

# %% [markdown]
# ## 7. The REVO+A action ([Lesson 4](../04_prior_knowledge.ipynb))
#
# REVO+A executes VOD's action plus $k$ times the agent's correction $a \in [-1, 1]$, kept
# inside [-1, 1]. $k$ is the agent's *authority* (`EnvConfig.revo_a_authority`): $k = 1$ is
# the paper's sum read literally; revo_lite uses $k = 2$, so that the agent can reach
# full throttle even where VOD brakes fully (why: `docs/results.md`, section 6, "The authority").


# %%
def revo_a_action(tau_vod: float, a_agent: float, k: float) -> float:
    raise NotImplementedError


# %%
check.check_revo_a_action(revo_a_action)
