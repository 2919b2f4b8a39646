"""`revo-lite sweep`: settings x methods x seeds, on the same backends as `reproduce`.

A sweep asks: does a change of the DDPG or protocol
settings (a remedy, a discount, ...) make the learners faster than VOD without failing
more? It is step 1 of the protocol (training with checkpoints) for every setting, and one
table: per setting and method, the best checkpoint by the protocol's rule
(`selection_rule`), its speed relative to VOD and its failure rate.

The sweep file (JSON; YAML if PyYAML is installed) names a preset, the methods and seeds,
overrides for every setting (`base`), and the settings: a `grid` (every combination of
the listed values) and/or a list of named `settings` (each a few overrides, e.g. TD3's
three options at once), crossed with each other. A key names a field of
`ExperimentConfig`, with a dot into its parts: "updates", "ddpg.gamma",
"env.revo_a_authority". Example (examples/sweep_gamma.json)::

    {"preset": "quick", "methods": ["revo+a"], "seeds": [0, 1],
     "base": {"updates": 2000, "eval_every": 500},
     "grid": {"ddpg.gamma": [0.95, 0.99]}}

Layout of a sweep directory::

    config.json              the sweep (SweepConfig) + package version + git commit
    settings/<name>/         one run directory per setting, as `reproduce` writes its
                             training part (config.json, vod_eval.json, runs/...); `revo-lite
                             report` draws its learning curves
    sweep.csv, summary.md    the table;  figures/sweep.png  the same as a figure
    done                     written last

The training runs of a setting and method, its seeds trained together, are one
`jobs.TrainJob`, so a sweep runs on every backend, resumes like `reproduce` (finished runs
skipped, the others from their last checkpoint) and gives the same files wherever its jobs
ran. Why plain Ray tasks and not Ray Tune: book/ray.md.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import re
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.files import atomic_write_text
from revo_lite.experiments.backends import LocalBackend, run_jobs
from revo_lite.experiments.checkpoints import best_checkpoint
from revo_lite.experiments.config import ExperimentConfig, load_config
from revo_lite.experiments.errors import MissingExtraError
from revo_lite.experiments.jobs import pending_train_jobs
from revo_lite.experiments.metrics import read_metrics, read_vod_eval
from revo_lite.experiments.protocol import eval_paths, selection_bound, vod_baseline
from revo_lite.experiments.rundir import open_run_dir, run_dir
from revo_lite.figures import plots

SWEEP_KEYS = ("preset", "methods", "seeds", "base", "grid", "settings")
OWN_KEYS = ("preset", "methods", "seeds")  # set by the sweep itself, not by overrides
MAX_SETTINGS = 256  # a larger grid is refused before anything is built (a typo, not a plan)
MAX_NAME_LENGTH = 120  # a setting's folder name (file systems allow 255 bytes)
# A setting's own name: a plain folder name (no "." or "..", no path separator, no dot first).
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._=+,-]*")


def with_overrides(config, overrides: dict, prefix: str = ""):
    """The frozen dataclass `config` with the fields named by `overrides` replaced.

    A key is a field name, or a dotted path into a field that is itself a dataclass
    ("ddpg.gamma"); a list becomes a tuple where the field holds a tuple. The dataclasses
    check the new values (a ValueError names the field)."""
    known = {f.name for f in fields(config)}
    flat, nested = {}, {}
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head not in known:
            owner = prefix.rstrip(".") or "ExperimentConfig"
            raise ValueError(
                f"unknown setting {prefix + key!r}; the fields of {owner} are: "
                f"{', '.join(sorted(known))}"
            )
        current = getattr(config, head)
        if rest:
            if not is_dataclass(current):
                raise ValueError(f"{prefix + head} is a single value, not a group of settings")
            nested.setdefault(head, {})[rest] = value
        elif is_dataclass(current):
            raise ValueError(
                f"{prefix + head} is a group of settings: name one, e.g. "
                f"{prefix + head}.{fields(current)[0].name}"
            )
        else:
            as_tuple = isinstance(current, tuple) and isinstance(value, list | tuple)
            flat[head] = tuple(value) if as_tuple else value
    for head, sub in nested.items():
        flat[head] = with_overrides(getattr(config, head), sub, f"{prefix}{head}.")
    try:
        return replace(config, **flat)
    except TypeError as exc:  # e.g. a list where a number belongs
        raise ValueError(f"bad value in {overrides}: {exc}") from None


def value_text(value) -> str:
    """A setting's value as it appears in a folder name: 0.95, true, 64x64."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple):
        return "x".join(value_text(v) for v in value)
    return str(value)


