"""Training runs: the loop, its per-episode CSV, checkpoints, validation, resume.

A run lives in one folder::

    config.json            what was asked for (segment, algorithm, budget, seed, noise, hp)
    episodes.csv           one row per finished episode: episode, steps, return (SB3's Monitor
                           data), success, collision, N1, N_Pri, N_Inf, timesteps, final
                           position error (m) and orientation error (rad)
    checkpoints/epNNNNNN/  a checkpoint (:mod:`rl.checkpoint`, the one adapter to SB3's internals)
    checkpoints/latest.json  which checkpoint is the newest (replaced atomically)
    validation.csv         with ``validation_tasks`` > 0: the deterministic policy's result on
                           the validation tasks at every periodic checkpoint (:mod:`rl.validation`)
    best/params.pt, best/best.json  the best of those iterates
    policy.pt, policy.json the exported actor (see :mod:`rl.policy`, :mod:`rl.pipeline`)

Checkpoints and ``best/`` are written at a temporary path and renamed into place
(:func:`planning.files.atomic_path`), every ``checkpoint_every`` episodes, at the end, and on
Ctrl-C (``rl-train`` treats SIGTERM the same). ``resume=True`` continues from the newest
complete checkpoint (if ``latest.json`` names one that is gone, the newest one on disk);
episodes after it (if the run was killed rather than interrupted) are dropped from the CSV and
from ``validation.csv`` and trained again. A checkpoint file that is missing or damaged is an
error that names it, never a silent fresh start.

A run owns its folder: while it trains, ``.lock`` holds its pid and a second run into the same
folder is refused; a folder that already holds a run is refused unless ``resume`` (continue
it) or ``overwrite`` (delete it first) is given.
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from planning.files import OutputError, RunFolder, atomic_path, write_atomic
from rl import checkpoint
from rl.algorithms import Hyperparameters, algorithm_spec, default_saturation_episode, make_model
from rl.defaults import CHECKPOINT_EVERY, MAX_SEED
from rl.env import MAX_STEPS, CellEnv
from rl.memory import HierarchicalReplayBuffer
from rl.noise import NOISES

CSV_FIELDS = [
    "episode",
    "steps",
    "return",
    "success",
    "collision",
    "n1",
    "n_pri",
    "n_inf",
    "timesteps",
    "final_position_error",
    "final_orientation_error",
]
KEEP_CHECKPOINTS = 2
#: Validation tasks are sampled (with IK) when a run starts: more than this takes many minutes.
MAX_VALIDATION_TASKS = 1000
#: What a run folder holds; a folder with any of these holds a run.
RUN_ENTRIES = (
    "config.json",
    "episodes.csv",
    "validation.csv",
    "checkpoints",
    "best",
    ".best.old",
    ".best.tmp",
    "policy.pt",
    "policy.json",
    "result.json",
    "error.json",
)


@dataclass
class TrainConfig:
    """What a training run is asked to do."""

    segment: int
    algo: str
    episodes: int
    max_steps: int = MAX_STEPS
    seed: int = 0
    noise: str = "ou"
    checkpoint_every: int = CHECKPOINT_EVERY
    validation_tasks: int = 0
    hp: Hyperparameters = field(default_factory=Hyperparameters)
    #: The cell folder (``cell.yaml`` and its models) trained in, as an absolute path; None: the shipped cell.
    models: str | None = None
    #: The fingerprint of that cell when the run began (:mod:`planning.cell.fingerprint`; "" for runs
    #: made before fingerprints): a resume in a changed cell is refused.
    cell_fingerprint: str = ""
    command: str = ""
    #: Each resume that raised the episode budget: ``{"from_episodes": a, "to_episodes": b}``.
    extensions: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Reject a config that would fail (or mislead) only after training has started."""

        def whole(name: str, low: int, high: int | None = None) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low or (high is not None and v > high):
                rng = f"from {low} to {high}" if high is not None else f"at least {low}"
                raise ValueError(f"{name} must be a whole number {rng}, got {v!r}.")

        from planning.cell.config import load_cell_config
        from planning.errors import CellModelError

        try:
            valid = [m.number for m in load_cell_config(self.models).moves]
        except CellModelError as exc:
            raise ValueError(str(exc)) from None
        if isinstance(self.segment, bool) or self.segment not in valid:
            raise ValueError(f"segment must be one of {', '.join(map(str, valid))} (the cell's moves), got {self.segment!r}.")
        algorithm_spec(self.algo)  # ValueError listing the valid names
        if self.noise not in NOISES:
            raise ValueError(f"unknown noise {self.noise!r}; valid noises: {', '.join(NOISES)}.")
        whole("episodes", 1)
        whole("max_steps", 1)
        whole("seed", 0, MAX_SEED)
        whole("checkpoint_every", 0)
        whole("validation_tasks", 0, MAX_VALIDATION_TASKS)
        if not 0.0 < self.hp.gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {self.hp.gamma}.")
        from rl.memory import ROUTINGS

        if self.hp.routing not in ROUTINGS:
            raise ValueError(f"unknown routing rule {self.hp.routing!r}; valid rules: {', '.join(ROUTINGS)}.")
        if not math.isfinite(self.hp.routing_threshold):
            raise ValueError(f"routing_threshold must be a finite number, got {self.hp.routing_threshold}.")
        if not 0.0 < self.hp.routing_quantile <= 1.0:
            raise ValueError(f"routing_quantile must be in (0, 1], got {self.hp.routing_quantile}.")
        if self.hp.saturation_episode < 1:
            raise ValueError(f"saturation_episode must be at least 1, got {self.hp.saturation_episode}.")
        if self.models is not None and not (Path(self.models) / "cell.yaml").is_file():
            raise ValueError(f"models {self.models!r} is no cell folder: it holds no cell.yaml (give the folder of your cell).")

    def make_cell(self):
        """The :class:`planning.cell.model.Cell` of :attr:`models`."""
        from planning.cell.model import Cell

        return Cell(self.models)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        d = dict(d)
        hp = dict(d.get("hp", {}))
        # Runs saved before the routing rules had a name routed by reward (threshold 0).
        hp.setdefault("routing", "reward")
        d["hp"] = Hyperparameters(**hp)
        return cls(**d)


