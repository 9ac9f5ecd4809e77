"""Sweeps: a grid of training runs (algorithms x segments x seeds x noises), on Ray or in-process.

Each cell of the grid is one run folder under the sweep's folder, named
``<algo>-segment<N>-seed<S>-<noise>``, holding what ``rl-train`` writes plus:

- ``result.json``: written atomically when the run is finished (training, export, test-set
  evaluation, and the noise-robustness test of the exported policy). A run with it is skipped when
  the sweep is started again. ``seconds_this_session`` is the wall time of the last session only
  (training, export and tests): a resumed run (``resumed`` true) took longer in all.
- ``error.json``: the exception and traceback of a run that failed; the sweep goes on, reports
  it, and retries it the next time.

A run interrupted half-way (its process killed) resumes from its newest checkpoint. With Ray
installed (``pip install .[cluster]``) each run is a Ray task; ``address`` joins an existing
cluster, otherwise a local Ray with the machine's cores is started. Without Ray the grid runs
sequentially in this process, with the same outputs.
"""

from __future__ import annotations

import itertools
import json
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from planning.files import write_json_atomic
from rl.algorithms import ALGORITHMS, Hyperparameters
from rl.defaults import CHECKPOINT_EVERY, EVAL_EPISODES, NOISE_EPISODES
from rl.env import MAX_STEPS
from rl.noise import NOISES


@dataclass
class SweepSpec:
    """The grid and the per-run budget."""

    algos: list[str]
    segments: list[int]
    seeds: list[int]
    noises: list[str] = field(default_factory=lambda: ["ou"])
    episodes: int = 1000
    max_steps: int = MAX_STEPS
    checkpoint_every: int = CHECKPOINT_EVERY
    eval_episodes: int = EVAL_EPISODES
    noise_episodes: int = NOISE_EPISODES
    learning_starts: int = Hyperparameters.learning_starts
    gamma: float = Hyperparameters.gamma
    routings: list[str] = field(default_factory=lambda: ["episode-success"])
    saturation_episode: int | None = None  # Bias-Free N1 reaches N1max here; None: 0.75 x episodes
    models: str | None = None  # the cell folder every run trains in (absolute); None: the shipped cell

    def __post_init__(self) -> None:
        from rl.defaults import MAX_SEED

        def is_int(v) -> bool:
            return isinstance(v, int) and not isinstance(v, bool)

        from rl.memory import ROUTINGS

        for name, kind in (("algos", str), ("segments", int), ("seeds", int), ("noises", str), ("routings", str)):
            v = getattr(self, name)
            if not isinstance(v, (list, tuple)) or not all(is_int(x) if kind is int else isinstance(x, str) for x in v):
                what = "whole numbers" if kind is int else "names"
                raise ValueError(f"{name} must be a list of {what}, e.g. {name}: {[0, 1] if kind is int else ['hm-ddpg']}; got {v!r}.")
        for name in ("episodes", "max_steps", "checkpoint_every", "eval_episodes", "noise_episodes", "learning_starts"):
            v = getattr(self, name)
            if not is_int(v) or v < 0:
                raise ValueError(f"{name} must be a whole number >= 0, got {v!r}.")
        if isinstance(self.gamma, bool) or not isinstance(self.gamma, (int, float)):
            raise ValueError(f"gamma must be a number in (0, 1], got {self.gamma!r}.")
        if self.models is not None:
            if not isinstance(self.models, (str, Path)) or not (Path(self.models) / "cell.yaml").is_file():
                raise ValueError(f"models {self.models!r} is no cell folder: it holds no cell.yaml (give the folder of your cell).")
            self.models = str(Path(self.models).resolve())
        from rl.pipeline import check_job, test_set_size

        size = None
        if self.eval_episodes > 0 or self.noise_episodes > 0:
            from planning.cell.fingerprint import StaleArtifactError
            from rl.training import TrainConfig

            try:  # the smallest test set of the grid's segments in its cell; one made for another cell is refused
                size = min(test_set_size(TrainConfig(segment=s, algo="ddpg", episodes=1, models=self.models)) for s in self.segments)
            except StaleArtifactError:
                raise
            except (FileNotFoundError, ValueError):
                size = None  # reported by the segment and cell checks, or by the run
        check_job(selection="last", eval_episodes=self.eval_episodes, noise_episodes=self.noise_episodes, test_set_size=size)
        bad_seeds = [x for x in self.seeds if not 0 <= x <= MAX_SEED]
        if bad_seeds:
            raise ValueError(f"seeds must be from 0 to {MAX_SEED}, got {bad_seeds}.")
        bad = [r for r in self.routings if r not in ROUTINGS]
        if bad or not self.routings:
            raise ValueError(f"unknown routing rule(s) {', '.join(bad) or '(none given)'}; valid rules: {', '.join(ROUTINGS)}.")
        if self.saturation_episode is not None and (not is_int(self.saturation_episode) or self.saturation_episode < 1):
            raise ValueError(f"saturation_episode must be a whole number >= 1 (or absent), got {self.saturation_episode!r}.")
        bad = [a for a in self.algos if a not in ALGORITHMS]
        if bad:
            raise ValueError(f"unknown algorithm(s) {', '.join(bad)}; valid algorithms: {', '.join(ALGORITHMS)}.")
        bad = [n for n in self.noises if n not in NOISES]
        if bad:
            raise ValueError(f"unknown noise(s) {', '.join(bad)}; valid noises: {', '.join(NOISES)}.")
        from planning.cell.config import load_cell_config
        from planning.errors import CellModelError

        try:
            valid = [m.number for m in load_cell_config(self.models).moves]
        except CellModelError as exc:
            raise ValueError(str(exc)) from None
        bad_segments = [s for s in self.segments if s not in valid]
        if bad_segments:
            raise ValueError(f"unknown segment(s) {bad_segments}; valid segments are {', '.join(map(str, valid))}.")
        for name in ("algos", "segments", "seeds", "noises", "routings"):
            values = getattr(self, name)
            twice = sorted({v for v in values if values.count(v) > 1}, key=str)
            if twice:
                raise ValueError(
                    f"{name} lists {', '.join(map(str, twice))} more than once; each run of the grid is "
                    f"one folder, so each value may appear once."
                )
        if not (self.algos and self.segments and self.seeds and self.noises):
            raise ValueError("a sweep needs at least one algorithm, segment, seed and noise.")
        if self.episodes < 1 or self.max_steps < 1:
            raise ValueError("episodes and max_steps must be at least 1.")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma}.")

    @classmethod
    def from_yaml(cls, path: Path) -> SweepSpec:
        """Read a spec: a YAML mapping with the fields of this class."""
        try:
            data = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"{path}: cannot read the sweep spec ({exc}).") from exc
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a sweep spec is a mapping (algos, segments, seeds, noises, episodes, ...).")
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"{path}: unknown keys {sorted(unknown)}; known: {sorted(cls.__dataclass_fields__)}.")
        return cls(**data)

    def cells(self) -> list[SweepCell]:
        """Every run of the grid. The routing rules apply to the HM family only: other
        algorithms get one cell per (segment, seed, noise)."""
        from rl.algorithms import uses_replay_memory

        out = []
        for a, s, seed, n in itertools.product(self.algos, self.segments, self.seeds, self.noises):
            for r in self.routings if uses_replay_memory(a) else [DEFAULT_ROUTING]:
                out.append(SweepCell(a, s, seed, n, r))
        return out


