"""The `revo-lite` command: demo, train, evaluate, reproduce, sweep, report.

Bad input prints one line on stderr and exits with code 2, never a traceback: a bad
option (unknown method, negative updates, a seed out of range), an unusable folder (a
file, read-only, used by another revo-lite process, holding another configuration), or a
damaged file of a run directory (revo_lite.core.files raises `RunFileError`, naming the file
and what to do). Options are all checked before anything is written, so a corrected
command can simply be run again. A run of `reproduce` or `sweep` some of whose jobs
failed (a worker died, ...) exits with code 1 after the others finished, with one line
naming the failed ones; `--resume` continues.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from dataclasses import replace
from pathlib import Path

# The parser needs names only, from modules that do not import torch: `revo-lite --help` and
# every command's --help answer without the learner (tests/test_light.py).
from revo_lite.core.checks import SEED_MAX  # what numpy's and torch's generators accept

# shared with the other commands (revo_lite.teaching.grade)
from revo_lite.core.commands import OneLineParser, interrupted, positive_int
from revo_lite.env.methods import LEARNERS
from revo_lite.experiments.preset_names import PRESETS


def seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be from 0 to 2**64 - 1, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="revo-lite",
        description="Time-optimal velocity control of a ground vehicle: VOD, REVO, REVO+A, REVO+F.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="VOD on a random path, a short REVO+A run, the shipped REVO+A vs VOD (~2 min)",
    )
    demo.add_argument("--out", default="runs/demo", help="output directory (default runs/demo)")
    demo.add_argument("--seed", type=seed, default=0, help="seed of the random path")
    demo.add_argument(
        "--engine",
        choices=("analytic", "pymunk"),
        default="analytic",
        help="roll engine (default analytic)",
    )
    demo.add_argument(
        "--updates",
        type=int,
        default=2000,
        help="REVO+A training updates after the VOD part (0: no training; the VOD and the "
        "shipped-policy parts always run)",
    )
    demo.add_argument("--quiet", action="store_true", help="no progress bars")

    tr = sub.add_parser("train", help="train one method with periodic checkpoints + evaluation")
    tr.add_argument("--method", required=True, choices=LEARNERS, help="the learner")
    tr.add_argument("--updates", type=positive_int, help="policy updates (preset default)")
    tr.add_argument("--seed", type=seed, default=0, help="training seed (default 0)")
    tr.add_argument("--out", required=True, help="run directory, e.g. runs/NAME")
    tr.add_argument(
        "--preset",
        choices=PRESETS,
        default="paper",
        help="hyper-parameters and schedule (default paper)",
    )
    tr.add_argument("--eval-every", type=positive_int, help="updates between checkpoints")
    tr.add_argument("--eval-paths", type=positive_int, help="evaluation paths per checkpoint")
    tr.add_argument("--resume", action="store_true", help="continue an interrupted run")
    tr.add_argument("--quiet", action="store_true", help="no progress bars")

    ev = sub.add_parser("evaluate", help="best checkpoint(s) of a run on new episodes vs VOD")
    ev.add_argument("run", help="a run directory (from train or reproduce)")
    ev.add_argument("--episodes", type=positive_int, help="new episodes (preset default)")

    rp = sub.add_parser("reproduce", help="the paper's experiments, then the report")
    rp.add_argument(
        "--preset",
        choices=PRESETS,
        default="quick",
        help="quick (9-25 min on 2 cores), smoke (2 min); paper, a gamma95* or an "
        "identified_prior* preset (REVO+A over the identified VOD, speeds vs the paper's VOD; "
        "1+ h); default quick",
    )
    rp.add_argument("--out", required=True, help="output directory, e.g. runs/NAME")
    add_backend_options(rp)

    sw = sub.add_parser(
        "sweep", help="settings x methods x seeds from a JSON (or YAML) file, and their table"
    )
    sw.add_argument("file", help="the sweep file (see revo_lite.experiments.sweep)")
    sw.add_argument("--out", required=True, help="output directory, e.g. runs/NAME")
    add_backend_options(sw)

    rep = sub.add_parser("report", help="figures and summary.md from saved results (no training)")
    rep.add_argument("run", help="a run directory")
    return parser


def add_backend_options(parser: argparse.ArgumentParser) -> None:
    """--backend, --jobs, --address, --resume, --quiet of `reproduce` and `sweep`."""
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="where the training runs go: local worker processes (default) or Ray tasks "
        '(needs pip install "revo-lite[ray]")',
    )
    parser.add_argument(
        "--jobs",
        type=positive_int,
        help="parallel worker processes, or the CPUs of the Ray instance started here "
        "(default: number of cores)",
    )
    parser.add_argument(
        "--address",
        help="with --backend ray: a running Ray cluster (auto, HOST:PORT or ray://HOST:PORT; "
        "default: start a Ray instance on this machine)",
    )
    parser.add_argument("--resume", action="store_true", help="continue an interrupted run")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def cmd_demo(args) -> None:
    from revo_lite.experiments.rundir import open_run_dir
    from revo_lite.teaching.demo import DEMO_MARKER, run_demo

    if args.updates < 0 or (args.updates and args.updates % 4):
        raise ValueError("--updates must be 0 or a positive multiple of 4")
    # The demo's folder is a run directory like the others: refused if it holds anything
    # else, or a demo with other options (which would mix two demos' figures).
    options = {"seed": args.seed, "engine": args.engine, "updates": args.updates}
    with open_run_dir(args.out, options, True, marker=DEMO_MARKER):
        files = run_demo(
            args.out,
            seed=args.seed,
            roll_engine=args.engine,
            updates=args.updates,
            progress=not args.quiet,
        )
    for f in files:
        print(f"figure written to {f}")


def experiment_config(args):
    """The ExperimentConfig of `train`: the preset, changed by the options given.

    Checked here, before anything is written, with messages that name the options. Without
    --eval-every, checkpoints come at the preset's interval, or at the largest interval
    below it that divides --updates (--updates 1200 with the smoke preset: every 600)."""
    from revo_lite.experiments import ExperimentConfig

    cfg = ExperimentConfig.preset_named(args.preset)
    updates = args.updates or cfg.updates
    every = args.eval_every
    if every is None:
        every = max(d for d in range(1, min(cfg.eval_every, updates) + 1) if updates % d == 0)
    elif updates % every and args.updates:
        raise ValueError(f"--updates {updates} must be a multiple of --eval-every {every}")
    elif updates % every:
        raise ValueError(
            f"--eval-every {every} must divide the {args.preset} preset's {updates} updates; "
            "set --updates too"
        )
    return replace(
        cfg,
        methods=(args.method,),
        seeds=(args.seed,),
        updates=updates,
        eval_every=every,
        eval_paths=args.eval_paths or cfg.eval_paths,
    )


def cmd_train(args) -> None:
    from revo_lite.experiments import ExperimentConfig, train_single, write_report

    cfg = experiment_config(args)
    if (
        args.eval_every is None
        and cfg.eval_every != ExperimentConfig.preset_named(args.preset).eval_every
    ):
        print(f"checkpoint every {cfg.eval_every} updates (--eval-every chooses another)")
    rows = train_single(
        Path(args.out), args.method, args.seed, cfg, args.resume, progress=not args.quiet
    )
    last = rows[-1]
    print(
        f"{args.method} seed {args.seed}: {last['updates']} updates, average velocity "
        f"{last['norm_speed']:.3f} x VOD, failure rate {last['failure_rate']:.1%}"
    )
    print(f"summary written to {write_report(Path(args.out))}")


def cmd_evaluate(args) -> None:
    from revo_lite import experiments
    from revo_lite.core.files import write_json

    with experiments.run_lock(experiments.check_run_dir(args.run)) as out:
        cfg = experiments.load_config(out)
        if args.episodes:
            cfg = replace(cfg, final_episodes=args.episodes)
        best = experiments.best_checkpoints(
            out, cfg.methods, cfg.seeds, experiments.selection_bound(out, cfg)
        )
        if not best:
            raise ValueError(f"{out} has no evaluated checkpoints yet")
        result = experiments.final_evaluation(out, cfg, best)
        write_json(out / "evaluation.json", result)
    v = result["vod"]
    print(
        f"{result['episodes']} new episodes; VOD {v['avg_speed']:.2f} m/s, "
        f"{v['failure_rate']:.1%} failures"
    )
    for m in best:
        r = result[m]
        print(
            f"{m:7s} seed {r['seed']} @ {r['updates']} updates: {r['avg_speed']:.2f} m/s "
            f"({r['norm_speed']:.3f} x VOD), {r['failure_rate']:.1%} failures, "
            f"Welch p = {r['p_value']:.2g}"
        )


def cmd_reproduce(args) -> None:
    from revo_lite.experiments import ExperimentConfig, make_backend, reproduce

    backend = make_backend(args.backend, args.jobs, args.address)
    with backend.session():  # Ray up (or refused) before anything is written
        out = reproduce(
            Path(args.out),
            ExperimentConfig.preset_named(args.preset),
            resume=args.resume,
            progress=not args.quiet,
            backend=backend,
        )
    print(f"figures in {out / 'figures'}, summary written to {out / 'summary.md'}")


def cmd_sweep(args) -> None:
    from revo_lite.experiments import load_sweep, make_backend, sweep

    spec = load_sweep(Path(args.file))
    backend = make_backend(args.backend, args.jobs, args.address)
    with backend.session():  # Ray up (or refused) before anything is written
        out = sweep(Path(args.out), spec, backend, args.resume, progress=not args.quiet)
    print(f"table written to {out / 'summary.md'}, figure to {out / 'figures' / 'sweep.png'}")


def cmd_report(args) -> None:
    from revo_lite.experiments import load_config, unfinished_note, write_report

    summary = write_report(Path(args.run))
    note = unfinished_note(args.run, load_config(args.run))
    print(f"summary written to {summary}" + (f" ({note})" if note else ""))


COMMANDS = {
    "demo": cmd_demo,
    "train": cmd_train,
    "evaluate": cmd_evaluate,
    "reproduce": cmd_reproduce,
    "sweep": cmd_sweep,
    "report": cmd_report,
}


def error(command: str, message: str, code: int = 2) -> int:
    """Print the one-line error (a message from a library may hold newlines); exit `code`."""
    print(f"revo-lite {command}: error: {' '.join(message.split())}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    command = "command"
    try:  # Ctrl-C at any moment - while torch is still importing, too - is one line, rc 130
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, interrupted)
        args = build_parser().parse_args(argv)
        command = args.command
        if getattr(args, "quiet", False):
            os.environ["TQDM_DISABLE"] = "1"
        return run_command(args)
    except KeyboardInterrupt:
        print(f"revo-lite {command}: interrupted; continue with --resume", file=sys.stderr)
        return 130


def run_command(args) -> int:
    # errors, not backends: which command raised what needs no learner (report runs without torch)
    from revo_lite.experiments.errors import BackendUnavailable, JobsFailed, MissingExtraError

    try:
        COMMANDS[args.command](args)
    except (ValueError, MissingExtraError) as exc:  # every check of the input, RunFileError
        return error(args.command, str(exc))  # included, and an optional extra missing
    except (JobsFailed, BackendUnavailable) as exc:  # not the input's fault: try --resume
        return error(args.command, str(exc), code=1)
    except OSError as exc:  # what the checks cannot foresee (a disk failing, ...)
        return error(args.command, f"{exc.filename or ''}: {exc.strerror or exc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
