"""Teacher's solutions to the revo_lite exercises (keep this file away from students).

Each function passes its checker in `revo_lite.teaching.exercises`; `tests/test_exercises.py`
checks that they do.
"""

import math

import numpy as np
import torch

G = 9.81


def curvature(points):
    """Signed Menger curvature: 4 * area / (|a| |b| |c|), ends copy their neighbour."""
    points = np.asarray(points, dtype=float)
    kappa = np.zeros(len(points))
    for i in range(1, len(points) - 1):
        a = points[i] - points[i - 1]
        b = points[i + 1] - points[i]
        c = points[i + 1] - points[i - 1]
        cross = a[0] * b[1] - a[1] * b[0]  # twice the signed triangle area
        kappa[i] = 2.0 * cross / (np.linalg.norm(a) * np.linalg.norm(b) * np.linalg.norm(c))
    kappa[0], kappa[-1] = kappa[1], kappa[-2]
    return kappa


def velocity_limit(kappa, params):
    """v_lim = min(sqrt(a_lat,max / |kappa|), v_max) over sliding, rollover and the roll limit."""
    a_slide = params.mu * G
    a_tip = G * params.track_m / (2 * params.cg_height_m)
    a_roll = params.alpha_max_rad / params.roll_gradient_rad_per_mps2
    a_lat = min(a_slide, a_tip, a_roll)
    out = []
    for k in np.abs(np.asarray(kappa, dtype=float)):
        out.append(params.v_max_mps if k == 0 else min(params.v_max_mps, math.sqrt(a_lat / k)))
    return np.array(out)


def backward_pass(v_limit, ds, a_brake):
    """From the end backwards: v_i^2 = min(v_lim,i^2, v_{i+1}^2 + 2 a_brake ds_i)."""
    v = np.array(v_limit, dtype=float)
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * a_brake * ds[i]))
    return v


def pure_pursuit(alpha, lookahead, wheelbase):
    """delta = atan(2 L sin(alpha) / L_d)."""
    return math.atan(2 * wheelbase * math.sin(alpha) / lookahead)


def critic_target(reward, terminated, truncated, next_q, gamma):
    """y = r + gamma (1 - terminated) Q'(s', mu'(s')): `truncated` (a time limit) does not
    stop the bootstrap, so it is not used."""
    return reward + gamma * (1.0 - terminated) * next_q


def soft_update(target_net, net, tau):
    """theta' <- tau theta + (1 - tau) theta', in place."""
    with torch.no_grad():
        for t, p in zip(target_net.parameters(), net.parameters(), strict=True):
            t.mul_(1 - tau).add_(tau * p)


def revo_a_action(tau_vod, a_agent, k):
    """REVO+A executes VOD's action plus k times the agent's correction, kept inside [-1, 1]."""
    return max(-1.0, min(1.0, tau_vod + k * a_agent))