#: The routing rule of a run whose folder name names none.
DEFAULT_ROUTING = "episode-success"


@dataclass(frozen=True)
class SweepCell:
    algo: str
    segment: int
    seed: int
    noise: str
    routing: str = DEFAULT_ROUTING

    @property
    def name(self) -> str:
        """``<algo>-segment<N>-seed<S>-<noise>``, plus ``-route-<rule>`` for a non-default routing."""
        tail = "" if self.routing == DEFAULT_ROUTING else f"-route-{self.routing}"
        return f"{self.algo}-segment{self.segment}-seed{self.seed}-{self.noise}{tail}"


def cell_config(cell: SweepCell, spec: SweepSpec):
    """The :class:`rl.training.TrainConfig` of one grid cell."""
    from rl.algorithms import Hyperparameters, default_saturation_episode
    from rl.training import TrainConfig

    return TrainConfig(
        segment=cell.segment,
        algo=cell.algo,
        episodes=spec.episodes,
        max_steps=spec.max_steps,
        seed=cell.seed,
        noise=cell.noise,
        checkpoint_every=spec.checkpoint_every,
        hp=Hyperparameters(
            learning_starts=spec.learning_starts,
            gamma=spec.gamma,
            routing=cell.routing,
            saturation_episode=spec.saturation_episode or default_saturation_episode(spec.episodes),
        ),
        models=spec.models,
        command=f"rl-sweep cell {cell.name}",
    )


#: What must agree between a sweep and a run already in its folder (config.json keys).
_BUDGET_KEYS = ("episodes", "max_steps")
_HP_KEYS = ("gamma", "learning_starts", "saturation_episode", "routing")


