"""The cell's named data (``models/cell.yaml``): home pose, regions, heights, teach points.

Everything is converted to SI units and radians on load; keys ending in ``_deg`` are the only
place degrees appear.
"""

from __future__ import annotations

import importlib.resources
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from planning.errors import CellModelError, UnknownSegmentError
from planning.moves import CarriedObject, Move, textile_moves
from planning.query import ObjectPose, Shape

#: Jerk limits (rad/s^3) = this x the acceleration limits when ``cell.yaml`` names none.
DEFAULT_JERK_FACTOR = 10.0
#: Clearance (m) the searching planners keep from the environment when ``cell.yaml`` names none.
DEFAULT_PLANNING_MARGIN = 0.01

#: The numeric IK's initial guesses, and their spread (rad), when ``cell.yaml`` names none.
DEFAULT_IK_SEEDS, DEFAULT_IK_SEED_SPREAD = 8, 0.6

#: The folder of the shipped textile cell: the package ``cell_models`` (the repository's
#: models/, installed as package data).
DEFAULT_MODEL_DIR = Path(str(importlib.resources.files("cell_models")))

#: The shipped example cells by name: the textile cell (the default) and a machine-tending
#: cell with a 7-joint arm. Every command's ``--models`` takes one of these names or a folder.
SHIPPED_CELLS: dict[str, Path] = {
    "textile": DEFAULT_MODEL_DIR,
    "machine-tending": DEFAULT_MODEL_DIR / "machine_tending",
}


def shipped_cell(name: str) -> Path:
    """The folder of the shipped cell called ``name`` (:data:`SHIPPED_CELLS`).

    Raises:
        CellModelError: no shipped cell has that name.
    """
    if name not in SHIPPED_CELLS:
        raise CellModelError(f"no shipped cell is called {name!r}; the shipped cells are {', '.join(SHIPPED_CELLS)}.")
    return SHIPPED_CELLS[name]


@dataclass(frozen=True)
class Region:
    """An axis-aligned box in the world frame W (m). A flat region has ``low[2] == high[2]``."""

    low: np.ndarray
    high: np.ndarray

    def contains(self, point: np.ndarray, tol: float = 1e-9) -> bool:
        """True if ``point`` (W, m) lies inside the box (boundary included)."""
        p = np.asarray(point, dtype=float)
        return bool(np.all(p >= self.low - tol) and np.all(p <= self.high + tol))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly drawn point of the box (W, m)."""
        return self.low + rng.random(3) * (self.high - self.low)


@dataclass(frozen=True)
class BobbinSpec:
    """The yarn bobbin: a cylinder with a central bore (m)."""

    radius: float
    height: float
    bore_radius: float
    grip_depth: float


@dataclass(frozen=True)
class CellConfig:
    """Named data of the cell, in SI units and radians, frame W."""

    model_dir: Path
    arm_model: Path
    environment_model: Path
    tcp_frame: str
    base_frame: str
    home: np.ndarray
    acceleration_limits: np.ndarray
    jerk_limits: np.ndarray
    tool_down_rpy: np.ndarray
    #: The cell's tasks (:mod:`planning.moves`): its moves, numbered from 1, the objects they
    #: carry or have standing, the spot boxes (W, m) their endpoints are drawn in, and the
    #: named configurations (rad; ``home`` among them).
    moves: tuple[Move, ...]
    objects: dict[str, CarriedObject]
    spots: dict[str, Region]
    configurations: dict[str, np.ndarray]
    #: The textile layout's own keys (None for a cell that defines its moves directly): the
    #: bobbin (the viewer draws its bore), Regions 1 and 2 (spots B and C), the heights, the
    #: teach points by segment.
    bobbin: BobbinSpec | None = None
    region_1: Region | None = None
    region_2: Region | None = None
    approach_height_b: float | None = None
    approach_height_c: float | None = None
    retreat_height_c: float | None = None
    teach_points: dict[int, np.ndarray] | None = None
    planning_margin: float = DEFAULT_PLANNING_MARGIN
    #: The numeric IK's settings (``ik:`` in cell.yaml): the posture it is pulled towards (rad;
    #: None: the UR5's elbow-up posture on a UR5, the middle of the joint limits otherwise),
    #: how many initial guesses it tries and their spread around that posture (rad).
    ik_nominal: np.ndarray | None = None
    ik_seeds: int = DEFAULT_IK_SEEDS
    ik_seed_spread: float = DEFAULT_IK_SEED_SPREAD

    def move(self, key: int | str) -> Move:
        """The move numbered ``key`` (1, 2, ... as ``cell.yaml`` lists them; also as text) or
        named ``key``.

        Raises:
            UnknownSegmentError: no such move; the message lists the cell's moves.
        """
        for m in self.moves:
            if str(key).strip() in (str(m.number), m.name) and not isinstance(key, bool):
                return m
        listed = ", ".join(f"{m.number} ({m.name})" for m in self.moves)
        raise UnknownSegmentError(f"unknown segment {key!r}: this cell's segments (moves) are {listed}.")

    @property
    def test_set_dir(self) -> Path:
        """Where this cell's frozen test sets live: ``<model_dir>/test_sets``."""
        return self.model_dir / "test_sets"


