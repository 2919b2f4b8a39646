"""Run directories on disk: atomic writes, JSON, the metrics CSV, config checks.

Every file of a run directory is written through `atomic_write_text` (a temp
file in the same folder, then `os.replace`), so a killed process leaves either
the old or the new file, never half of one.
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import tempfile
from pathlib import Path as FsPath

from revo_lite import __version__


def atomic_write_text(path: FsPath, text: str) -> None:
    """Write `text` to `path` via a temp file in the same folder and os.replace."""
    path = FsPath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_torch_save(obj, path: FsPath) -> None:
    """`torch.save` through a temp file and os.replace (checkpoints, policy snapshots)."""
    import torch

    path = FsPath(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}-", suffix=".tmp")
    os.close(fd)
    try:
        torch.save(obj, tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path: FsPath, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True) + "\n")


def read_json(path: FsPath):
    return json.loads(FsPath(path).read_text())


METRIC_FIELDS = ("updates", "avg_speed", "norm_speed", "failure_rate", "failures", "return")


def read_metrics(path: FsPath) -> list[dict]:
    if not FsPath(path).exists():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["updates"] = int(r["updates"])
        for k in ("avg_speed", "norm_speed", "failure_rate", "return"):
            r[k] = float(r[k])
    return rows


def write_metrics(path: FsPath, rows: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_FIELDS, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r[k] for k in METRIC_FIELDS})
    atomic_write_text(path, buf.getvalue())


def git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=FsPath(__file__).parent,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def prepare_dir(out: FsPath, config: dict, resume: bool) -> None:
    """Create `out` with config.json, or check that the existing one holds the same config."""
    out = FsPath(out)
    cfg_file = out / "config.json"
    if cfg_file.exists():
        old = read_json(cfg_file)
        if old.get("config") != config:
            raise ValueError(f"{out} holds a different configuration; choose another --out")
        if not resume and not (out / "done").exists():
            raise ValueError(f"{out} holds an unfinished run; pass --resume to continue it")
        return
    if out.exists() and any(out.iterdir()):
        raise ValueError(f"{out} exists and is not a revo_lite run directory")
    write_json(cfg_file, {"config": config, "version": __version__, "git_commit": git_commit()})
