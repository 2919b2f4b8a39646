"""Figures (matplotlib, Agg-safe). One function per figure; each returns the Figure.

Every figure is drawn with the course's colours, line styles and text sizes
(`revo_lite.core.palette`: Okabe-Ito colours, a line style per colour), whatever the
caller's matplotlib settings are.
"""

from __future__ import annotations

# No backend is forced here: without a display matplotlib falls back to Agg by itself,
# and in a notebook the inline backend keeps working.
import functools
import warnings

import matplotlib.pyplot as plt
import numpy as np

from revo_lite.core.palette import COLOURS, GREY, METHOD_STYLE, RC
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import Path

WHEELS = ("front left", "front right", "rear left", "rear right")
__all__ = ["METHOD_STYLE"]  # re-exported: the methods' styles live in revo_lite.core.palette


def styled(figure_function):
    """Draw the figure inside the course's rcParams (`palette.RC`)."""

    @functools.wraps(figure_function)
    def draw(*args, **kwargs):
        with plt.rc_context(RC):
            return figure_function(*args, **kwargs)

    return draw


@styled
def drive_figure(path: Path, trace: dict[str, np.ndarray], params: VehicleParams, title: str = ""):
    """Path and driven trajectory, speed, roll angle and wheel loads over time.

    `trace` holds arrays over time: t [s], x, y [m], speed [m/s], roll [rad],
    loads (T, 4) [N]; optionally tau [-].
    """
    fig = plt.figure(figsize=(11, 7.5), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.1, 1])
    ax_path = fig.add_subplot(grid[:, 0])
    # An explicit colour does not stop the cycle's line style, hence ls= on every such line.
    ax_path.plot(*path.points.T, color=GREY, ls="-", lw=5, alpha=0.5, label="path")
    ax_path.plot(trace["x"], trace["y"], color=COLOURS["vermillion"], ls="-", lw=1.5,
                 label="driven (CoM)")  # fmt: skip
    ax_path.plot(trace["x"][0], trace["y"][0], "ko", label="start")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("x [m]")
    ax_path.set_ylabel("y [m]")
    ax_path.legend(loc="best")
    ax_path.set_title(title or "random path")

    t = trace["t"]
    ax_v = fig.add_subplot(grid[0, 1])
    ax_v.plot(t, trace["speed"], color=COLOURS["blue"], ls="-", label="speed")
    ax_v.set_ylabel("speed [m/s]", color=COLOURS["blue"])
    ax_v.set_ylim(0, params.v_max_mps * 1.05)
    if "tau" in trace:
        ax_tau = ax_v.twinx()
        ax_tau.step(t, trace["tau"], where="post", color=COLOURS["orange"], ls="--", lw=1)
        ax_tau.set_ylim(-1.1, 1.1)
        ax_tau.set_ylabel("throttle/brake tau [-]", color=COLOURS["orange"])
        ax_tau.plot([], [], color=COLOURS["blue"], ls="-", label="speed (left)")
        ax_tau.plot([], [], color=COLOURS["orange"], ls="--", lw=1, label="tau (right)")
        ax_tau.legend(loc="lower right", fontsize=9)

    ax_r = fig.add_subplot(grid[1, 1], sharex=ax_v)
    ax_r.plot(t, np.degrees(trace["roll"]), color=COLOURS["bluish green"], ls="-",
              label="roll angle")  # fmt: skip
    for sign in (-1, 1):
        ax_r.axhline(sign * params.alpha_max_deg, color="k", ls="--", lw=1,
                     label="the 4 deg limit" if sign > 0 else None)  # fmt: skip
    ax_r.set_ylabel("roll angle [deg]")
    ax_r.legend(loc="lower right", fontsize=9)

    ax_l = fig.add_subplot(grid[2, 1], sharex=ax_v)
    loads = np.asarray(trace["loads"]) / 1000.0
    for i, name in enumerate(WHEELS):
        ax_l.plot(t, loads[:, i], lw=1.2, label=name)
    ax_l.axhline(0, color="k", lw=0.8)
    ax_l.set_ylabel("wheel load [kN]")
    ax_l.set_xlabel("time [s]")
    ax_l.legend(ncol=2, fontsize=9)
    return fig


