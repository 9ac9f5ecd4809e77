"""``plan-compare``'s options, and a resumed run's: the settings it takes from its ``run.json``."""

from __future__ import annotations

import argparse
import os

from planning.cli.meshcat_options import add_meshcat_options
from planning.cli.options import MAX_WORKERS, add_model_dir_option, bounded_int_arg, path_arg, ray_address_arg

#: Worker processes by default: one per core, at most 4 (each loads its own cell and policies).
DEFAULT_WORKERS = max(1, min(4, os.cpu_count() or 1))

#: Shipped defaults: sized so that the whole default run takes well under 2 minutes on 2 cores.
#: Planners stop on their collision-check budgets (machine-independent); the time limit is a
#: safety net that should never bind.
DEFAULT_TRIALS = 20
DEFAULT_TIME_LIMIT = 5.0


#: The options (flag, argparse keywords), in the order of ``--help`` (the cell folder after the
#: first two, the Meshcat server's after the tenth).
_OPTIONS: list[tuple[str, dict]] = [
    ("--segment", dict(default="2", help="the move (segment) to compare on: its number or name (the textile cell: 1 A->B, 2 B->C with "
                       "the bobbin held, 3 C->A), or all (each, one report); default 2")),
    ("--planners", dict(help="comma-separated planner names (default: all registered; see --list-planners)")),
    ("--trials", dict(type=int, default=DEFAULT_TRIALS, help=f"tasks from the frozen test set (default {DEFAULT_TRIALS})")),
    ("--seed", dict(type=int, default=0, help="fixes the tasks chosen and every planner's randomness (default 0)")),
    ("--time-limit", dict(type=float, default=DEFAULT_TIME_LIMIT, help=f"wall-clock safety net per plan, s (default "
                          f"{DEFAULT_TIME_LIMIT}; planners stop on their check budgets first)")),
    ("--simplify", dict(action=argparse.BooleanOptionalAction, default=True, help="shortcut every planner's path with the same "
                        "shortcutter before timing (default on); raw and shortcut lengths are both recorded")),
    ("--timing", dict(default="toppra", help="toppra: time-optimal (default); ruckig: TOPP-RA, then jerk-limited smoothing with "
                      "Ruckig within cell.yaml's jerk_limits, re-checked the same way")),
    ("--out", dict(type=path_arg, help="folder for trials.csv, trials.json, benchmark.db (default: a new "
                   "runs/plan-compare/segment-N-seed-S/<date-time>)")),
    ("--overwrite", dict(action="store_true", help="allow replacing the results already in --out")),
    ("--resume", dict(type=path_arg, metavar="OUT", help="continue the interrupted (or killed) run in OUT with its own settings "
                      "(OUT/run.json): its finished trials are kept, the others run; the files end as an uninterrupted run's (timing "
                      "columns aside). Other options that differ from the run's are refused (--workers, --no-progress may differ)")),
    ("--html", dict(type=path_arg, help="also write a Meshcat replay of one task, every planner that solved it, to this HTML file")),
    ("--meshcat", dict(action="store_true", help="serve the replay live in Meshcat (prints the URL; Ctrl-C ends)")),
    ("--planner-option", dict(action="append", default=[], metavar="PLANNER.OPTION=VALUE", help="an option of one planner over its "
                              "registered ones, e.g. rrtconnect.max_checks=200000 (repeatable; recorded in run.json; a planner's "
                              "options: --list-planners)")),
    ("--register", dict(action="append", default=[], metavar="NAME=MODULE:CLASS", help="register a planner of your own for this run (repeatable)")),
    ("--list-planners", dict(action="store_true", help="list the registered planners and exit")),
    ("--workers", dict(type=bounded_int_arg(1, MAX_WORKERS, "workers"), default=DEFAULT_WORKERS, help=f"workers for the trials, each "
                       f"with its own cell: a local Ray's (a process pool's where Ray is not installed; default {DEFAULT_WORKERS}: this "
                       "machine's cores, at most 4; 1 runs them in this process); records equal a serial run's")),
    ("--address", dict(type=ray_address_arg, help="run the trials on this running Ray cluster (host:port, ray://..., auto; default the "
                       "RAY_ADDRESS variable's): one worker per CPU it has, each with the same models/ (see docs/cluster.md); without it, "
                       "--workers > 1 starts a local Ray on loopback only (a process pool where Ray is not installed)")),
    ("--no-progress", dict(action="store_true", help="no progress bar")),
]  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="plan-compare", description="``plan-compare``: every planner on the same tasks of one segment, measured the same way."
    )
    for flag, keywords in _OPTIONS[:2]:
        p.add_argument(flag, **keywords)
    add_model_dir_option(p)
    for flag, keywords in _OPTIONS[2:10]:
        p.add_argument(flag, **keywords)
    add_meshcat_options(p)
    for flag, keywords in _OPTIONS[10:]:
        p.add_argument(flag, **keywords)
    return p