def conflicting_runs(spec: SweepSpec, root: Path) -> dict[str, str]:
    """Runs in ``root`` (finished or not) that were made with another budget or discount than
    ``spec`` asks: ``{run name: what differs}``. Such a run must not count as this sweep's.
    A run whose ``config.json`` is unreadable is left to fail (and be recorded) on its own."""
    from rl.algorithms import uses_replay_memory

    out = {}
    for cell in spec.cells():
        path = Path(root) / cell.name / "config.json"
        if not path.is_file():
            continue
        try:
            saved = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            saved = None
        if not isinstance(saved, dict) or not all(k in saved for k in (*_BUDGET_KEYS, "hp")):
            continue  # a damaged run: resuming it fails, and that run is recorded as failed
        want = cell_config(cell, spec).to_dict()
        saved_hp = {"routing": "reward", **saved.get("hp", {})}  # runs from before named rules routed by reward
        hp_keys = [k for k in _HP_KEYS if k != "routing" or uses_replay_memory(cell.algo)]
        diffs = [f"{k} {saved.get(k)!r} (asked {want[k]!r})" for k in _BUDGET_KEYS if saved.get(k) != want[k]]
        diffs += [f"{k} {saved_hp.get(k)!r} (asked {want['hp'][k]!r})" for k in hp_keys if saved_hp.get(k) != want["hp"][k]]
        if diffs:
            out[cell.name] = ", ".join(diffs)
    return out


#: The fields of a sweep spec that name the grid; a rerun may change these (to grow the grid).
GRID_FIELDS = ("algos", "segments", "seeds", "noises", "routings")


def changed_settings(spec: SweepSpec, root: Path) -> list[str]:
    """The per-run settings (every field but :data:`GRID_FIELDS`) in which ``spec`` differs from
    the ``sweep.json`` already in ``root``, as ``name: saved -> asked``; empty for a new folder.

    Raises:
        ValueError: ``root/sweep.json`` is damaged (named).
    """
    path = Path(root) / "sweep.json"
    if not path.is_file():
        return []
    try:
        saved = json.loads(path.read_text())
        if not isinstance(saved, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path} is damaged ({exc}); repair or delete it (the runs' own config.json files are checked too).") from None
    asked = asdict(spec)
    return [f"{k}: {saved[k]!r} -> {v!r}" for k, v in asked.items() if k not in GRID_FIELDS and k in saved and saved[k] != v]


def run_cell(cell: SweepCell, spec: SweepSpec, root: str) -> dict:
    """Train, export and evaluate one grid cell in ``root/<cell.name>``; resumes if it can.

    Returns the result dict (also written to ``result.json``). Exceptions propagate to the
    caller, which records them.
    """
    import torch

    from rl.pipeline import train_and_export

    torch.set_num_threads(1)  # one thread per run, runs side by side (rl.fast_ddpg)
    folder = Path(root) / cell.name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "error.json").unlink(missing_ok=True)
    config = cell_config(cell, spec)
    resume = (folder / "checkpoints" / "latest.json").is_file()
    t0 = time.time()
    # A folder without a checkpoint holds at most a run that never reached one: start afresh.
    # The last iterate (a sweep's runs have no validation); Table 5 for every exported policy.
    job = train_and_export(
        config,
        folder,
        selection="last",
        resume=resume,
        overwrite=not resume,
        progress=False,
        eval_episodes=spec.eval_episodes,
        noise_episodes=spec.noise_episodes,
    )
    result = {"cell": asdict(cell), "episodes": job.training.episodes, "resumed": resume, "seconds_this_session": time.time() - t0}
    if job.test_set is not None:
        result["test_set"] = job.test_set.as_dict()
    if job.noise_robustness:
        result["noise_robustness"] = [s.as_dict() for s in job.noise_robustness]
    write_json_atomic(folder / "result.json", result)
    return result


def _record_failure(root: Path, cell: SweepCell, exc: BaseException, tb: str) -> None:
    folder = root / cell.name
    folder.mkdir(parents=True, exist_ok=True)
    write_json_atomic(folder / "error.json", {"cell": asdict(cell), "error": f"{type(exc).__name__}: {exc}", "traceback": tb})


@dataclass
class SweepOutcome:
    done: list[str]
    skipped: list[str]
    failed: dict[str, str]


def _status_line(total: int, done: int, running: int, failed: int, skipped: int) -> str:
    return f"rl-sweep: {done + skipped}/{total} done ({skipped} already finished), {running} running, {failed} failed"