def _require(data: dict[str, Any], key: str, path: Path) -> Any:
    if key not in data:
        raise CellModelError(f"{path}: missing key '{key}'. Expected it as in the shipped models/cell.yaml.")
    return data[key]


def _vector(value: Any, n: int | None, key: str, path: Path) -> np.ndarray:
    """``value`` as a float vector of ``n`` finite numbers (``n`` None: one per joint, any
    number; the cell checks it against its model's joints)."""
    what = f"{n}" if n is not None else "one per joint, that is a list of"
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CellModelError(f"{path}: '{key}' must be {what} numbers, got {value!r}.") from exc
    if v.ndim != 1 or len(v) == 0 or (n is not None and len(v) != n) or not np.all(np.isfinite(v)):
        raise CellModelError(f"{path}: '{key}' must be {'a list of ' if n is not None else ''}{what} finite numbers, got {value!r}.")
    return v


def _region(value: Any, key: str, path: Path) -> Region:
    if not isinstance(value, dict) or "low" not in value or "high" not in value:
        raise CellModelError(f"{path}: '{key}' must be a mapping with 'low' and 'high' (3 numbers each).")
    low = _vector(value["low"], 3, f"{key}.low", path)
    high = _vector(value["high"], 3, f"{key}.high", path)
    if np.any(high < low):
        raise CellModelError(f"{path}: '{key}' has high < low in some axis: low={low}, high={high}.")
    return Region(low=low, high=high)


def _positive(value: Any, key: str, path: Path) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise CellModelError(f"{path}: '{key}' must be a positive number (m), got {value!r}.") from exc
    if not np.isfinite(x) or x <= 0:
        raise CellModelError(f"{path}: '{key}' must be a positive number (m), got {value!r}.")
    return x


def load_cell_config(model_dir: str | Path | None = None, filename: str = "cell.yaml") -> CellConfig:
    """Read and validate ``<model_dir>/<filename>``.

    Raises:
        CellModelError: the file is missing, is not YAML, or a key is absent or malformed.
    """
    model_dir = Path(model_dir) if model_dir is not None else DEFAULT_MODEL_DIR
    path = model_dir / filename
    if not path.is_file():
        raise CellModelError(
            f"cell data file not found: {path}. Pass the folder that holds cell.yaml and the arm and scene "
            f"models it names (the shipped cell's is {DEFAULT_MODEL_DIR})."
        )
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise CellModelError(f"{path}: not valid YAML ({exc}).") from exc
    if not isinstance(data, dict):
        raise CellModelError(f"{path}: expected a YAML mapping at the top level, got {type(data).__name__}.")

    def model_file(key: str) -> Path:
        f = model_dir / str(_require(data, key, path))
        if not f.is_file():
            raise CellModelError(f"{path}: '{key}' names {f}, which does not exist.")
        return f

    common = dict(
        model_dir=model_dir,
        arm_model=model_file("arm_model"),
        environment_model=model_file("environment_model"),
        tcp_frame=str(_require(data, "tcp_frame", path)),
        base_frame=str(_require(data, "base_frame", path)),
        home=np.radians(_vector(_require(data, "home_deg", path), None, "home_deg", path)),
        acceleration_limits=_vector(_require(data, "acceleration_limits", path), None, "acceleration_limits", path),
        jerk_limits=(
            _vector(data["jerk_limits"], None, "jerk_limits", path)
            if "jerk_limits" in data
            else DEFAULT_JERK_FACTOR * _vector(_require(data, "acceleration_limits", path), None, "acceleration_limits", path)
        ),
        tool_down_rpy=np.radians(_vector(_require(data, "tool_down_rpy_deg", path), 3, "tool_down_rpy_deg", path)),
        planning_margin=_margin(data.get("planning_margin", DEFAULT_PLANNING_MARGIN), path),
        **_ik_settings(data.get("ik"), path),
    )
    configurations = {"home": common["home"]}
    for name, value in (data.get("configurations_deg") or {}).items():
        configurations[str(name)] = np.radians(_vector(value, None, f"configurations_deg.{name}", path))
    if "moves" in data:
        objects, spots, moves = _moves(data, configurations, path)
        return CellConfig(**common, moves=moves, objects=objects, spots=spots, configurations=configurations)
    return _textile_layout(data, common, configurations, path)


