"""System identification of a speed-dependent lateral limit a_safe(v) for VOD.

VOD's model is quasi-static: at a lateral acceleration a_y = v^2 |kappa| the body rolls
phi = G_phi a_y, and the 4 deg limit is reached at a_y = 6.5 m/s^2. The simulated closed
loop rolls further: the suspension overshoots on every change of a_y (damping ratio
0.4), and pure pursuit turns tighter than the path on curve entries. Both grow with the
rate at which a_y changes, v^3 dkappa/ds, so with speed. The paper-VOD's flat 30 % margin
is one number for all of it; this script measures it, speed by speed.

**Experiment.** For each speed v of a grid and each nominal lateral acceleration a of a
grid, one vehicle drives at constant speed v (a proportional speed hold on tau) along a
path built with the random generator's own clothoids (`rate_limited` at
``PathConfig.curvature_rate_per_m2``, the sharpest transition the generator makes):

    straight 30 m -> entry to kappa = -a / v^2 -> hold 60 m -> reversal to +kappa -> hold 60 m

(kappa capped at the generator's 1 / min_radius). Everything through the package's API:
the path as a `revo_lite.sim.Path`, the closed loop `revo_lite.sim.DrivingSim` (pure
pursuit, the analytic roll engine, failure checks), stepped every internal step
(control_dt = internal_dt = 0.02 s) so that the roll's peak is seen. Per run: the peak
|roll| on the entry (up to the reversal) and on the reversal, and any failure.

**Identification.** a_entry(v), a_reversal(v): the largest a of the grid such that every
a' <= a drives without failure and with peak roll <= ROLL_SHARE * alpha_max on the entry
(and, for a_reversal, on the reversal as well). The table is a_safe(v) = a_reversal(v),
made non-increasing in v (a running minimum from the slow end: conservative, and what
`VODConfig.lateral_limit_mps2` asks for); speeds at which even the generator's sharpest
curve stays under the limit (v^2 kappa_max) are left out, the limit does not bind there.

**The safety margin** is ROLL_SHARE = 0.85: 15 % of the roll limit kept free for what a
constant-speed drive does not excite (braking into the curve, curves that end before the
roll settles, sequences of curves). It was chosen on tuning paths, never on the paths the
study reports: the identified VOD on 300 paths of seed 40,000 failed on 0.3 % at 0.85
(1.104x the paper VOD), 4.3 % at 0.87, 11.7 % at 0.89, and with the entry limit alone
(no reversal) at 0.9 on 49 %; on 300 paths of seed 41,000, 0.3 % at 0.85 (1.101x) and
0 % at 0.84 (1.097x). The failure rate rises steeply above 0.85: the margin is not generous.

    python -m benchmarks.studies.identify_lateral_limit [--out DIR]   # ~2 min on 1 core

Prints the table (paste it into revo_lite/vod/identified.py, IDENTIFIED_LATERAL_LIMIT) and writes
DIR/identify_lateral_limit.png (default: benchmarks/studies/).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path as FsPath

import numpy as np

from revo_lite.env import EnvConfig
from revo_lite.sim import DrivingSim, Path
from revo_lite.sim.random_paths import path_from_curvature, rate_limited

SPEEDS = tuple(float(v) for v in range(6, 31, 2))  # m/s
ACCELS = tuple(np.round(np.arange(2.0, 7.61, 0.1), 2))  # nominal v^2 kappa [m/s^2]
ROLL_SHARE = 0.85  # peak roll allowed: 85 % of alpha_max (the safety margin, see above)
LEAD_M, HOLD_M = 30.0, 60.0
FINE_DS = 0.05  # the generator's integration step [m]
SPEED_GAIN = 2.0  # tau per m/s of speed error (time constant 1 / (2 a_max) = 0.08 s)
DT = 0.02


def manoeuvre_path(kappa: float, rate: float, spacing: float = 1.0) -> tuple[Path, float]:
    """The entry-then-reversal path for curvature `kappa` (points `spacing` apart, on the
    curve integrated as `random_path` does); also the arc length where the reversal starts."""
    entry = abs(kappa) / rate
    reversal = 2.0 * abs(kappa) / rate
    length = LEAD_M + entry + HOLD_M + reversal + HOLD_M
    n = int(math.ceil(length / FINE_DS)) + 1
    s = np.arange(n) * FINE_DS
    targets = np.where(s < LEAD_M, 0.0, -kappa)
    targets = np.where(s >= LEAD_M + entry + HOLD_M, kappa, targets)
    k = rate_limited(targets, rate * FINE_DS)
    m = int(round(spacing / FINE_DS))
    return Path(path_from_curvature(k, FINE_DS)[::m]), LEAD_M + entry + HOLD_M


def drive(v: float, accels: tuple[float, ...], env: EnvConfig) -> dict[str, np.ndarray]:
    """Constant-speed drives at `v` for each nominal lateral acceleration: peak |roll| on
    the entry and on the reversal [rad], and the first failure ("" if none)."""
    kappa_max = 1.0 / env.path.min_radius_m
    rate = env.path.curvature_rate_per_m2
    kappas = [min(a / v**2, kappa_max) for a in accels]
    built = [manoeuvre_path(k, rate) for k in kappas]
    paths = [p for p, _ in built]
    s_rev = np.array([s for _, s in built])
    sim = DrivingSim(
        paths, env.params, env.roll_engine, DT, DT, env.pursuit, scalar=False
    )  # one internal step per control step: the roll seen at every 0.02 s
    sim.reset(speed=v)
    peak_entry = np.zeros(len(paths))
    peak_rev = np.zeros(len(paths))
    t_end = max(p.length_m for p in paths) / v * 1.2 + 5.0
    for _ in range(int(t_end / DT)):
        tau = np.clip(SPEED_GAIN * (v - sim.vehicle.vx), -1.0, 1.0)
        sim.step(tau)
        roll = np.abs(sim.vehicle.roll)
        open_ = ~sim.reached_end & (sim.failure == "")
        on_entry = open_ & (sim.progress < s_rev)
        peak_entry = np.where(on_entry, np.maximum(peak_entry, roll), peak_entry)
        peak_rev = np.where(open_ & ~on_entry, np.maximum(peak_rev, roll), peak_rev)
        if sim.reached_end.all() or not open_.any():
            break
    return {
        "kappa": np.array(kappas),
        "a_nominal": np.array([k * v**2 for k in kappas]),
        "peak_entry": peak_entry,
        "peak_reversal": peak_rev,
        "failure": sim.failure.copy(),
        "steady": np.array(kappas) * v**2 * env.params.roll_gradient_rad_per_mps2,
    }


def largest_safe(a: np.ndarray, ok: np.ndarray) -> float:
    """The largest a with every a' <= a of the grid ok (nan if the first is not)."""
    if not ok[0]:
        return float("nan")
    bad = np.flatnonzero(~ok)
    return float(a[-1] if len(bad) == 0 else a[bad[0] - 1])