#: A new run's options where ``rl-train`` has a default of its own (the paper's budget, and
#: validation on); every other option defaults to :class:`TrainConfig`'s and
#: :class:`rl.algorithms.Hyperparameters`' (the Bias-Free saturation episode to
#: :func:`rl.algorithms.default_saturation_episode` of the episodes).
RUN_DEFAULTS = {"segment": 2, "algo": "hm-ddpg", "episodes": 1000, "seed": 0, "validation_tasks": 100}
#: The options that define a run (saved in its config.json), by the name of their field.
RUN_OPTIONS = (
    "models",
    "segment",
    "algo",
    "episodes",
    "max_steps",
    "seed",
    "noise",
    "checkpoint_every",
    "validation_tasks",
    "saturation_episode",
    "gamma",
    "routing",
    "routing_threshold",
    "routing_quantile",
)
#: Those of :data:`RUN_OPTIONS` that are :class:`rl.algorithms.Hyperparameters` fields.
HP_OPTIONS = ("saturation_episode", "gamma", "routing", "routing_threshold", "routing_quantile")


def config_from_options(given: dict, *, saved: TrainConfig | None = None, command: str = "") -> TrainConfig:
    """The :class:`TrainConfig` a set of run options asks for (names of :data:`RUN_OPTIONS`,
    only those given): ``saved`` (a resumed run's) or :data:`RUN_DEFAULTS`, with ``given``
    applied. A new run's Bias-Free saturation episode defaults to 0.75 x its episodes.

    Raises:
        ValueError: an unknown option name, or a value :class:`TrainConfig` refuses.
    """
    unknown = sorted(set(given) - set(RUN_OPTIONS))
    if unknown:
        raise ValueError(f"unknown run option(s) {', '.join(unknown)}; the run options are {', '.join(RUN_OPTIONS)}.")
    top = {k: v for k, v in given.items() if k not in HP_OPTIONS}
    if top.get("models") is not None:
        top["models"] = str(Path(top["models"]).resolve())
    hp = {k: v for k, v in given.items() if k in HP_OPTIONS}
    if saved is not None:
        config = replace(saved, **top, hp=replace(saved.hp, **hp), command=command)
        now = current_fingerprint(config.models)
        if saved.cell_fingerprint and now != saved.cell_fingerprint:
            raise ValueError(
                f"the cell changed since this run began (its fingerprint was {saved.cell_fingerprint}, it is {now}): "
                f"a resumed run would mix two cells; start a new run (another --out, or --overwrite)."
            )
        return config
    values = {**RUN_DEFAULTS, **top}
    hp.setdefault("saturation_episode", default_saturation_episode(values["episodes"]))
    return TrainConfig(**values, hp=Hyperparameters(**hp), command=command, cell_fingerprint=current_fingerprint(values.get("models")))