def save(fig, path) -> None:
    """Write a figure atomically (temp file + rename, see revo_lite.core.files) and close it."""
    from pathlib import Path as FsPath

    from revo_lite.core.files import atomic_write

    target = FsPath(path)
    try:
        atomic_write(target, lambda f: fig.savefig(f, format=target.suffix[1:], dpi=110))
    finally:
        plt.close(fig)


# The binding constraint's shading in Fig. 2: a colour and a hatch each, so that the
# shades differ in grey print too.
BINDING_STYLE = {
    "sliding": {"color": COLOURS["sky blue"], "hatch": ".."},
    "rollover": {"color": COLOURS["reddish purple"], "hatch": "xx"},
    "contact": {"color": COLOURS["orange"], "hatch": "\\\\"},
    "roll_limit": {"color": COLOURS["bluish green"], "hatch": "//"},
    "v_max": {"color": GREY, "hatch": ""},
}


def fig2_points(v_limit: np.ndarray, v_profile: np.ndarray, tol: float = 1e-6) -> dict[str, int]:
    """Indices of the paper's points B-E on an optimal profile (sec. IV, Fig. 2).

    The paper: the optimal velocity "starts at zero (the initial boundary condition),
    accelerates at a constant acceleration until point B, where it decelerates to avoid
    crossing the velocity limit towards point c. At point D, the optimal velocity
    decelerates to a stop at the end point E"; C and D are also its "sharp curves". Here:

    * B: the first point where the profile stops rising and starts to fall;
    * C: the first point after B where the profile meets the limit curve (it braked for it);
    * D: the point where the final deceleration to the end begins;
    * E: the last point.

    A point that does not exist on this profile (no braking before the end, D = B) is left
    out.
    """
    v, dv = np.asarray(v_profile), np.diff(v_profile)
    points = {}
    falling = np.flatnonzero(dv < -tol)
    rising = np.flatnonzero(dv > tol)
    if falling.size and rising.size and rising[0] < falling[-1]:
        b = int(falling[falling > rising[0]][0])  # dv[b] < 0 follows a rise: v[b] is the top
        points["B"] = b
        touch = np.flatnonzero(np.abs(v - v_limit) <= tol)
        after = touch[touch > b]
        if after.size:
            points["C"] = int(after[0])
    d = len(v) - 1
    while d > 0 and dv[d - 1] < -tol:
        d -= 1
    if d < len(v) - 1 and d != points.get("B") and d > points.get("C", -1):
        points["D"] = d
    points["E"] = len(v) - 1
    return points


@styled
def velocity_profile_figure(
    path: Path,
    v_limit: np.ndarray,
    v_profile: np.ndarray,
    binding: np.ndarray,
    title: str = "",
):
    """The paper's Fig. 2: (a) a curved path, (b) the velocity limit curve (black)
    and the optimal velocity profile (red), with the binding constraint shaded and the
    paper's points B-E (`fig2_points`) marked on both."""
    fig, (ax_p, ax_v) = plt.subplots(
        2, 1, figsize=(8, 7.5), constrained_layout=True, gridspec_kw={"height_ratios": [1, 1.1]}
    )
    ax_p.plot(*path.points.T, color="k", ls="-", lw=1.5)
    ax_p.plot(*path.points[0], "o", color="k", ms=8, label="start")
    ax_p.plot(*path.points[-1], "s", color="k", mfc="white", ms=8, mew=1.5, label="end")
    ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.set_xlabel("x [m]")
    ax_p.set_ylabel("y [m]")
    ax_p.legend(loc="best")
    ax_p.set_title(title or "(a) path")

    s = path.s
    for name, style in BINDING_STYLE.items():
        mask = binding == name
        if mask.any():
            ax_v.fill_between(
                s,
                0,
                1,
                where=mask,
                facecolor=style["color"],
                edgecolor=style["color"],
                hatch=style["hatch"],
                alpha=0.25,
                lw=0,
                transform=ax_v.get_xaxis_transform(),
                label=f"binds: {name}",
            )
    ax_v.plot(s, v_limit, color="k", ls="-", lw=1.5, label="velocity limit curve")
    ax_v.plot(s, v_profile, color=METHOD_STYLE["vod"]["color"], ls="-", lw=2.5,
              label="optimal velocity profile")  # fmt: skip
    top = min(np.max(v_limit), 40) * 1.1
    for letter, i in fig2_points(v_limit, v_profile).items():
        ax_v.plot(s[i], v_profile[i], "o", color="k", ms=5)
        ax_v.annotate(letter, (s[i], v_profile[i]), xytext=(-9 if letter == "E" else 0, 7),
                      textcoords="offset points", ha="center", fontsize=12,
                      fontweight="bold")  # fmt: skip
        ax_p.plot(*path.points[i], "o", color="k", ms=5)
        ax_p.annotate(letter, path.points[i], xytext=(6, 6), textcoords="offset points",
                      fontsize=12, fontweight="bold")  # fmt: skip
    ax_v.set_ylim(0, top)
    ax_v.set_xlabel("arc length s [m]")
    ax_v.set_ylabel("speed [m/s]")
    ax_v.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=9, frameon=False)
    return fig