def identify(env: EnvConfig, roll_share: float = ROLL_SHARE) -> dict:
    alpha = env.params.alpha_max_rad
    runs, rows = {}, []
    for v in SPEEDS:
        r = drive(v, ACCELS, env)
        runs[v] = r
        failed = r["failure"] != ""
        ok_entry = ~failed & (r["peak_entry"] <= roll_share * alpha)
        ok_rev = ok_entry & (r["peak_reversal"] <= roll_share * alpha)
        # The curve is as sharp as the generator allows: beyond a = v^2 kappa_max the grid
        # repeats kappa_max, so the limit found there is v^2 kappa_max (not binding).
        a = r["a_nominal"]
        rows.append(
            {
                "v": v,
                "a_entry": largest_safe(a, ok_entry),
                "a_reversal": largest_safe(a, ok_rev),
            }
        )
    # Speeds at which even the sharpest curve (v^2 kappa_max) drives safely say nothing
    # about the limit (it never binds there): left out, a_safe is constant below the first
    # knot that binds.
    kappa_max = 1.0 / env.path.min_radius_m
    binding = [r for r in rows if r["a_reversal"] < r["v"] ** 2 * kappa_max - 1e-9]
    a_safe = np.minimum.accumulate([r["a_reversal"] for r in binding])
    table = tuple((r["v"], float(a)) for r, a in zip(binding, a_safe, strict=True))
    return {"runs": runs, "rows": rows, "table": table}


