"""Auto-checked classroom exercises.

Each exercise is one function the student writes (see
``notebooks/exercises/exercises.ipynb``); its checker calls it on random inputs,
compares with revo_lite's reference implementation and prints a verdict: on the
first mismatch, which input, what was expected and what came back. Every
checker returns True (passed) or False, so a notebook cell can assert on it.

| checker                    | the student writes                                   |
|----------------------------|------------------------------------------------------|
| `check_curvature`          | signed curvature of a polyline, kappa_i (Menger)     |
| `check_velocity_limit`     | v_lim(kappa) from mu g, g t / 2h, the roll limit, v_max |
| `check_backward_pass`      | VOD's backward pass in b = v^2 (max braking to the end) |
| `check_pure_pursuit`       | pure-pursuit steering angle delta                    |
| `check_critic_target`      | y = r + gamma (1 - terminated) Q'                    |
| `check_soft_update`        | theta' <- tau theta + (1 - tau) theta'               |
| `check_revo_a_action`      | REVO+A's executed action clip(tau_VOD + k a, -1, 1)  |
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import torch

from revo_lite.ddpg import critic_target, soft_update
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod import velocity_limit_curve


def _report(name: str, failures: list[str], n: int) -> bool:
    if failures:
        print(f"[FAIL] {name}: {failures[0]}")
        return False
    print(f"[PASS] {name}: {n} random cases agree with the reference")
    return True


def _compare(name, fn, cases, reference, rtol=1e-6, atol=1e-9) -> bool:
    """Run `fn(*args)` on every case; collect the first mismatch with its input."""
    failures = []
    for args in cases:
        expected = reference(*args)
        try:
            got = fn(*copy.deepcopy(args))
        except NotImplementedError:
            return _report(name, ["not implemented yet (the stub raises NotImplementedError)"], 0)
        except Exception as exc:  # a student's bug: report it, don't crash the notebook
            failures.append(f"raised {type(exc).__name__}: {exc} on input {_short(args)}")
            break
        got_arr = np.asarray(got, dtype=float)
        if got_arr.shape != np.shape(expected):
            failures.append(
                f"wrong shape on input {_short(args)}: expected {np.shape(expected)}, "
                f"got {got_arr.shape}"
            )
            break
        if not np.allclose(got_arr, expected, rtol=rtol, atol=atol, equal_nan=True):
            bad = int(np.argmax(~np.isclose(got_arr, expected, rtol=rtol, atol=atol).ravel()))
            failures.append(
                f"on input {_short(args)}: expected {np.ravel(expected)[bad]:.6g}, "
                f"got {got_arr.ravel()[bad]:.6g} (element {bad})"
            )
            break
    return _report(name, failures, len(cases))


def _short(args) -> str:
    parts = []
    for a in args:
        if isinstance(a, np.ndarray):
            parts.append(np.array2string(a, precision=3, threshold=8, edgeitems=2))
        elif isinstance(a, VehicleParams):
            parts.append("VehicleParams()")
        else:
            parts.append(repr(a))
    return "(" + ", ".join(parts) + ")"


# --- 1. Curvature -----------------------------------------------------------------


def check_curvature(fn: Callable[[np.ndarray], np.ndarray], n_cases: int = 20, seed: int = 0):
    """`fn(points (N, 2)) -> kappa (N,)`: signed Menger curvature, ends copy their neighbour."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n_cases):
        n = int(rng.integers(3, 12))
        heading = np.cumsum(rng.uniform(-0.5, 0.5, n - 1))
        steps = rng.uniform(0.5, 2.0, n - 1)[:, None] * np.c_[np.cos(heading), np.sin(heading)]
        cases.append((np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]),))
    return _compare("curvature", fn, cases, menger_curvature)


# --- 2. Velocity limit curve ------------------------------------------------------------


def check_velocity_limit(
    fn: Callable[[np.ndarray, VehicleParams], np.ndarray], n_cases=20, seed: int = 0
):
    """`fn(kappa (N,), params) -> v_lim (N,)`: min of sliding, rollover, roll limit, v_max."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n_cases):
        p = VehicleParams(
            mu=float(rng.choice([0.3, 0.8, 5.0])), alpha_max_deg=float(rng.choice([4.0, 30.0]))
        )
        kappa = rng.uniform(-0.2, 0.2, int(rng.integers(2, 10)))
        kappa[rng.random(kappa.shape) < 0.2] = 0.0
        cases.append((kappa, p))
    return _compare("velocity limit curve", fn, cases, lambda k, p: velocity_limit_curve(k, p))


# --- 3. VOD's backward pass --------------------------------------------------------------


def backward_pass_reference(v_limit: np.ndarray, ds: np.ndarray, a_brake: float) -> np.ndarray:
    """b_back[N-1] = v_lim[N-1]^2; b_back[i] = min(v_lim[i]^2, b_back[i+1] + 2 a_brake ds_i);
    returns sqrt(b_back)."""
    b = v_limit**2
    for i in range(len(b) - 2, -1, -1):
        b[i] = min(b[i], b[i + 1] + 2 * a_brake * ds[i])
    return np.sqrt(b)


def check_backward_pass(fn, n_cases: int = 20, seed: int = 0):
    """`fn(v_limit (N,), ds (N-1,), a_brake) -> v (N,)`: the fastest speeds that can still brake
    at `a_brake` to stay under the limit curve up to the end (v_limit[-1] = end speed)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n_cases):
        n = int(rng.integers(2, 30))
        v_lim = rng.uniform(0.0, 30.0, n)
        v_lim[-1] = 0.0
        cases.append((v_lim, rng.uniform(0.2, 2.0, n - 1), float(rng.uniform(1.0, 8.0))))
    return _compare("VOD backward pass", fn, cases, backward_pass_reference)