def _textile_layout(data: dict, common: dict, configurations: dict, path: Path) -> CellConfig:
    """The original layout: one bobbin, Regions 1 and 2, the approach heights and the teach
    points by segment, read as the three moves of :func:`planning.moves.textile_moves`."""
    bob = _require(data, "bobbin", path)
    if not isinstance(bob, dict):
        raise CellModelError(f"{path}: 'bobbin' must be a mapping of radius, height, bore_radius, grip_depth.")
    bobbin = BobbinSpec(
        radius=_positive(_require(bob, "radius", path), "bobbin.radius", path),
        height=_positive(_require(bob, "height", path), "bobbin.height", path),
        bore_radius=_positive(_require(bob, "bore_radius", path), "bobbin.bore_radius", path),
        grip_depth=_positive(_require(bob, "grip_depth", path), "bobbin.grip_depth", path),
    )
    teach_raw = _require(data, "teach_points", path)
    teach: dict[int, np.ndarray] = {}
    for seg in (1, 2, 3):
        pts = teach_raw.get(seg, teach_raw.get(str(seg))) if isinstance(teach_raw, dict) else None
        if pts is None:
            raise CellModelError(f"{path}: 'teach_points' needs an entry for segment {seg} (a list of [x, y, z]).")
        teach[seg] = np.array([_vector(p, 3, f"teach_points.{seg}", path) for p in pts]).reshape(-1, 3)
    region_1 = _region(_require(data, "region_1", path), "region_1", path)
    region_2 = _region(_require(data, "region_2", path), "region_2", path)
    heights = {k: _positive(_require(data, k, path), k, path) for k in ("approach_height_b", "approach_height_c", "retreat_height_c")}
    shape = Shape("cylinder", (bobbin.radius, bobbin.height))
    objects = {
        "bobbin": CarriedObject(
            "bobbin", shape, ObjectPose((0.0, 0.0, bobbin.height / 2)), ObjectPose((0.0, 0.0, bobbin.height / 2 - bobbin.grip_depth))
        )
    }
    moves = textile_moves(
        bobbin_height=bobbin.height,
        grip_depth=bobbin.grip_depth,
        approach_b=heights["approach_height_b"],
        approach_c=heights["approach_height_c"],
        retreat_c=heights["retreat_height_c"],
        teach_points=teach,
    )
    return CellConfig(
        **common,
        moves=moves,
        objects=objects,
        spots={"B": region_1, "C": region_2},
        configurations=configurations,
        bobbin=bobbin,
        region_1=region_1,
        region_2=region_2,
        teach_points=teach,
        approach_height_b=heights["approach_height_b"],
        approach_height_c=heights["approach_height_c"],
        retreat_height_c=heights["retreat_height_c"],
    )


def _pose(value: Any, key: str, path: Path) -> ObjectPose:
    if value is None:
        return ObjectPose()
    if not isinstance(value, dict) or set(value) - {"xyz", "rpy_deg"}:
        raise CellModelError(f"{path}: '{key}' must be a mapping of xyz (m) and rpy_deg (degrees), got {value!r}.")
    xyz = _vector(value.get("xyz", [0, 0, 0]), 3, f"{key}.xyz", path)
    rpy = np.radians(_vector(value.get("rpy_deg", [0, 0, 0]), 3, f"{key}.rpy_deg", path))
    return ObjectPose(tuple(xyz.tolist()), tuple(rpy.tolist()))