def current_fingerprint(models: str | None) -> str:
    """The fingerprint of the cell in the folder ``models`` (the shipped cell for None) now."""
    from planning.cell.config import load_cell_config
    from planning.cell.fingerprint import cell_fingerprint

    return cell_fingerprint(load_cell_config(models))


def default_run_dir(given: dict) -> Path:
    """Where the run of the options ``given`` lives unless told (also when resumed, before its
    config is read): ``runs/train/<algo>-segment<N>-seed<S>``, :data:`RUN_DEFAULTS` filling in."""
    v = {**RUN_DEFAULTS, **given}
    return Path("runs") / "train" / f"{v['algo']}-segment{v['segment']}-seed{v['seed']}"


def load_config(path: Path) -> TrainConfig:
    """The :class:`TrainConfig` saved in a run's ``config.json``.

    Raises:
        FileNotFoundError: there is no such file.
        ValueError: it is damaged or not a training config; the message names it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"nothing to resume in {path.parent}: no config.json (start the run without --resume).")
    try:
        return TrainConfig.from_dict(json.loads(path.read_text()))
    except (OSError, json.JSONDecodeError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(
            f"{path} is damaged ({type(exc).__name__}: {exc}); the run cannot be resumed: restore the "
            f"file, or start again with --overwrite."
        ) from None


def config_differences(saved: TrainConfig, asked: TrainConfig) -> list[str]:
    """What ``asked`` changes in the run ``saved`` describes, as ``name: saved -> asked``,
    leaving out the two things a resume may change: a larger episode budget and the command."""
    a, b = saved.to_dict(), asked.to_dict()
    out = []
    for key in a:
        if key in ("episodes", "command", "extensions", "cell_fingerprint"):  # the cell: checked by _train_owned
            continue
        if key == "hp":
            out += [f"hp.{k}: {a['hp'][k]!r} -> {b['hp'].get(k)!r}" for k in a["hp"] if a["hp"][k] != b["hp"].get(k)]
        elif a[key] != b[key]:
            out.append(f"{key}: {a[key]!r} -> {b[key]!r}")
    if asked.episodes < saved.episodes:
        out.append(f"episodes: {saved.episodes} -> {asked.episodes} (a resume may only extend the budget)")
    return out


class TrainingInterrupted(RuntimeError):
    """Raised by :func:`train` after Ctrl-C, once the checkpoint is written."""


def _episode_of(path: Path) -> int:
    try:
        return int(path.name[2:])
    except ValueError:
        return -1


class TrainingRun:
    """The state of one run folder; :func:`train` drives it."""

    def __init__(self, out: Path, config: TrainConfig) -> None:
        self.out = Path(out)
        self.config = config
        self.ckpt_dir = self.out / "checkpoints"
        self.csv_path = self.out / "episodes.csv"
        self.episodes_done = 0
        self.started = time.perf_counter()
        self.recent: list[bool] = []
        self.checkpoint_due = False  # a checkpoint is taken at the next boundary (the callbacks' flags)
        self.budget_reached = False  # no more episodes: the last one ended (budget, or a stop asked for)
        self.stop_requested = False  # Ctrl-C / SIGTERM: stop at the end of the current episode

    # ------------------------------------------------------------------ CSV

    def start_csv(self, keep_until: int) -> None:
        """Create the CSV, or keep only its rows up to episode ``keep_until`` (resume)."""
        rows = _truncate_csv(self.csv_path, keep_until if self.csv_path.is_file() else 0, CSV_FIELDS)
        self.recent = [r["success"] == "1" for r in rows][-50:]

    def log_episode(self, row: dict) -> None:
        with self.csv_path.open("a", newline="") as fh:
            csv.DictWriter(fh, fieldnames=CSV_FIELDS).writerow(row)
        self.recent = (self.recent + [bool(row["success"])])[-50:]

    # ------------------------------------------------------------------ checkpoints

    def save_checkpoint(self, model, env: CellEnv, timesteps: int) -> Path:
        """Write checkpoint ``ep<episodes done>`` atomically, point ``latest.json`` at it and
        keep the newest :data:`KEEP_CHECKPOINTS`. Returns its folder."""
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        name = f"ep{self.episodes_done:06d}"
        final = self.ckpt_dir / name
        with atomic_path(final, directory=True) as tmp:
            tmp.mkdir()
            checkpoint.write(tmp, model, env, checkpoint.Counters(self.episodes_done, timesteps))
        write_atomic(self.ckpt_dir / "latest.json", json.dumps({"checkpoint": name, "episodes_done": self.episodes_done}))
        older = sorted((p for p in self.ckpt_dir.glob("ep*") if p.is_dir() and p != final), key=_episode_of)
        for old in older[: max(0, len(older) - (KEEP_CHECKPOINTS - 1))]:
            shutil.rmtree(old)
        return final

    def latest_checkpoint(self) -> Path | None:
        """The checkpoint ``latest.json`` names; if that one is gone or incomplete (or the
        pointer is damaged), the newest complete checkpoint on disk; None if there is none."""
        pointer = self.ckpt_dir / "latest.json"
        if pointer.is_file():
            try:
                path = self.ckpt_dir / str(json.loads(pointer.read_text())["checkpoint"])
            except (json.JSONDecodeError, KeyError, TypeError):
                path = None
            if path is not None and checkpoint.is_complete(path):
                return path
        found = sorted((p for p in self.ckpt_dir.glob("ep*") if checkpoint.is_complete(p)), key=_episode_of)
        return found[-1] if found else None

    def owned_entries(self) -> list[Path]:
        """What this folder holds of a run (see :data:`RUN_ENTRIES`)."""
        return [self.out / e for e in RUN_ENTRIES if (self.out / e).exists()]

    def clear(self) -> None:
        """Delete every entry of a previous run from the folder (``overwrite``)."""
        for p in self.owned_entries():
            shutil.rmtree(p) if p.is_dir() else p.unlink()

    def truncate_validation(self, keep_until: int) -> None:
        """Keep only the ``validation.csv`` rows up to episode ``keep_until`` (resume)."""
        path = self.out / "validation.csv"
        if path.is_file():
            _truncate_csv(path, keep_until)

    # ------------------------------------------------------------------ validation

    @property
    def best_dir(self) -> Path:
        return self.out / "best"

    def best(self) -> dict | None:
        """The best validated iterate so far (episode, success rate, ...), or None."""
        path = self.best_dir / "best.json"
        return json.loads(path.read_text()) if path.is_file() else None

    def validate(self, model, validator) -> dict:
        """Validate the model now; log it to ``validation.csv``; keep it in ``best/`` if best."""

        from rl.validation import better

        row = {"episode": self.episodes_done, **validator(model).as_dict()}
        new = not (self.out / "validation.csv").is_file()
        with (self.out / "validation.csv").open("a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)
        if better(row, self.best()):
            with atomic_path(self.best_dir, directory=True) as tmp:
                tmp.mkdir()
                checkpoint.save_tensors(model.get_parameters(), tmp / "params.pt")
                (tmp / "best.json").write_text(json.dumps(row, indent=1))
        return row

    def load_best(self, model) -> dict | None:
        """Put the best validated parameters into ``model``; returns their record (None: none)."""
        best = self.best()
        if best is not None:
            checkpoint.load_parameters(model, self.best_dir / "params.pt")
        return best

    def load_checkpoint(self, model, env: CellEnv, path: Path) -> int:
        """Restore a checkpoint into a freshly built model (:func:`rl.checkpoint.read`).
        Returns its timestep count."""
        counters = checkpoint.read(path, model, env)
        self.episodes_done = counters.episodes_done
        return counters.timesteps


def _make_callbacks(run: TrainingRun, env: CellEnv, progress, validator=None):
    """The training loop's callbacks, composed in SB3's ``CallbackList`` in this order: take a
    due checkpoint (and validation), stop once the budget's episodes are done (or a stop was
    asked for), log the episode that ended. Episode return and length are SB3's ``Monitor``
    data (``info["episode"]``)."""
    return CallbackList([_Checkpoints(run, env, progress, validator), _Budget(run), _EpisodeLog(run, progress)])


class _Checkpoints(BaseCallback):
    """Checkpoints (and validates) at an episode boundary, after every ``checkpoint_every``-th
    episode, after the last and when a stop was asked for.

    Off-policy learners (the DDPG family, SAC) are checkpointed when their next step's
    rollout starts: the ended episode's last transition is stored, its gradient step done,
    the env reset for the next episode and no action drawn yet. That is a state the run
    passes through whether or not it is interrupted, so a run resumed from any checkpoint
    continues exactly as the uninterrupted run does (:func:`rl.checkpoint.write` saves the
    rest). PPO collects rollouts of many steps and is checkpointed at the first step after
    the episode instead; its partial rollout is not saved, so its resume is not exact."""

    def __init__(self, run: TrainingRun, env: CellEnv, progress, validator) -> None:
        super().__init__()
        self.run, self.env, self.progress, self.validator = run, env, progress, validator

    def _take(self, timesteps: int) -> None:
        run, validator = self.run, self.validator
        run.save_checkpoint(self.model, self.env, timesteps)
        run.checkpoint_due = False
        # Validated where an uninterrupted run validates (every checkpoint_every-th episode and
        # the last): the checkpoint a stop asked for is not, so a resumed run's best iterate,
        # and the policy it exports, are an uninterrupted run's.
        every = run.config.checkpoint_every
        scheduled = (every > 0 and run.episodes_done % every == 0) or run.episodes_done >= run.config.episodes
        if validator is not None and scheduled:
            row = run.validate(self.model, validator)
            if self.progress is not None:
                self.progress.write(
                    f"episode {row['episode']}: validation success {row['success_rate']:.0%} ({len(validator.tasks)} tasks)"
                )

    def _on_rollout_start(self) -> None:
        if self.run.checkpoint_due and isinstance(self.model, OffPolicyAlgorithm):
            self._take(self.model.num_timesteps)

    def _on_step(self) -> bool:
        if self.run.checkpoint_due and not isinstance(self.model, OffPolicyAlgorithm):
            self._take(self.model.num_timesteps - 1)
        return True


class _Budget(BaseCallback):
    """Ends training at the first step after the checkpoint of the last episode (the
    budget's, or the one that ended after a stop was asked for)."""

    def __init__(self, run: TrainingRun) -> None:
        super().__init__()
        self.run = run

    def _on_step(self) -> bool:
        return not (self.run.budget_reached and not self.run.checkpoint_due)


class _EpisodeLog(BaseCallback):
    """One ``episodes.csv`` row per finished episode, and the progress bar."""

    def __init__(self, run: TrainingRun, progress) -> None:
        super().__init__()
        self.run, self.progress = run, progress

    def _on_step(self) -> bool:
        run, info = self.run, self.locals["infos"][0]
        if run.budget_reached or "episode" not in info:
            return True
        run.episodes_done += 1
        buf = getattr(self.model, "replay_buffer", None)
        n1, n_pri, n_inf = (buf.n1, buf.n_pri, buf.n_inf) if isinstance(buf, HierarchicalReplayBuffer) else ("", "", "")
        run.log_episode(
            {
                "episode": run.episodes_done,
                "steps": int(info["episode"]["l"]),
                "return": round(float(info["episode"]["r"]), 6),
                "success": int(bool(info.get("success"))),
                "collision": int(bool(info.get("collision"))),
                "n1": n1,
                "n_pri": n_pri,
                "n_inf": n_inf,
                "timesteps": self.model.num_timesteps,
                "final_position_error": round(float(info.get("position_error", float("nan"))), 6),
                "final_orientation_error": round(float(info.get("orientation_error", float("nan"))), 6),
            }
        )
        if self.progress is not None:
            self.progress.update(1)
            self.progress.set_postfix(success_last_50=f"{np.mean(run.recent):.0%}")
        every = run.config.checkpoint_every
        if every > 0 and run.episodes_done % every == 0:
            run.checkpoint_due = True
        if run.episodes_done >= run.config.episodes or run.stop_requested:
            run.checkpoint_due = run.budget_reached = True
        return True


class _GracefulStop:
    """While training runs in the main thread: the first Ctrl-C or SIGTERM asks the run to stop
    at the end of the current episode (checkpointed there, so the resume is exact); a second
    one stops it at once (the newest checkpoint stays; the episodes after it are trained
    again on resume). Elsewhere (a worker thread, a Ray task) signals are left as they are."""

    def __init__(self, run: TrainingRun) -> None:
        self.run = run
        self.previous: dict = {}

    def _handler(self, signum, frame) -> None:
        if self.run.stop_requested:
            raise KeyboardInterrupt
        self.run.stop_requested = True
        print(
            f"\nrl-train: stopping after episode {self.run.episodes_done + 1} (it is checkpointed); press Ctrl-C again to stop at once",
            file=sys.stderr,
            flush=True,
        )

    def __enter__(self) -> _GracefulStop:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.getsignal(sig)
                signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)


