"""Recompute every number in the teacher's guide's answers (notebooks/teachers/answers.md).

    python notebooks/teachers/check_answers.py            # the fast ones (2.5 min on a loaded 2-core machine)
    python notebooks/teachers/check_answers.py L2-HWa     # one answer
    python notebooks/teachers/check_answers.py --all      # also the trainings (about 8 min more)
    python notebooks/teachers/check_answers.py --list

Each function prints the numbers its answer quotes; the IDs are the guide's: L<lesson>-Q<n>
for "check yourself" question n, L<lesson>-HW<letter> for a homework item. The code is the
lessons' own, cut down to the number asked for.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
import types
from dataclasses import replace
from tempfile import TemporaryDirectory

import numpy as np

ANSWERS: dict[str, tuple[bool, object]] = {}  # ID -> (slow, function)


def answer(key: str, slow: bool = False):
    def register(fn):
        ANSWERS[key] = (slow, fn)
        return fn

    return register


# --------------------------------------------------------------------------- lesson 1


@answer("L1-Q1")
def l1_q1():
    from revo_lite import VehicleParams
    from revo_lite.sim.contact import LEFT_WHEEL, RollPlane
    from revo_lite.sim.roll import liftoff_accel_suspended

    p = VehicleParams()
    for rigid in (True, False):  # lesson 1, section 5's ramp in full mode
        plane, a = RollPlane(p, rigid=rigid), 0.0
        while plane.load[LEFT_WHEEL] > 0 and a < 14:
            a += 0.5 * plane.dt
            plane.step(a, plane.dt)
        print(f"pymunk, {'rigid' if rigid else 'suspended'}: lift-off at {a:.2f} m/s^2")
    print(
        f"rigid g t / (2 h) = {p.tipover_accel_mps2:.2f} m/s^2, suspended lift-off "
        f"{liftoff_accel_suspended(p):.2f} m/s^2; steady roll {p.roll_gradient_deg_per_g:.2f} "
        f"deg/g, roll arm h' = {p.roll_arm_m:.3f} m"
    )


@answer("L1-Q2")
def l1_q2():
    from revo_lite import VehicleParams
    from revo_lite.sim.roll import AnalyticRoll

    p = VehicleParams()
    ay = np.radians(3.3) / p.roll_gradient_rad_per_mps2  # the step that gives 3.3 deg steady
    roll, peak = AnalyticRoll(p, 1), 0.0
    for _ in range(400):  # 4 s
        roll.step(np.array([ay]), 0.01)
        peak = max(peak, np.degrees(roll.roll[0]))
    zeta = 0.4
    print(
        f"a_y = {ay:.2f} m/s^2: peak roll {peak:.2f} deg; overshoot of a 2nd-order system at "
        f"zeta 0.4: exp(-zeta pi / sqrt(1 - zeta^2)) = {np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)):.3f}"
    )


def exact_roll_limit(p) -> float:
    """Steady a_y at the roll limit with cos and sin kept: K phi = m_s h' (a cos phi + g sin phi)."""
    from revo_lite.sim.params import G

    phi, msh = p.alpha_max_rad, p.sprung_mass_kg * p.roll_arm_m
    return (p.roll_stiffness_nm_per_rad * phi / msh - G * np.sin(phi)) / np.cos(phi)


@answer("L1-Q3")
def l1_q3():
    from revo_lite import VehicleParams
    from revo_lite.sim.roll import liftoff_accel_suspended, steady_lateral_transfer

    for p in (VehicleParams(), VehicleParams(cg_height_m=0.99)):
        print(
            f"h = {p.cg_height_m:.2f} m: rigid transfer at 5 m/s^2 "
            f"{p.mass_kg * 5 * p.cg_height_m / p.track_m:.0f} N, with roll "
            f"{steady_lateral_transfer(p, 5.0):.0f} N, roll gradient "
            f"{p.roll_gradient_deg_per_g:.2f} deg/g, roll limit {exact_roll_limit(p):.2f} m/s^2, "
            f"tip-over {p.tipover_accel_mps2:.2f}, suspended lift-off "
            f"{liftoff_accel_suspended(p):.2f}"
        )


