"""The vehicle's and VOD's figures (matplotlib, Agg-safe): one drive (path, speed, roll,
wheel loads) and the paper's Fig. 2 (the limit curve, the optimal profile, its points B-E).
Each function returns the Figure; `revo_lite.figures.plots.save` writes it.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from revo_lite.core.palette import COLOURS, GREY, METHOD_STYLE, styled
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import Path

WHEELS = ("front left", "front right", "rear left", "rear right")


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
