"""``rl-eval``: a trained policy on a frozen test set, and the paper's noise-robustness test.

Prints a table and writes JSON: success rate, mean and SD of episode steps and return, for
the plain policy and (with ``--noise-test``) under each exploration noise (Table 5: 100
episodes per segment and noise). ``--tolerances-mm`` adds the plain policy's success rate had
the goal's position tolerance been looser (same episodes, exact: see
:func:`rl.evaluation.success_rate_within`).
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import add_model_dir_option, bounded_int_arg, path_arg


def build_parser() -> argparse.ArgumentParser:
    from rl.defaults import EVAL_EPISODES, MAX_SEED, NOISE_EPISODES

    p = argparse.ArgumentParser(prog="rl-eval", description=__doc__.splitlines()[0])
    p.add_argument("--policy", type=path_arg, required=True, help="policy stem or .pt file (its .json must be beside it)")
    p.add_argument("--segment", default=None, help="segment to test on (default: the policy's own)")
    add_model_dir_option(
        p, "the cell to test in", "the cell folder the policy file sits in (<cell>/policies/), else the one it was trained in"
    )
    episodes = bounded_int_arg(1, 10**6, "episodes")
    p.add_argument("--episodes", type=episodes, help=f"frozen test-set tasks (default: the whole set, at most {EVAL_EPISODES})")
    p.add_argument("--noise-test", action="store_true", help="also run the robustness test under each noise")
    p.add_argument(
        "--noise-episodes",
        type=episodes,
        help=f"episodes per noise in the robustness test (default {NOISE_EPISODES}, at most the test set's size)",
    )
    p.add_argument("--tolerances-mm", default=None, help="comma-separated looser position tolerances (mm, each at least the toolkit's "
                   "10 mm) at which to count the plain policy's success too, e.g. 15,20,30")  # fmt: skip
    p.add_argument("--max-steps", type=bounded_int_arg(1, 10**7, "steps"), default=1000)
    p.add_argument("--seed", type=bounded_int_arg(0, MAX_SEED, "seed"), default=0)
    p.add_argument("--json", type=path_arg, default=None, help="write the results here")
    p.add_argument("--no-progress", action="store_true")
    return p


def _error(msg: str) -> int:
    print(f"rl-eval: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.errors import CellModelError, UnknownMoveError
    from planning.files import OutputError, check_writable_file, write_json_atomic
    from rl.eval_job import EvalRequest, evaluate_policy_file, parse_tolerances_mm
    from rl.policy import PolicyFileError

    try:
        tolerances_mm = parse_tolerances_mm(args.tolerances_mm)
    except ValueError as exc:
        return _error(f"--tolerances-mm: {exc}")
    request = EvalRequest(
        args.policy,
        args.models,
        args.segment,
        args.episodes,
        args.noise_test,
        args.noise_episodes,
        tolerances_mm,
        args.max_steps,
        args.seed,
    )
    try:
        if args.json is not None:
            check_writable_file(args.json, what="--json file")
        report = evaluate_policy_file(request, notice=lambda line: print(line, file=sys.stderr), progress=not args.no_progress)
    except (PolicyFileError, UnknownMoveError, OutputError, CellModelError, FileNotFoundError, ValueError) as exc:
        return _error(str(exc))
    print("\n".join(report.table_lines()))
    if args.json is not None:
        write_json_atomic(args.json, report.as_json())
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