@answer("L1-Q4")
def l1_q4():
    from revo_lite import VehicleParams
    from revo_lite.sim.params import G

    p = VehicleParams()
    print(
        f"mu g = {p.mu * G:.1f} m/s^2 against tip-over {p.tipover_accel_mps2:.2f} and the roll "
        f"limit {exact_roll_limit(p):.2f}; dry asphalt mu ~ 1: {G:.1f} m/s^2"
    )


@answer("L1-HWa")
def l1_hwa():
    from revo_lite import VehicleParams
    from revo_lite.sim.roll import liftoff_accel_suspended

    for p in (VehicleParams(), VehicleParams(cg_height_m=1.0)):
        print(
            f"h = {p.cg_height_m:.1f} m: roll limit {exact_roll_limit(p):.3f} m/s^2 (linear "
            f"{p.alpha_max_rad / p.roll_gradient_rad_per_mps2:.3f}), lift-off "
            f"{liftoff_accel_suspended(p):.2f}, tip-over {p.tipover_accel_mps2:.2f}"
        )
    print("30 m arc, lowest failing speed:", arc_threshold(VehicleParams(cg_height_m=1.0)), "m/s")


@answer("L1-HWb")
def l1_hwb():
    from revo_lite import VehicleParams
    from revo_lite.sim.drive import DrivingSim
    from revo_lite.sim.pursuit import PursuitConfig
    from revo_lite.sim.random_paths import random_path

    p = VehicleParams()
    path = random_path(np.random.default_rng(3), min_turn_radius_m=p.min_turn_radius_m)
    for ff in (True, False):
        for speed in (12.0, 16.0):  # lesson 1, section 2's loop
            sim = DrivingSim([path], p, pursuit=PursuitConfig(understeer_feedforward=ff))
            sim.reset(speed=speed)
            dev = []
            for _ in range(60):
                sim.step(np.clip(speed - sim.vehicle.vx, -1, 1))
                dev.append(sim.deviation[0])
                if sim.failure[0]:
                    break
            print(
                f"feed-forward {ff!s:5s} {speed:.0f} m/s: max |d_err| {max(np.abs(dev)):.2f} m, "
                f"mean {np.mean(np.abs(dev)):.2f} m, {sim.failure[0] or 'no failure'} at "
                f"{0.2 * len(dev):.1f} s"
            )


def arc_threshold(p) -> float:
    """Lowest constant speed (0.1 m/s grid) at which lesson 1's 30 m arc fails."""
    from revo_lite.sim.drive import DrivingSim
    from revo_lite.sim.paths import Path

    s = np.arange(0.0, 300.0)
    arc = Path(np.c_[30 * np.sin(s / 30), 30 * (1 - np.cos(s / 30))])
    for v in np.arange(10.0, 16.0, 0.1):
        sim = DrivingSim([arc], p)
        sim.reset(speed=v)
        for _ in range(40):
            sim.step(np.clip(v - sim.vehicle.vx, -1, 1))
        if sim.failure[0]:
            return round(float(v), 1)
    return float("nan")


@answer("L1-HWc")
def l1_hwc():
    from revo_lite import VehicleParams

    p = VehicleParams()
    v = arc_threshold(p)
    print(
        f"the 30 m arc first fails at {v} m/s (a_y = {v * v / 30:.2f} m/s^2); steady "
        f"prediction sqrt(30 x {exact_roll_limit(p):.3f}) = {np.sqrt(30 * exact_roll_limit(p)):.2f} m/s"
    )


# --------------------------------------------------------------------------- lesson 2


def cruise(d: float, v_end: float = 0.0) -> float:
    """VOD's cruise speed on a straight: v^2 <= v_end^2 + 2 a (d - v dt), solved for v."""
    from revo_lite import VehicleParams

    a, dt = VehicleParams().max_accel_mps2, 0.2
    return -a * dt + np.sqrt((a * dt) ** 2 + 2 * a * d + v_end**2)


def lesson2_paths():
    from revo_lite.sim.random_paths import random_path

    rng = np.random.default_rng(0)  # lesson 2, section 4's 100 paths
    return [random_path(rng) for _ in range(100)]


