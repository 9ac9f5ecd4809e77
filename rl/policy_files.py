"""Where a cell's policies live, and whether a policy file belongs to a cell: a policy is
evidence only for the cell it was trained in (:mod:`planning.cell.fingerprint`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.fingerprint import FINGERPRINT_KEY, check_artifact
from planning.tasks import move_number

if TYPE_CHECKING:
    from planning.cell.model import Cell
    from rl.policy import PolicyNet

#: The folder of a cell's policies, inside its model folder.
POLICY_FOLDER = "policies"


def policy_path(policy: str, segment: int, directory: Path | None = None) -> Path:
    """Where the policy ``policy`` for ``segment`` lives (the ``.pt`` file): in ``directory``,
    by default the shipped cell's ``models/policies``."""
    return (directory or DEFAULT_MODEL_DIR / POLICY_FOLDER) / f"{policy}-segment{move_number(segment)}.pt"


def policy_cell_folder(path: Path | None) -> Path | None:
    """The cell folder a policy file sits in (``<cell>/policies/<name>.pt``, the folder holding a
    ``cell.yaml``), or None when it sits elsewhere."""
    if path is None:
        return None
    folder = Path(path).resolve().parent
    if folder.name == POLICY_FOLDER and (folder.parent / "cell.yaml").is_file():
        return folder.parent
    return None


def check_policy_cell(net: PolicyNet, path: Path, cell: Cell, segment: int, algo: str = "hm-ddpg") -> None:
    """Raise :class:`planning.cell.fingerprint.StaleArtifactError` unless the policy in ``path`` was
    trained in ``cell`` (the fingerprint its provenance records)."""
    found = net.meta.get("provenance", {}).get(FINGERPRINT_KEY)
    remake = f"rl-train --models {cell.config.model_dir} --segment {segment} --algo {algo} --export {Path(path).with_suffix('')}"
    check_artifact(Path(path), found, cell.fingerprint, remake, "policy")
