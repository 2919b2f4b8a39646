"""Progress bars: tqdm's notebook widget where it can be drawn, its text bar elsewhere.

``tqdm.auto`` picks the notebook widget inside Jupyter, but without ipywidgets it warns
("TqdmWarning: IProgress not found") and falls back to the text bar anyway. This picks
the text bar itself when ipywidgets is missing, with at most one refresh per second, so a
notebook shows one bar that updates in place (Jupyter honours the carriage return) and
keeps a few kilobytes of output, not thousands of lines. ``TQDM_DISABLE=1`` switches every
bar off, as `make test` and `make book` do: tqdm reads it only for a bar created without
``disable=``, so it is applied here to the bars that pass ``disable=not progress`` too.
"""

from __future__ import annotations

import importlib.util
import os


def progress_bar(iterable=None, **kwargs):
    """``tqdm(iterable, **kwargs)``: the widget if ipywidgets is installed, else the text bar;
    no bar at all under ``TQDM_DISABLE=1``."""
    if os.environ.get("TQDM_DISABLE", "").strip().lower() not in {"", "0", "false", "no"}:
        kwargs["disable"] = True
    if importlib.util.find_spec("ipywidgets") is not None:
        from tqdm.auto import tqdm
    else:
        from tqdm.std import tqdm

        kwargs.setdefault("mininterval", 1.0)
    return tqdm(iterable, **kwargs)
