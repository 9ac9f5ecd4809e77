"""A comparison of planners: every named planner on the same tasks of a move, trial after trial
through :func:`planning.compare.harness.run_trial`, in this process or on workers
(:mod:`planning.compare.backends`) with the same records. Ctrl-C stops it between trials and
keeps the finished ones (:attr:`Comparison.interrupted`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from contextlib import ExitStack

from planning.cell.model import Cell
from planning.compare.backends import parallel_trials
from planning.compare.harness import TrialContext, failed_record, load_planners, select_tasks
from planning.compare.records import Comparison, TrialRecord, WorkerLost
from planning.compare.settings import ComparisonSettings, SettingsError
from planning.failures import FailureKind
from planning.pipeline.timing import TimedPath
from planning.planners.registry import check_planner_names, check_planner_options, planner_entry
from planning.tasks import Task


def run_comparison(
    cell: Cell,
    planner_names: list[str],
    *,
    segment: int,
    trials: int,
    seed: int,
    time_limit: float,
    simplify: bool,
    progress: bool = True,
    on_record: Callable[[TrialRecord], None] | None = None,
    workers: int = 1,
    timing: str = "toppra",
) -> Comparison:
    """Run every named planner on the same ``trials`` tasks of ``segment``: the settings as
    keywords, checked as a :class:`ComparisonSettings` (see :func:`compare_planners`).

    Raises:
        KeyError: a planner name is not registered (the message lists the valid ones).
        SettingsError: a setting out of range (:class:`ComparisonSettings`); ValueError: more
            trials than the test set holds, no planner named, or a name given twice (its
            trials would count twice).
    """
    settings = ComparisonSettings(trials=trials, seed=seed, time_limit=time_limit, simplify=simplify, timing=timing, workers=workers)
    return compare_planners(cell, planner_names, segment, settings, progress=progress, on_record=on_record)


def _check_planners(planner_names: list[str], settings: ComparisonSettings) -> None:
    """Fail fast, before any work: unknown or repeated names (KeyError, ValueError), options for
    a planner the run does not plan with, or options a planner does not take (ValueError)."""
    check_planner_names(planner_names)
    for name in planner_names:
        planner_entry(name)
    strays = sorted(set(settings.planner_options) - set(planner_names))
    if strays:
        raise ValueError(
            f"options are given for {', '.join(strays)}, which this run does not plan with (it plans with {', '.join(planner_names)})."
        )
    for name, options in settings.planner_options.items():
        check_planner_options(name, options)


def compare_planners(
    cell: Cell,
    planner_names: list[str],
    segment: int,
    settings: ComparisonSettings,
    *,
    progress: bool = True,
    on_record: Callable[[TrialRecord], None] | None = None,
    finished: Iterable[TrialRecord] = (),
) -> Comparison:
    """Run every named planner on the same ``settings.trials`` tasks of ``segment``.

    ``on_record`` is called with each record as its trial finishes (e.g.
    :meth:`ResultWriter.append`). Ctrl-C between or during trials ends the run early with the
    finished trials kept and :attr:`Comparison.interrupted` set. ``finished`` holds the records
    of trials an interrupted run of the same settings already made (``plan-compare
    --resume``): they are kept as they are (handed to ``on_record`` first) and only the other
    trials run, so the records are an uninterrupted run's (timing columns aside; their
    trajectories are not kept for a replay).

    ``settings.workers`` > 1 (or a cluster ``settings.address``) runs the trials on workers
    (:mod:`planning.compare.backends`: Ray actors, or a process pool where Ray is not installed),
    each with a :class:`Cell` of its own from the same model folder and the same registry; every
    trial's seed comes from ``(seed, trial)`` alone, so the records are those of a serial run
    (apart from the timing columns, and PRM, which is not seed-deterministic), in the same order.

    Raises:
        KeyError: a planner name is not registered (the message lists the valid ones).
        ValueError: more trials than the test set holds, no planner named, a name given twice, or
            options for a planner the run does not plan with.
    """
    seg = cell.config.move(int(segment)).number  # UnknownMoveError lists the cell's moves
    _check_planners(planner_names, settings)
    tasks = select_tasks(seg, settings.trials, settings.seed, cell=cell)
    done = _finished_by_trial(finished, planner_names, tasks, cell.fingerprint)
    remaining = len(planner_names) * len(tasks) - len(done)
    parallel = remaining > 0 and (settings.workers > 1 or settings.address is not None)
    stack = ExitStack()
    try:
        run_jobs = _open_workers(stack, cell, planner_names, int(seg), settings, remaining) if parallel else None
        planners, unavailable = load_planners(cell, planner_names, int(seg), settings.planner_options)
    except BaseException:  # Ctrl-C while loading: the workers go too
        stack.close()
        raise
    result = Comparison(
        int(seg), int(settings.seed), float(settings.time_limit), bool(settings.simplify), [], unavailable,
        {p.name: p.describe() for p in planners}, tasks, {}, timing=settings.timing, models=str(cell.config.model_dir),
        cell_fingerprint=cell.fingerprint,
    )  # fmt: skip
    t_start = time.perf_counter()
    bar = _progress_bar(len(planners) * len(tasks), len(done), int(seg)) if progress else None
    for rec in done.values():
        result.records.append(rec)
        if on_record is not None:
            on_record(rec)
    outcomes: Iterable[tuple[tuple[str, int], tuple[TrialRecord, TimedPath | None]]]
    try:
        if run_jobs is not None and planners and tasks:
            # Task by task, so the slow planners' trials spread over the workers; the records are
            # put back in the serial order at the end.
            by_task = [(p.name, k) for k in range(len(tasks)) for p in planners if (p.name, k) not in done]
            outcomes = run_jobs(by_task)
        else:
            context = TrialContext(cell, {p.name: p for p in planners}, tasks, settings)
            outcomes = (((p.name, k), context.run(p.name, k)) for p in planners for k in range(len(tasks)) if (p.name, k) not in done)
        _take_outcomes(result, outcomes, settings, on_record, bar)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        stack.close()
        if bar is not None:
            bar.close()
        result.wall_time = time.perf_counter() - t_start
        order = {p.name: i for i, p in enumerate(planners)}
        result.records.sort(key=lambda r: (order.get(r.planner, len(order)), r.trial))
    return result


def _progress_bar(total: int, done: int, segment: int):
    """The run's progress bar (tqdm), started at the trials already done."""
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=f"segment {segment}", unit="trial", leave=False)


