"""Tests of DDPG-Lagrangian (DDPGConfig.cost_budget): failures as a constraint.

The cost is the failure indicator c_t = terminated_t; a cost critic Q_c learns its return,
the actor maximises (Q - lambda Q_c) / (1 + lambda), and lambda follows the training
episodes' failure rate against the budget (parts.PIDLagrangian)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from ddpg_helpers import TINY, run_and_resume

from revo_lite.ddpg import DDPG, DDPGConfig, load_agent, make_agent, train
from revo_lite.ddpg.extensions.lagrangian import CostReplayBuffer, DDPGLagrangian, PIDLagrangian
from revo_lite.ddpg.replay import Batch, NStepReplayBuffer
from revo_lite.experiments import ExperimentConfig

LAG = dataclasses.replace(
    TINY, cost_budget=0.05, lagrangian_ki=0.5, lagrangian_kp=2.0, lagrangian_kd=1.0,
    lagrangian_window=5, n_step=3,
)  # fmt: skip


class FailingPendulum(gym.Wrapper):
    """Pendulum-v1 whose episodes fail (terminated) when it spins faster than 5 rad/s and
    are truncated after 40 steps: a cheap deterministic env with failures."""

    def __init__(self) -> None:
        super().__init__(gym.make("Pendulum-v1"))
        self.t = 0

    def reset(self, **kw):
        self.t = 0
        return self.env.reset(**kw)

    def step(self, action):
        obs, reward, _, _, info = self.env.step(action)
        self.t += 1
        return obs, reward, bool(abs(obs[2]) > 5.0), self.t >= 40, info


def same_params(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    return all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters(), strict=True))


# ------------------------------------------------------------------------- the multiplier


def test_multiplier_rises_above_budget_then_falls_to_zero_and_never_below_it():
    m = PIDLagrangian(budget=0.1, kp=0.0, ki=0.5, kd=0.0, init=0.0, window=4)
    values = [m.update(1.0) for _ in range(10)]  # every episode fails: J_c = 1 > 0.1
    assert all(b > a for a, b in zip([0.0, *values], values, strict=False))
    assert values[-1] == pytest.approx(10 * 0.5 * 0.9)
    for _ in range(120):  # no more failures: J_c falls to 0 < 0.1 as the window empties
        m.update(0.0)
    lams = [v for *_, v in m.history]
    for (_, j_c, lam), before in zip(m.history[10:], lams[9:], strict=False):
        # lambda rises while the window's failure rate is above budget, falls while below
        assert lam > before if j_c > 0.1 else (lam < before or lam == 0.0)
    assert lams[-1] == 0.0 and min(lams) >= 0.0 and m.integral == 0.0
    # J_c is the mean of the last 4 episodes, recorded with lambda in the history
    assert [j for _, j, _ in m.history[9:14]] == [1.0, 0.75, 0.5, 0.25, 0.0]


def test_pid_multiplier_overshoots_less_than_the_pure_integral_one():
    """Toy closed loop: the policy's failure rate x follows p(lambda) = 0.2 exp(-lambda) with
    a lag (as a policy learns), budget 0.02 (lambda* = ln 10). The integral controller winds
    up while x lags, overshoots lambda* and pushes x far below the budget; the proportional
    term damps both and violates the budget less in total (Stooke et al. 2020, Fig. 1)."""

    def run(kp: float) -> tuple[float, float, float]:
        m = PIDLagrangian(budget=0.02, kp=kp, ki=0.5, kd=0.0, init=0.0, window=1)
        x, lams, costs = 0.2, [], []
        for _ in range(4000):
            lams.append(m.update(x))
            x += 0.02 * (0.2 * np.exp(-lams[-1]) - x)
            costs.append(x)
        assert lams[-1] == pytest.approx(np.log(10.0), rel=1e-3)  # both settle at lambda*
        violation = float(np.sum(np.maximum(0.0, np.array(costs) - 0.02)))
        return max(lams) / np.log(10.0) - 1.0, min(costs), violation

    over_i, low_i, viol_i = run(kp=0.0)
    over_pid, low_pid, viol_pid = run(kp=10.0)
    assert over_i > 0.9 and over_pid < 0.7  # lambda overshoots lambda* by 94 % / 64 %
    assert low_i < 0.005 < 0.008 < low_pid  # failure rate's swing below the budget 0.02
    assert viol_pid < 0.9 * viol_i


def test_config_refuses_bad_lagrangian_settings_with_a_clear_error():
    for kw, field in [
        ({"cost_budget": -0.1}, "cost_budget"),
        ({"cost_budget": 0.01, "lagrangian_ki": 0.0}, "cost_budget"),
        ({"lagrangian_kp": -1.0}, "lagrangian_kp"),
        ({"lagrangian_init": -1.0}, "lagrangian_init"),
        ({"lagrangian_window": 0}, "lagrangian_window"),
    ]:
        with pytest.raises(ValueError, match=f"DDPGConfig.{field}"):
            dataclasses.replace(TINY, **kw)


# --------------------------------------------------------------------------- the critic


def test_n_step_cost_return_is_gamma_to_the_steps_before_the_failure():
    """Episode of 4 steps failing on its last; C_t = gamma^(3 - t) if the failure is within
    n = 3 steps of t, else 0; the cost is sampled without drawing extra random numbers."""
    gamma = 0.9
    buf, plain, one = (
        CostReplayBuffer(1, 1, 10, 3, gamma),
        NStepReplayBuffer(1, 1, 10, 3, gamma),
        CostReplayBuffer(1, 1, 10, 1, gamma),
    )
    for t in range(4):
        for b in (buf, plain, one):
            b.add([t], [0.0], 1.0, [t + 1], terminated=t == 3)
    idx = np.random.default_rng(3).integers(0, 4, size=50)
    b = buf.sample(50, np.random.default_rng(3))
    without = plain.sample(50, np.random.default_rng(3))
    expected = np.array([gamma ** (3 - t) if 3 - t < 3 else 0.0 for t in range(4)])
    np.testing.assert_allclose(b.cost, expected[idx], rtol=1e-6)
    for k in ("obs", "reward", "next_obs", "terminated", "discount"):
        np.testing.assert_array_equal(getattr(b, k), getattr(without, k))
    assert without.cost is None
    np.testing.assert_array_equal(one.sample(50, np.random.default_rng(3)).cost,
                                  (idx == 3).astype(np.float32))  # fmt: skip


def test_cost_critic_target_on_a_hand_made_batch_matches_a_hand_computation():
    """y_c = C + gamma^m (1 - terminated) Q_c'(s', mu'(s')); the cost critic's loss is
    mean (Q_c(s, a) - y_c)^2 before its Adam step."""
    agent = DDPGLagrangian(
        3, np.array([-1.0]), np.array([1.0]), dataclasses.replace(LAG, batch_size=4), 0
    )
    rng = np.random.default_rng(0)
    obs, next_obs = rng.normal(size=(2, 4, 3)).astype(np.float32)
    act = rng.uniform(-1, 1, (4, 1)).astype(np.float32)
    cost = np.array([0.0, 1.0, 0.9, 0.0], np.float32)  # C of 4 transitions
    terminated = np.array([0.0, 1.0, 1.0, 0.0], np.float32)
    discount = np.array([0.99**3, 0.99, 0.99**2, 0.99**3], np.float32)
    batch = Batch(obs, act, np.zeros(4, np.float32), next_obs, terminated, discount, cost)
    with torch.no_grad():
        a2 = agent.actor_targ(torch.from_numpy(next_obs)).numpy()
        qc2 = agent.cost_critic_targ(torch.from_numpy(next_obs), torch.from_numpy(a2)).numpy()
        qc = agent.cost_critic(torch.from_numpy(obs), torch.from_numpy(act)).numpy()
    y_c = cost + discount * (1 - terminated) * qc2  # by hand
    assert y_c[1] == 1.0 and y_c[2] == pytest.approx(0.9)  # failures: no bootstrap
    losses = agent.update(batch)
    assert losses["cost_critic_loss"] == pytest.approx(float(np.mean((qc - y_c) ** 2)), rel=1e-5)
    with pytest.raises(ValueError, match="costs"):
        agent.update(batch._replace(cost=None))


def test_actor_loss_is_q_minus_lambda_qc_over_one_plus_lambda():
    agent = DDPGLagrangian(3, np.array([-1.0]), np.array([1.0]), LAG, 0)
    agent.multiplier.value = 2.5
    obs = torch.from_numpy(np.random.default_rng(1).normal(size=(8, 3)).astype(np.float32))
    with torch.no_grad():
        mu = agent.actor(obs)
        q, qc = agent.critic(obs, mu), agent.cost_critic(obs, mu)
        loss = agent.compute_loss_pi(obs, mu)
    assert loss.item() == pytest.approx(-((q - 2.5 * qc) / 3.5).mean().item(), rel=1e-6)


# ------------------------------------------------------------- off by default, bitwise


def test_every_preset_has_the_lagrangian_off():
    for cfg in (DDPGConfig.paper(), DDPGConfig.quick(), DDPGConfig.rl_zoo_pendulum()):
        assert cfg.cost_budget is None
    for name in ExperimentConfig.PRESETS:
        assert ExperimentConfig.preset_named(name).ddpg.cost_budget is None


def test_without_a_budget_the_lagrangian_gains_change_nothing_bitwise(tmp_path):
    plain = make_agent(TINY, FailingPendulum(), seed=3)
    h_plain = train(FailingPendulum(), plain, total_updates=200)
    cfg = dataclasses.replace(TINY, lagrangian_kp=5.0, lagrangian_ki=1.0, lagrangian_window=3)
    other = make_agent(cfg, FailingPendulum(), seed=3)
    h_other = train(FailingPendulum(), other, total_updates=200)
    for key in h_plain:
        np.testing.assert_array_equal(h_plain[key], h_other[key])
    for name in ("actor", "critic", "actor_targ", "critic_targ"):
        assert same_params(getattr(plain, name), getattr(other, name))
    assert type(other) is DDPG and not hasattr(other, "cost_critic")
    other.save(tmp_path / "c.pt")
    assert "lagrangian" not in torch.load(tmp_path / "c.pt", weights_only=True)


def test_with_lambda_zero_the_lagrangian_learner_is_bitwise_plain_ddpg():
    """Pendulum never fails, so lambda stays 0 and (Q - 0 Q_c) / 1 = Q: actor, critic and
    history are those of plain DDPG; the only difference is the lambda-weighted term."""
    plain = make_agent(TINY, gym.make("Pendulum-v1"), seed=5)
    h_plain = train(gym.make("Pendulum-v1"), plain, total_updates=200)
    lag = make_agent(dataclasses.replace(TINY, cost_budget=0.0), gym.make("Pendulum-v1"), seed=5)
    h_lag = train(gym.make("Pendulum-v1"), lag, total_updates=200)
    for key in h_plain:
        np.testing.assert_array_equal(h_plain[key], h_lag[key])
    for name in ("actor", "critic", "actor_targ", "critic_targ"):
        assert same_params(getattr(plain, name), getattr(lag, name))
    assert lag.multiplier.value == 0.0 and len(lag.multiplier.history) > 0


# ------------------------------------------------------------------------- checkpoints


def test_lagrangian_run_resumes_bitwise(tmp_path):
    full, resumed = run_and_resume(
        FailingPendulum, LAG, seed=2, total=301, half=151, folder=tmp_path
    )
    for name in ("actor", "critic", "cost_critic", "cost_critic_targ", "actor_targ"):
        assert same_params(getattr(full, name), getattr(resumed, name))
    assert full.multiplier.history == resumed.multiplier.history
    assert full.multiplier.state_dict()["costs"] == resumed.multiplier.state_dict()["costs"]
    assert max(v for *_, v in full.multiplier.history) > 0  # the multiplier did move
    assert str(full.cost_critic_opt.state_dict()) == str(resumed.cost_critic_opt.state_dict())


def test_old_checkpoints_without_the_lagrangian_fields_still_load(tmp_path):
    agent = make_agent(TINY, gym.make("Pendulum-v1"), seed=1)
    train(gym.make("Pendulum-v1"), agent, total_updates=5)
    agent.save(tmp_path / "new.pt")
    ckpt = torch.load(tmp_path / "new.pt", weights_only=True)
    for key in [k for k in ckpt["config"] if k == "cost_budget" or k.startswith("lagrangian")]:
        del ckpt["config"][key]  # as written before DDPG-Lagrangian existed
    torch.save(ckpt, tmp_path / "old.pt")
    old = load_agent(tmp_path / "old.pt")
    assert type(old) is DDPG and same_params(old.actor, agent.actor)
