"""DDPG, from scratch: Deep Deterministic Policy Gradient (Lillicrap et al. 2015).

Reference: T. P. Lillicrap, J. J. Hunt, A. Pritzel, N. Heess, T. Erez, Y. Tassa, D. Silver,
D. Wierstra, "Continuous control with deep reinforcement learning", arXiv:1509.02971.

Usage::

    env = gymnasium.make("Pendulum-v1")
    agent = make_agent(DDPGConfig.rl_zoo_pendulum(), env, seed=0)
    history = train(env, agent, total_updates=10_000)   # 10k warm-up steps + 10k updates
    print(evaluate_returns(gymnasium.make("Pendulum-v1"), agent, n_episodes=10))
    agent.save("ddpg.pt");  agent = load_agent("ddpg.pt")

    # five seeds at once, one sub-env each, one update for all five (each seed's numbers
    # are those it gives trained alone)
    envs = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make("Pendulum-v1")] * 5,
                                          autoreset_mode=gymnasium.vector.AutoresetMode.DISABLED)
    agent = make_agent(DDPGConfig.rl_zoo_pendulum(), envs, seed=(0, 1, 2, 3, 4))
    histories = train_seeds(envs, agent, total_updates=10_000)   # one history per seed
    agent.save("seed3.pt", member=3)   # a one-seed checkpoint; load_seeds(files): all again

Read in this order: ``config.py`` (``DDPGConfig`` and presets), ``parts.py`` (networks,
``OUNoise`` / ``GaussianNoise``, ``critic_target``, ``soft_update``), ``replay.py``
(``ReplayBuffer``, the paper's; ``NStepReplayBuffer``), ``agent.py`` (the paper's agent:
``act``, ``update`` in named steps, ``state_dict`` / ``save``), ``training.py`` (``train``:
Algorithm 1 as one loop; ``evaluate_returns``) and ``factory.py`` (``make_agent``,
``load_agent``: which class a config gets). ``stacked.py`` (K seeds' networks as one, for an
agent of several seeds), ``train_state.py`` (the loop's bookkeeping) and ``checkpoint.py``
(the file format) support them. The variants that no preset and no lesson
uses - TD3, DDPG-Lagrangian, prioritised replay, the residual remedies, annealed noise -
are in ``extensions/``, each a subclass of ``DDPG`` that overrides the hooks where it acts.
The public names are importable from here, each module on first use (``DDPGConfig``
without torch: see ``PUBLIC_NAMES`` below). This layer uses nothing of the vehicle: it
learns on any Gymnasium env with a 1-D Box observation and a Box action (lesson 03 trains
it on Pendulum-v1).

Algorithm 1 of the paper (the tags [1]..[15] are repeated in the code):

    [1]  randomly initialise critic Q(s, a | theta_Q) and actor mu(s | theta_mu)
    [2]  initialise target networks Q', mu' with theta_Q' <- theta_Q, theta_mu' <- theta_mu
    [3]  initialise replay buffer R
    [4]  for episode = 1..M:
    [5]      initialise a random process N for action exploration
    [6]      receive initial observation s_1
    [7]      for t = 1..T:
    [8]          select a_t = mu(s_t | theta_mu) + N_t   (current policy + exploration noise)
    [9]          execute a_t, observe reward r_t and new state s_{t+1}
    [10]         store transition (s_t, a_t, r_t, s_{t+1}) in R
    [11]         sample a random minibatch of N transitions (s_i, a_i, r_i, s_{i+1}) from R
    [12]         set y_i = r_i + gamma Q'(s_{i+1}, mu'(s_{i+1} | theta_mu') | theta_Q')
    [13]         update the critic by minimising L = 1/N sum_i (y_i - Q(s_i, a_i | theta_Q))^2
    [14]         update the actor with the sampled policy gradient
                     grad_theta_mu J ~ 1/N sum_i grad_a Q(s, a | theta_Q)|_{s=s_i, a=mu(s_i)}
                                                 grad_theta_mu mu(s | theta_mu)|_{s_i}
    [15]         update the targets: theta_Q' <- tau theta_Q + (1 - tau) theta_Q'
                                     theta_mu' <- tau theta_mu + (1 - tau) theta_mu'

What this implementation adds to Algorithm 1, and why:

* [12] uses y_i = r_i + gamma (1 - terminated_i) Q'(...): no bootstrap from a terminal state,
  but *do* bootstrap through a time-limit truncation (gymnasium's ``truncated``), which
  ends the episode without ending the task. The buffer stores ``terminated`` (and where an
  episode ended, for n-step returns).
* [8] acts in unit space [-1, 1]^act_dim (tanh actor, noise, clipping) and maps affinely onto
  the env's ``Box(low, high)``, so every action sent to the env is inside the action space.
* A warm-up of ``config.warmup_steps`` env steps with uniform random actions (or a given
  ``warmup_policy``, e.g. a prior controller) and no updates; then ``updates_per_step``
  repetitions of [11]-[15] after every env step.
* Two options the presets use, both off in the ``paper`` preset: n-step returns in [12]
  (``n_step``: ``replay.NStepReplayBuffer``) and a Polyak-averaged actor that is
  evaluated and shipped (``policy_average_tau``: ``agent.py``). The other remedies, each a
  ``DDPGConfig`` field and all off in every preset, are the variants of ``extensions/``:
  ``TD3`` (Fujimoto et al. 2018: ``twin_critics``, ``target_noise``, ``policy_delay``;
  ``DDPGConfig.with_td3()`` switches on all three), ``DDPGLagrangian`` (``cost_budget``:
  failures as a constraint, with a cost critic and a PID-controlled multiplier; Stooke et
  al. 2020), ``PrioritizedDDPG`` (``replay_alpha``: Schaul et al. 2016), ``ResidualDDPG``
  (``actor_action_l2``, ``critic_warmup_updates``) and ``AnnealedNoiseDDPG``
  (``noise_decay_updates``). ``make_agent`` builds the one a config switches on (one at a
  time). Why they matter for the vehicle: docs/results.md, "Ablations".
* Each env episode is reset with a seed drawn from the agent's RNG. Together with one numpy
  Generator for all randomness (noise, sampling, warm-up actions) and seeded initialisation,
  this makes a run bitwise reproducible on CPU, and lets a checkpoint resume mid-episode: the
  env is brought back by resetting with the episode's seed and replaying its actions
  (this needs an env that is deterministic given its reset seed; ``train`` checks it).
"""

