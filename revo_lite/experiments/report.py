"""`revo-lite report`: every figure and the summary table from a run directory's saved
results, without retraining (deterministic: the same files give the same summary.md).

Every input is read and checked before the first figure is written, so a damaged file
stops the report with its one-line error and leaves the old figures and summary as they
were. A run that is not finished gets a report too, marked as unfinished.
"""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.files import atomic_write_text, damaged, read_json
from revo_lite.experiments.config import ExperimentConfig, load_config
from revo_lite.experiments.metrics import read_metrics, read_vod_eval
from revo_lite.experiments.rundir import check_run_dir, read_run_meta, run_dir, run_lock
from revo_lite.figures import plots


def optional_json(path: FsPath, keys: tuple[str, ...] = ()):
    """read_json, or None if the file is not there (a step not done yet)."""
    return read_json(path, keys) if path.exists() else None


def optional_vod_eval(out: FsPath) -> dict | None:
    """vod_eval.json (range-checked), or None if VOD was not evaluated yet."""
    path = FsPath(out) / "vod_eval.json"
    return read_vod_eval(path) if path.exists() else None


def vod_factor_rows(out: FsPath) -> list[dict] | None:
    path = FsPath(out) / "vod_factors.json"
    rows = optional_json(path)
    fields = ("factor", "failure_rate", "avg_speed")
    if rows is not None and not (
        isinstance(rows, list) and all(isinstance(r, dict) and set(fields) <= set(r) for r in rows)
    ):
        raise damaged(path, f"not a list of rows with {', '.join(fields)}")
    return rows


def unfinished_note(out: FsPath, cfg: ExperimentConfig) -> str | None:
    """What is missing in a run that has no `done` marker yet; None if it is finished."""
    out = FsPath(out)
    if (out / "done").exists():
        return None
    runs = [(m, s) for m in cfg.methods for s in cfg.seeds]
    done = sum((run_dir(out, m, s) / "done").exists() for m, s in runs)
    return (
        f"unfinished run: {done} of {len(runs)} trainings done; "
        "continue it with --resume (train or reproduce)"
    )


def learning_curves(out: FsPath, cfg: ExperimentConfig, key: str) -> dict:
    """method -> (updates (C,), values (S, C)) over the seeds that have metrics."""
    curves = {}
    for method in cfg.methods:
        per_seed = [read_metrics(run_dir(out, method, s) / "metrics.csv") for s in cfg.seeds]
        per_seed = [rows for rows in per_seed if rows]
        if not per_seed:
            continue
        n = min(len(rows) for rows in per_seed)
        updates = np.array([r["updates"] for r in per_seed[0][:n]])
        values = np.array([[r[key] for r in rows[:n]] for rows in per_seed], dtype=float)
        curves[method] = (updates, values)
    return curves


def fmt(x: float, spec: str = ".3f") -> str:
    return "n/a" if x is None or (isinstance(x, float) and np.isnan(x)) else format(x, spec)


