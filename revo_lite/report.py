"""`revo-lite report`: every figure and the summary table from a run directory's saved
results, without retraining (deterministic: the same files give the same summary.md)."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from revo_lite import experiments as X
from revo_lite import plots


def learning_curves(out: FsPath, cfg: X.ExperimentConfig, key: str) -> dict:
    """method -> (updates (C,), values (S, C)) over the seeds that have metrics."""
    curves = {}
    for method in cfg.methods:
        per_seed = [
            X.read_metrics(FsPath(out) / "runs" / f"{method}_seed{s}" / "metrics.csv")
            for s in cfg.seeds
        ]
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


def summary_markdown(out: FsPath, cfg: X.ExperimentConfig) -> str:
    out = FsPath(out)
    meta = X.read_json(out / "config.json")
    lines = [
        f"# revo_lite results: preset `{cfg.preset}`",
        "",
        f"- package {meta['version']}, git commit `{meta['git_commit']}`",
        f"- methods {', '.join(cfg.methods)}; seeds {list(cfg.seeds)}; {cfg.updates} updates, "
        f"checkpoint every {cfg.eval_every}; {cfg.eval_paths} evaluation paths",
        "",
    ]
    vod = X.read_json(out / "vod_eval.json") if (out / "vod_eval.json").exists() else None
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
    if (out / "final.json").exists():
        final = X.read_json(out / "final.json")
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
    if (out / "vod_factors.json").exists():
        rows = X.read_json(out / "vod_factors.json")
        lines += [
            "## VOD scaled up (Fig. 8)",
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
    from revo_lite.reproduce import load_config

    out = FsPath(out)
    cfg = load_config(out)
    figs = out / "figures"
    speed = learning_curves(out, cfg, "norm_speed")
    if speed:
        plots.save(
            plots.learning_curve_figure(speed, "norm_speed", "average velocity / VOD's", 1.0),
            figs / "fig5_velocity.png",
        )
        fails = learning_curves(out, cfg, "failure_rate")
        pct = {m: (u, 100 * v) for m, (u, v) in fails.items()}
        vod = X.read_json(out / "vod_eval.json")
        plots.save(
            plots.learning_curve_figure(
                pct, "failure_rate", "failure rate [%]", 100 * vod["failure_rate"]
            ),
            figs / "fig6_failures.png",
        )
    if (out / "vod_factors.json").exists():
        rows = X.read_json(out / "vod_factors.json")
        plots.save(
            plots.vod_factor_figure(
                [r["factor"] for r in rows], [r["failure_rate"] for r in rows], cfg.vod_factor_paths
            ),
            figs / "fig8_vod_factor.png",
        )
    if (out / "example.json").exists():
        plots.save(
            plots.example_profile_figure(X.read_json(out / "example.json")),
            figs / "fig4_example.png",
        )
    if (out / "single_path.json").exists():
        plots.save(
            plots.single_path_figure(
                X.read_json(out / "single_path.json"), cfg.single_path_episodes
            ),
            figs / "fig9_single_path.png",
        )
    target = out / "summary.md"
    X.atomic_write_text(target, summary_markdown(out, cfg))
    return target
