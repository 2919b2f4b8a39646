"""Exercises 5-7, on DDPG and REVO+A (Lessons 3 and 4): each one's reference answer, its
cases and its common mistakes (the engine that checks them: `revo_lite.teaching.checking`).

| exercise          | lesson   | the student writes                                      |
|-------------------|----------|---------------------------------------------------------|
| 5. critic target  | Lesson 3 | y = r + gamma (1 - terminated) Q'; truncated bootstraps |
| 6. soft update    | Lesson 3 | theta' <- tau theta + (1 - tau) theta'                  |
| 7. REVO+A action  | Lesson 4 | clip(tau_VOD + k a, -1, 1)                              |
"""

from __future__ import annotations

import numpy as np
import torch

from revo_lite import ddpg
from revo_lite.ddpg import parts
from revo_lite.env.methods import revo_a_action
from revo_lite.teaching.checking import Exercise, Mistake
from revo_lite.teaching.checking import rounded as _rounded

# --- 5. DDPG critic target (Lesson 3) ----------------------------------------------------


def critic_target_reference(reward, terminated, truncated, next_q, gamma):
    """y = r + gamma (1 - terminated) Q'(s', mu'(s')).

    Only a *terminated* transition (the episode ended by itself: s' has no future) stops
    the bootstrap. A *truncated* one (the time limit) keeps it: the task would go on from
    s'. So `truncated` is not used - on purpose (`revo_lite.ddpg.critic_target`)."""
    return ddpg.critic_target(reward, terminated, next_q, gamma)


def _random_batch(rng: np.random.Generator) -> tuple:
    b = int(rng.integers(1, 8))
    reward, next_q = np.round(rng.normal(size=(2, b)), 2)
    terminated, truncated = (rng.random((2, b)) < 0.3).astype(float)
    gamma = float(_rounded(rng, 0.9, 0.999, decimals=3))
    f32 = [torch.tensor(x, dtype=torch.float32) for x in (reward, terminated, truncated, next_q)]
    return (*f32, gamma)


CRITIC_TARGET = Exercise(
    name="critic_target",
    title="5. critic target",
    lesson="Lesson 3",
    reference=critic_target_reference,
    package_answers=(ddpg.critic_target,),
    random_case=_random_batch,
    # Rows: running, terminated, truncated only (bootstraps!), terminated and truncated.
    fixed_cases=(
        (
            torch.tensor([0.5, -1.0, 0.25, 2.0]),
            torch.tensor([0.0, 1.0, 0.0, 1.0]),
            torch.tensor([0.0, 0.0, 1.0, 1.0]),
            torch.tensor([2.0, 3.0, -1.5, 1.0]),
            0.9,
        ),
    ),
    rtol=1e-5,
    atol=1e-6,
    # A tensor, as the inputs are: the critic's loss compares it with Q(s, a), a tensor, and
    # a numpy array or a list there breaks the loss or its gradient.
    returns=torch.Tensor,
    mistakes=(
        Mistake(
            "numpy",
            "return a torch tensor, not a numpy array: the critic's loss compares y with "
            "Q(s, a), a tensor; compute with the input tensors themselves (no .numpy(), no np.*)",
            returned=np.ndarray,
        ),
        Mistake(
            "list",
            "return one torch tensor for the whole batch, not a list: tensor arithmetic works "
            "on every row at once, reward + gamma * (1 - terminated) * next_q",
            returned=list,
        ),
        Mistake(
            "in_place",
            "`reward += gamma * (1 - terminated) * next_q` (or .add_) changes the caller's "
            "reward tensor, the rewards of the replay batch: compute a new tensor, "
            "y = reward + gamma * (1 - terminated) * next_q",
            changed="reward",
        ),
        Mistake(
            "truncated_as_terminal",
            "truncation is not termination: a time-limit cut (truncated) must keep the "
            "bootstrap gamma Q'; only terminated stops it, y = r + gamma (1 - terminated) Q'",
            lambda r, d, t, q, g: ddpg.critic_target(r, torch.maximum(d, t), q, g),
        ),
        Mistake(
            "no_mask",
            "a terminated transition has no future: multiply the bootstrap by (1 - terminated)",
            lambda r, d, t, q, g: r + g * q,
        ),
        Mistake(
            "mask_flipped",
            "the mask is flipped: bootstrap when the episode did NOT terminate, (1 - terminated)",
            lambda r, d, t, q, g: r + g * d * q,
        ),
        Mistake(
            "sum_of_flags",
            "1 - (terminated + truncated) is -1 where both flags are set, and a truncated "
            "transition keeps its bootstrap anyway: y = r + gamma (1 - terminated) Q'",
            lambda r, d, t, q, g: r + g * (1 - (d + t)) * q,
        ),
        Mistake(
            "flags_swapped",
            "the flags are swapped: the mask is (1 - terminated), the second argument, not "
            "(1 - truncated)",
            lambda r, d, t, q, g: r + g * (1 - t) * q,
        ),
        Mistake(
            "column",
            "return shape (B,), not (B, 1): a critic's [B, 1] output against a [B] target "
            "broadcasts to [B, B] in the loss, silently; use .squeeze(-1)",
            lambda r, d, t, q, g: critic_target_reference(r, d, t, q, g)[:, None],
        ),
        Mistake(
            "python_logic",
            "on tensors use arithmetic, (1 - terminated), not Python's `not`, `and`, `or`, `if`",
            error="Boolean value of Tensor",
        ),
    ),
)


