"""``rl-sweep``: a grid of trainings (algos x segments x seeds x noises) on Ray, resumable.

The grid comes from a YAML file (``--spec``) or from flags. Each run writes its own folder
under ``--out``; starting the sweep again skips finished runs and resumes unfinished ones.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from planning.cli.options import add_model_dir_option, path_arg
from rl.defaults import EVAL_EPISODES


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def _names(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rl-sweep", description=__doc__.splitlines()[0])
    p.add_argument("--spec", type=path_arg, default=None, help="YAML with algos, segments, seeds, noises, episodes, max_steps, ...")
    p.add_argument("--algos", type=_names, default=None, help="comma-separated, e.g. ddpg,hm1,hm5,hm-ddpg")
    p.add_argument("--segments", type=_ints, default=None, help="comma-separated, e.g. 2")
    p.add_argument("--seeds", type=_ints, default=None, help="comma-separated, e.g. 0,1,2")
    p.add_argument("--noises", type=_names, default=None, help="training noises (default ou)")
    p.add_argument("--episodes", type=int, default=None)
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument("--gamma", type=float, default=None, help="discount factor (default: the paper's 0.99)")
    p.add_argument(
        "--routings", type=_names, default=None, help="routing rules of the HM family, comma-separated (default episode-success)"
    )
    p.add_argument(
        "--saturation-episode",
        type=int,
        default=None,
        help="Bias-Free schedule: episode at which N1 reaches N1max (default 0.75 x episodes)",
    )
    p.add_argument("--eval-episodes", type=int, default=None, help=f"test-set episodes per run (default {EVAL_EPISODES})")
    p.add_argument(
        "--noise-episodes",
        type=int,
        default=None,
        help="robustness-test episodes under each noise, for every run's exported policy (default 100; 0: none)",
    )
    add_model_dir_option(p, "the cell every run trains in")
    p.add_argument("--out", type=path_arg, default=Path("runs/sweep"), help="sweep folder (default runs/sweep)")
    p.add_argument(
        "--address",
        default=None,
        help="join an existing Ray cluster at this address (or set RAY_ADDRESS); its own security applies. "
        "Without it a local Ray is started that listens on loopback only, with token authentication",
    )
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument("--no-ray", action="store_true", help="run the grid sequentially in this process")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from rl.sweep import SweepSpec, run_sweep

    try:
        if args.spec is not None:
            spec = SweepSpec.from_yaml(args.spec)
        elif args.algos and args.segments and args.seeds:
            spec = SweepSpec(algos=args.algos, segments=args.segments, seeds=args.seeds)
        else:
            raise ValueError("give --spec FILE, or --algos, --segments and --seeds.")
        options = (
            "noises",
            "episodes",
            "max_steps",
            "gamma",
            "eval_episodes",
            "noise_episodes",
            "routings",
            "saturation_episode",
            "models",
        )
        spec = replace(spec, **{k: getattr(args, k) for k in options if getattr(args, k) is not None})  # checked again
    except (ValueError, TypeError) as exc:
        print(f"rl-sweep: error: {exc}", file=sys.stderr)
        return 2
    if args.num_cpus is not None and args.num_cpus < 1:
        print(f"rl-sweep: error: --num-cpus must be at least 1, got {args.num_cpus}.", file=sys.stderr)
        return 2
    from planning.files import OutputError, check_writable_dir
    from planning.interrupts import EXIT_INTERRUPTED, interruptible
    from rl.sweep import SweepInterrupted

    try:
        check_writable_dir(args.out, what="--out folder")
        with interruptible():
            outcome = run_sweep(
                spec,
                args.out,
                use_ray=not args.no_ray,
                address=args.address,
                num_cpus=args.num_cpus,
                progress=lambda line: print(line, flush=True),
            )
    except (ValueError, OutputError) as exc:
        print(f"rl-sweep: error: {exc}", file=sys.stderr)
        return 2
    except SweepInterrupted as exc:
        done = exc.outcome
        print(
            f"rl-sweep: interrupted; {len(done.done)} run(s) finished this time, {len(done.skipped)} earlier. Runs that "
            f"were training wrote a checkpoint at their last finished episode: run the same command again to resume.",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    for name, err in outcome.failed.items():
        print(f"rl-sweep: FAILED {name}: {err} (traceback in {args.out / name / 'error.json'})", file=sys.stderr)
    print(f"rl-sweep: {len(outcome.done)} run(s) done, {len(outcome.skipped)} skipped (already finished), {len(outcome.failed)} failed")
    return 1 if outcome.failed else 0


if __name__ == "__main__":
    sys.exit(main())
