"""Progress bars (revo_lite.core.progress): TQDM_DISABLE switches every bar off."""

from revo_lite.core.progress import progress_bar


def test_tqdm_disable_switches_off_a_bar_that_was_asked_for(monkeypatch):
    monkeypatch.setenv("TQDM_DISABLE", "1")
    assert progress_bar(range(3), disable=False).disable  # as `train(..., progress=True)`
    assert progress_bar(range(3)).disable


def test_without_tqdm_disable_a_bar_shows_as_asked(monkeypatch):
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    bar = progress_bar(range(3), disable=False)
    assert not bar.disable
    bar.close()
    assert progress_bar(range(3), disable=True).disable