def vod_row(label, paths, cfg):
    from revo_lite import evaluate

    res = evaluate(None, "vod", paths, cfg)
    ok = res["failure"] == ""
    print(f"{label}: {res['avg_speed'][ok].mean():.2f} m/s, failures {1 - ok.mean():.0%}")


@answer("L2-Q2")
def l2_q2():
    from revo_lite import VehicleParams
    from revo_lite.vod import velocity_limit_curve

    p = VehicleParams()
    a_roll = p.alpha_max_rad / p.roll_gradient_rad_per_mps2
    k = a_roll / 10.0**2
    print(
        f"kappa = alpha_max / (G_phi v^2) = {k:.4f} 1/m (R = {1 / k:.1f} m); "
        f"velocity_limit_curve there: {velocity_limit_curve(np.array([k]), p)[0]:.3f} m/s; "
        f"with VOD's 70 %: {0.7 * k:.4f} 1/m"
    )


@answer("L2-Q3")
def l2_q3():
    from revo_lite import VehicleParams
    from revo_lite.vod import velocity_limit_curve

    print("limit curve at kappa = 0:", velocity_limit_curve(np.array([0.0]), VehicleParams()))


@answer("L2-Q4")
def l2_q4():
    from revo_lite import EnvConfig

    paths = lesson2_paths()
    for n in (25, 50):
        d = EnvConfig(horizon_points=n).horizon_length_m
        print(f"{n} points, d = {d:.0f} m: cruise on a straight {cruise(d):.2f} m/s")
        vod_row(f"  VOD, {n} points, 100 paths", paths, EnvConfig(horizon_points=n))


@answer("L2-HWa")
def l2_hwa():
    from revo_lite import EnvConfig
    from revo_lite.vod import VODConfig

    paths = lesson2_paths()
    for m in (0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4):
        vod_row(f"lateral_margin {m:.2f}", paths, EnvConfig(vod=VODConfig(lateral_margin=m)))


@answer("L2-HWb")
def l2_hwb():
    from revo_lite import EnvConfig

    paths = lesson2_paths()
    for n in (15, 25, 50, 100):
        d = EnvConfig(horizon_points=n).horizon_length_m
        vod_row(
            f"{n:3d} points (cruise {cruise(d):.1f} m/s, v_max 30)",
            paths,
            EnvConfig(horizon_points=n),
        )


@answer("L2-HWc")
def l2_hwc():
    from revo_lite import EnvConfig, VehicleParams
    from revo_lite.vod import VODConfig

    p = VehicleParams()
    a_lat = 0.7 * p.alpha_max_rad / p.roll_gradient_rad_per_mps2
    print(
        f"cruise ending at 5 m/s: {cruise(24.0, 5.0):.2f} m/s (stop: {cruise(24.0):.2f}); VOD's "
        f"plan limit in the sharpest curve (R = 10 m): {np.sqrt(a_lat * 10):.2f} m/s"
    )
    paths = lesson2_paths()
    for v_end in (0.0, 5.0):
        vod_row(f"v_end {v_end:.0f} m/s", paths, EnvConfig(vod=VODConfig(v_end_mps=v_end)))


# --------------------------------------------------------------------------- lesson 3


@answer("L3-Q1")
def l3_q1():
    for g in (0.95, 0.99):
        print(
            f"gamma {g}: 1 / (1 - gamma) = {1 / (1 - g):.0f} steps = {0.2 / (1 - g):.0f} s; "
            f"weight of a reward 3 s (15 steps) ahead gamma^15 = {g**15:.2f}"
        )


def braking_table(gamma: float):
    """Lesson 3, section 2's road of 12 cells (curve in cells 6-8, speed 1 at most there):
    (the model {(x, v, a): (r, x', v', d)}, Q* by value iteration at this discount)."""
    n_cells, v_max, curve, actions = 12, 3, (6, 7, 8), (-1, 0, +1)

    def step(x, v, a):
        v_next = min(max(v + actions[a], 0), v_max)
        passed = [(x + k) % n_cells for k in range(1, v_next + 1)]
        if v_next > 1 and any(cell in curve for cell in passed):
            return -1.0, x, v, True
        return (0.2 * v_next / v_max if v_next > 0 else -0.2), (x + v_next) % n_cells, v_next, False

    model = {(x, v, a): step(x, v, a) for x in range(n_cells) for v in range(v_max + 1)
             for a in range(3)}  # fmt: skip
    q, change = np.zeros((n_cells, v_max + 1, 3)), np.inf
    while change > 1e-12:
        q_next = np.empty_like(q)
        for (x, v, a), (r, x2, v2, d) in model.items():
            q_next[x, v, a] = r + gamma * (1 - d) * q[x2, v2].max()
        change, q = np.abs(q_next - q).max(), q_next
    return model, q


