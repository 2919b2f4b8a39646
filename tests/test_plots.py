"""The experiment figures show what the numbers say: no silent gaps, no bars below 0 %."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from revo_lite.figures import plots, vod_plots  # noqa: E402

UPDATES = np.arange(0, 30_001, 5_000)
# three seeds of REVO: at 5k all fail every episode (no speed), at 10k one seed survives on
# 10 % of the paths (its speed is the survivors' only)
NAN = np.nan
SPEED = {
    "revo": (
        UPDATES,
        np.array(
            [
                [0.01, NAN, 0.8, 0.95, 1.0, 1.01, 1.02],
                [0.01, NAN, NAN, 0.9, 1.0, 1.0, 1.03],
                [0.01, NAN, NAN, 0.9, 1.0, 1.0, 1.03],
            ]
        ),
    )
}
FAILURES = {
    "revo": (
        UPDATES,
        np.array([
            [0, 1, 0.9, 0.3, 0.02, 0.0, 0.0],
            [0, 1, 1, 0.6, 0.05, 0.0, 0.01],
            [0, 1, 1, 0.4, 0.05, 0.09, 0.01],
        ]),
    )
}  # fmt: skip


def markers(ax, marker):
    return [line for line in ax.lines if line.get_marker() == marker and len(line.get_xdata())]


def test_a_checkpoint_where_every_episode_failed_is_marked_not_dropped():
    fig5, _ = plots.training_figures(SPEED, FAILURES, 0.02)
    (crosses,) = markers(fig5.axes[0], "x")
    assert crosses.get_xdata().tolist() == [5_000]


def test_speeds_of_mostly_failed_checkpoints_are_drawn_hollow():
    fig5, _ = plots.training_figures(SPEED, FAILURES, 0.02)
    hollow = [ln for ln in markers(fig5.axes[0], "o") if ln.get_markerfacecolor() == "white"]
    assert [ln.get_xdata().tolist() for ln in hollow] == [[10_000]]  # mean failures 95 %


def test_failure_error_bars_stay_within_0_and_100_percent():
    _, fig6 = plots.training_figures(SPEED, FAILURES, 0.02)
    bars = fig6.axes[0].containers[0]  # ErrorbarContainer: (line, caps, (bar lines,))
    lower = np.array([seg[0, 1] for seg in bars.lines[2][0].get_segments()])
    # at 25k the seeds fail on 0, 0 and 9 %: mean 3 %, std 4.2 %, so mean - std = -1.2 %
    mean, std = 100 * FAILURES["revo"][1].mean(axis=0), 100 * FAILURES["revo"][1].std(axis=0)
    assert (mean - std)[5] < 0
    np.testing.assert_allclose(lower, np.maximum(mean - std, 0.0))


def test_single_path_figure_has_a_legend_of_every_method():
    data = {
        "vod": {"distance": [0, 10], "speed": [0, 5]},
        "revo": {"5": {"distance": [0, 5], "speed": [0, 3]}},
        "revo+f": {"5": {"distance": [0, 8], "speed": [0, 4]}},
    }
    fig = plots.single_path_figure(data, (5, 155))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["VOD", "REVO", "REVO+F"]


def test_fig2_marks_the_papers_points_b_to_e_where_the_profile_does_what_the_paper_says():
    from revo_lite.sim.paths import Path
    from revo_lite.vod import optimal_velocity_profile

    # a limit curve of 200 points with two sharp curves (dips to 8 and 10 m/s)
    s = np.arange(200.0)
    v_limit = np.full_like(s, 30.0)
    v_limit[60:80], v_limit[150:165] = 8.0, 10.0
    profile = optimal_velocity_profile(v_limit, 1.0, 0.0)
    points = vod_plots.fig2_points(v_limit, profile)
    assert list(points) == ["B", "C", "D", "E"]
    b, c, d, e = points.values()
    assert 0 < b < 60 <= c < 80 < d < e == 199
    assert np.all(np.diff(profile[: b + 1]) >= 0) and profile[b + 1] < profile[b]  # B: a top
    assert profile[c] == v_limit[c]  # C: braked onto the limit curve
    assert np.all(np.diff(profile[d:]) < 0) and profile[d] >= profile[d - 1]  # D: final braking
    path = Path(np.c_[s, np.zeros_like(s)])
    fig = vod_plots.velocity_profile_figure(path, v_limit, profile, np.full(200, "v_max"))
    for ax in fig.axes:  # the letters on the path and on the profile
        assert sorted(t.get_text() for t in ax.texts) == ["B", "C", "D", "E"]


def test_a_profile_that_never_brakes_before_the_end_has_only_b_and_e():
    s = np.arange(50.0)
    profile = np.sqrt(2 * 6.5 * np.minimum(s, 49 - s))  # up, then straight down to a stop
    assert list(vod_plots.fig2_points(np.full(50, 30.0), profile)) == ["B", "E"]


def test_the_four_methods_differ_in_line_style_as_well_as_colour():
    styles = list(plots.METHOD_STYLE.values())
    assert len({s["ls"] for s in styles}) == len({s["color"] for s in styles}) == 4


def test_figures_use_the_palette_whatever_the_callers_settings():
    from revo_lite.core import palette

    with matplotlib.rc_context({"axes.prop_cycle": matplotlib.cycler(color=["red", "green"])}):
        line = {"distance": [0, 1], "speed": [0, 1]}
        fig = plots.single_path_figure({"vod": line, "revo": {"5": line}}, (5,))
        (ax,) = fig.axes
        assert [line.get_color() for line in ax.lines] == [
            palette.METHOD_STYLE["vod"]["color"],
            palette.METHOD_STYLE["revo"]["color"],
        ]
        assert ax.lines[0].get_linestyle() != ax.lines[1].get_linestyle()
