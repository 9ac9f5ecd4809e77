"""Where a comparison's trials run when not in this process: Ray (a local Ray on loopback only,
or a cluster joined with ``address``), or, where Ray is not installed, a pool of spawned
processes. Each worker keeps its own :class:`planning.compare.harness.TrialContext` (its cell,
its loaded planners, the tasks) between trials; every trial's seed comes from ``(seed, trial)``
alone, so any backend gives the records of a serial run (timing columns aside).

:func:`parallel_trials` is a context manager: it starts the workers (they load their cells while
the caller loads its own), and yields a function that runs a list of ``(planner, trial)`` jobs
and yields each job with its outcome as it finishes.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from planning.compare.records import WorkerLost
from planning.compare.settings import BACKENDS

#: The backends by name: ``auto`` is Ray where it is installed, else the process pool.

Job = tuple[str, int]
Outcomes = Callable[[list[Job]], Iterator[tuple[Job, Any]]]


def ray_installed() -> bool:
    """Whether Ray can be imported here (``pip install .[cluster]``)."""
    return importlib.util.find_spec("ray") is not None


def choose_backend(backend: str, address: str | None) -> str:
    """``"ray"`` or ``"pool"`` for a run of more than one worker (or any run with ``address``).

    Raises:
        ValueError: ``ray`` (or an address) asked for where Ray is not installed, or an unknown
            backend.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}.")
    if address and backend == "pool":
        raise ValueError("a cluster address needs the ray backend, not the process pool.")
    if backend == "ray" or address:
        if not ray_installed():
            raise ValueError("Ray is not installed: pip install '.[cluster]' (or run without --address).")
        return "ray"
    if backend == "auto":
        return "ray" if ray_installed() else "pool"
    return "pool"


@contextmanager
def parallel_trials(model_dir: str, names: list[str], segment: int, settings, jobs: int, *, backend: str = "auto") -> Iterator[Outcomes]:
    """Workers for ``jobs`` trials (at most ``settings.workers`` of them; on a cluster, one per
    CPU it has), each with a :class:`~planning.compare.harness.TrialContext` built from
    ``model_dir``, this process's planner registry, ``names``, ``segment`` and ``settings``.

    Yields a function that runs its ``(planner, trial)`` jobs on them and yields
    ``(job, (record, trajectory))`` as each finishes (Ray: in the order they finish; the pool: in
    the jobs' order). The workers stop when the block ends (Ctrl-C included).
    """
    from planning.planners.registry import registry_snapshot

    entries = dict(registry_snapshot())
    kind = choose_backend(backend, settings.address)
    if kind == "pool":
        with _pool(model_dir, entries, names, segment, settings, jobs) as run:
            yield run
    else:
        with _ray(model_dir, entries, names, segment, settings, jobs) as run:
            yield run


@contextmanager
def _pool(model_dir: str, entries: dict, names: list[str], segment: int, settings, jobs: int) -> Iterator[Outcomes]:
    import multiprocessing as mp

    import planning.compare.harness as harness

    pool = mp.get_context("spawn").Pool(
        max(1, min(int(settings.workers), jobs)),
        initializer=harness._worker_init,
        initargs=(model_dir, entries, list(names), int(segment), settings),
    )
    try:
        yield lambda todo: zip(todo, pool.imap(harness._worker_trial, todo))
    finally:
        pool.terminate()
        pool.join()


#: Jobs each Ray actor holds at once: the next one waits in the actor's queue while it runs
#: one, so it does not idle for the round trip through the driver between trials (the process
#: pool's workers take their next job from its queue the same way).
JOBS_IN_FLIGHT = 2
#: A trial whose worker died is run again on a fresh worker this many times before it is
#: recorded as ``worker_lost`` (the run goes on either way).
WORKER_RETRIES = 1


class TrialActor:
    """A Ray actor holding one :class:`~planning.compare.harness.TrialContext`."""

    def __init__(self, model_dir: str, entries: dict, names: list[str], segment: int, settings, sys_path: list[str]) -> None:
        import sys

        from planning.compare.harness import worker_context

        # Where the driver imports from (a planner registered from a folder of its own), as a
        # spawned pool worker would: entries this node lacks are skipped by Python's import.
        sys.path[:0] = [p for p in sys_path if p not in sys.path]

        self.context = worker_context(model_dir, entries, names, segment, settings)

    def run(self, name: str, k: int):
        """Trial ``k`` of planner ``name``: ``(record, trajectory)``."""
        return self.context.run(name, k)


@contextmanager
def _ray(model_dir: str, entries: dict, names: list[str], segment: int, settings, jobs: int) -> Iterator[Outcomes]:
    import sys

    from planning.local_ray import ray_session

    workers = int(settings.workers)
    with ray_session(address=settings.address, num_cpus=workers, notice=lambda m: print(m, file=sys.stderr)) as ray:
        if settings.address:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        actor_class = ray.remote(num_cpus=1)(TrialActor)

        def start_actor():
            return actor_class.remote(model_dir, entries, list(names), int(segment), settings, list(sys.path))

        actors = [start_actor() for _ in range(max(1, min(workers, jobs)))]

        def run(todo: list[Job]) -> Iterator[tuple[Job, Any]]:
            queue = list(reversed(todo))
            retries: list[Job] = []  # jobs whose worker died: each runs again alone on a worker
            pending: dict[Any, tuple[Any, Job]] = {}
            deaths: dict[Job, int] = {}
            alone: set[Job] = set()

            def submit(actor) -> None:
                held = [job for a, job in pending.values() if a is actor]
                if any(job in alone for job in held) or len(held) >= JOBS_IN_FLIGHT:
                    return  # it runs a retried job, which has it to itself, or its queue is full
                if retries:
                    if not held:  # a job that only shared the dead worker's queue passes alone; the one that kills its worker dies again
                        job = retries.pop(0)
                        alone.add(job)
                        pending[actor.run.remote(*job)] = (actor, job)
                    return
                if queue:
                    job = queue.pop()
                    pending[actor.run.remote(*job)] = (actor, job)

            for _ in range(JOBS_IN_FLIGHT):
                for actor in actors:
                    submit(actor)
            while pending:  # every completion refills the workers' queues, so a queued job always has one
                ready, _ = ray.wait(list(pending), num_returns=1)
                actor, job = pending.pop(ready[0])
                alone.discard(job)
                try:
                    outcome = ray.get(ready[0])
                except ray.exceptions.RayActorError as exc:  # its worker died (killed, out of memory, a crash)
                    deaths[job] = deaths.get(job, 0) + 1
                    if any(a is actor for a in actors):  # replaced once (its other jobs fail the same way)
                        actors[next(i for i, a in enumerate(actors) if a is actor)] = actor = start_actor()
                    if deaths[job] <= WORKER_RETRIES:
                        retries.append(job)
                        for a in actors:
                            submit(a)
                        continue
                    outcome = WorkerLost(f"its worker died running it {deaths[job]} times ({type(exc).__name__}: {str(exc)[:200]})")
                for a in actors:
                    submit(a)
                yield job, outcome

        try:
            yield run
        finally:
            for actor in actors:
                ray.kill(actor)
