"""One training job end to end: train (or resume), select the iterate, export it, evaluate it.

``rl-train`` and every cell of ``rl-sweep`` run this one function; they differ only in which
iterate they export (``selection``) and how much they evaluate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from planning.cell.model import Cell
from rl.defaults import EVAL_EPISODES
from rl.evaluation import EvalSummary, evaluate, noise_robustness
from rl.policy import export_policy, load_policy, update_provenance
from rl.training import TrainConfig, TrainingRun, TrainResult, config_from_options, current_fingerprint, load_config, train

#: Which iterate a job exports: ``best``, the best validated one (the last where the run has
#: no validation or none was recorded); ``last``, the final one.
SELECTIONS = ("best", "last")


@dataclass
class JobResult:
    """What :func:`train_and_export` made: the training, the exported policy's file stem
    (``<stem>.pt`` and ``<stem>.json``), the iterate it holds, and its evaluations."""

    training: TrainResult
    policy_stem: Path
    selected_iterate: dict
    test_set: EvalSummary | None = None
    noise_robustness: list[EvalSummary] = field(default_factory=list)

    def summary_lines(self, out: Path, segment: int) -> list[str]:
        """What ``rl-train`` prints of it: the training, the iterate exported, the test set, the files."""
        t, selected, stem = self.training, self.selected_iterate, self.policy_stem
        lines = [f"trained {t.episodes} episodes ({t.timesteps} steps this session, {t.seconds:.0f} s); run folder {out}"]
        if selected.get("rule") != "last":
            lines.append(
                f"exported the best validated iterate: episode {selected['episode']}, "
                f"validation success {selected['success_rate']:.1%} on {selected['episodes']} tasks"
            )
        if self.test_set is not None:
            s = self.test_set
            lines.append(
                f"test set (segment {segment}, {s.episodes} tasks): success {s.success_rate:.1%}, steps {s.steps_mean:.1f} +- {s.steps_sd:.1f}"
            )
        lines.append(f"policy: {stem}.pt, {stem}.json")
        return lines


def test_set_size(config: TrainConfig, cell: Cell | None = None) -> int:
    """How many tasks the frozen test set of the run's cell and segment holds (``cell``: that
    cell, when it is built already).

    Raises:
        FileNotFoundError: the cell has no test set for the segment (the message says how to make one).
        planning.cell.fingerprint.StaleArtifactError: its test set was made for another cell.
    """
    from planning.tasks import load_test_set

    return len(load_test_set(config.segment, cell=cell if cell is not None else config.make_cell()))


def check_job(
    *,
    selection: str = "best",
    resume: bool = False,
    overwrite: bool = False,
    eval_episodes: int = 0,
    noise_episodes: int = 0,
    test_set_size: int | None = None,
) -> None:
    """Raise ValueError for a job :func:`train_and_export` cannot do, before any work: an
    unknown ``selection``, ``resume`` with ``overwrite``, or more evaluation episodes than the
    test set has tasks (``test_set_size``; the shipped sets' 500 when not given)."""
    from planning.tasks import TEST_SET_SIZE

    size = TEST_SET_SIZE if test_set_size is None else test_set_size
    if selection not in SELECTIONS:
        raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {selection!r}.")
    if resume and overwrite:
        raise ValueError("resume and overwrite exclude each other: continue the run in its folder, or replace it.")
    for name, n in (("eval_episodes", eval_episodes), ("noise_episodes", noise_episodes)):
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= size:
            raise ValueError(f"{name} must be from 0 to {size} (the test set's size), got {n!r}.")


def resolve_job(
    given: dict, out: Path, *, resume: bool = False, overwrite: bool = False, eval_episodes: int | None = None, command: str = ""
) -> tuple[TrainConfig, int]:
    """The job ``rl-train`` asks for, checked before any work: the run's :class:`TrainConfig`
    (a new run's from ``given``, options of :data:`rl.training.RUN_OPTIONS`; a resumed run's
    own, from ``out/config.json``, which ``given`` must agree with but for a larger episode
    budget) and the test-set episodes to evaluate the exported policy on (``None``: the whole
    set, at most :data:`EVAL_EPISODES`).

    Raises:
        ValueError: as :func:`check_job`, or a setting :func:`rl.training.config_from_options` refuses.
        FileNotFoundError: a resumed run without its config, or a cell without a test set.
    """
    check_job(resume=resume, overwrite=overwrite)  # before the run's files are read
    saved = load_config(out / "config.json") if resume else None
    config = config_from_options(given, saved=saved, command=command)
    size = None
    if eval_episodes is None or eval_episodes > 0:
        size = test_set_size(config)
        eval_episodes = min(EVAL_EPISODES, size) if eval_episodes is None else eval_episodes
    check_job(resume=resume, overwrite=overwrite, eval_episodes=eval_episodes, test_set_size=size)
    return config, eval_episodes


def train_and_export(
    config: TrainConfig,
    out: Path,
    *,
    selection: str = "best",
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    eval_episodes: int = 0,
    noise_episodes: int = 0,
) -> JobResult:
    """Train ``config`` in ``out`` (see :func:`rl.training.train`), export the ``selection``
    iterate to ``out/policy.{pt,json}`` with its provenance, then play it deterministically on
    ``eval_episodes`` test-set tasks (recorded in the policy's JSON) and on ``noise_episodes``
    tasks under each exploration noise (the paper's Table 5), all with the run's seed and step
    limit.

    Raises what :func:`rl.training.train` raises, and ValueError from :func:`check_job`.
    """
    cell = config.make_cell() if eval_episodes > 0 or noise_episodes > 0 else None  # the evaluations' cell
    size = test_set_size(config, cell) if cell is not None else None
    check_job(
        selection=selection,
        resume=resume,
        overwrite=overwrite,
        eval_episodes=eval_episodes,
        noise_episodes=noise_episodes,
        test_set_size=size,
    )
    res = train(config, out, resume=resume, overwrite=overwrite, progress=progress)
    config = res.config or config  # when resumed: the run's saved config, with every command that made it
    selected = None
    if selection == "best" and config.validation_tasks > 0:
        selected = TrainingRun(Path(out), config).load_best(res.model)
    if selected is None:
        selected = {"episode": res.episodes, "rule": "last"}
    stem = Path(out) / "policy"
    export_policy(
        res.model,
        stem,
        {
            "command": config.command,
            "seed": config.seed,
            "algo": config.algo,
            "segment": config.segment,
            "episodes": res.episodes,
            "max_steps": config.max_steps,
            "noise": config.noise,
            "models": config.models,
            "cell_fingerprint": config.cell_fingerprint or current_fingerprint(config.models),
            "hyperparameters": config.to_dict()["hp"],
            "selected_iterate": selected,
        },
    )
    job = JobResult(res, stem, selected)
    if eval_episodes > 0 or noise_episodes > 0:
        policy = load_policy(stem)
        if eval_episodes > 0:
            job.test_set = evaluate(
                policy, config.segment, episodes=eval_episodes, seed=config.seed, max_steps=config.max_steps, cell=cell, progress=progress
            )
            update_provenance(stem, test_set=job.test_set.as_dict())
        if noise_episodes > 0:
            job.noise_robustness = noise_robustness(
                policy, config.segment, episodes=noise_episodes, seed=config.seed, max_steps=config.max_steps, cell=cell
            )
    return job
