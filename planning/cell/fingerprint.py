"""A cell's fingerprint, and the artifacts bound to it.

Test sets, region files, policies and run records are only evidence for the cell they were
made for. The fingerprint is a hash of what decides the cell's geometry, kinematics, limits
and tasks, taken from the parsed content, so comments, whitespace and key order do not count:

- the arm and scene model files (URDF/SDF), canonicalised XML (C14N 2.0, comments and
  whitespace between elements dropped), and the bytes of every mesh file they name (relative
  paths, ``file://`` and ``package://`` URIs through the cell's package map);
- ``cell.yaml``'s parsed data, keys sorted, without ``planning_margin`` and ``planning_self_margin`` (planners' settings:
  changing them changes no task, region or policy) and ``package_map`` (where files lie).

Every artifact stores the fingerprint of its cell; :func:`check_artifact` refuses one made for
another cell (or made before fingerprints existed) with :class:`StaleArtifactError`, which names
the file, both fingerprints and the command that remakes it.
"""

from __future__ import annotations

import hashlib
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

from planning.cell.config import CellConfig
from planning.cell.model_files import referenced_files
from planning.errors import CellModelError

#: Hex digits of the fingerprint kept (of SHA-256): 64 bits, ample against accidental matches.
FINGERPRINT_LENGTH = 16
#: ``cell.yaml`` keys that are settings of the planners, not of the cell, or where files lie
#: (the files a package map leads to are hashed themselves).
NOT_FINGERPRINTED = ("planning_margin", "planning_self_margin", "package_map")
#: The key artifacts store their cell's fingerprint under.
FINGERPRINT_KEY = "cell_fingerprint"


class StaleArtifactError(ValueError):
    """An artifact (test set, region file, policy, run record) made for another cell.

    Attributes:
        path: the artifact's file.
        found: the fingerprint it stores ("" when it has none).
        expected: the fingerprint of the cell it was asked for.
        remake: the command that makes it for this cell.
    """

    def __init__(self, path: Path, found: str, expected: str, remake: str, what: str = "artifact") -> None:
        self.path, self.found, self.expected, self.remake = Path(path), found, expected, remake
        made = f"made for another cell (fingerprint {found})" if found else "made before cells had fingerprints (it has none)"
        super().__init__(
            f"{path}: this {what} was {made}; this cell's fingerprint is {expected}. Make it for this cell: `{remake}`"
            + (
                ""
                if found
                else f" (or, if it was made for this very cell, stamp it: `cell-fingerprint --models {path.parent.parent} --stamp`)"
            )
        )


def _canonical_xml(path: Path) -> bytes:
    try:
        return ET.canonicalize(from_file=str(path), with_comments=False, strip_text=True).encode()
    except (ET.ParseError, OSError) as exc:
        raise CellModelError(f"{path}: cannot be read as XML for the cell's fingerprint ({exc}).") from exc


def cell_fingerprint(config: CellConfig) -> str:
    """The fingerprint of the cell ``config`` describes (hex, :data:`FINGERPRINT_LENGTH` digits)."""
    h = hashlib.sha256()
    for model in (config.arm_model, config.environment_model):
        h.update(model.name.encode() + b"\0" + _canonical_xml(model))
        for mesh in referenced_files(model, config.package_map):
            h.update(mesh.name.encode() + b"\0" + mesh.read_bytes())
    data = yaml.safe_load((config.model_dir / "cell.yaml").read_text())
    kept = {k: v for k, v in data.items() if k not in NOT_FINGERPRINTED}
    h.update(json.dumps(kept, sort_keys=True, default=str).encode())
    return h.hexdigest()[:FINGERPRINT_LENGTH]


def check_artifact(path: Path, found: str | None, expected: str, remake: str, what: str = "artifact") -> None:
    """Raise :class:`StaleArtifactError` unless the fingerprint ``found`` in ``path`` is ``expected``."""
    if found != expected:
        raise StaleArtifactError(path, found or "", expected, remake, what)


def artifact_files(model_dir: Path) -> list[Path]:
    """The artifacts of the cell folder ``model_dir`` that are bound to it: its test sets, its
    region files and its policies (their ``.json``)."""
    model_dir = Path(model_dir)
    return (
        sorted((model_dir / "test_sets").glob("*.json"))
        + sorted((model_dir / "regions").glob("*.yaml"))
        + sorted((model_dir / "policies").glob("*.json"))
    )


def regions_meta_path(path: Path) -> Path:
    """The file beside a region file that says which cell its regions were made for (Drake's
    region YAML has no room for it): ``segment_N.json`` beside ``segment_N.yaml``."""
    return Path(path).with_suffix(".json")


def _doc_path(path: Path) -> Path:
    """The JSON that holds an artifact's fingerprint: itself, or a region file's companion."""
    return regions_meta_path(path) if path.suffix == ".yaml" else path


def fingerprint_of(doc: dict) -> str:
    """The fingerprint an artifact's parsed JSON stores ("" when none): a test set's ``meta``,
    a policy's ``provenance``, a region file's companion document itself."""
    holder = doc.get("meta") if "tasks" in doc else doc.get("provenance") if "provenance" in doc else doc
    return str((holder or {}).get(FINGERPRINT_KEY) or "")


def stored_fingerprint(path: Path) -> str:
    """The fingerprint the artifact at ``path`` stores ("" when none): :func:`fingerprint_of`
    its JSON (a region file's companion)."""
    doc_path = _doc_path(Path(path))
    if not doc_path.is_file():
        return ""
    return fingerprint_of(json.loads(doc_path.read_text()))


def artifact_status(model_dir: Path) -> list[tuple[Path, str]]:
    """Each artifact of ``model_dir`` with the fingerprint it stores ("" when none)."""
    return [(p, stored_fingerprint(p)) for p in artifact_files(model_dir)]


def stamp_artifact(path: Path, fingerprint: str) -> None:
    """Write ``fingerprint`` into an artifact that has none, atomically, changing nothing else.

    Raises:
        ValueError: it already stores a fingerprint (an artifact is never restamped).
    """
    from planning.files import write_atomic

    path = Path(path)
    found = stored_fingerprint(path)
    if found:
        raise ValueError(f"{path} already stores the fingerprint {found}; an artifact is never restamped: remake it.")
    doc_path = _doc_path(path)
    if not doc_path.is_file():  # a region file from before the companion file
        from pydrake.geometry.optimization import LoadIrisRegionsYamlFile

        doc: dict = {"regions": len(dict(LoadIrisRegionsYamlFile(path)))}
    else:
        doc = json.loads(doc_path.read_text())
    holder = doc.setdefault("meta", {}) if "tasks" in doc else doc["provenance"] if "provenance" in doc else doc
    holder[FINGERPRINT_KEY] = fingerprint
    write_atomic(doc_path, json.dumps(doc, indent=1))