def run_sweep(
    spec: SweepSpec, root: Path, *, use_ray: bool = True, address: str | None = None, num_cpus: int | None = None, progress=print
) -> SweepOutcome:
    """Run every unfinished cell of the grid. Returns what was done, skipped and failed.

    Raises:
        ValueError: ``root`` holds runs of this grid made with another budget or discount
            (they would be reported as this sweep's); nothing is run.
    """
    root = Path(root)
    conflicts = conflicting_runs(spec, root)
    if conflicts:
        listed = "; ".join(f"{k}: {v}" for k, v in list(conflicts.items())[:5])
        raise ValueError(
            f"{root} holds {len(conflicts)} run(s) made with other settings ({listed}); use another --out, or delete those runs."
        )
    changed = changed_settings(spec, root)
    if changed:
        raise ValueError(
            f"{root} is a sweep made with other per-run settings ({'; '.join(changed)}); its runs would "
            f"not be comparable. Rerun it with the same settings (the grid may grow), or use another --out."
        )
    root.mkdir(parents=True, exist_ok=True)
    write_json_atomic(root / "sweep.json", asdict(spec))
    cells = spec.cells()
    todo = [c for c in cells if not (root / c.name / "result.json").is_file()]
    outcome = SweepOutcome([], [c.name for c in cells if c not in todo], {})
    if use_ray:
        try:
            import ray  # noqa: F401
        except ImportError:
            use_ray = False
            progress("rl-sweep: Ray is not installed (pip install .[cluster]); running the grid sequentially")
    try:
        if use_ray:
            _run_on_ray(spec, root, todo, cells, outcome, address=address, num_cpus=num_cpus, progress=progress)
        else:
            _run_in_process(spec, root, todo, cells, outcome, progress=progress)
    except KeyboardInterrupt:
        raise SweepInterrupted(outcome) from None
    return outcome


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM in ``rl-sweep``) stopped the sweep. The runs that were training wrote
    a checkpoint at their last finished episode; starting the same sweep again skips the
    finished runs and resumes the others. ``outcome`` is what had finished by then."""

    def __init__(self, outcome: SweepOutcome) -> None:
        super().__init__("sweep interrupted")
        self.outcome = outcome


def _run_in_process(spec: SweepSpec, root: Path, todo: list[SweepCell], cells: list[SweepCell], outcome: SweepOutcome, *, progress) -> None:
    from rl.training import TrainingInterrupted

    for cell in todo:
        progress(_status_line(len(cells), len(outcome.done), 1, len(outcome.failed), len(outcome.skipped)) + f" - {cell.name}")
        try:
            run_cell(cell, spec, str(root))
            outcome.done.append(cell.name)
        except TrainingInterrupted:
            raise KeyboardInterrupt from None  # the run checkpointed itself: stop the sweep, not the run alone
        except Exception as exc:  # recorded, and the sweep goes on
            _record_failure(root, cell, exc, traceback.format_exc())
            outcome.failed[cell.name] = f"{type(exc).__name__}: {exc}"
    progress(_status_line(len(cells), len(outcome.done), 0, len(outcome.failed), len(outcome.skipped)))


def _run_on_ray(
    spec: SweepSpec,
    root: Path,
    todo: list[SweepCell],
    cells: list[SweepCell],
    outcome: SweepOutcome,
    *,
    address: str | None,
    num_cpus: int | None,
    progress,
) -> None:
    """Every unfinished cell as a Ray task on a local loopback-only Ray, or on the cluster at
    ``address`` (:func:`planning.local_ray.ray_session`). On Ctrl-C the tasks are cancelled with
    a KeyboardInterrupt inside them, so each running training checkpoints before it ends."""
    from planning.local_ray import ray_session

    with ray_session(address=address, num_cpus=num_cpus, notice=lambda line: progress(f"rl-sweep: {line}")) as ray:
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_cell)
        pending = {remote.remote(c, spec, str(root.resolve())): c for c in todo}
        progress(_status_line(len(cells), 0, len(pending), 0, len(outcome.skipped)))
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    cell = pending.pop(ref)
                    status, message = ray.get(ref)
                    if status == "ok":
                        outcome.done.append(cell.name)
                    elif status == "failed":
                        outcome.failed[cell.name] = message
                progress(_status_line(len(cells), len(outcome.done), len(pending), len(outcome.failed), len(outcome.skipped)))
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=False)  # KeyboardInterrupt in the task: it checkpoints and returns
            for ref, cell in pending.items():
                try:
                    status, _ = ray.get(ref, timeout=_CANCEL_GRACE_S)
                except Exception:  # cancelled before it started, or did not end in time
                    continue
                if status == "ok":
                    outcome.done.append(cell.name)
            raise


#: Seconds a cancelled Ray task gets to write its checkpoint.
_CANCEL_GRACE_S = 60.0


def _ray_cell(cell: SweepCell, spec: SweepSpec, root: str) -> tuple[str, str]:
    """A Ray task: run one cell; a failure is written to its error.json and returned, not raised."""
    from rl.training import TrainingInterrupted

    try:
        run_cell(cell, spec, root)
        return "ok", ""
    except (TrainingInterrupted, KeyboardInterrupt):
        return "interrupted", ""  # cancelled: the run checkpointed itself and resumes next time
    except Exception as exc:
        _record_failure(Path(root), cell, exc, traceback.format_exc())
        return "failed", f"{type(exc).__name__}: {exc}"
