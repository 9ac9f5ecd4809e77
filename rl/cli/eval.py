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

from planning.cli.options import add_model_dir_option, path_arg

#: Test-set episodes by default: the whole set, at most this many (``rl.pipeline.EVAL_EPISODES``,
#: not imported: that would load torch before ``--help``).
EVAL_EPISODES = 500
#: Episodes per noise by default (Table 5's 100), at most the test set's size.
NOISE_EPISODES = 100


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rl-eval", description=__doc__.splitlines()[0])
    p.add_argument("--policy", type=path_arg, required=True, help="policy stem or .pt file (its .json must be beside it)")
    p.add_argument("--segment", default=None, help="segment to test on (default: the policy's own)")
    add_model_dir_option(
        p, "the cell to test in", "the cell folder the policy file sits in (<cell>/policies/), else the one it was trained in"
    )
    p.add_argument("--episodes", type=int, default=None, help=f"frozen test-set tasks (default: the whole set, at most {EVAL_EPISODES})")
    p.add_argument("--noise-test", action="store_true", help="also run the robustness test under each noise")
    p.add_argument(
        "--noise-episodes",
        type=int,
        default=None,
        help=f"episodes per noise in the robustness test (default {NOISE_EPISODES}, at most the test set's size)",
    )
    p.add_argument(
        "--tolerances-mm",
        default=None,
        help="comma-separated looser position tolerances (mm, each at least the toolkit's 10 mm) at which to "
        "count the plain policy's success too, e.g. 15,20,30",
    )
    p.add_argument("--max-steps", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=path_arg, default=None, help="write the results here")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.cell import TextileCell
    from planning.errors import CellModelError, UnknownSegmentError
    from planning.files import OutputError, check_writable_file, write_json_atomic
    from planning.tasks import load_test_set
    from rl.evaluation import noise_robustness, play_test_set, success_rate_within, summarize_episodes
    from rl.policy import PolicyFileError, load_policy, policy_files
    from rl.policy_files import check_policy_cell, policy_cell_folder

    for name in ("episodes", "noise_episodes"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            print(f"rl-eval: error: --{name.replace('_', '-')} must be at least 1, got {getattr(args, name)}.", file=sys.stderr)
            return 2
    try:
        tolerances_mm = _parse_tolerances_mm(args.tolerances_mm)
    except ValueError as exc:
        print(f"rl-eval: error: --tolerances-mm: {exc}", file=sys.stderr)
        return 2
    if args.max_steps < 1:
        print(f"rl-eval: error: --max-steps must be at least 1, got {args.max_steps}.", file=sys.stderr)
        return 2
    from rl.training import MAX_SEED

    if not 0 <= args.seed <= MAX_SEED:
        print(f"rl-eval: error: --seed must be from 0 to {MAX_SEED}, got {args.seed}.", file=sys.stderr)
        return 2
    try:
        if args.json is not None:
            check_writable_file(args.json, what="--json file")
        policy = load_policy(args.policy)
        folder = args.models or policy_cell_folder(policy.source) or policy.meta["provenance"].get("models")
        cell = TextileCell(folder)
        print(f"cell {cell.config.model_dir} (fingerprint {cell.fingerprint})", file=sys.stderr)
        seg = cell.config.move(args.segment if args.segment is not None else policy.meta["provenance"].get("segment", 2)).number
        check_policy_cell(policy, policy_files(args.policy)[0], cell, seg, str(policy.meta["provenance"].get("algo", "hm-ddpg")))
        size = len(load_test_set(seg, cell=cell))
        args.episodes = min(size, EVAL_EPISODES) if args.episodes is None else args.episodes
        args.noise_episodes = min(size, NOISE_EPISODES) if args.noise_episodes is None else args.noise_episodes
        for name in ("episodes", "noise_episodes"):
            if getattr(args, name) > size:
                raise ValueError(
                    f"--{name.replace('_', '-')} must be from 1 to {size} (the tasks of the test set), got {getattr(args, name)}."
                )
    except (PolicyFileError, UnknownSegmentError, OutputError, CellModelError, FileNotFoundError, ValueError) as exc:
        print(f"rl-eval: error: {exc}", file=sys.stderr)
        return 2
    try:
        episodes = play_test_set(
            policy, seg, episodes=args.episodes, seed=args.seed, max_steps=args.max_steps, cell=cell, progress=not args.no_progress
        )
        rows = [summarize_episodes(seg, "none", episodes)]
        within = {f"{t:g}": success_rate_within(episodes, t / 1000.0) for t in tolerances_mm}
        if args.noise_test:
            rows += noise_robustness(
                policy,
                seg,
                episodes=args.noise_episodes,
                seed=args.seed,
                max_steps=args.max_steps,
                cell=cell,
                progress=not args.no_progress,
            )[1:]
    except ValueError as exc:
        print(f"rl-eval: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{'noise':10s} {'episodes':>8s} {'success':>8s} {'collide':>8s} {'steps mean':>10s} {'steps SD':>9s} {'return mean':>11s} {'return SD':>9s}"
    )
    for r in rows:
        print(
            f"{r.noise:10s} {r.episodes:8d} {r.success_rate:8.1%} {r.collision_rate:8.1%} {r.steps_mean:10.1f} "
            f"{r.steps_sd:9.1f} {r.return_mean:11.2f} {r.return_sd:9.2f}"
        )
    for t, rate in within.items():
        print(f"success within {t} mm (no noise, same episodes): {rate:.1%}")
    if args.json is not None:
        doc = {"policy": str(args.policy), "segment": seg, "results": [r.as_dict() for r in rows]}
        if within:
            doc["success_within_mm"] = within
        write_json_atomic(args.json, doc)
        print(f"wrote {args.json}")
    return 0


def _parse_tolerances_mm(text: str | None) -> list[float]:
    """``"15,20"`` -> [15.0, 20.0] (mm); each at least the toolkit's position tolerance."""
    from planning.tasks import POSITION_TOLERANCE

    if text is None:
        return []
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"expected comma-separated numbers of millimetres, got {text!r}.") from None
    floor_mm = POSITION_TOLERANCE * 1000.0
    bad = [v for v in values if not (v >= floor_mm and v < float("inf"))]
    if bad:
        raise ValueError(
            f"each tolerance must be at least the toolkit's {floor_mm:g} mm (episodes end there) and finite, "
            f"got {', '.join(f'{v:g}' for v in bad)}."
        )
    return values


if __name__ == "__main__":
    sys.exit(main())