def _open_workers(stack: ExitStack, cell: Cell, names: list[str], segment: int, settings: ComparisonSettings, jobs: int):
    """The workers for ``jobs`` trials (:func:`planning.compare.backends.parallel_trials`), closed with ``stack``."""
    try:
        return stack.enter_context(parallel_trials(str(cell.config.model_dir), names, segment, settings, jobs, backend=settings.backend))
    except ValueError as exc:
        raise SettingsError("backend", str(exc)) from None


def _take_outcomes(result: Comparison, outcomes: Iterable, settings: ComparisonSettings, on_record, bar) -> None:
    """Add each trial's record (a failed one for a worker lost) and trajectory to ``result`` as it comes."""
    for (name, k), outcome in outcomes:
        if isinstance(outcome, WorkerLost):
            task = result.tasks[k]
            rec, traj = failed_record(name, task, k, settings.seed, result.cell_fingerprint, FailureKind.WORKER_LOST, outcome.message), None
        else:
            rec, traj = outcome
        result.records.append(rec)
        if traj is not None:
            result.trajectories[(name, k)] = traj
        if on_record is not None:
            on_record(rec)
        if bar is not None:
            bar.set_postfix_str(name)
            bar.update(1)


def _finished_by_trial(
    finished: Iterable[TrialRecord], names: list[str], tasks: list[Task], fingerprint: str
) -> dict[tuple[str, int], TrialRecord]:
    """``finished`` by (planner, trial), each checked to be a trial of this run, made in the cell
    whose fingerprint is ``fingerprint``.

    Raises:
        ValueError: a record of another cell, planner, trial or task, or one trial twice.
    """
    done: dict[tuple[str, int], TrialRecord] = {}
    for rec in finished:
        if rec.cell_fingerprint != fingerprint:
            made = f"in the cell with fingerprint {rec.cell_fingerprint}" if rec.cell_fingerprint else "before records named their cell"
            raise ValueError(
                f"a finished record ({rec.planner}, trial {rec.trial}) was made {made}; this cell's fingerprint is {fingerprint}: "
                f"records of one cell are no evidence for another. Start a new run (another --out, or --overwrite)."
            )
        key = (rec.planner, int(rec.trial))
        if rec.planner not in names or not 0 <= key[1] < len(tasks) or tasks[key[1]].task_id != rec.task_id:
            raise ValueError(
                f"a finished record ({rec.planner}, trial {rec.trial}, task {rec.task_id}) is not a trial of this run: "
                f"the records to resume were made with other settings."
            )
        if key in done:
            raise ValueError(f"two finished records of {rec.planner} trial {rec.trial}.")
        done[key] = rec
    return done