# --- the experiment figures (Fig. 4, 5, 6, 7, 8) ------------------------------------------


@styled
def learning_curve_figure(
    curves: dict,
    key: str,
    ylabel: str,
    vod_level: float | None,
    *,
    failures: dict | None = None,
    bounds: tuple[float, float] = (-np.inf, np.inf),
):
    """Fig. 5 / Fig. 6: `key` vs updates, mean over seeds with +-1 std bars.

    `curves[method]` = (updates (C,), values (S, C)) for S seeds and C checkpoints. A
    checkpoint where every seed failed every episode has no speed (NaN): it is marked with
    an x on the bottom axis instead of leaving a silent gap. With `failures` (the failure
    rates in the same layout) a speed point is drawn hollow where more than half of the
    episodes failed: it is the speed of the few that survived, not of the policy. The
    error bars are cut at `bounds` (e.g. a failure rate stays within 0-100 %).
    """
    fig, ax = plt.subplots(figsize=(8.5, 4.5), constrained_layout=True)
    marked = {"x": False, "hollow": False}
    for method, (updates, values) in curves.items():
        style = METHOD_STYLE[method]
        with warnings.catch_warnings():  # a checkpoint where every seed failed is NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            mean, std = np.nanmean(values, axis=0), np.nanstd(values, axis=0)
        lo, hi = np.maximum(mean - std, bounds[0]), np.minimum(mean + std, bounds[1])
        ax.errorbar(
            updates,
            mean,
            yerr=[mean - lo, hi - mean],
            color=style["color"],
            ls=style["ls"],
            label=style["label"],
            marker="o",
            ms=3,
            capsize=3,
            lw=1.5,
        )
        if failures is not None and method in failures:
            mostly_failed = (np.nanmean(failures[method][1], axis=0) > 0.5) & ~np.isnan(mean)
            if mostly_failed.any():
                ax.plot(
                    updates[mostly_failed],
                    mean[mostly_failed],
                    "o",
                    ms=7,
                    mfc="white",
                    mec=style["color"],
                )
                marked["hollow"] = True
        none_left = np.isnan(mean)
        if none_left.any():  # x data, y at the bottom of the axes: visible whatever the limits
            ax.plot(
                updates[none_left],
                np.full(none_left.sum(), 0.02),
                "x",
                ms=8,
                mew=2,
                color=style["color"],
                transform=ax.get_xaxis_transform(),
                clip_on=False,
            )
            marked["x"] = True
    if vod_level is not None:
        vod = METHOD_STYLE["vod"]
        ax.axhline(vod_level, color=vod["color"], ls=vod["ls"], lw=1.5, label="VOD")
    # legend entries for the markings, in grey: they apply to every method's colour
    if marked["hollow"]:
        ax.plot([], [], "o", ms=7, mfc="white", mec="0.3", label="> 50 % failed: survivors only")
    if marked["x"]:
        ax.plot([], [], "x", ms=8, mew=2, color="0.3", label="every episode failed")
    ax.set_xlabel("policy updates")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: never hides a curve
    return fig


