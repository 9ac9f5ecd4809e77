"""A robot description (URDF and SRDF, as a MoveIt configuration ships them) copied into a cell
folder in the form the cell loads.

- Every file the URDF names (meshes; a mesh's ``.mtl`` beside it) is copied under
  ``<cell>/robot/``, its reference rewritten to the copy's relative path: ``package://NAME/rest``
  through the package map given, a relative path against the URDF's folder. (The cell converts
  STL collision meshes to OBJ when it loads, :mod:`planning.cell.model_files`.)
- The SRDF's ``disable_collisions`` pairs become Drake collision filter groups in the copy (one
  group of the two links, ignoring itself), so that Drake, the collision checker and the
  certificate skip the same pairs MoveIt does.
- Elements Drake does not read and would warn about (``transmission``, ``gazebo``, a joint's
  ``safety_controller``, a fixed joint's ``mimic``, a massless link's ``inertial``) are left out
  of the copy; a material named before it is defined gets its definition at the top.
- The planning group's joints (an SRDF ``chain``, or ``joint`` entries) in chain order, its
  named states (``group_state``), the root link (the world frame W) and the group's tip link.
"""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from planning.cell.model_files import resolve_uri
from planning.errors import CellModelError

#: Drake's URDF extension namespace (collision filter groups).
DRAKE_NS = "http://drake.mit.edu"


@dataclass(frozen=True)
class ImportedRobot:
    """What the cell needs to know of an imported robot.

    Attributes:
        urdf: the copy, relative to the cell folder.
        root_link: the URDF's root link: the world frame W of the scenes.
        tip_link: the planning group's last link (the TCP frame of the cell).
        joints: the planning group's movable joints, from the root out.
        velocity_limits: by joint (rad/s, or m/s), from the URDF.
        named_states: the SRDF's group states of the planning group, by name (rad).
        filtered_pairs: the link pairs whose collisions are not checked (the SRDF's).
    """

    urdf: Path
    root_link: str
    tip_link: str
    joints: tuple[str, ...]
    velocity_limits: dict[str, float]
    named_states: dict[str, dict[str, float]]
    filtered_pairs: tuple[tuple[str, str], ...]


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise CellModelError(f"{path}: cannot be read as XML ({exc}).") from exc


def _link(joint: ET.Element, which: str) -> str:
    """The ``parent`` or ``child`` link a URDF joint names."""
    element = joint.find(which)
    name = element.get("link") if element is not None else None
    if name is None:
        raise CellModelError(f"joint {joint.get('name')!r} names no {which} link.")
    return name


def _chain(urdf: ET.Element, base: str, tip: str, where: Path) -> list[ET.Element]:
    """The joints from ``base`` out to ``tip`` (every joint whose child lies on the way)."""
    by_child = {_link(j, "child"): j for j in urdf.findall("joint")}
    out, link = [], tip
    while link != base:
        joint = by_child.get(link)
        if joint is None:
            raise CellModelError(f"{where}: the chain from {base!r} to {tip!r} is broken at link {link!r}.")
        out.append(joint)
        link = _link(joint, "parent")
    return out[::-1]


def _group(srdf: ET.Element, urdf: ET.Element, name: str | None, where: Path) -> tuple[str, list[ET.Element]]:
    """The planning group's name and its joints (chain order), ``name`` or the SRDF's first group."""
    groups = {g.get("name"): g for g in srdf.findall("group") if g.get("name")}  # top level: a <group> inside one is a reference
    if not groups:
        raise CellModelError(f"{where}: the SRDF defines no group; name the joints to plan for in a <group>.")
    if name is None:
        name = next(iter(groups))
    if name not in groups:
        raise CellModelError(f"{where}: no group {name!r}; its groups are {', '.join(map(str, groups))}.")
    group = groups[name]
    chain = group.find("chain")
    if chain is not None:
        joints = _chain(urdf, str(chain.get("base_link")), str(chain.get("tip_link")), where)
    else:
        by_name = {j.get("name"): j for j in urdf.findall("joint")}
        missing = [j.get("name") for j in group.findall("joint") if j.get("name") not in by_name]
        if missing:
            raise CellModelError(f"{where}: group {name!r} names joints the URDF lacks: {', '.join(map(str, missing))}.")
        joints = [by_name[j.get("name")] for j in group.findall("joint")]
    return str(name), joints


def _copy_meshes(urdf: ET.Element, source: Path, package_map: dict[str, Path], into: Path) -> None:
    """Copy every file the URDF names into ``into`` and point the references at the copies."""
    for element in urdf.iter():
        uri = element.get("filename")
        if uri is None:
            continue
        src = resolve_uri(uri, source.parent, package_map).resolve()
        if not src.is_file():
            raise CellModelError(f"{source}: it names {uri} ({src}), which does not exist.")
        if uri.startswith("package://"):
            rel = Path(uri[len("package://") :])
        else:
            try:
                rel = src.relative_to(source.parent.resolve())
            except ValueError:
                rel = Path("files") / src.name
        dst = into / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
        mtl = src.with_suffix(".mtl")
        if src.suffix.lower() == ".obj" and mtl.is_file():
            shutil.copyfile(mtl, dst.with_suffix(".mtl"))
        element.set("filename", rel.as_posix())


