"""The numbers a training run is judged by: metrics.csv, one row per checkpoint, and
vod_eval.json, VOD's on the same evaluation paths (what every speed is divided by).

metrics.csv columns (`METRIC_FIELDS`): the policy updates at the checkpoint, then
`protocol.summarise` of its evaluation: average speed over the successful episodes (m/s),
that speed over VOD's (`norm_speed`), the failure rate, the failures by reason (JSON), the
mean return. The file is rewritten whole at every checkpoint (atomically,
`revo_lite.core.files`) and checked row by row when read: a checkpoint is picked by these
numbers, so a damaged file must not reach the rule. vod_eval.json is `protocol.summarise`
of VOD's evaluation, written once by `protocol.vod_baseline` and range-checked when read
(`read_vod_eval`).

Reading either needs no torch: `revo-lite report` draws its figures from these files alone.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.checks import Range
from revo_lite.core.files import atomic_write_text, damaged, read_json

METRIC_FIELDS = ("updates", "avg_speed", "norm_speed", "failure_rate", "failures", "return")
FLOAT_FIELDS = ("avg_speed", "norm_speed", "failure_rate", "return")


def read_metrics(path: FsPath) -> list[dict]:
    """The rows of a metrics.csv (numbers converted); [] if there is no such file."""
    path = FsPath(path)
    try:
        text = path.read_bytes().decode()
    except FileNotFoundError:
        return []
    except UnicodeDecodeError:
        raise damaged(path, "not text") from None
    # write_metrics ends every file with a newline: without it the last row was cut short.
    if not text.endswith("\n"):
        raise damaged(path, "its last line is incomplete" if text else "empty, not even a header")
    reader = csv.DictReader(io.StringIO(text))
    if tuple(reader.fieldnames or ()) != METRIC_FIELDS:
        raise damaged(path, f"its first line is not the header {','.join(METRIC_FIELDS)}")
    rows = []
    for line, r in enumerate(reader, start=2):
        try:
            if None in r or None in r.values():  # too many or too few fields
                raise ValueError
            r["updates"] = int(r["updates"])
            for k in FLOAT_FIELDS:
                r[k] = float(r[k])
        except ValueError:
            raise damaged(path, f"line {line} is not a row of numbers") from None
        problem = _metrics_row_problem(r)
        if problem:
            raise damaged(path, f"line {line}: {problem}")
        rows.append(r)
    return rows


def _metrics_row_problem(r: dict) -> str | None:
    """What is out of range in a metrics row (None if nothing): a checkpoint is picked by
    these numbers, so a failure rate of 5.0 or NaN must not reach the rule."""
    if r["updates"] < 0:
        return f"updates {r['updates']} < 0"
    if not 0.0 <= r["failure_rate"] <= 1.0:  # False for NaN too
        return f"failure_rate {r['failure_rate']} is not a rate in [0, 1]"
    for k in ("avg_speed", "norm_speed"):  # NaN where every episode failed
        if r[k] < 0 or r[k] == float("inf"):
            return f"{k} {r[k]} is not a speed"
    if not np.isfinite(r["return"]):
        return f"return {r['return']} is not finite"
    return None


def write_metrics(path: FsPath, rows: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_FIELDS, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r[k] for k in METRIC_FIELDS})
    atomic_write_text(path, buf.getvalue())


def read_vod_eval(path: FsPath) -> dict:
    """vod_eval.json, range-checked: every later speed is divided by its avg_speed (a real
    number > 0, or null where VOD failed on every path), and failure_rate is a rate."""
    path = FsPath(path)
    vod = read_json(path, keys=("avg_speed", "failure_rate"))
    speed, rate = vod["avg_speed"], vod["failure_rate"]
    if speed is not None and not _is_real(speed, 0.0, math.inf, low_open=True):
        raise damaged(path, f"avg_speed {speed!r} is not a speed > 0 m/s")
    if not _is_real(rate, 0.0, 1.0):
        raise damaged(path, f"failure_rate {rate!r} is not a rate in [0, 1]")
    return vod


def _is_real(value, low: float, high: float, low_open: bool = False) -> bool:
    try:
        Range(low, high, low_open=low_open).check("", value)
    except ValueError:
        return False
    return True