def _moves(data: dict, configurations: dict, path: Path) -> tuple[dict, dict, tuple]:
    """``objects``, ``spots`` and ``moves`` of a cell that defines its moves (:mod:`planning.moves`)."""
    from planning.moves import Endpoint

    objects: dict[str, CarriedObject] = {}
    for name, spec in (data.get("objects") or {}).items():
        if not isinstance(spec, dict) or "shape" not in spec or "size" not in spec:
            raise CellModelError(f"{path}: object '{name}' needs a shape (box, cylinder, capsule, sphere) and its size (m).")
        try:
            shape = Shape(str(spec["shape"]), tuple(spec["size"]))
        except (ValueError, TypeError) as exc:
            raise CellModelError(f"{path}: object '{name}': {exc}") from None
        objects[str(name)] = CarriedObject(
            str(name),
            shape,
            _pose(spec.get("base_to_centre"), f"objects.{name}.base_to_centre", path),
            _pose(spec.get("grasp"), f"objects.{name}.grasp", path),
        )
    spots = {str(k): _region(v, f"spots.{k}", path) for k, v in (data.get("spots") or {}).items()}
    raw = data["moves"]
    if not isinstance(raw, list) or not raw:
        raise CellModelError(f"{path}: 'moves' must be a list of moves (name, start, goal; optionally carried, standing, teach_points).")

    def endpoint(value: Any, key: str) -> Endpoint:
        if not isinstance(value, dict) or ("configuration" in value) == ("spot" in value):
            raise CellModelError(f"{path}: '{key}' must name a configuration, or a spot with offsets (m), got {value!r}.")
        if "configuration" in value:
            if value["configuration"] not in configurations:
                raise CellModelError(
                    f"{path}: '{key}' names configuration {value['configuration']!r}; the cell has "
                    f"{', '.join(configurations)} (configurations_deg adds more)."
                )
            return Endpoint(configuration=str(value["configuration"]))
        if value["spot"] not in spots:
            raise CellModelError(f"{path}: '{key}' names spot {value['spot']!r}; the spots are {', '.join(spots) or 'none'}.")
        offsets = tuple(tuple(_vector(o, 3, f"{key}.offsets", path).tolist()) for o in value.get("offsets", []))
        return Endpoint(spot=str(value["spot"]), offsets=offsets)

    moves = []
    for i, m in enumerate(raw, 1):
        key = f"moves[{i - 1}]"
        if not isinstance(m, dict) or "start" not in m or "goal" not in m:
            raise CellModelError(f"{path}: '{key}' needs a start and a goal.")
        carried = m.get("carried")
        if carried is not None and carried not in objects:
            raise CellModelError(f"{path}: '{key}.carried' names object {carried!r}; the objects are {', '.join(objects) or 'none'}.")
        standing = []
        for s in m.get("standing", []) or []:
            if not isinstance(s, dict) or s.get("object") not in objects or s.get("spot") not in spots:
                raise CellModelError(f"{path}: '{key}.standing' entries need an object and a spot of the cell, got {s!r}.")
            standing.append((str(s["object"]), str(s["spot"])))
        teach = np.array([_vector(p, 3, f"{key}.teach_points", path) for p in m.get("teach_points", []) or []]).reshape(-1, 3)
        seed = m.get("test_set_seed", 1_000_000 + i)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise CellModelError(f"{path}: '{key}.test_set_seed' must be a whole number >= 0, got {seed!r}.")
        route = str(m.get("reward_route", "taught"))
        if route not in ("taught", "straight"):
            raise CellModelError(f"{path}: '{key}.reward_route' must be taught or straight, got {route!r}.")
        moves.append(
            Move(
                i,
                str(m.get("name", f"move-{i}")),
                endpoint(m["start"], f"{key}.start"),
                endpoint(m["goal"], f"{key}.goal"),
                carried=carried,
                standing=tuple(standing),
                teach_points=teach,
                test_set_seed=seed,
                reward_route=route,
            )
        )
    names = [m.name for m in moves]
    if len(set(names)) != len(names):
        raise CellModelError(f"{path}: move names must differ, got {names}.")
    return objects, spots, tuple(moves)


def _ik_settings(value: Any, path: Path) -> dict[str, Any]:
    """``ik: {nominal_deg: [...], seeds: N, seed_spread: rad}`` (each optional) as CellConfig fields."""
    if value is None:
        return {}
    if not isinstance(value, dict) or set(value) - {"nominal_deg", "seeds", "seed_spread"}:
        raise CellModelError(f"{path}: 'ik' must be a mapping of nominal_deg (one angle per joint), seeds and seed_spread, got {value!r}.")
    out: dict[str, Any] = {}
    if "nominal_deg" in value:
        out["ik_nominal"] = np.radians(_vector(value["nominal_deg"], None, "ik.nominal_deg", path))
    if "seeds" in value:
        seeds = value["seeds"]
        if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
            raise CellModelError(f"{path}: 'ik.seeds' must be a whole number >= 1, got {seeds!r}.")
        out["ik_seeds"] = seeds
    if "seed_spread" in value:
        out["ik_seed_spread"] = _positive(value["seed_spread"], "ik.seed_spread", path)
    return out


def _margin(value: Any, path: Path) -> float:
    try:
        m = float(value)
    except (TypeError, ValueError):
        m = float("nan")
    if not (np.isfinite(m) and 0.0 <= m <= 0.1):
        raise CellModelError(f"{path}: 'planning_margin' must be a distance from 0 to 0.1 m, got {value!r}.")
    return m
