"""Model files as Drake loads them, from an arm as its description package ships it.

A URDF or SDF names its meshes by ``package://NAME/...`` URIs (resolved through the cell's
``package_map``), by ``file://`` URIs or by paths relative to itself. Drake builds collision
convex hulls only from OBJ, VTK and glTF meshes, and a cell may fix some joints of an arm (a
gripper's fingers: ``fixed_joints``). :func:`prepared_model` writes a copy of the model in which
every mesh reference is an absolute path, each STL mesh converted to OBJ (trimesh), and each
fixed joint a ``fixed`` joint at its given position; the copy lives in a cache folder named by
the hash of everything it was made from, so an edit of the model, a mesh, the map or the fixed
joints makes a new one and a stale copy is never used. A model that needs none of this is used
as it is.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from planning.errors import CellModelError

#: Attributes and elements that name files in URDF (``filename=``) and SDF (``<uri>``).
_FILENAME = re.compile(r'(filename=")([^"]+)(")')
_URI = re.compile(r"(<uri>\s*)([^<\s]+)(\s*</uri>)")
#: File endings of meshes: a reference to one must resolve to a file.
_MESHES = (".stl", ".obj", ".dae", ".gltf", ".glb", ".vtk", ".ply")
#: Hex digits of the cache folder's name.
_KEY_LENGTH = 16


def resolve_uri(uri: str, base: Path, package_map: dict[str, Path]) -> Path:
    """The file a model's ``uri`` names: ``package://NAME/rest`` under ``package_map[NAME]``,
    ``file://`` and absolute paths as they are, anything else relative to the folder ``base``.

    Raises:
        CellModelError: a package the map does not name (the message says how to add it).
    """
    if uri.startswith("package://"):
        name, _, rest = uri[len("package://") :].partition("/")
        if name not in package_map:
            known = ", ".join(package_map) or "none"
            raise CellModelError(
                f"{uri}: the package {name!r} is not in cell.yaml's package_map (it names {known}); add "
                f"`package_map: {{{name}: <its folder, absolute or relative to the cell folder>}}`."
            )
        return package_map[name] / rest
    if uri.startswith("file://"):
        return Path(uri[len("file://") :])
    if uri.startswith("model://"):
        return base / uri[len("model://") :]
    return base / uri


def _references(text: str) -> list[str]:
    return [m.group(2) for m in _FILENAME.finditer(text)] + [m.group(2) for m in _URI.finditer(text)]


def referenced_files(model: Path, package_map: dict[str, Path]) -> list[Path]:
    """The files a model names that exist (meshes mostly), resolved (:func:`resolve_uri`), sorted.

    Raises:
        CellModelError: a ``package://`` URI of a package the map does not name.
    """
    found = set()
    for uri in _references(Path(model).read_text(errors="replace")):
        path = resolve_uri(uri, Path(model).parent, package_map).resolve()
        if path.is_file():
            found.add(path)
    return sorted(found)


def _needs_preparing(text: str, fixed_joints: dict[str, float]) -> bool:
    return bool(fixed_joints) or any(
        uri.startswith(("package://", "file://", "model://")) or uri.lower().endswith(".stl") for uri in _references(text)
    )


def _cache_root(root: Path) -> Path:
    """``root``, or a folder in the system's temp folder when ``root`` cannot be written."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        if os.access(root, os.W_OK):
            return root
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / "cell-planning-models"


