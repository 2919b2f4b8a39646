"""The command line and the quick demo."""

import subprocess
import sys

import pytest

from revo_lite.cli import main


def test_demo_writes_its_figures_and_compares_the_shipped_policy_with_vod(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--updates", "0"]) == 0
    out = capsys.readouterr().out
    assert "x VOD" in out and "50 fresh random paths" in out
    assert "REVO+A over the identified VOD" in out
    for name in ("vod_profile.png", "vod_drive.png", "fig4_shipped.png"):
        assert (tmp_path / name).stat().st_size > 10_000
        assert str(tmp_path / name) in out


def test_help_works_for_every_command():
    for args in (["--help"], ["demo", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 0


def test_entry_point_is_installed():
    res = subprocess.run([sys.executable, "-m", "revo_lite.cli", "--help"], capture_output=True)
    assert res.returncode == 0 and b"demo" in res.stdout