def summary_markdown(out: FsPath, cfg: ExperimentConfig) -> str:
    out = FsPath(out)
    meta = read_run_meta(out)
    note = unfinished_note(out, cfg)
    lines = [
        f"# revo_lite results: preset `{cfg.preset}`",
        "",
        *([f"**This is an {note}.** The tables show what is there so far.", ""] if note else []),
        f"- package {meta['version']}, git commit `{meta['git_commit']}`",
        f"- methods {', '.join(cfg.methods)}; seeds {list(cfg.seeds)}; {cfg.updates} updates, "
        f"checkpoint every {cfg.eval_every}; {cfg.eval_paths} evaluation paths",
        "",
    ]
    vod = optional_vod_eval(out)
    if vod:
        lines += [
            f"VOD on the evaluation paths: {fmt(vod['avg_speed'], '.2f')} m/s over "
            f"successful episodes, failure rate {fmt(100 * vod['failure_rate'], '.1f')} %.",
            "",
        ]
    speed = learning_curves(out, cfg, "norm_speed")
    fails = learning_curves(out, cfg, "failure_rate")
    if speed:
        lines += [
            "## Learning curves (mean +- std over seeds)",
            "",
            "| updates | " + " | ".join(f"{m} speed / VOD | {m} failures" for m in speed) + " |",
            "|---" * (1 + 2 * len(speed)) + "|",
        ]
        updates = next(iter(speed.values()))[0]
        for i, u in enumerate(updates):
            cells = []
            for m in speed:
                sv = speed[m][1][:, i] if i < speed[m][1].shape[1] else np.array([np.nan])
                fv = fails[m][1][:, i] if i < fails[m][1].shape[1] else np.array([np.nan])
                ok = sv[np.isfinite(sv)]  # seeds with at least one successful episode
                spread = f" +- {fmt(ok.std())}" if len(ok) > 1 else f" ({len(ok)} seed)"
                cells += [
                    f"{fmt(ok.mean())}{spread}" if len(ok) else "n/a",
                    f"{fmt(100 * np.mean(fv), '.1f')} %",
                ]
            lines.append(f"| {u} | " + " | ".join(cells) + " |")
        lines.append("")
    final = optional_json(out / "final.json", ("episodes", "vod"))
    if final:
        v = final["vod"]
        lines += [
            f"## Best checkpoints on {final['episodes']} new episodes",
            "",
            "| method | seed | updates | avg speed [m/s] | vs VOD | failures | Welch t | p |",
            "|---|---|---|---|---|---|---|---|",
            f"| vod | - | - | {fmt(v['avg_speed'], '.2f')} | 1.000 | "
            f"{fmt(100 * v['failure_rate'], '.1f')} % | - | - |",
        ]
        for m in cfg.methods:
            if m in final:
                r = final[m]
                lines.append(
                    f"| {m} | {r['seed']} | {r['updates']} | {fmt(r['avg_speed'], '.2f')} | "
                    f"{fmt(r['norm_speed'])} | {fmt(100 * r['failure_rate'], '.1f')} % | "
                    f"{fmt(r['t_statistic'], '.2f')} | {fmt(r['p_value'], '.2g')} |"
                )
        lines.append("")
    rows = vod_factor_rows(out)
    if rows is not None:
        lines += [
            "## VOD scaled up (Fig. 7)",
            "",
            "| factor | failure rate | avg speed [m/s] |",
            "|---|---|---|",
        ]
        lines += [
            f"| {r['factor']:.2f} | {fmt(100 * r['failure_rate'], '.1f')} % | "
            f"{fmt(r['avg_speed'], '.2f')} |"
            for r in rows
        ]
        lines.append("")
    return "\n".join(lines) + "\n"


def write_report(out: FsPath) -> FsPath:
    """figures/*.png and summary.md of `out`; returns the summary's path."""
    with run_lock(check_run_dir(out)) as out:
        # 1. Read and check every input; nothing is written if one of them is damaged.
        cfg = load_config(out)
        summary = summary_markdown(out, cfg)
        speed = learning_curves(out, cfg, "norm_speed")
        fails = learning_curves(out, cfg, "failure_rate")
        vod = optional_vod_eval(out)
        factors = vod_factor_rows(out)
        example = optional_json(out / "example.json")
        single = optional_json(out / "single_path.json")
        # 2. Write the figures, then the summary.
        figs = out / "figures"
        if speed:
            fig5, fig6 = plots.training_figures(speed, fails, vod and vod["failure_rate"])
            plots.save(fig5, figs / "fig5_velocity.png")
            plots.save(fig6, figs / "fig6_failures.png")
        if factors is not None:
            plots.save(
                plots.vod_factor_figure(
                    [r["factor"] for r in factors],
                    [r["failure_rate"] for r in factors],
                    cfg.vod_factor_paths,
                ),
                figs / "fig7_vod_factor.png",
            )
        if example is not None:
            plots.save(plots.example_profile_figure(example), figs / "fig4_example.png")
        if single is not None:
            plots.save(
                plots.single_path_figure(single, cfg.single_path_episodes),
                figs / "fig8_single_path.png",
            )
        target = out / "summary.md"
        atomic_write_text(target, summary)
    return target