@styled
def training_figures(speed: dict, failures: dict, vod_failure_rate: float | None):
    """Fig. 5 (velocity / VOD's) and Fig. 6 (failure rate in %) of one run, as a pair.

    `speed` and `failures` are `experiments.learning_curves(out, cfg, key)` for the keys
    "norm_speed" and "failure_rate"; `vod_failure_rate` is VOD's on the same paths (0-1).
    """
    fig5 = learning_curve_figure(
        speed, "norm_speed", "average velocity / VOD's", 1.0, failures=failures
    )
    pct = {m: (u, 100 * v) for m, (u, v) in failures.items()}
    vod_pct = None if vod_failure_rate is None else 100 * vod_failure_rate
    fig6 = learning_curve_figure(pct, "failure_rate", "failure rate [%]", vod_pct, bounds=(0, 100))
    return fig5, fig6


# The paper's numbers for Fig. 7, from its text ("when the velocity is scaled up by 5 %,
# the vehicle fails on 3 % of the episodes, and scaling up by 20 % results in a failure
# rate of nearly 50 %"); its other points are only in the figure.
PAPER_VOD_FACTOR_FAILURES = ((1.05, 0.03), (1.20, 0.50))


@styled
def vod_factor_figure(factors, failure_rates, n_paths: int):
    """Fig. 7: failure rate of VOD with its velocity scaled up, with the paper's numbers."""
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.plot(
        factors,
        100 * np.asarray(failure_rates),
        "o-",
        color=METHOD_STYLE["vod"]["color"],
        label=f"revo_lite ({n_paths} paths)",
    )
    paper_f, paper_rate = zip(*PAPER_VOD_FACTOR_FAILURES, strict=True)
    ax.plot(
        paper_f, 100 * np.asarray(paper_rate), "s", ms=8, mfc="white", mec="k", mew=1.5,
        label="the paper (its text: 3 % at 1.05, ~50 % at 1.20)",
    )  # fmt: skip
    ax.set_xlabel("VOD velocity factor")
    ax.set_ylabel("failure rate [%]")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=9)
    return fig


@styled
def example_profile_figure(
    data: dict,
    path_title: str = "(a) an evaluation path",
    profile_title: str = "(b) velocity profiles over the 20 s episode",
):
    """Fig. 4: (a) an example random path, (b) VOD's and REVO+A's velocity profiles."""
    fig, (ax_p, ax_v) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    pts = np.asarray(data["path"])
    ax_p.plot(*pts.T, color="k", ls="-", lw=1.5)
    ax_p.plot(*pts[0], "o", color="k", ms=8, label="start")
    ax_p.legend(loc="best")
    ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.set_xlabel("x [m]")
    ax_p.set_ylabel("y [m]")
    ax_p.set_title(path_title)
    s = np.asarray(data["s"])
    ax_v.plot(s, data["v_limit"], color="0.5", lw=1, ls=":", label="velocity limit (no margin)")
    ax_v.plot(s, data["v_limit_vod"], color="0.4", lw=1, ls=(0, (8, 3)),
              label="VOD's planning limit")  # fmt: skip
    end = 0.0
    for method in ("vod", "revo+a"):
        if method in data:
            tr = data[method]
            ax_v.plot(
                tr["s"],
                tr["speed"],
                color=METHOD_STYLE[method]["color"],
                ls=METHOD_STYLE[method]["ls"],
                lw=2,
                label=METHOD_STYLE[method]["label"],
            )
            end = max(end, np.nanmax(tr["s"]))
    ax_v.set_xlim(0, end * 1.02 + 1)
    ax_v.set_ylim(0, 32)
    ax_v.set_xlabel("distance along the path [m]")
    ax_v.set_ylabel("speed [m/s]")
    ax_v.set_title(profile_title)
    ax_v.legend(fontsize=9, loc="lower center", ncol=2)  # below the profiles, above 0
    return fig