@dataclass
class TrainResult:
    """What :func:`train` did: the run folder, the episodes done in all, the steps and seconds
    of this session, the model, and the run's config (the saved one when resumed)."""

    out: Path
    episodes: int
    timesteps: int
    seconds: float
    model: object
    config: TrainConfig | None = None


def train(
    config: TrainConfig, out: Path, *, resume: bool = False, overwrite: bool = False, progress: bool = True, device: str = "cpu"
) -> TrainResult:
    """Train (or resume) a run in ``out``, which this process owns meanwhile (``out/.lock``).

    Raises:
        TrainingInterrupted: after Ctrl-C, once the checkpoint is written.
        OutputError: ``out`` cannot be written, another process trains in it, or it holds a
            run and neither ``resume`` nor ``overwrite`` is given.
        FileNotFoundError: ``resume`` with no run or no checkpoint in ``out``.
        CheckpointError: the checkpoint to resume from is missing a file or damaged.
        ValueError: ``resume`` with another segment, algorithm, seed, noise or step limit.
    """
    if resume and overwrite:
        raise ValueError("resume and overwrite exclude each other: continue the run, or replace it.")
    with RunFolder(out):
        return _train_owned(config, Path(out), resume=resume, overwrite=overwrite, progress=progress, device=device)


def _train_owned(config: TrainConfig, out: Path, *, resume: bool, overwrite: bool, progress: bool, device: str) -> TrainResult:
    cfg_path = out / "config.json"
    if not resume:
        held = TrainingRun(out, config).owned_entries()
        if held and not overwrite:
            raise OutputError(
                f"{out} already holds a run ({', '.join(p.name for p in held)}): continue it with "
                f"--resume, replace it with --overwrite, or choose another --out."
            )
        TrainingRun(out, config).clear()
        if not config.cell_fingerprint:
            config = replace(config, cell_fingerprint=current_fingerprint(config.models))
    if resume:
        saved = load_config(cfg_path)
        now = current_fingerprint(saved.models)
        if saved.cell_fingerprint and saved.cell_fingerprint != now:
            raise ValueError(
                f"the cell changed since the run in {out} began (its fingerprint was {saved.cell_fingerprint}, it is {now}): "
                f"a resumed run would mix two cells; start a new run in another --out (or --overwrite)."
            )
        diffs = config_differences(saved, config)
        if diffs:
            raise ValueError(
                f"--resume continues the run in {out} as it was made; these settings differ from it: "
                f"{'; '.join(diffs)}. Resume without them (only a larger --episodes may be given), or "
                f"start a new run in another --out."
            )
        if config.episodes > saved.episodes:
            saved.extensions = [*saved.extensions, {"from_episodes": saved.episodes, "to_episodes": config.episodes}]
        saved.episodes = config.episodes
        # The provenance is the whole sequence of commands that produced the run.
        if config.command and config.command not in saved.command.split(" && "):
            saved.command = f"{saved.command} && {config.command}" if saved.command else config.command
        config = saved
    run = TrainingRun(out, config)
    ckpt = run.latest_checkpoint() if resume else None
    if resume and ckpt is None:
        raise FileNotFoundError(f"nothing to resume in {out}: no complete checkpoint in {run.ckpt_dir} (start again with --overwrite).")
    env = CellEnv(config.segment, cell=config.make_cell(), max_steps=config.max_steps)
    model = make_model(config.algo, env, seed=config.seed, noise=config.noise, hp=config.hp, device=device)
    start_steps = 0
    if ckpt is not None:
        start_steps = run.load_checkpoint(model, env, ckpt)
    # Only a run that could start (or resume) is recorded, with its command in the provenance.
    write_atomic(cfg_path, json.dumps(config.to_dict(), indent=1))
    run.start_csv(run.episodes_done)
    run.truncate_validation(run.episodes_done)
    if run.episodes_done >= config.episodes:
        return TrainResult(out, run.episodes_done, model.num_timesteps, 0.0, model, config)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=config.episodes, initial=run.episodes_done, desc=f"{config.algo} segment {config.segment}", unit="ep")
    validator = None
    if config.validation_tasks > 0:
        from rl.validation import Validator

        validator = Validator(config.segment, config.validation_tasks, config.seed, config.max_steps, cell=env.cell)
    callback = _make_callbacks(run, env, bar, validator)
    t0 = time.perf_counter()
    try:
        with _GracefulStop(run):
            model.learn(total_timesteps=10**9, callback=callback, reset_num_timesteps=ckpt is None, progress_bar=False)
    except KeyboardInterrupt:
        newest = run.latest_checkpoint()
        kept = f"the newest checkpoint ({newest.name}) is kept" if newest is not None else "no checkpoint was written yet"
        raise TrainingInterrupted(
            f"stopped at once during episode {run.episodes_done + 1}; {kept}: continue with "
            f"--resume (episodes after the checkpoint are trained again)"
        ) from None
    finally:
        if bar is not None:
            bar.close()
    if run.stop_requested and run.episodes_done < config.episodes:
        raise TrainingInterrupted(
            f"interrupted after {run.episodes_done} episodes; checkpoint written at episode {run.episodes_done}, continue with --resume"
        )
    return TrainResult(out, run.episodes_done, model.num_timesteps - start_steps, time.perf_counter() - t0, model, config)


def _truncate_csv(path: Path, keep_until: int, fieldnames: list[str] | None = None) -> list[dict[str, str]]:
    """Keep the rows of the CSV at ``path`` up to episode ``keep_until`` (all dropped for 0), as
    written, and return them; the file is rewritten atomically (with ``fieldnames`` as its
    header, or its own)."""
    rows: list[dict[str, str]] = []
    names = fieldnames
    if Path(path).is_file():
        with Path(path).open(newline="") as fh:
            reader = csv.DictReader(fh)
            names = names or list(reader.fieldnames or [])
            rows = [r for r in reader if keep_until > 0 and int(r["episode"]) <= keep_until]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=names or [])
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, buf.getvalue())
    return rows


def read_episodes(path: Path) -> list[dict]:
    """The rows of an ``episodes.csv`` (or ``validation.csv``) with numeric fields converted
    (empty fields None): the one reader of training logs."""
    with Path(path).open() as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        out.append({k: (float(v) if v not in ("", None) else None) for k, v in r.items()})
    return out
