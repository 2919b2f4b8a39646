"""The colours and line styles of every figure, in one place.

Colours: Okabe & Ito's palette ("Color Universal Design", 2008), whose eight colours stay
apart for the common forms of colour blindness (red-green as well as blue-yellow). Each
colour of the cycle comes with its own line style, so that two lines can be told apart in
grey print too, and a plot never pairs red with green by colour alone.

* `COLOURS`: the palette by name; `GREY` for what lies behind the data (paths, limits).
* `CYCLE`: (colour, line style) pairs, the order in which lines are drawn.
* `METHOD_STYLE`: the four controllers' colour, line style and label, the same in every
  figure (VOD red, as in the paper).
* `RC`: matplotlib settings (the cycle, larger text); `use()` sets them for a session
  (the lessons call it once); `styled` draws a figure function inside them.
"""

from __future__ import annotations

from cycler import cycler

COLOURS = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky blue": "#56B4E9",
    "bluish green": "#009E73",
    "yellow": "#F0E442",  # too light for lines on white; not in the cycle
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
}
GREY = "0.6"

CYCLE = (
    (COLOURS["blue"], "-"),
    (COLOURS["vermillion"], "--"),
    (COLOURS["bluish green"], "-."),
    (COLOURS["orange"], ":"),
    (COLOURS["reddish purple"], (0, (6, 2, 1, 2, 1, 2))),
    (COLOURS["sky blue"], (0, (1, 1))),
    (COLOURS["black"], (0, (8, 2))),
)

METHOD_STYLE = {
    "vod": {"color": COLOURS["vermillion"], "ls": "-", "label": "VOD"},
    "revo": {"color": COLOURS["blue"], "ls": "--", "label": "REVO"},
    "revo+a": {"color": COLOURS["black"], "ls": "-.", "label": "REVO+A"},
    "revo+f": {"color": COLOURS["bluish green"], "ls": ":", "label": "REVO+F"},
}


# matplotlib rcParams of the course's figures: the cycle above and larger text (matplotlib's
# default is 10 pt everywhere, legends included).
RC = {
    "axes.prop_cycle": cycler(color=[c for c, _ in CYCLE], linestyle=[ls for _, ls in CYCLE]),
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "xtick.labelsize": 10,
    "ytick.labelsize": 10,
    "legend.fontsize": 10,
}


def use() -> None:
    """Set `RC` for every figure that follows (the lessons' first cell calls this)."""
    import matplotlib as mpl

    mpl.rcParams.update(RC)


def styled(figure_function):
    """Draw the figure inside `RC`, whatever the caller's matplotlib settings are."""
    import functools

    import matplotlib.pyplot as plt

    @functools.wraps(figure_function)
    def draw(*args, **kwargs):
        with plt.rc_context(RC):
            return figure_function(*args, **kwargs)

    return draw