def _drop_unread(urdf: ET.Element) -> None:
    for tag in ("transmission", "gazebo"):
        for element in urdf.findall(tag):
            urdf.remove(element)
    for link in urdf.iter("link"):
        for inertial in link.findall("inertial"):
            mass = inertial.find("mass")
            if mass is not None and not float(mass.get("value", "0")) > 0:
                link.remove(inertial)  # a massless link: Drake refuses its inertia, planning needs none
    for joint in urdf.iter("joint"):
        for child in list(joint):
            if child.tag == "safety_controller" or (child.tag == "mimic" and joint.get("type") == "fixed"):
                joint.remove(child)


def _hoist_materials(urdf: ET.Element) -> None:
    """Give every material a visual names by name a definition at the top of the URDF (Drake
    needs one before its first use); a name defined nowhere is dropped from its visual."""
    import copy

    defined: dict[str, ET.Element] = {}
    for material in urdf.iter("material"):
        if material.get("name") and len(material) and material.get("name") not in defined:
            defined[str(material.get("name"))] = material
    top = {m.get("name") for m in urdf.findall("material")}
    for k, name in enumerate(n for n in defined if n not in top):
        urdf.insert(k, copy.deepcopy(defined[name]))
    for visual in urdf.iter("visual"):
        for material in visual.findall("material"):
            if not len(material) and material.get("name") not in defined:
                visual.remove(material)


def _filter_groups(urdf: ET.Element, pairs: list[tuple[str, str]]) -> None:
    for k, (a, b) in enumerate(pairs):
        group = ET.SubElement(urdf, f"{{{DRAKE_NS}}}collision_filter_group", {"name": f"srdf_disabled_{k:03d}"})
        ET.SubElement(group, f"{{{DRAKE_NS}}}member", {"link": a})
        ET.SubElement(group, f"{{{DRAKE_NS}}}member", {"link": b})
        ET.SubElement(group, f"{{{DRAKE_NS}}}ignored_collision_filter_group", {"name": f"srdf_disabled_{k:03d}"})


def import_robot(
    urdf_path: Path, srdf_path: Path, cell_dir: Path, *, package_map: dict[str, Path], group: str | None = None
) -> ImportedRobot:
    """Copy the robot of ``urdf_path`` and ``srdf_path`` into ``cell_dir/robot/`` (see the
    module docstring); ``package_map`` resolves its ``package://`` URIs, ``group`` names the
    planning group (default: the SRDF's first).

    Raises:
        CellModelError: a file that cannot be read, a mesh that does not exist, a group or chain
            the files do not define, a disabled pair naming a link the URDF lacks.
    """
    urdf, srdf = _parse(urdf_path), _parse(srdf_path)
    links = {link.get("name") for link in urdf.iter("link")}
    children = {_link(j, "child") for j in urdf.findall("joint")}
    roots = sorted(str(r) for r in links - children)
    if len(roots) != 1:
        raise CellModelError(f"{urdf_path}: expected one root link, found {roots}.")
    name, chain = _group(srdf, urdf, group, srdf_path)
    movable = [j for j in chain if j.get("type") in ("revolute", "continuous", "prismatic")]
    if not movable:
        raise CellModelError(f"{srdf_path}: group {name!r} has no movable joint.")
    velocity: dict[str, float] = {}
    for j in movable:
        limit = j.find("limit")
        velocity[str(j.get("name"))] = float(limit.get("velocity", "nan")) if limit is not None else float("nan")
    states: dict[str, dict[str, float]] = {}
    for state in srdf.iter("group_state"):
        if state.get("group") == name:
            states[str(state.get("name"))] = {str(j.get("name")): float(j.get("value", "nan")) for j in state.findall("joint")}
    pairs: list[tuple[str, str]] = []
    for d in srdf.iter("disable_collisions"):
        a, b = str(d.get("link1")), str(d.get("link2"))
        unknown = [x for x in (a, b) if x not in links]
        if unknown:
            raise CellModelError(f"{srdf_path}: disable_collisions names {', '.join(unknown)}, which {urdf_path.name} lacks.")
        pairs.append((a, b))
    robot_dir = Path(cell_dir) / "robot"
    robot_dir.mkdir(parents=True, exist_ok=True)
    _copy_meshes(urdf, Path(urdf_path), package_map, robot_dir)
    _drop_unread(urdf)
    _hoist_materials(urdf)
    _filter_groups(urdf, pairs)
    ET.register_namespace("drake", DRAKE_NS)
    out = robot_dir / Path(urdf_path).name
    ET.ElementTree(urdf).write(out, encoding="unicode", xml_declaration=True)
    shutil.copyfile(srdf_path, robot_dir / Path(srdf_path).name)
    tip = _link(chain[-1], "child")
    return ImportedRobot(out.relative_to(cell_dir), roots[0], tip, tuple(velocity), velocity, states, tuple(pairs))