def reckless_states(gamma: float) -> list[tuple[int, int]]:
    """States (x, v) that some action could save but from which the greedy policy of Q*
    fails within 40 steps."""
    model, q = braking_table(gamma)
    doomed = q.max(axis=-1) == -1.0  # every action fails
    lost = []
    for x0, v0 in zip(*np.nonzero(~doomed), strict=True):
        x, v = int(x0), int(v0)
        for _ in range(40):
            _, x, v, d = model[x, v, int(q[x, v].argmax())]
            if d:
                lost.append((int(x0), int(v0)))
                break
    return lost


@answer("L3-Q5")
def l3_q5():
    for gamma in (0.9, 0.3, 0.1, 0.05):
        _, q = braking_table(gamma)
        rows = {
            v: "".join("x" if q[x, v].max() == -1.0 else "-0+"[q[x, v].argmax()] for x in range(12))
            for v in (3, 2)
        }
        savable = int((q.max(axis=-1) > -1.0).sum())
        print(
            f"gamma {gamma:4.2f}: speed 3 {rows[3]}, speed 2 {rows[2]} (cells 0-11); the greedy "
            f"policy fails from {len(reckless_states(gamma))} of the {savable} savable states"
        )
    lo, hi = 0.05, 0.1  # reckless at lo, safe at hi: bisect the switch
    for _ in range(16):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if reckless_states(mid) else (lo, mid)
    print(f"the greedy policy turns reckless below gamma = {hi:.4f}")
    for gamma in (0.1, 0.05):  # cell 2 at speed 2: accelerate into cell 5 at speed 3, or hold
        _, q = braking_table(gamma)
        print(
            f"gamma {gamma:4.2f}, cell 2 at speed 2: accelerate (0.2 now, -1 next step) "
            f"{q[2, 2, 2]:.4f}, hold (0.133, then brake for the curve) {q[2, 2, 1]:.4f}"
        )


def planted(subs):
    """revo_lite.ddpg.agent.DDPG with text substitutions (a planted bug)."""
    import revo_lite.ddpg.agent as agent_module

    src = open(agent_module.__file__).read()
    for old, new in subs:
        assert src.count(old) == 1, old
        src = src.replace(old, new)
    module = types.ModuleType("planted")
    sys.modules["planted"] = module  # (its dataclasses look their module up there)
    exec(compile(src, agent_module.__file__, "exec"), module.__dict__)
    return module.DDPG


BUGS = {
    "no bug": [],
    "(1 - d) dropped": [
        ("critic_target(t.reward, t.terminated,", "critic_target(t.reward, 0 * t.terminated,")
    ],
    "tau and 1 - tau swapped": [
        (
            "polyak_update(*self.critic_tracked, self.config.tau)",
            "polyak_update(*self.critic_tracked, 1 - self.config.tau)",
        ),
        (
            "polyak_update(*self.actor_tracked, self.config.tau)",
            "polyak_update(*self.actor_tracked, 1 - self.config.tau)",
        ),
    ],
    "zero_grad forgotten": [("optimizer.zero_grad(set_to_none=True)", "pass")],
    "critic [B, 1]": [
        ("q = self.critic(t.obs, t.act)\n", "q = self.critic(t.obs, t.act).unsqueeze(-1)\n")
    ],
    "critic [B, 1], shape assert deleted": [
        ("q = self.critic(t.obs, t.act)\n", "q = self.critic(t.obs, t.act).unsqueeze(-1)\n"),
        ("assert q.shape == y.shape", "assert True or q.shape == y.shape"),
    ],
}


