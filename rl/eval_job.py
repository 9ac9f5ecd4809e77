"""What ``rl-eval`` does, as a library call a notebook makes the same way: a policy file on its
cell's frozen test set, the paper's noise-robustness test (Table 5) and the success rates at
looser position tolerances, returned as an :class:`EvalReport` the caller prints or saves."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from planning.cell.model import Cell
from planning.tasks import POSITION_TOLERANCE, load_test_set
from rl.defaults import EVAL_EPISODES, NOISE_EPISODES
from rl.evaluation import EvalSummary, noise_robustness, play_test_set, success_rate_within, summarize_episodes
from rl.policy import load_policy, policy_files
from rl.policy_files import check_policy_cell, policy_cell_folder


def parse_tolerances_mm(text: str | None) -> list[float]:
    """``"15,20"`` -> [15.0, 20.0] (mm); each at least the toolkit's position tolerance.

    Raises:
        ValueError: not numbers, or one under the toolkit's tolerance or not finite.
    """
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


@dataclass(frozen=True)
class EvalRequest:
    """What to evaluate (``rl-eval``'s options): the policy file (stem or ``.pt``), the cell
    folder (None: the one the file sits in, else the one it was trained in), the move (None: the
    policy's own), the test-set episodes and noise episodes (None: the defaults, at most the
    set's size), the noise test, the looser tolerances (mm), the step limit and the seed."""

    policy: Path
    models: Path | None = None
    segment: int | str | None = None
    episodes: int | None = None
    noise_test: bool = False
    noise_episodes: int | None = None
    tolerances_mm: list[float] = field(default_factory=list)
    max_steps: int = 1000
    seed: int = 0


@dataclass
class EvalReport:
    """:func:`evaluate_policy_file`'s result: the plain policy's row first, then one per noise."""

    policy: Path
    segment: int
    rows: list[EvalSummary]
    within: dict[str, float]

    def table_lines(self) -> list[str]:
        head = f"{'noise':10s} {'episodes':>8s} {'success':>8s} {'collide':>8s} {'steps mean':>10s} {'steps SD':>9s} {'return mean':>11s} {'return SD':>9s}"
        rows = [
            f"{r.noise:10s} {r.episodes:8d} {r.success_rate:8.1%} {r.collision_rate:8.1%} {r.steps_mean:10.1f} "
            f"{r.steps_sd:9.1f} {r.return_mean:11.2f} {r.return_sd:9.2f}"
            for r in self.rows
        ]
        return [head, *rows, *(f"success within {t} mm (no noise, same episodes): {rate:.1%}" for t, rate in self.within.items())]

    def as_json(self) -> dict:
        doc: dict = {"policy": str(self.policy), "segment": self.segment, "results": [r.as_dict() for r in self.rows]}
        if self.within:
            doc["success_within_mm"] = self.within
        return doc


def evaluate_policy_file(request: EvalRequest, *, notice: Callable[[str], None] = print, progress: bool = False) -> EvalReport:
    """Play the policy of ``request`` on its cell's frozen test set (and, with the noise test,
    under each noise); ``notice`` is told which cell (folder and fingerprint) before it plays.

    Raises:
        rl.policy.PolicyFileError, planning.errors.CellModelError, planning.errors.UnknownMoveError,
        FileNotFoundError, planning.cell.fingerprint.StaleArtifactError: a policy, cell or test set
            that cannot be used; ValueError: more episodes than the test set holds.
    """
    policy = load_policy(request.policy)
    provenance = policy.meta["provenance"]
    cell = Cell(request.models or policy_cell_folder(policy.source) or provenance.get("models"))
    notice(f"cell {cell.config.model_dir} (fingerprint {cell.fingerprint})")
    seg = cell.config.move(request.segment if request.segment is not None else provenance.get("segment", 2)).number
    check_policy_cell(policy, policy_files(request.policy)[0], cell, seg, str(provenance.get("algo", "hm-ddpg")))
    size = len(load_test_set(seg, cell=cell))
    episodes = min(size, EVAL_EPISODES) if request.episodes is None else request.episodes
    noise_episodes = min(size, NOISE_EPISODES) if request.noise_episodes is None else request.noise_episodes
    for name, n in (("episodes", episodes), ("noise-episodes", noise_episodes)):
        if not 1 <= n <= size:
            raise ValueError(f"--{name} must be from 1 to {size} (the tasks of the test set), got {n}.")
    played = play_test_set(policy, seg, episodes=episodes, seed=request.seed, max_steps=request.max_steps, cell=cell, progress=progress)
    rows = [summarize_episodes(seg, "none", played)]
    within = {f"{t:g}": success_rate_within(played, t / 1000.0) for t in request.tolerances_mm}
    if request.noise_test:
        rows += noise_robustness(
            policy, seg, episodes=noise_episodes, seed=request.seed, max_steps=request.max_steps, cell=cell, progress=progress
        )[1:]
    return EvalReport(request.policy, int(seg), rows, within)