def setting_name(name: str | None, point: dict) -> str:
    """The folder name of a setting: its own name and the grid's values (gamma=0.95)."""
    parts = ([name] if name else []) + [
        f"{k.split('.')[-1]}={value_text(v)}" for k, v in point.items()
    ]
    return re.sub(r"[^A-Za-z0-9._=+,-]", "_", ",".join(parts)) or "base"


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: a preset changed by `base`, then by each setting; methods x seeds each."""

    preset: str = "quick"  # ExperimentConfig.PRESETS
    methods: tuple[str, ...] = ("revo+a",)  # learners trained in every setting
    seeds: tuple[int, ...] = (0,)  # seeds of every (setting, method)
    base: dict = field(default_factory=dict)  # overrides of every setting, e.g. {"updates": 2000}
    grid: dict = field(default_factory=dict)  # key -> list of values; every combination
    settings: tuple[dict, ...] = ()  # named points: {"name": "td3", "ddpg.twin_critics": true}

    def __post_init__(self) -> None:
        if not isinstance(self.preset, str):
            raise ValueError(f"sweep preset must be a preset's name, got {self.preset!r}")
        for name in ("methods", "seeds", "settings"):  # lists in the file, tuples here
            if not isinstance(getattr(self, name), tuple):
                raise ValueError(f"sweep {name} must be a list, got {getattr(self, name)!r}")
        for name in ("base", "grid"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"sweep {name} must be an object of settings")
        for key, values in self.grid.items():
            if not isinstance(values, list | tuple) or not values:
                raise ValueError(f"grid {key!r} must be a non-empty list of values")
        for point in self.settings:
            if not isinstance(point, dict) or not isinstance(point.get("name"), str):
                raise ValueError('every entry of settings must be an object with a "name"')
            if not SAFE_NAME.fullmatch(point["name"]):
                raise ValueError(
                    f"setting name {point['name']!r} is not a plain folder name: letters, "
                    "digits and ._=+,- only, starting with a letter or digit"
                )
        for key in OWN_KEYS:
            if any(key in d for d in (self.base, self.grid, *self.settings)):
                raise ValueError(f"{key!r} is a key of the sweep itself, not of a setting")
        for point in self.settings:
            if set(point) & set(self.grid):
                raise ValueError(f"setting {point['name']!r} sets a key of the grid")
        count = max(1, len(self.settings)) * int(np.prod([len(v) for v in self.grid.values()]))
        if count > MAX_SETTINGS:
            raise ValueError(
                f"the sweep has {count} settings, more than {MAX_SETTINGS}; split it into "
                "several sweep files"
            )
        names = [name for name, _ in self.experiments()]  # also checks every setting
        for name in names:
            if len(name) > MAX_NAME_LENGTH:
                raise ValueError(
                    f"setting folder name {name[:40]!r}... is {len(name)} characters long, "
                    f"more than {MAX_NAME_LENGTH}; give the setting a shorter name"
                )
        if len(set(names)) < len(names):
            raise ValueError(f"two settings have the same name: {names}")

    def experiments(self) -> list[tuple[str, ExperimentConfig]]:
        """(folder name, ExperimentConfig) of every setting, in the order of the file."""
        base = ExperimentConfig.preset_named(self.preset)
        base = with_overrides(
            replace(base, methods=tuple(self.methods), seeds=tuple(self.seeds)), self.base
        )
        keys = list(self.grid)
        grid = [
            dict(zip(keys, values, strict=True))
            for values in itertools.product(*self.grid.values())
        ]
        found = []
        for point in self.settings or ({"name": None},):
            own = {k: v for k, v in point.items() if k != "name"}
            for values in grid:
                found.append(
                    (setting_name(point["name"], values), with_overrides(base, {**own, **values}))
                )
        return found

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, d: dict) -> SweepConfig:
        """A sweep file's contents; unknown keys are refused."""
        if not isinstance(d, dict):
            raise ValueError("a sweep file holds one object (keys: " + ", ".join(SWEEP_KEYS) + ")")
        unknown = set(d) - set(SWEEP_KEYS)
        if unknown:
            raise ValueError(
                f"unknown sweep keys {sorted(unknown)}; valid keys: {', '.join(SWEEP_KEYS)}"
            )
        lists = ("methods", "seeds", "settings")
        d = {k: tuple(v) if k in lists and isinstance(v, list | tuple) else v for k, v in d.items()}
        return cls(**d)