# --- 4. Pure pursuit -----------------------------------------------------------------


def pure_pursuit_reference(alpha: float, lookahead_m: float, wheelbase_m: float) -> float:
    """delta = atan(2 L sin(alpha) / L_d) (Snider 2009, eq. 6)."""
    return float(np.arctan(2.0 * wheelbase_m * np.sin(alpha) / lookahead_m))


def check_pure_pursuit(fn, n_cases: int = 30, seed: int = 0):
    """`fn(alpha [rad], lookahead [m], wheelbase [m]) -> delta [rad]`."""
    rng = np.random.default_rng(seed)
    cases = [
        (float(rng.uniform(-1.2, 1.2)), float(rng.uniform(1.0, 20.0)), float(rng.uniform(2.0, 4.0)))
        for _ in range(n_cases)
    ]
    return _compare("pure pursuit", fn, cases, pure_pursuit_reference)


# --- 5. DDPG critic target ---------------------------------------------------------------


def check_critic_target(fn, n_cases: int = 20, seed: int = 0):
    """`fn(reward (B,), terminated (B,), next_q (B,), gamma) -> y (B,)` with torch tensors.

    Terminated transitions do not bootstrap; truncated ones (time limit) do - the
    checker's cases include both kinds, as `terminated` False with a time-out."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n_cases):
        b = int(rng.integers(1, 16))
        cases.append(
            (
                torch.tensor(rng.normal(size=b), dtype=torch.float32),
                torch.tensor(rng.random(b) < 0.3, dtype=torch.float32),
                torch.tensor(rng.normal(size=b), dtype=torch.float32),
                float(rng.uniform(0.9, 0.999)),
            )
        )

    def to_np(fn_):
        return lambda *a: np.asarray(torch.as_tensor(fn_(*a)).detach().numpy(), dtype=float)

    return _compare("critic target", to_np(fn), cases, to_np(critic_target), rtol=1e-5)


# --- 6. Soft target update -------------------------------------------------------------


def check_soft_update(fn, n_cases: int = 10, seed: int = 0):
    """`fn(target_net, net, tau)` updates target_net in place:
    theta' <- tau theta + (1 - tau) theta'."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    failures = []
    for _ in range(n_cases):
        net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.ReLU(), torch.nn.Linear(4, 1))
        target = copy.deepcopy(net)
        for p in target.parameters():
            p.data.normal_()
        tau = float(rng.uniform(0.001, 0.5))
        expected = copy.deepcopy(target)
        soft_update(expected, net, tau)
        try:
            out = fn(target, net, tau)
        except NotImplementedError:
            return _report(
                "soft update", ["not implemented yet (the stub raises NotImplementedError)"], 0
            )
        except Exception as exc:
            return _report("soft update", [f"raised {type(exc).__name__}: {exc}"], n_cases)
        if isinstance(out, torch.nn.Module) and out is not target:
            target = out  # also accept a function that returns the updated network
        for (name, got), want in zip(target.named_parameters(), expected.parameters(), strict=True):
            if not torch.allclose(got, want, rtol=1e-5, atol=1e-7):
                expected, obtained = want.flatten()[0].item(), got.flatten()[0].item()
                failures.append(
                    f"tau = {tau:.4f}: parameter {name} expected {expected:.6g}, got {obtained:.6g}"
                )
                break
        if failures:
            break
    return _report("soft update", failures, n_cases)


# --- 7. REVO+A action --------------------------------------------------------------------


def check_revo_a_action(fn, n_cases: int = 30, seed: int = 0):
    """`fn(tau_vod, a_agent, k) -> tau`: the action REVO+A executes, clip(tau_VOD + k a, -1, 1)
    with the authority k (`EnvConfig.revo_a_authority`; 1 is the paper's literal sum)."""
    from revo_lite.env.methods import revo_a_action

    rng = np.random.default_rng(seed)
    cases = [
        (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.choice([1.0, 2.0])))
        for _ in range(n_cases)
    ]
    cases += [(0.9, 0.5, 1.0), (-0.8, -0.7, 1.0), (0.3, 0.0, 2.0), (-1.0, 0.8, 2.0)]
    return _compare(
        "REVO+A action", fn, cases, lambda t, a, k: float(revo_a_action(np.array([t]), [a], k)[0])
    )


ALL_CHECKERS = {
    "curvature": check_curvature,
    "velocity_limit": check_velocity_limit,
    "backward_pass": check_backward_pass,
    "pure_pursuit": check_pure_pursuit,
    "critic_target": check_critic_target,
    "soft_update": check_soft_update,
    "revo_a_action": check_revo_a_action,
}