#: The options a resumed run takes from its run.json (dest, run.json key).
_RESUMED = (
    ("segment", "segment"),
    ("planners", "planners"),
    ("trials", "trials"),
    ("seed", "seed"),
    ("time_limit", "time_limit"),
    ("simplify", "simplify"),
    ("timing", "timing"),
    ("models", "models"),
    ("register", "register"),
)


def take_resumed_settings(args) -> str | None:
    """Set ``args`` from the run.json of ``args.resume``; an error message when an option given
    differs from the run's, or the folder holds no run."""
    from planning.compare.session import RunSpec, SessionError

    try:
        spec = RunSpec.read(args.resume).to_json()
    except SessionError as exc:
        return str(exc)
    defaults = build_parser().parse_args([])
    if args.out is not None and args.out != args.resume:
        return f"--out {args.out} differs from --resume {args.resume}: a resumed run writes into its own folder."
    if args.overwrite:
        return "--overwrite and --resume contradict each other: --resume keeps the finished trials."
    wanted = {"planners": lambda v: ",".join(v), "models": lambda v: v}
    for dest, key in _RESUMED:
        given, theirs = getattr(args, dest), spec[key]
        if dest == "planners" and given is not None:
            given = given.split(",")
        if dest == "models" and given is not None:
            given = str(given)
        if given != getattr(defaults, dest) and str(given) != str(theirs) and given != theirs:
            return f"--{dest.replace('_', '-')} {given} differs from the run's {theirs} ({args.resume}/run.json); leave it out to resume."
    for dest, key in _RESUMED:
        value = spec[key]
        setattr(args, dest, wanted[dest](value) if dest in wanted and value is not None else value)
    theirs = spec.get("planner_options", {})
    try:
        given = planner_options(args.planner_option)
    except ValueError as exc:
        return str(exc)
    if args.planner_option and given != theirs:
        return f"--planner-option {' '.join(args.planner_option)} differs from the run's {theirs} ({args.resume}/run.json); leave it out to resume."
    args.planner_option = [f"{name}.{key}={value}" for name, options in theirs.items() for key, value in options.items()]
    args.out = args.resume
    return None


def planner_options(given: list[str]) -> dict[str, dict]:
    """``--planner-option`` values as options by planner (a value read as YAML: 200000, 0.5,
    true, null for None (an option's "none": ``aorrtc.refine_checks=null``), a word).

    Raises:
        ValueError: a value that is not ``PLANNER.OPTION=VALUE``, or an option given twice.
    """
    import yaml

    out: dict[str, dict] = {}
    for text in given:
        head, eq, value = text.partition("=")
        planner, dot, option = head.strip().partition(".")
        if not (eq and dot and planner and option.strip() and value.strip()):
            raise ValueError(f"--planner-option takes PLANNER.OPTION=VALUE (e.g. rrtconnect.max_checks=200000), got {text!r}.")
        options = out.setdefault(planner, {})
        if option.strip() in options:
            raise ValueError(f"--planner-option {planner}.{option.strip()} is given twice.")
        parsed = yaml.safe_load(value)
        options[option.strip()] = parsed if parsed is None or isinstance(parsed, (bool, int, float)) else value.strip()
    return out