# --- 6. Soft target update (Lesson 3) ----------------------------------------------------


def soft_update_reference(target_net, net, tau):
    """theta' <- tau theta + (1 - tau) theta' for every pair of parameters, in place."""
    ddpg.soft_update(target_net, net, tau)


def _small_network(rng: np.random.Generator) -> torch.nn.Module:
    net = torch.nn.Sequential(torch.nn.Linear(2, 3), torch.nn.ReLU(), torch.nn.Linear(3, 1))
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(torch.as_tensor(np.round(rng.normal(size=tuple(p.shape)), 2)))
    return net


def _parameters(out, args) -> torch.Tensor:
    """The target network's parameters after the update: of the network that was passed in.
    A returned new network does not count - DDPG holds the target it made, so the update
    must change that one in place."""
    return torch.cat([p.detach().flatten() for p in args[0].parameters()])


SOFT_UPDATE = Exercise(
    name="soft_update",
    title="6. soft update",
    lesson="Lesson 3",
    reference=soft_update_reference,
    package_answers=(ddpg.soft_update, parts.polyak_update),
    random_case=lambda rng: (
        _small_network(rng),
        _small_network(rng),
        float(rng.choice([0.005, 0.01, 0.05, 0.1, 0.2])),
    ),
    n_random=20,
    rtol=1e-5,
    atol=1e-7,
    literal_input=False,
    read_output=_parameters,
    element="target parameter (flattened)",
    changes=("target_net",),  # and only the target: the online network must stay as it was
    mistakes=(
        Mistake(
            "online_changed",
            "the online network changed: only the target moves. Read net's parameters, "
            "never write them: p.mul_(tau) scales p itself, tau * p makes a new tensor, "
            "p_targ.mul_(1 - tau).add_(tau * p)",
            changed="net",
        ),
        Mistake(
            "swapped",
            "tau and 1 - tau are swapped: the target moves a small step tau towards the "
            "online network, theta' <- tau theta + (1 - tau) theta'",
            lambda t, n, tau: ddpg.soft_update(t, n, 1.0 - tau),
        ),
        Mistake(
            "hard_copy",
            "that is a hard copy (theta' <- theta): blend, theta' <- tau theta + (1 - tau) theta'",
            lambda t, n, tau: ddpg.soft_update(t, n, 1.0),
        ),
        Mistake(
            "unchanged",
            "the target did not change: update its parameters in place, "
            "p_targ.mul_(1 - tau).add_(tau * p); `p_targ = new` only rebinds a name, and a "
            "returned new network is not the target DDPG holds",
            lambda t, n, tau: None,
        ),
        Mistake(
            "no_grad",
            "in-place updates of parameters go inside `with torch.no_grad():`",
            error="leaf Variable",
        ),
    ),
)


# --- 7. REVO+A action (Lesson 4) ---------------------------------------------------------


def revo_a_action_reference(tau_vod: float, a_agent: float, k: float) -> float:
    """tau = clip(tau_VOD + k a, -1, 1): VOD's action plus k times the agent's correction,
    with the authority k (`EnvConfig.revo_a_authority`; k = 1 is the paper's literal sum)."""
    return float(revo_a_action(np.array([tau_vod]), [a_agent], k)[0])


REVO_A_ACTION = Exercise(
    name="revo_a_action",
    title="7. REVO+A action",
    lesson="Lesson 4",
    reference=revo_a_action_reference,
    package_answers=(revo_a_action,),
    random_case=lambda rng: (
        float(_rounded(rng, -1.0, 1.0)),
        float(_rounded(rng, -1.0, 1.0)),
        float(rng.choice([1.0, 2.0])),
    ),
    # Each shows one mistake alone: k matters; the sum saturates; k a alone exceeds 1.
    fixed_cases=((0.2, 0.3, 2.0), (-0.2, 0.8, 2.0), (0.9, 0.5, 1.0), (-0.8, -0.7, 1.0)),
    n_random=60,
    mistakes=(
        Mistake(
            "no_clip",
            "keep the executed action inside [-1, 1]: clip(tau_VOD + k a, -1, 1)",
            lambda t, a, k: t + k * a,
        ),
        Mistake(
            "no_authority",
            "scale the agent's correction by the authority k: tau_VOD + k a",
            lambda t, a, k: float(np.clip(t + a, -1.0, 1.0)),
        ),
        Mistake(
            "clipped_correction",
            "clip the sum tau_VOD + k a, not the correction k a alone",
            lambda t, a, k: t + float(np.clip(k * a, -1.0, 1.0)),
        ),
    ),
)