import importlib

# Each module and the names it hands on, in the reading order above. Each is imported on
# first use (PEP 562's module `__getattr__`): `from revo_lite.ddpg import DDPGConfig` reads
# config.py alone, without torch (an experiment's config.json is read so by `revo-lite
# report`); `from revo_lite.ddpg import DDPG` imports the agent, and torch with it.
PUBLIC_NAMES = {
    "config": ("DDPGConfig",),
    "parts": ("Actor", "Critic", "GaussianNoise", "OUNoise", "critic_target", "soft_update"),
    "replay": ("Batch", "NStepReplayBuffer", "ReplayBuffer"),
    "agent": ("DDPG",),
    "training": (
        "evaluate_returns",
        "flush_denormals",
        "owed_updates",
        "schedule_updates",
        "select_action",
        "train",
        "train_seeds",
        "use_torch_threads",
    ),
    "factory": ("agent_class", "load_agent", "load_seeds", "make_agent", "stack_agents"),
    "train_state": ("TrainState",),
}
MODULE_OF = {name: module for module, names in PUBLIC_NAMES.items() for name in names}

__all__ = sorted(MODULE_OF)


def __getattr__(name: str):
    """`revo_lite.ddpg.NAME`: imports NAME's module on first use (PEP 562) and keeps the
    value here, so the second use is an ordinary attribute."""
    if name not in MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{MODULE_OF[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
