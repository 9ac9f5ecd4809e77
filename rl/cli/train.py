"""``rl-train``: train HM-DDPG or a baseline on one segment of the cell.

Writes the run folder (see :mod:`rl.training`): per-episode CSV, atomic checkpoints every
``--checkpoint-every`` episodes and on Ctrl-C, and at the end the exported policy with its
provenance and test-set result.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import add_model_dir_option, path_arg


def build_parser() -> argparse.ArgumentParser:
    from rl.algorithms import ALGORITHMS
    from rl.noise import NOISES

    p = argparse.ArgumentParser(prog="rl-train", description=__doc__.splitlines()[0])
    p.add_argument("--segment", default=None, help="the move to train on: its number (default 2)")
    p.add_argument("--algo", default=None, help=f"one of {', '.join(ALGORITHMS)} (default hm-ddpg)")
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="training episodes (default: the paper's 1000); with --resume a larger budget extends the run",
    )
    p.add_argument("--max-steps", type=int, default=None, help="step limit per episode (default: the paper's 1000)")
    p.add_argument("--seed", type=int, default=None, help="default 0")
    p.add_argument("--noise", default=None, help=f"exploration noise of the DDPG family: {', '.join(NOISES)} (default ou)")
    add_model_dir_option(p, "the cell to train in")
    p.add_argument("--out", type=path_arg, default=None, help="run folder (default runs/train/<algo>-segment<N>-seed<S>)")
    p.add_argument("--checkpoint-every", type=int, default=None, help="episodes between checkpoints (default 50)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its newest checkpoint, with its own settings "
        "(a setting given that differs from the run's is refused; only a larger --episodes is allowed)",
    )
    p.add_argument("--overwrite", action="store_true", help="delete the run already in --out and start afresh")
    p.add_argument(
        "--saturation-episode",
        type=int,
        default=None,
        help="Bias-Free schedule: episode at which N1 reaches N1max (default 0.75 x episodes)",
    )
    p.add_argument("--gamma", type=float, default=None, help="discount factor (default: the paper's 0.99)")
    p.add_argument(
        "--routing", default=None, help="which transitions go to B_Pri (HM family): episode-success (default), return-quantile or reward"
    )
    p.add_argument("--routing-threshold", type=float, default=None, help="the reward rule's threshold (default 0)")
    p.add_argument("--routing-quantile", type=float, default=None, help="the return-quantile rule's top share (default 0.2)")
    p.add_argument(
        "--validation-tasks",
        type=int,
        default=None,
        help="validation tasks played at every checkpoint; the best iterate is exported (0: export the last; default 100)",
    )
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="frozen test-set episodes played after training for the policy's JSON (0: none; default the whole set, at most 500)",
    )
    p.add_argument(
        "--export", type=path_arg, default=None, help="also copy the exported policy to this stem (e.g. models/policies/hm-ddpg-segment2)"
    )
    p.add_argument(
        "--threads", type=int, default=1, help="torch threads (default 1: on small CPUs one thread per run, runs side by side, is fastest)"
    )
    p.add_argument("--no-progress", action="store_true")
    return p


def _error(msg: str) -> int:
    print(f"rl-train: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.errors import UnknownSegmentError
    from planning.tasks import move_number

    if args.threads < 1:
        return _error(f"--threads must be at least 1, got {args.threads}.")

    from planning.files import OutputError, check_writable_dir
    from rl.checkpoint import CheckpointError
    from rl.pipeline import EVAL_EPISODES, check_job, test_set_size, train_and_export
    from rl.policy import command_line, copy_policy
    from rl.training import RUN_OPTIONS, TrainingInterrupted, config_from_options, default_run_dir, load_config

    try:
        seg = move_number(args.segment) if args.segment is not None else None
    except UnknownSegmentError as exc:
        return _error(str(exc))
    given = {k: getattr(args, k) for k in RUN_OPTIONS if k != "segment" and getattr(args, k) is not None}
    if seg is not None:
        given["segment"] = seg
    out = args.out or default_run_dir(given)
    try:
        check_job(resume=args.resume, overwrite=args.overwrite)  # before the run's files are read
        if args.resume:
            # The run's own settings; what was given on this command line must agree with them
            # (train() names any difference), except a larger episode budget.
            config = config_from_options(given, saved=load_config(out / "config.json"), command=command_line())
        else:
            config = config_from_options(given, command=command_line())
        eval_episodes = args.eval_episodes
        if eval_episodes is None or eval_episodes > 0:
            size = test_set_size(config)
            eval_episodes = min(EVAL_EPISODES, size) if eval_episodes is None else eval_episodes
        else:
            size = None
        check_job(resume=args.resume, overwrite=args.overwrite, eval_episodes=eval_episodes, test_set_size=size)
        if args.export is not None:
            check_writable_dir(args.export.parent, what="folder of --export")
    except FileNotFoundError as exc:
        return _error(str(exc))
    except ValueError as exc:
        return _error(f"{exc} (see rl-train --help)")
    except OutputError as exc:
        return _error(str(exc))
    import torch

    from planning.interrupts import EXIT_INTERRUPTED, interruptible

    torch.set_num_threads(args.threads)
    try:
        with interruptible():  # Ctrl-C and SIGTERM both stop training with a checkpoint
            job = train_and_export(
                config,
                out,
                selection="best",
                resume=args.resume,
                overwrite=args.overwrite,
                progress=not args.no_progress,
                eval_episodes=eval_episodes,
            )
    except TrainingInterrupted as exc:
        print(f"rl-train: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (FileNotFoundError, ValueError, OutputError, CheckpointError) as exc:
        return _error(str(exc))
    except OSError as exc:  # a full disk, or a folder that became unwritable
        print(
            f"rl-train: error: could not write to {out} ({exc.strerror or exc}{': ' + str(exc.filename) if exc.filename else ''}); "
            f"the checkpoints written before are intact: free space, then continue with --resume.",
            file=sys.stderr,
        )
        return 1
    result, selected, stem = job.training, job.selected_iterate, job.policy_stem
    print(f"trained {result.episodes} episodes ({result.timesteps} steps this session, {result.seconds:.0f} s); run folder {out}")
    if selected.get("rule") != "last":
        print(
            f"exported the best validated iterate: episode {selected['episode']}, "
            f"validation success {selected['success_rate']:.1%} on {selected['episodes']} tasks"
        )
    if job.test_set is not None:
        summary = job.test_set
        print(
            f"test set (segment {config.segment}, {summary.episodes} tasks): success {summary.success_rate:.1%}, "
            f"steps {summary.steps_mean:.1f} +- {summary.steps_sd:.1f}"
        )
    print(f"policy: {stem}.pt, {stem}.json")
    if args.export is not None:
        written = copy_policy(stem, args.export)
        print(f"exported to {written[0]} and {written[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