def plot(result: dict, env: EnvConfig, target: FsPath, roll_share: float = ROLL_SHARE) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    alpha_deg = env.params.alpha_max_deg
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    cmap = plt.get_cmap("viridis")
    for i, (v, r) in enumerate(result["runs"].items()):
        if i % 2:
            continue
        color = cmap(i / (len(result["runs"]) - 1))
        a = r["a_nominal"]
        keep = np.r_[True, np.diff(a) > 1e-9]  # kappa capped: the same run repeated
        ok = r["failure"] == ""  # failed runs (roll > 4 deg somewhere) are not drawn
        entry = np.where(ok, np.degrees(r["peak_entry"]), np.nan)
        reversal = np.where(ok, np.degrees(r["peak_reversal"]), np.nan)
        ax1.plot(a[keep], entry[keep], color=color, label=f"{v:.0f} m/s")
        ax1.plot(a[keep], reversal[keep], color=color, ls=":", lw=1)
    a = np.array(ACCELS)
    steady = np.degrees(a * env.params.roll_gradient_rad_per_mps2)
    ax1.plot(a, steady, color="k", lw=1, ls="--", label="steady roll (VOD's model)")
    ax1.axhline(alpha_deg, color="C3", lw=1.5, label="roll limit 4 deg")
    ax1.axhline(
        roll_share * alpha_deg, color="C3", lw=1, ls="--", label=f"{roll_share:.0%} (margin)"
    )
    ax1.set(
        xlabel="nominal lateral acceleration v^2 kappa [m/s^2]",
        ylabel="peak |roll| [deg]",
        title="constant-speed drives without failure: entry (solid), reversal (dotted)",
        ylim=(0, 6),
    )
    ax1.legend(fontsize=7, ncol=2, loc="upper left")
    v = np.array(SPEEDS)
    rows = result["rows"]
    share = f"{roll_share:.0%} roll"
    ax2.plot(v, [r["a_entry"] for r in rows], "o:", label=f"entry limit ({share})")
    ax2.plot(v, [r["a_reversal"] for r in rows], "s:", label=f"entry + reversal limit ({share})")
    tv, ta = zip(*result["table"], strict=True)
    ax2.plot(tv, ta, "k-", lw=2, label="a_safe(v): the table (binding speeds, non-increasing)")
    flat = 0.7 * env.params.alpha_max_rad / env.params.roll_gradient_rad_per_mps2
    ax2.axhline(flat, color="C3", ls="--", label=f"paper VOD: 70 % of the roll limit ({flat:.2f})")
    kmax = 1.0 / env.path.min_radius_m
    ax2.plot(v, np.minimum(v**2 * kmax, 8), color="0.6", lw=1, label="v^2 kappa_max (sharpest)")
    ax2.set(
        xlabel="speed v [m/s]",
        ylabel="lateral acceleration [m/s^2]",
        title="identified lateral limit",
        ylim=(0, 8),
    )
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(target, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=FsPath, default=FsPath(__file__).parent)
    ap.add_argument("--roll-share", type=float, default=ROLL_SHARE, help="peak roll allowed")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args()
    env = EnvConfig()
    t0 = time.perf_counter()
    result = identify(env, args.roll_share)
    print("| v [m/s] | entry limit [m/s^2] | reversal limit | a_safe(v) | v^2 kappa_max |")
    print("|---|---|---|---|---|")
    table = dict(result["table"])
    kappa_max = 1.0 / env.path.min_radius_m
    for r in result["rows"]:
        a = f"{table[r['v']]:.2f}" if r["v"] in table else "(not binding)"
        print(
            f"| {r['v']:.0f} | {r['a_entry']:.2f} | {r['a_reversal']:.2f} | {a} "
            f"| {r['v'] ** 2 * kappa_max:.1f} |"
        )
    print("\nIDENTIFIED_LATERAL_LIMIT = (")
    for v, a in result["table"]:
        print(f"    ({v:.1f}, {a:.2f}),")
    print(")")
    if not args.no_plot:
        args.out.mkdir(parents=True, exist_ok=True)
        target = args.out / "identify_lateral_limit.png"
        plot(result, env, target, args.roll_share)
        print(f"\nplot: {target}")
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