def line_style(method: str, lw: float = 1.5) -> dict:
    """The keyword arguments of `plot` that draw `method`'s line (colour, style, width)."""
    style = METHOD_STYLE[method]
    return {"color": style["color"], "ls": style["ls"], "lw": lw}


@styled
def single_path_figure(data: dict, episodes):
    """Fig. 8: training snapshots on one path, REVO (top) and REVO+F (bottom) vs VOD."""
    methods = [m for m in ("revo", "revo+f") if m in data]
    fig, axes = plt.subplots(
        len(methods),
        len(episodes),
        figsize=(3.2 * len(episodes), 2.6 * len(methods)),
        sharex=True,
        sharey=True,
        constrained_layout=True,
        squeeze=False,
    )
    vod = data["vod"]
    for row, method in enumerate(methods):
        for col, ep in enumerate(episodes):
            ax = axes[row, col]
            ax.plot(vod["distance"], vod["speed"], **line_style("vod"))
            tr = data[method].get(str(ep))
            if tr:
                ax.plot(tr["distance"], tr["speed"], **line_style(method))
            ax.set_title(f"{METHOD_STYLE[method]['label']}, episode {ep}", fontsize=10)
            if row == len(methods) - 1:
                ax.set_xlabel("distance [m]")
            if col == 0:
                ax.set_ylabel("speed [m/s]")
    handles = [plt.Line2D([], [], **line_style(m), label=METHOD_STYLE[m]["label"])
               for m in ["vod", *methods]]  # fmt: skip
    fig.legend(handles=handles, loc="outside upper center", ncol=len(handles), frameon=False)
    return fig


@styled
def sweep_figure(rows: list[dict]):
    """A sweep (`experiments.sweep.sweep_rows`): per setting, each method's best checkpoint
    over all seeds (large marker) and each seed's own best (the bar: min to max), speed /
    VOD's on the left; the failure rate of that best checkpoint and of the seeds' last
    checkpoints (mean) on the right, with VOD's."""
    settings = list(dict.fromkeys(r["setting"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    fig, (ax_v, ax_f) = plt.subplots(
        1, 2, figsize=(max(8, 1.2 * len(settings) + 5), 4.5), constrained_layout=True
    )
    width = 0.8 / max(1, len(methods))
    for j, method in enumerate(methods):
        mine = {r["setting"]: r for r in rows if r["method"] == method}
        x = np.array(
            [i + (j - (len(methods) - 1) / 2) * width for i, s in enumerate(settings) if s in mine]
        )
        got = [mine[s] for s in settings if s in mine]
        style = METHOD_STYLE.get(method, {})
        best = np.array([r["best_norm_speed"] for r in got])
        low = best - np.array([r["seed_best_min"] for r in got])
        high = np.array([r["seed_best_max"] for r in got]) - best
        color = style.get("color")
        yerr = np.clip([low, high], 0, None)
        ax_v.errorbar(x, best, yerr=yerr, fmt="o", ms=8, capsize=3, color=color, label=method)
        best_fail = [100 * r["best_failure_rate"] for r in got]
        ax_f.plot(x, best_fail, "o", ms=8, color=color, label=f"{method} best")
        last_fail = [100 * r["last_failure_rate"] for r in got]
        ax_f.plot(x, last_fail, "x", ms=8, color=color, label=f"{method} last (mean)")
    vod = [100 * r["vod_failure_rate"] for r in rows if r["method"] == methods[0]] if rows else []
    ax_f.plot(range(len(vod)), vod, "_", ms=20, mew=2, color="k", label="VOD")
    ax_v.axhline(1.0, color="k", ls="--", lw=1, label="VOD")
    for ax in (ax_v, ax_f):
        ax.set_xticks(range(len(settings)), settings, rotation=20, ha="right", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax_v.set_ylabel("best checkpoint: average velocity / VOD's")
    ax_f.set_ylabel("failure rate [%]")
    ax_v.set_title("speed (bar: each seed's best, min to max)", fontsize=10)
    ax_f.set_title("failures (o: best checkpoint, x: last checkpoints)", fontsize=10)
    return fig
