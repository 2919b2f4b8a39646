"""K seeds in one update: one single-seed ``DDPG.update()`` against one ``update()`` of an
agent of K seeds (its networks stacked, revo_lite/ddpg/stacked.py), side by side in one
process.

    python -m benchmarks.speed.bench_k_seeds [--ks 1 5 15] [--n 200] [--repeats 7]

The learner of `gamma95_avg_n3_roll` (64/64 networks, batch 64, 3-step returns, the
Polyak-averaged evaluation actor), REVO+A's observation (53 numbers), each seed's buffer
filled with the same 20,000 random transitions in episodes of 200 steps. Both sides sample
their minibatches from their seeds' buffers with their seeds' generators, as in training:
an update here is ``agent.update()``, [11]-[15].

Before timing, the script checks that after 30 updates every seed of each K-seed agent is
bitwise the same seed updated alone (its checkpoint, ``member_state_dict``).

Last, an estimate of the floor that the K seeds' arithmetic sets: the batched matrix products
of one update (recorded with their shapes and strides), each timed against the same product
for one seed; one single-seed update + the difference is about what a K-seed update would
cost if everything but its products were as cheap as one seed's.

Timing: `--repeats` rounds, alternating the sides; each round times `--n` updates of each;
medians of the mean time per update, as wall time and as this process's CPU time (on a
machine shared with other work the CPU time is the steadier one). "per seed-update" is a
K-seed update's time / K.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np
import torch

from revo_lite import experiments
from revo_lite.ddpg import DDPG, make_agent
from revo_lite.ddpg.training import flush_denormals

PRESET, OBS_DIM, TRANSITIONS, EPISODE = "gamma95_avg_n3_roll", 53, 20_000, 200


def filled_agent(seeds: tuple[int, ...]) -> DDPG:
    """An agent of `seeds` with the preset's learner, each seed's buffer holding the same
    random transitions."""
    cfg = dataclasses.replace(experiments.ExperimentConfig.preset_named(PRESET).ddpg,
                              torch_threads=1)  # fmt: skip
    high = np.ones(1, np.float32)
    agent = make_agent(cfg, seed=seeds, obs_dim=OBS_DIM, action_low=-high, action_high=high)
    rng = np.random.default_rng(12345)
    for t in range(TRANSITIONS):
        transition = (rng.uniform(-1, 1, OBS_DIM), rng.uniform(-1, 1, 1), rng.normal(),
                      rng.uniform(-1, 1, OBS_DIM), False, (t + 1) % EPISODE == 0)  # fmt: skip
        for member in agent.members:
            member.buffer.add(*transition)
    return agent


def bitwise_as_alone(k: int, updates: int = 30) -> bool:
    """Seed j of a K-seed agent after `updates` updates == seed j updated alone."""
    together = filled_agent(tuple(range(k)))
    alone = [filled_agent((seed,)) for seed in range(k)]
    with flush_denormals():
        for _ in range(updates):
            together.update()
            for agent in alone:
                agent.update()
    return all(same(together.member_state_dict(j), agent.state_dict())
               for j, agent in enumerate(alone))  # fmt: skip


def same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[key], b[key]) for key in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, torch.Tensor):
        nan = a.isnan() & b.isnan() if a.is_floating_point() else torch.zeros_like(a, dtype=bool)
        return a.shape == b.shape and bool(((a == b) | nan).all())
    return a == b or (a != a and b != b)


def ms_per_update(agent: DDPG, n: int) -> tuple[float, float]:
    """(wall, CPU) milliseconds per update over `n` updates."""
    with flush_denormals():
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(n):
            agent.update()
        return ((time.perf_counter() - wall) / n * 1e3, (time.process_time() - cpu) / n * 1e3)


def products_of_one_update(agent: DDPG) -> list[tuple[str, tuple]]:
    """The batched matrix products (``torch.baddbmm``, ``torch.bmm``) one update of a K-seed
    agent runs, recorded by wrapping them for one update: (name, (shape, stride) of each
    tensor argument), the strides too, as transposed views multiply at another speed."""
    calls, originals = [], {name: getattr(torch, name) for name in ("baddbmm", "bmm")}

    def recording(name, fn):
        def wrapped(*args, **kwargs):
            layouts = tuple((tuple(a.shape), a.stride()) for a in args if torch.is_tensor(a))
            calls.append((name, layouts))
            return fn(*args, **kwargs)

        return wrapped

    try:
        for name, fn in originals.items():
            setattr(torch, name, recording(name, fn))
        agent.update()
    finally:
        for name, fn in originals.items():
            setattr(torch, name, fn)
    return calls


def us_per_product(name: str, layouts: tuple, one_seed: bool, n: int = 2000) -> float:
    """CPU microseconds of one product with these argument layouts; with `one_seed`, of the
    same product for one seed (each argument's row 0, ``torch.mm`` / ``torch.addmm``: the
    products ``F.linear`` and its backward run for a single-seed agent, at their shapes; an
    estimate, since ``F.linear`` may order a 1-wide output's operands otherwise)."""
    args = []
    for shape, stride in layouts:
        storage = 1 + sum((size - 1) * step for size, step in zip(shape, stride, strict=True))
        args.append(torch.as_strided(torch.randn(storage), shape, stride))
    fn = getattr(torch, name)
    if one_seed:
        args, fn = [a[0] for a in args], {"bmm": torch.mm, "baddbmm": torch.addmm}[name]
    for _ in range(200):
        fn(*args)
    t0 = time.process_time()
    for _ in range(n):
        fn(*args)
    return (time.process_time() - t0) / n * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 5, 15])
    parser.add_argument("--n", type=int, default=200, help="updates per timing")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)

    print(f"{PRESET}'s learner, obs {OBS_DIM}, batch 64, 64/64 networks, 1 torch thread; "
          f"load average at start {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")  # fmt: skip
    for k in args.ks:
        if k > 1:
            print(f"K = {k:2d}: every seed after 30 updates bitwise the seed alone: "
                  f"{bitwise_as_alone(k)}")  # fmt: skip
    single = filled_agent((0,))
    stacked = {k: filled_agent(tuple(range(k))) for k in args.ks}
    for agent in (single, *stacked.values()):  # warm-up: allocator, Adam state
        ms_per_update(agent, 20)
    times: dict = {"single": [], **{k: [] for k in args.ks}}
    for _ in range(args.repeats):
        times["single"].append(ms_per_update(single, args.n))
        for k in args.ks:
            times[k].append(ms_per_update(stacked[k], args.n))
    wall, cpu = (statistics.median(t[i] for t in times["single"]) for i in (0, 1))
    print(f"\none single-seed DDPG.update(): {wall:.2f} ms wall, {cpu:.2f} ms CPU "
          f"(median of {args.repeats} x {args.n}); load average at end "
          f"{os.getloadavg()[0]:.1f}")  # fmt: skip
    print(
        "| K | one update of K seeds [ms wall / CPU] | per seed-update [ms CPU] | one update "
        "of K seeds vs one single-seed update (CPU) | per seed-update, single-seed vs K "
        "seeds (CPU) |"
    )
    print("|---|---|---|---|---|")
    for k in args.ks:
        k_wall, k_cpu = (statistics.median(t[i] for t in times[k]) for i in (0, 1))
        print(
            f"| {k} | {k_wall:.2f} / {k_cpu:.2f} | {k_cpu / k:.2f} | {k_cpu / cpu:.2f}x | "
            f"{cpu / (k_cpu / k):.1f}x |"
        )

    # The floor: a K-seed update does K seeds' arithmetic. Each of its batched products is
    # timed at its own shapes against the same product for one seed; with everything else
    # as cheap as one seed's, one update costs about single + the sum of the differences.
    print(
        "\n| K | products per update | their CPU [us]: K seeds / one seed | floor: single + "
        "the difference [ms] | floor vs single |"
    )
    print("|---|---|---|---|---|")
    for k in args.ks:
        if k == 1:
            continue
        calls = products_of_one_update(stacked[k])
        t_k = sum(us_per_product(name, layouts, one_seed=False) for name, layouts in calls)
        t_1 = sum(us_per_product(name, layouts, one_seed=True) for name, layouts in calls)
        floor = cpu + (t_k - t_1) / 1e3
        print(f"| {k} | {len(calls)} | {t_k:.0f} / {t_1:.0f} | {floor:.2f} | "
              f"{floor / cpu:.2f}x |")  # fmt: skip


if __name__ == "__main__":
    main()