def load_sweep(path: FsPath) -> SweepConfig:
    """The SweepConfig in a .json file (or .yaml/.yml, with PyYAML)."""
    path = FsPath(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"cannot read the sweep file {path}: {exc.strerror}") from None
    if path.suffix in (".yaml", ".yml"):
        try:
            import yaml
        except ImportError:
            raise MissingExtraError(
                f"{path} is YAML, which needs PyYAML: pip install pyyaml, or write it as JSON"
            ) from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"{path} is not valid YAML: {' '.join(str(exc).split())}") from None
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path} is not valid JSON: {exc}") from None
    try:
        return SweepConfig.from_dict(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def sweep(
    out: FsPath, spec: SweepConfig, backend=None, resume: bool = False, progress: bool = True
) -> FsPath:
    """Train every setting x method x seed of `spec` in `out` on `backend` (default: local
    processes, one per core), then write the table and its figure."""
    out, backend = FsPath(out), backend or LocalBackend()
    settings = spec.experiments()
    with ExitStack() as held:
        held.enter_context(open_run_dir(out, spec.to_dict(), resume, SweepConfig.from_dict))
        jobs = []
        for name, cfg in settings:
            where = out / "settings" / name
            held.enter_context(open_run_dir(where, cfg.to_dict(), True, ExperimentConfig.from_dict))
            vod_baseline(where, cfg, eval_paths(cfg))  # once, before the workers need it
            inner = progress and backend.one_at_a_time
            jobs += pending_train_jobs(where, cfg, label=name, progress=inner)
        with backend.session():
            run_jobs(backend, jobs, progress, "training jobs")
        for name, _ in settings:
            atomic_write_text(out / "settings" / name / "done", "sweep\n")
        rows = sweep_rows(out, spec)
        write_table(out, rows)
        plots.save(plots.sweep_figure(rows), out / "figures" / "sweep.png")
        atomic_write_text(out / "done", "sweep\n")
    return out


# ---------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------

TABLE_FIELDS = (
    "setting",
    "method",
    "seeds",
    "best_norm_speed",
    "best_failure_rate",
    "best_seed",
    "best_updates",
    "seed_best_median",
    "seed_best_min",
    "seed_best_max",
    "last_failure_rate",
    "vod_failure_rate",
)


def sweep_rows(out: FsPath, spec: SweepConfig) -> list[dict]:
    """Per setting and method: the best checkpoint by the protocol's rule over all seeds
    (speed / VOD, failure rate, where), the spread of each seed's own best, and the mean
    failure rate of the seeds' last checkpoints."""
    rows = []
    for name, _ in spec.experiments():
        where = FsPath(out) / "settings" / name
        cfg = load_config(where)
        bound = selection_bound(where, cfg)
        vod = read_vod_eval(where / "vod_eval.json")
        for method in cfg.methods:
            per_seed = {
                s: read_metrics(run_dir(where, method, s) / "metrics.csv") for s in cfg.seeds
            }
            per_seed = {s: r for s, r in per_seed.items() if r}
            if not per_seed:
                continue

            def at(seed: int, updates: int, metrics=per_seed) -> dict:
                return next(r for r in metrics[seed] if r["updates"] == updates)

            seed, updates = best_checkpoint(per_seed, bound)
            bests = [at(*best_checkpoint({s: r}, bound))["norm_speed"] for s, r in per_seed.items()]
            rows.append(
                {
                    "setting": name,
                    "method": method,
                    "seeds": len(per_seed),
                    "best_norm_speed": at(seed, updates)["norm_speed"],
                    "best_failure_rate": at(seed, updates)["failure_rate"],
                    "best_seed": seed,
                    "best_updates": updates,
                    "seed_best_median": float(np.median(bests)),
                    "seed_best_min": float(np.min(bests)),
                    "seed_best_max": float(np.max(bests)),
                    "last_failure_rate": float(
                        np.mean([r[-1]["failure_rate"] for r in per_seed.values()])
                    ),
                    "vod_failure_rate": vod["failure_rate"],
                }
            )
    return rows


def write_table(out: FsPath, rows: list[dict]) -> None:
    """sweep.csv (every number) and summary.md (the table to read)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=TABLE_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(FsPath(out) / "sweep.csv", buf.getvalue())
    lines = [
        "# revo_lite sweep",
        "",
        "Best checkpoint per setting and method by the protocol's rule (the fastest failing on",
        "at most the selection bound of the evaluation paths), over all seeds; each seed's own",
        "best as median [min, max]; the mean failure rate of the seeds' last checkpoints.",
        "",
        "| setting | method | seeds | best speed / VOD | its failures | at (seed, updates) "
        "| seeds' bests / VOD | last failures | VOD failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['setting']} | {r['method']} | {r['seeds']} | {r['best_norm_speed']:.3f} | "
            f"{100 * r['best_failure_rate']:.1f} % | ({r['best_seed']}, {r['best_updates']}) | "
            f"{r['seed_best_median']:.3f} [{r['seed_best_min']:.3f}, {r['seed_best_max']:.3f}] | "
            f"{100 * r['last_failure_rate']:.1f} % | {100 * r['vod_failure_rate']:.1f} % |"
        )
    atomic_write_text(FsPath(out) / "summary.md", "\n".join(lines) + "\n")
