"""rgb_array frames of the environment, drawn with matplotlib's Agg backend.

Uses a `matplotlib.figure.Figure` with its own Agg canvas (no pyplot, no
display), so it works headless and never touches a notebook's figures. Colours and text
sizes are the course's (`revo_lite.core.palette`), at 100 dpi: 11 pt text is 15 px high.
"""

from __future__ import annotations

import matplotlib as mpl
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from revo_lite.core.palette import COLOURS, GREY, RC


class EnvRenderer:
    """Draws the path, the vehicle footprint, P_s, and speed and roll gauges."""

    def __init__(self, config, width_px: int = 640, height_px: int = 480, view_m: float = 40.0):
        self.config = config
        self.view_m = view_m
        dpi = 100
        with mpl.rc_context(RC):
            self.fig = Figure(
                figsize=(width_px / dpi, height_px / dpi), dpi=dpi, layout="constrained"
            )
            self.canvas = FigureCanvasAgg(self.fig)
            grid = self.fig.add_gridspec(1, 3, width_ratios=[6, 1, 1])
            self.ax = self.fig.add_subplot(grid[0])
            self.ax_speed = self.fig.add_subplot(grid[1])
            self.ax_roll = self.fig.add_subplot(grid[2])

    def footprint(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Corners of the vehicle's rectangle (length x width) around its CoM."""
        p = self.config.params
        a, b, w = p.length_m / 2, p.length_m / 2, p.width_m / 2
        local = np.array([[a, w], [a, -w], [-b, -w], [-b, w]])
        c, s = np.cos(yaw), np.sin(yaw)
        return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])

    def draw(self, sim, i: int = 0, time_s: float | None = None) -> np.ndarray:
        """The frame of vehicle `i` of `sim`, titled with `time_s` (default: the sim's time)."""
        with mpl.rc_context(RC):
            return self._draw(sim, i, time_s)

    def _draw(self, sim, i: int, time_s: float | None) -> np.ndarray:
        p = self.config.params
        v = sim.vehicle
        x, y, yaw = float(v.x[i]), float(v.y[i]), float(v.yaw[i])
        ax = self.ax
        ax.clear()
        ax.plot(*sim.paths[i].points.T, color=GREY, lw=6, alpha=0.5, label="path")
        cfg = self.config
        points = sim.lookahead(cfg.horizon_points, cfg.horizon_spacing_m, np.array([i]))[0]
        c, s = np.cos(yaw), np.sin(yaw)
        world = points @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        ax.plot(*world.T, "o", ms=3, color=COLOURS["blue"], label="look-ahead $P_s$")
        body = Polygon(self.footprint(x, y, yaw), closed=True, color=COLOURS["vermillion"],
                       label="vehicle")  # fmt: skip
        ax.add_patch(body)
        ax.set_xlim(x - self.view_m, x + self.view_m)
        ax.set_ylim(y - self.view_m * 0.75, y + self.view_m * 0.75)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        status = sim.failure[i] or "stable"
        t = sim.vehicle_time if time_s is None else time_s
        ax.set_title(f"t = {t:.1f} s   d_err = {sim.deviation[i]:+.2f} m   {status}")
        ax.legend(loc="upper right")

        speed = float(v.vx[i])
        self.ax_speed.clear()
        self.ax_speed.bar([0], [speed], color=COLOURS["blue"])
        self.ax_speed.set_ylim(0, p.v_max_mps)
        self.ax_speed.set_xticks([])
        self.ax_speed.set_title(f"v\n{speed:.1f}\nm/s")

        roll = float(np.degrees(v.roll[i]))
        self.ax_roll.clear()
        ok = abs(roll) <= p.alpha_max_deg
        # beyond the limit: vermillion and hatched, so that it shows without colour too
        self.ax_roll.bar([0], [roll], color=COLOURS["bluish green" if ok else "vermillion"],
                         hatch="" if ok else "xx")  # fmt: skip
        for sign in (-1, 1):
            self.ax_roll.axhline(sign * p.alpha_max_deg, color="k", ls="--", lw=1)
        self.ax_roll.set_ylim(-1.5 * p.alpha_max_deg, 1.5 * p.alpha_max_deg)
        self.ax_roll.set_xticks([])
        self.ax_roll.set_title(f"roll\n{roll:+.1f}\ndeg")

        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[..., :3])

    def close(self) -> None:
        self.fig.clear()
