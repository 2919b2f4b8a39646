"""The experiments' figures (the paper's Fig. 4-8, sweeps; matplotlib, Agg-safe). One
function per figure; each returns the Figure. The vehicle's and VOD's figures (a drive,
Fig. 2) are in `revo_lite.figures.vod_plots`.

Every figure is drawn with the course's colours, line styles and text sizes
(`revo_lite.core.palette`: Okabe-Ito colours, a line style per colour), whatever the
caller's matplotlib settings are.
"""

from __future__ import annotations

# No backend is forced here: without a display matplotlib falls back to Agg by itself,
# and in a notebook the inline backend keeps working.
import warnings

import matplotlib.pyplot as plt
import numpy as np

from revo_lite.core.palette import METHOD_STYLE, styled

__all__ = ["METHOD_STYLE"]  # re-exported: the methods' styles live in revo_lite.core.palette


def save(fig, path) -> None:
    """Write a figure atomically (temp file + rename, see revo_lite.core.files) and close it."""
    from pathlib import Path as FsPath

    from revo_lite.core.files import atomic_write

    target = FsPath(path)
    try:
        atomic_write(target, lambda f: fig.savefig(f, format=target.suffix[1:], dpi=110))
    finally:
        plt.close(fig)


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
