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
# Seven exercises, one function each. Replace `raise NotImplementedError` by your code
# and run the cell below it: the checker calls your function on random inputs, compares
# with revo_lite's reference and tells you what failed, on which input, expected vs got.
# The equations are in the lessons (01-04).

# %%


from revo_lite import VehicleParams
from revo_lite.teaching import exercises as check

# %% [markdown]
# ## 1. Curvature of a polyline (lesson 1)
#
# `points` has shape (N, 2). Return the signed Menger curvature at every point:
# $\kappa_i = 2\,(a \times b)/(|a|\,|b|\,|c|)$ with $a = p_i - p_{i-1}$,
# $b = p_{i+1} - p_i$, $c = p_{i+1} - p_{i-1}$; the two end points copy their neighbour.


# %%
def curvature(points):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_curvature(curvature)

# %% [markdown]
# ## 2. The velocity limit curve (lesson 2)
#
# Return, per curvature, the smallest of $\sqrt{\mu g/|\kappa|}$, $\sqrt{g t/(2h|\kappa|)}$,
# $\sqrt{\alpha_{max}/(G_\phi|\kappa|)}$ and $v_{max}$. Useful: `params.mu`,
# `params.track_m`, `params.cg_height_m`, `params.alpha_max_rad`,
# `params.roll_gradient_rad_per_mps2`, `params.v_max_mps`; g = 9.81.


# %%
def velocity_limit(kappa, params: VehicleParams):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_velocity_limit(velocity_limit)

# %% [markdown]
# ## 3. VOD's backward pass (lesson 2)
#
# From the last point backwards: $v_i = \min(v_{lim,i},\ \sqrt{v_{i+1}^2 + 2 a_{brk} ds_i})$,
# starting with $v_{N-1} = v_{lim,N-1}$. `ds` holds the N-1 segment lengths.


# %%
def backward_pass(v_limit, ds, a_brake):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_backward_pass(backward_pass)

# %% [markdown]
# ## 4. Pure pursuit (lesson 1)
#
# Steering angle $\delta = \arctan(2 L \sin\alpha / L_d)$ for the angle $\alpha$ to the
# target, the look-ahead distance $L_d$ and the wheelbase $L$.


# %%
def pure_pursuit(alpha, lookahead, wheelbase):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_pure_pursuit(pure_pursuit)

# %% [markdown]
# ## 5. The DDPG critic target (lesson 3)
#
# Torch tensors of shape (B,): $y = r + \gamma (1 - d) Q'$, where $d$ = 1.0 for a
# *terminated* transition (failure). A time-limit truncation is not a termination.


# %%
def critic_target(reward, terminated, next_q, gamma):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_critic_target(critic_target)

# %% [markdown]
# ## 6. The soft target update (lesson 3)
#
# Update `target_net` in place: $\theta' \leftarrow \tau\theta + (1-\tau)\theta'$ for every
# pair of parameters (hint: `torch.no_grad()`, `zip(target.parameters(), net.parameters())`).


# %%
def soft_update(target_net, net, tau):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_soft_update(soft_update)

# %% [markdown]
# ## 7. The REVO+A action (lesson 4)
#
# REVO+A executes VOD's action plus $k$ times the agent's correction $a \in [-1, 1]$, kept
# inside [-1, 1]. $k$ is the agent's *authority* (`EnvConfig.revo_a_authority`): $k = 1$ is
# the paper's sum read literally; revo_lite uses $k = 2$, so that the agent can reach
# full throttle even where VOD brakes fully (why: `docs/results.md`, section 4.2).


# %%
def revo_a_action(tau_vod, a_agent, k):
    raise NotImplementedError


# %% tags=["raises-exception"]
assert check.check_revo_a_action(revo_a_action)