# L3-Q3: the actor's step without the critic's freeze, and without the critic's zero_grad too
NO_FREEZE = [("set_requires_grad(self.critic_params, False)", "pass")]
FREEZE_BUGS = {
    "critic not frozen": NO_FREEZE,
    "not frozen, no critic zero_grad": [
        *NO_FREEZE,
        (
            "adam_step(self.critic_opt, loss_q.sum())",
            "loss_q.sum().backward()\n        self.critic_opt.step()",
        ),
    ],
}


def section5_check(DDPG) -> str:
    """Lesson 3, section 7: one update by hand against the (planted) package, bitwise."""
    import gymnasium as gym
    import torch

    from revo_lite.ddpg import DDPGConfig

    env, config = gym.make("Pendulum-v1"), DDPGConfig.quick()
    agent = DDPG.from_env(env, config, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        action = agent.random_action()
        next_obs, r, term, trunc, _ = env.step(action)
        agent.buffer.add(obs, agent.env_to_unit(action), r, next_obs, term)
        obs = next_obs if not (term or trunc) else env.reset()[0]
    batch = agent.buffer.sample(64, agent.rng)
    mine = copy.deepcopy(agent)
    s, a, r, s2, d = (torch.from_numpy(x) for x in batch[:5])
    with torch.no_grad():
        y = r + config.gamma * (1.0 - d) * mine.critic_targ(s2, mine.actor_targ(s2))
    opt = torch.optim.Adam(
        mine.critic.parameters(),
        lr=config.critic_lr,
        weight_decay=config.critic_weight_decay,
        fused=True,
    )
    loss = ((mine.critic(s, a) - y) ** 2).mean()
    opt.zero_grad()
    loss.backward()
    opt.step()
    opt = torch.optim.Adam(mine.actor.parameters(), lr=config.actor_lr, fused=True)
    mine.critic.requires_grad_(False)
    loss = -mine.critic(s, mine.actor(s)).mean()
    opt.zero_grad()
    loss.backward()
    opt.step()
    mine.critic.requires_grad_(True)
    with torch.no_grad():
        for target, net in ((mine.critic_targ, mine.critic), (mine.actor_targ, mine.actor)):
            for pt, p in zip(target.parameters(), net.parameters(), strict=True):
                pt.mul_(1.0 - config.tau).add_(p, alpha=config.tau)
    try:
        agent.update(batch)
    except Exception as exc:  # noqa: BLE001 - what the student would see
        return f"raises {type(exc).__name__}"
    names = ("critic", "actor", "critic_targ", "actor_targ")
    differ = [
        n
        for n in names
        if not all(
            torch.equal(p, q)
            for p, q in zip(
                getattr(mine, n).parameters(), getattr(agent, n).parameters(), strict=True
            )
        )
    ]
    return f"differs in {', '.join(differ)}" if differ else "bitwise equal"


def pendulum(DDPG, seed: int = 0, **changes) -> str:
    """Lesson 3, section 9 in full mode (RL Zoo's settings with the lesson's 64/64 networks,
    4,000 updates after the 10k warm-up): evaluation return."""
    import gymnasium as gym

    from revo_lite.ddpg import DDPGConfig, evaluate_returns, train

    env = gym.make("Pendulum-v1")
    config = replace(DDPGConfig.rl_zoo_pendulum(), hidden_sizes=(64, 64), **changes)
    agent = DDPG.from_env(env, config, seed=seed)
    start = time.process_time()
    try:
        train(env, agent, 4_000)
    except Exception as exc:  # noqa: BLE001
        return f"raises {type(exc).__name__}"
    scores = evaluate_returns(gym.make("Pendulum-v1"), agent, n_episodes=5)
    return (
        f"{np.mean(scores):.0f} +- {np.std(scores):.0f} ({time.process_time() - start:.0f} s CPU)"
    )


def pendulum_batches(random_steps: int, n_batches: int):
    """Pendulum-v1, the quick config and `n_batches` minibatches of 64 from a buffer filled
    with `random_steps` random-action transitions (seeded: the same batches every run)."""
    import gymnasium as gym

    from revo_lite.ddpg import DDPGConfig, make_agent

    env, cfg = gym.make("Pendulum-v1"), DDPGConfig.quick()
    filler = make_agent(cfg, env, seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(random_steps):
        a = filler.random_action()
        obs2, r, term, trunc, _ = env.step(a)
        filler.buffer.add(obs, filler.env_to_unit(a), r, obs2, term)
        obs = obs2 if not (term or trunc) else env.reset()[0]
    return env, cfg, [filler.buffer.sample(64, np.random.default_rng(i)) for i in range(n_batches)]


@answer("L3-Q3")
def l3_q3():
    import torch

    from revo_lite.ddpg import DDPG

    env, cfg, batches = pendulum_batches(500, 50)

    def fifty_updates(DDPG):
        agent = DDPG.from_env(env, cfg, seed=0)
        for b in batches:
            agent.update(b)
        return agent

    ref = fifty_updates(DDPG)
    for name, subs in FREEZE_BUGS.items():
        agent = fifty_updates(planted(subs))
        same = all(
            torch.equal(p, q)
            for n in ("critic", "actor")
            for p, q in zip(
                getattr(ref, n).parameters(), getattr(agent, n).parameters(), strict=True
            )
        )
        with torch.no_grad():
            s = torch.from_numpy(batches[0].obs)
            q, q_ref = (a.critic(s, a.actor(s)).mean().item() for a in (agent, ref))
        print(
            f"{name}: bitwise equal after 50 updates: {same}; mean Q(s, mu(s)) {q:.2f} (package {q_ref:.2f})"
        )


@answer("L3-HWa")
def l3_hwa_section5():
    for name, subs in BUGS.items():
        print(f"{name:36s} section 7: {section5_check(planted(subs))}")


@answer("L3-HWa-misses")
def l3_hwa_misses():
    import gymnasium as gym
    import torch

    from revo_lite.ddpg import DDPG, make_agent, train

    env, cfg, batches = pendulum_batches(300, 2)
    bug = planted(BUGS["zero_grad forgotten"])
    for n in (1, 2):
        ours, theirs = make_agent(cfg, env, seed=0), bug.from_env(env, cfg, seed=0)
        for b in batches[:n]:
            ours.update(b)
            theirs.update(b)
        same = all(
            torch.equal(p, q)
            for name in ("critic", "actor")
            for p, q in zip(
                getattr(ours, name).parameters(), getattr(theirs, name).parameters(), strict=True
            )
        )
        print(f"zero_grad forgotten, {n} update(s): bitwise equal {same}")

    class Terminating(gym.Env):  # lesson 3, section 8's toy, ending after 3 steps
        observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.t = 0
            return np.zeros(1, np.float32), {}

        def step(self, action):
            self.t += 1
            return np.zeros(1, np.float32), 1.0, self.t == 3, False, {}

    toy = replace(cfg, hidden_sizes=(32, 32), batch_size=128, warmup_steps=64, gamma=0.8,
                  tau=0.05)  # fmt: skip
    for name, agent_class in (
        ("package", DDPG),
        ("(1 - d) dropped", planted(BUGS["(1 - d) dropped"])),
    ):
        task = Terminating()
        agent = agent_class.from_env(task, toy, seed=0)
        train(task, agent, 1000, eval_every=1000)
        with torch.no_grad():
            o = torch.zeros(1, 1)
            q = agent.critic(o, agent.actor(o)).item()
        print(
            f"section 8's terminating toy, {name}: Q after 1000 updates {q:.2f} (closed form 2.14)"
        )


@answer("L3-HWa-training", slow=True)
def l3_hwa_section7():
    for name, subs in BUGS.items():
        print(f"{name:36s} section 9: {pendulum(planted(subs))}", flush=True)


@answer("L3-HWb")
def l3_hwb():
    import gymnasium as gym
    import torch
    from gymnasium.wrappers import TimeLimit

    from revo_lite.ddpg import DDPGConfig, make_agent, train

    class ConstantTask(gym.Env):  # lesson 3, section 8
        observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

        def __init__(self, terminate):
            self.terminate = terminate

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.t = 0
            return np.zeros(1, np.float32), {}

        def step(self, action):
            self.t += 1
            return np.zeros(1, np.float32), 1.0, self.terminate and self.t == 3, False, {}

    gamma = 0.95
    toy = replace(
        DDPGConfig.quick(),
        hidden_sizes=(32, 32),
        batch_size=128,
        warmup_steps=64,
        gamma=gamma,
        tau=0.05,
    )
    print(
        f"closed forms: 1 / (1 - gamma) = {1 / (1 - gamma):.2f}, "
        f"1 / (1 - 2 gamma / 3) = {1 / (1 - 2 * gamma / 3):.2f}"
    )
    for label, env in (
        ("truncated", TimeLimit(ConstantTask(False), max_episode_steps=3)),
        ("terminated", ConstantTask(True)),
    ):
        agent, curve = make_agent(toy, env, seed=0), []

        def record(agent, n, curve=curve):
            with torch.no_grad():
                o = torch.zeros(1, 1)
                curve.append(f"{n}: {agent.critic(o, agent.actor(o)).item():.2f}")

        train(env, agent, 6000, callback=record, eval_every=500)
        print(f"{label:10s} Q by updates: {', '.join(curve)}")


@answer("L3-HWc", slow=True)
def l3_hwc():
    from revo_lite.ddpg import DDPG

    for noise in ("gaussian", "ou"):
        for seed in (0, 1, 2):
            print(f"{noise:8s} seed {seed}: {pendulum(DDPG, seed, noise=noise)}", flush=True)


# --------------------------------------------------------------------------- lesson 4


@answer("L4-Q1")
def l4_q1():
    from revo_lite.env.methods import revo_a_action

    for k in (1.0, 2.0):
        reach = [float(revo_a_action(np.array([t]), [a], k)[0]) for t, a in ((-1, 1), (1, -1))]
        print(
            f"k = {k:.0f}: from tau_VOD = -1 the most is {reach[0]:+.0f}, from +1 the least "
            f"{reach[1]:+.0f}; zero actor: {float(revo_a_action(np.array([0.37]), [0.0], k)[0])}"
        )
    from revo_lite.vod import VODController

    straight = np.c_[np.arange(25.0), np.zeros(25)]  # the 25-point look-ahead on a straight
    speeds = np.arange(15.0, 20.01, 0.5)
    tau = VODController()(speeds, np.broadcast_to(straight, (len(speeds), 25, 2)))
    print(
        "tau_VOD on a straight: "
        + ", ".join(
            f"{v:.1f} m/s {float(t):+.2f}" for v, t in zip(speeds, np.ravel(tau), strict=True)
        )
    )


@answer("L4-Q2")
def l4_q2():
    print(f"d = 24 m: {cruise(24.0):.2f} m/s, d = 50 m: {cruise(50.0):.2f} m/s (v_max 30)")


def shipped_vs_vod(n: int = 200, seed: int = 123):
    """Lesson 4, section 4: the shipped REVO+A and VOD on its new paths."""
    import revo_lite
    from revo_lite import evaluate, evaluation_paths

    policy = revo_lite.pretrained("revo+a")
    cfg = policy.env_config
    paths = evaluation_paths(n, seed, cfg)
    return (
        policy,
        cfg,
        paths,
        evaluate(policy, "revo+a", paths, cfg),
        evaluate(None, "vod", paths, cfg),
    )


@answer("L4-Q3")
def l4_q3():
    _, _, _, ours, vod = shipped_vs_vod()
    r_vod = vod["return"][vod["success"]].mean()
    gain = 0.06 * r_vod  # 6 % more speed: 6 % more reward per step
    worst, mid = 1 + 1.06 * r_vod, 1 + 0.5 * 1.06 * r_vod  # a failure at step 1 / mid-way
    print(
        f"VOD's return per successful episode ({len(vod['return'])} paths): {r_vod:.2f}; 6 % more speed earns "
        f"{gain:.2f}; a failure costs 1 + the lost rest, {mid:.1f} mid-way, {worst:.1f} at "
        f"the start; break-even extra failure rate {gain / worst:.1%} to {gain / mid:.1%}"
    )


@answer("L4-Q4")
def l4_q4():
    from revo_lite import experiments

    run = experiments.shipped_results()
    cfg = experiments.load_config(run)
    speed = experiments.learning_curves(run, cfg, "norm_speed")
    fails = experiments.learning_curves(run, cfg, "failure_rate")
    for method in ("revo+f", "revo"):
        x, v = speed[method]
        i = list(x).index(5000)
        f = fails[method][1][:, i]
        print(
            f"{method} at 5,000 updates: speed per seed {np.round(v[:, i], 3)}, mean "
            f"{np.nanmean(v[:, i]):.3f}; failures per seed {np.round(f, 2)}, mean {f.mean():.1%}"
        )


@answer("L4-HWb")
def l4_hwb():
    from revo_lite import evaluate

    _, cfg, paths, ours, vod = shipped_vs_vod()
    vod51 = evaluate(None, "vod", paths, replace(cfg, horizon_points=51))

    def speed(r):
        return r["avg_speed"][r["success"]].mean()

    for name, r in (("VOD, 25 points", vod), ("VOD, 51 points", vod51), ("REVO+A", ours)):
        print(f"{name:15s} {speed(r):.2f} m/s, failures {1 - r['success'].mean():.1%}")
    print(
        f"REVO+A / VOD(25) = {speed(ours) / speed(vod):.3f}, "
        f"REVO+A / VOD(51) = {speed(ours) / speed(vod51):.3f}"
    )


@answer("L4-HWc", slow=True)
def l4_hwc():
    from revo_lite import experiments

    run = experiments.shipped_results()
    cfg = experiments.load_config(run)
    base = experiments.ExperimentConfig.gamma95_avg_n3_roll()
    for r_fail in (-1.0, -5.0):  # lesson 4, section 7's small run, full mode: 3 seeds at once
        small = replace(
            base,
            methods=("revo+a",),
            seeds=(0, 1, 2),
            updates=1000,
            eval_every=500,
            eval_paths=20,
            ddpg=replace(cfg.ddpg, warmup_steps=250),
            env=replace(base.env, reward_unstable=r_fail),
        )
        with TemporaryDirectory() as tmp:
            paths = experiments.eval_paths(small)
            vod = experiments.vod_baseline(tmp, small, paths)
            runs = experiments.train_runs(
                [experiments.run_dir(tmp, "revo+a", seed) for seed in small.seeds],
                "revo+a",
                list(small.seeds),
                small,
                vod["avg_speed"],
                paths,
            )
        for seed, rows in zip(small.seeds, runs, strict=True):
            print(
                f"reward {r_fail:+.0f} seed {seed}: "
                + "; ".join(
                    f"{r['updates']}: {r['norm_speed']:.3f}x {r['failure_rate']:.0%}" for r in rows
                ),
                flush=True,
            )


class OneLineParser(argparse.ArgumentParser):
    """argparse with its errors on one line, like the `revo-lite` command's (`--help` has the
    usage)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parse(argv: list[str]) -> argparse.Namespace:
    """The options, checked before anything is computed: a misspelled option or an unknown
    ID is one line on stderr and exit code 2."""
    parser = OneLineParser(
        prog="check_answers.py",
        description="Recompute the numbers of notebooks/teachers/answers.md, one answer per ID.",
    )
    parser.add_argument(
        "ids", nargs="*", metavar="ID", help="answers to recompute (default: all fast ones)"
    )
    parser.add_argument("--all", action="store_true", help="also the slow ones (the trainings)")
    parser.add_argument("--list", action="store_true", help="list the IDs and exit")
    args = parser.parse_args(argv)
    unknown = [key for key in args.ids if key not in ANSWERS]
    if unknown:
        parser.error(f"unknown answer {', '.join(unknown)}; --list shows them")
    return args


def main(argv: list[str]) -> int:
    args = parse(argv)
    if args.list:
        print("\n".join(f"{k}{' (slow)' if slow else ''}" for k, (slow, _) in ANSWERS.items()))
        return 0
    import torch

    torch.set_num_threads(1)
    for key in args.ids or [k for k, (slow, _) in ANSWERS.items() if args.all or not slow]:
        print(f"== {key}", flush=True)
        ANSWERS[key][1]()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
