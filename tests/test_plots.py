"""The experiment figures show what the numbers say: no silent gaps, no bars below 0 %."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from revo_lite.experiments import plots  # noqa: E402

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
