"""`revo-lite sweep` on local processes, sweep files, and the backend options (Ray absent).

The same sweep on Ray, and reproduce on Ray: tests/test_ray.py.
"""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from revo_lite import experiments
from revo_lite.cli import main
from revo_lite.experiments import SweepConfig, load_sweep

EXAMPLES = Path(__file__).parents[1] / "examples"


def write(path, data) -> str:
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return str(path)


def test_a_tiny_sweep_through_the_cli_writes_its_table_and_resumes(tiny_sweep, tmp_path, capsys):
    file, out = tiny_sweep  # conftest.TINY_SWEEP: gamma 0.95 and 0.99, seeds 0 and 1
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert [(r["setting"], r["method"], r["seeds"]) for r in rows] == [
        ("gamma=0.95", "revo+a", "2"),
        ("gamma=0.99", "revo+a", "2"),
    ]
    for r in rows:
        assert 0.0 <= float(r["best_failure_rate"]) <= 1.0 and r["best_seed"] in ("0", "1")
        assert float(r["seed_best_min"]) <= float(r["seed_best_median"])
        assert float(r["seed_best_median"]) <= float(r["seed_best_max"])
    # Each setting is a run directory of its own, with its config changed as the file says.
    for gamma in (0.95, 0.99):
        setting = out / "settings" / f"gamma={gamma}"
        cfg = experiments.load_config(setting)
        assert (cfg.ddpg.gamma, cfg.updates, cfg.seeds) == (gamma, 200, (0, 1))
        metrics = experiments.read_metrics(setting / "runs" / "revo+a_seed1" / "metrics.csv")
        assert [r["updates"] for r in metrics] == [0, 100, 200]
    summary = (out / "summary.md").read_text()
    assert summary.count("| revo+a | 2 |") == 2
    assert (out / "figures" / "sweep.png").stat().st_size > 5000
    # A finished sweep is skipped when run again; the table is written again, the same.
    table = (out / "sweep.csv").read_text()
    trained = out / "settings" / "gamma=0.99" / "runs" / "revo+a_seed0" / "latest.pt"
    stamp = trained.stat().st_mtime_ns
    assert main(["sweep", str(file), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    assert "table written" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == table and trained.stat().st_mtime_ns == stamp
    setting = shutil.copytree(out / "settings" / "gamma=0.95", tmp_path / "setting")
    assert main(["report", str(setting)]) == 0  # (on a copy: test_ray compares the sweep)
    assert (setting / "figures" / "fig5_velocity.png").exists()
    # Another sweep file is another sweep: refused in the same folder.
    spec = {**json.loads(file.read_text()), "grid": {"ddpg.gamma": [0.9]}}
    assert main(["sweep", write(file.with_name("other.json"), spec), "--out", str(out)]) == 2
    assert "different configuration" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["sweep_gamma.json", "sweep_remedies.json"])
def test_the_example_sweep_files_load(name):
    spec = load_sweep(EXAMPLES / name)
    assert len(spec.experiments()) == {"sweep_gamma.json": 2, "sweep_remedies.json": 4}[name]


def test_settings_are_the_named_points_crossed_with_the_grid():
    spec = SweepConfig(
        base={"updates": 2000, "eval_every": 500},
        settings=(
            {"name": "plain"},
            {"name": "td3", "ddpg.twin_critics": True, "ddpg.policy_delay": 2},
        ),
        grid={"ddpg.gamma": [0.95, 0.99], "ddpg.hidden_sizes": [[32, 32]]},
    )
    found = dict(spec.experiments())
    assert list(found) == [
        "plain,gamma=0.95,hidden_sizes=32x32",
        "plain,gamma=0.99,hidden_sizes=32x32",
        "td3,gamma=0.95,hidden_sizes=32x32",
        "td3,gamma=0.99,hidden_sizes=32x32",
    ]
    td3 = found["td3,gamma=0.99,hidden_sizes=32x32"]
    assert (td3.ddpg.twin_critics, td3.ddpg.policy_delay, td3.ddpg.gamma) == (True, 2, 0.99)
    assert td3.ddpg.hidden_sizes == (32, 32) and td3.updates == 2000
    plain = found["plain,gamma=0.95,hidden_sizes=32x32"]
    assert not plain.ddpg.twin_critics and plain.ddpg.actor_lr == 1e-4  # the smoke preset's
    assert SweepConfig.from_dict(spec.to_dict()) == spec
    assert [name for name, _ in SweepConfig().experiments()] == ["base"]


@pytest.mark.parametrize(
    "data, message",
    [
        ({"grids": {}}, "unknown sweep keys \\['grids'\\]"),
        ({"grid": {"ddpg.gama": [0.9]}}, "unknown setting 'ddpg.gama'; the fields of ddpg"),
        ({"base": {"ddpg": 1}}, "ddpg is a group of settings: name one, e.g. ddpg.hidden_sizes"),
        ({"base": {"updates.x": 1}}, "updates is a single value"),
        ({"grid": {"ddpg.gamma": [2.0]}}, "gamma"),
        ({"grid": {"ddpg.gamma": []}}, "non-empty list"),
        ({"base": {"seeds": [3]}}, "'seeds' is a key of the sweep itself"),
        ({"settings": [{"ddpg.gamma": 0.9}]}, 'must be an object with a "name"'),
        ({"settings": [{"name": "a"}, {"name": "a"}]}, "the same name"),
        ({"preset": "huge"}, "unknown preset 'huge'"),
        ({"methods": ["ppo"]}, "unknown method 'ppo'"),
        ([1, 2], "holds one object"),
        ("{not json", "not valid JSON"),
    ],
)
def test_a_bad_sweep_file_is_refused_with_one_line_naming_it(data, message, tmp_path, capsys):
    file = write(tmp_path / "bad.json", data)
    with pytest.raises(ValueError, match=message):
        load_sweep(file)
    assert main(["sweep", file, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "bad.json" in err, err
    assert not (tmp_path / "out").exists()


def test_yaml_sweep_files_need_pyyaml_and_say_so(tmp_path, monkeypatch):
    file = write(tmp_path / "s.yaml", "preset: smoke\ngrid:\n  ddpg.gamma: [0.95, 0.99]\n")
    pytest.importorskip("yaml")
    assert len(load_sweep(file).experiments()) == 2
    monkeypatch.setitem(sys.modules, "yaml", None)  # as if PyYAML were not installed
    with pytest.raises(experiments.MissingExtraError, match="pip install pyyaml"):
        load_sweep(file)


def test_without_ray_the_ray_backend_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    out = tmp_path / "run"
    assert main(["reproduce", "--backend", "ray", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert 'pip install "revo-lite[ray]"' in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()  # refused before anything was written


@pytest.mark.parametrize(
    "options, message",
    [
        (["--address", "auto"], "--address is the address of a Ray cluster"),
        (["--backend", "ray", "--address", "auto", "--jobs", "2"], "leave out one of them"),
    ],
)
def test_backend_options_that_do_not_go_together(options, message, tmp_path, capsys):
    if "ray" in options:
        pytest.importorskip("ray")
    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out), "--quiet", *options]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_ray_is_not_imported_unless_asked_for():
    code = (
        "import sys, revo_lite, revo_lite.cli, revo_lite.experiments\n"
        "from revo_lite.experiments import make_backend\n"
        "with make_backend('local', 1).session(): pass\n"
        "assert 'ray' not in sys.modules, 'ray was imported'\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