def prepared_model(model: Path, package_map: dict[str, Path], fixed_joints: dict[str, float], cache: Path) -> Path:
    """The file Drake should parse for ``model``: the model itself when it names no package,
    no STL mesh and fixes no joint; else its prepared copy (see the module docstring), kept in
    a folder under ``cache`` (the cell folder's ``.cache/models``; the system's temp folder
    where that cannot be written).

    ``fixed_joints`` maps joint names to positions (m for prismatic, rad for revolute joints).

    Raises:
        CellModelError: an unknown package, a mesh that does not exist or cannot be converted, or
            a fixed joint the model does not have.
    """
    model = Path(model)
    text = model.read_text(errors="replace")
    if not _needs_preparing(text, fixed_joints):
        return model
    base = model.parent
    h = hashlib.sha256(text.encode())
    h.update(json.dumps({k: str(v) for k, v in sorted(package_map.items())}).encode())
    h.update(json.dumps(sorted(fixed_joints.items())).encode())
    for path in referenced_files(model, package_map):
        h.update(str(path).encode() + b"\0" + path.read_bytes())
    folder = _cache_root(cache) / h.hexdigest()[:_KEY_LENGTH]
    out = folder / model.name
    if out.is_file():
        return out
    tmp = Path(tempfile.mkdtemp(prefix=".prep-", dir=folder.parent))
    try:
        converted: dict[Path, Path] = {}

        def absolute(m: re.Match) -> str:
            if not m.group(2).lower().endswith(_MESHES) and not m.group(2).startswith("package://"):
                return m.group(0)  # not a mesh (a simulator's plugin, say): left as it is
            path = resolve_uri(m.group(2), base, package_map).resolve()
            if not path.is_file():
                raise CellModelError(f"{model}: it names the mesh {m.group(2)} ({path}), which does not exist.")
            if path.suffix.lower() == ".stl":
                if path not in converted:
                    converted[path] = _stl_to_obj(path, tmp / "meshes", folder / "meshes", model)
                path = converted[path]
            return f"{m.group(1)}{path}{m.group(3)}"

        text = _URI.sub(absolute, _FILENAME.sub(absolute, text))
        if fixed_joints:
            text = _fix_joints(text, fixed_joints, model)
        (tmp / model.name).write_text(text)
        try:
            tmp.rename(folder)
        except OSError:  # another process made it meanwhile: theirs is the same
            if not out.is_file():
                raise
    finally:
        if tmp.exists():
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
    return out


def _stl_to_obj(stl: Path, into: Path, final: Path, model: Path) -> Path:
    """``stl`` written as OBJ into ``into`` (its final home: ``final``); the final path."""
    import trimesh

    try:
        mesh = trimesh.load(stl, force="mesh")
    except Exception as exc:  # trimesh raises several types for a damaged file
        raise CellModelError(f"{model}: its mesh {stl} cannot be read as STL ({type(exc).__name__}: {exc}).") from exc
    if mesh.is_empty:
        raise CellModelError(f"{model}: its mesh {stl} holds no triangles.")
    name = hashlib.sha256(stl.read_bytes()).hexdigest()[:_KEY_LENGTH] + ".obj"
    into.mkdir(parents=True, exist_ok=True)
    mesh.export(into / name)
    return final / name


def _fix_joints(text: str, fixed_joints: dict[str, float], model: Path) -> str:
    """The URDF ``text`` with each joint of ``fixed_joints`` made ``fixed`` at its position: its
    origin moved along (prismatic) or turned about (revolute) its axis by that amount."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    root = ET.fromstring(text)
    joints = {j.get("name"): j for j in root.iter("joint") if j.get("type") is not None}
    for name, value in fixed_joints.items():
        joint = joints.get(name)
        if joint is None:
            movable = ", ".join(str(n) for n, j in joints.items() if j.get("type") != "fixed") or "none"
            raise CellModelError(f"{model}: cell.yaml's fixed_joints names {name!r}, which it does not have; its joints: {movable}.")
        kind = joint.get("type")
        if kind not in ("prismatic", "revolute", "continuous"):
            raise CellModelError(f"{model}: fixed_joints: joint {name!r} is {kind}; only prismatic and revolute joints can be fixed.")
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
        rpy = np.array([float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
        axis_el = joint.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()])
        axis = axis / np.linalg.norm(axis)
        X = RigidTransform(RollPitchYaw(rpy), xyz)
        move = RigidTransform(axis * float(value)) if kind == "prismatic" else RigidTransform(RotationMatrix(AngleAxis(float(value), axis)))
        X = X @ move
        joint.set("type", "fixed")
        for child in list(joint):
            if child.tag not in ("origin", "parent", "child"):
                joint.remove(child)
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        origin.set("xyz", " ".join(f"{v:.17g}" for v in X.translation()))
        origin.set("rpy", " ".join(f"{v:.17g}" for v in RollPitchYaw(X.rotation()).vector()))
    return ET.tostring(root, encoding="unicode")
