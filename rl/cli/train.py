"""``rl-train``: train HM-DDPG or a baseline on one segment of the cell.

Writes the run folder (see :mod:`rl.training`): per-episode CSV, atomic checkpoints every
``--checkpoint-every`` episodes and on Ctrl-C, and at the end the exported policy with its
provenance and test-set result.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import add_model_dir_option, bounded_int_arg, path_arg
from rl.defaults import CHECKPOINT_EVERY, EVAL_EPISODES


def _options() -> list[tuple[str, dict]]:
    """The options (flag, argparse keywords) after ``--noise``, in the order of ``--help``."""
    return [
        ("--out", dict(type=path_arg, help="run folder (default runs/train/<algo>-segment<N>-seed<S>)")),
        ("--checkpoint-every", dict(type=int, help=f"episodes between checkpoints (default {CHECKPOINT_EVERY})")),
        ("--resume", dict(action="store_true", help="continue the run in --out from its newest checkpoint, with its own settings "
                          "(a setting given that differs from the run's is refused; only a larger --episodes is allowed)")),
        ("--overwrite", dict(action="store_true", help="delete the run already in --out and start afresh")),
        ("--saturation-episode", dict(type=int, help="Bias-Free schedule: episode at which N1 reaches N1max (default 0.75 x episodes)")),
        ("--gamma", dict(type=float, help="discount factor (default: the paper's 0.99)")),
        ("--routing", dict(help="which transitions go to B_Pri (HM family): episode-success (default), return-quantile or reward")),
        ("--routing-threshold", dict(type=float, help="the reward rule's threshold (default 0)")),
        ("--routing-quantile", dict(type=float, help="the return-quantile rule's top share (default 0.2)")),
        ("--validation-tasks", dict(type=int, help="validation tasks played at every checkpoint; the best iterate is exported "
                                    "(0: export the last; default 100)")),
        ("--eval-episodes", dict(type=int, help="frozen test-set episodes played after training for the policy's JSON (0: none; "
                                 f"default the whole set, at most {EVAL_EPISODES})")),
        ("--export", dict(type=path_arg, help="also copy the exported policy to this stem (e.g. models/policies/hm-ddpg-segment2)")),
        ("--threads", dict(type=bounded_int_arg(1, 1024, "threads"), default=1, help="torch threads (default 1: on small CPUs one "
                           "thread per run, runs side by side, is fastest)")),
        ("--no-progress", dict(action="store_true")),
    ]  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    from rl.algorithms import ALGORITHMS
    from rl.noise import NOISES

    p = argparse.ArgumentParser(prog="rl-train", description=__doc__.splitlines()[0])
    p.add_argument("--segment", default=None, help="the move to train on: its number (default 2)")
    p.add_argument("--algo", default=None, help=f"one of {', '.join(ALGORITHMS)} (default hm-ddpg)")
    p.add_argument(
        "--episodes", type=int, help="training episodes (default: the paper's 1000); with --resume a larger budget extends the run"
    )
    p.add_argument("--max-steps", type=int, default=None, help="step limit per episode (default: the paper's 1000)")
    p.add_argument("--seed", type=int, default=None, help="default 0")
    p.add_argument("--noise", default=None, help=f"exploration noise of the DDPG family: {', '.join(NOISES)} (default ou)")
    add_model_dir_option(p, "the cell to train in")
    for flag, keywords in _options():
        p.add_argument(flag, **keywords)
    return p


def _error(msg: str) -> int:
    print(f"rl-train: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.errors import UnknownMoveError
    from planning.files import OutputError, check_writable_dir
    from planning.interrupts import EXIT_INTERRUPTED, interruptible
    from planning.tasks import move_number
    from rl.checkpoint import CheckpointError
    from rl.pipeline import resolve_job, train_and_export
    from rl.policy import command_line, copy_policy
    from rl.training import RUN_OPTIONS, TrainingInterrupted, default_run_dir

    try:
        given = {k: getattr(args, k) for k in RUN_OPTIONS if k != "segment" and getattr(args, k) is not None}
        if args.segment is not None:
            given["segment"] = move_number(args.segment)
        out = args.out or default_run_dir(given)
        config, episodes = resolve_job(
            given, out, resume=args.resume, overwrite=args.overwrite, eval_episodes=args.eval_episodes, command=command_line()
        )
        if args.export is not None:
            check_writable_dir(args.export.parent, what="folder of --export")
    except (FileNotFoundError, OutputError, UnknownMoveError) as exc:
        return _error(str(exc))
    except ValueError as exc:
        return _error(f"{exc} (see rl-train --help)")
    import torch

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
                eval_episodes=episodes,
            )
    except TrainingInterrupted as exc:
        print(f"rl-train: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (FileNotFoundError, ValueError, OutputError, CheckpointError) as exc:
        return _error(str(exc))
    except OSError as exc:  # a full disk, or a folder that became unwritable
        where = f": {exc.filename}" if exc.filename else ""
        print(f"rl-train: error: could not write to {out} ({exc.strerror or exc}{where}); the checkpoints written before are intact: "
              "free space, then continue with --resume.", file=sys.stderr)  # fmt: skip
        return 1
    print("\n".join(job.summary_lines(out, config.segment)))
    if args.export is not None:
        written = copy_policy(job.policy_stem, args.export)
        print(f"exported to {written[0]} and {written[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
