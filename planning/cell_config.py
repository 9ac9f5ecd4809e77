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

from planning.errors import CellModelError

#: Jerk limits (rad/s^3) = this x the acceleration limits when ``cell.yaml`` names none.
DEFAULT_JERK_FACTOR = 10.0
#: Clearance (m) the searching planners keep from the environment when ``cell.yaml`` names none.
DEFAULT_PLANNING_MARGIN = 0.01

#: The numeric IK's initial guesses, and their spread (rad), when ``cell.yaml`` names none.
DEFAULT_IK_SEEDS, DEFAULT_IK_SEED_SPREAD = 8, 0.6

#: The folder of the shipped textile cell: the package ``cell_models`` (the repository's
#: models/, installed as package data).
DEFAULT_MODEL_DIR = Path(str(importlib.resources.files("cell_models")))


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
    bobbin: BobbinSpec
    region_1: Region
    region_2: Region
    approach_height_b: float
    approach_height_c: float
    retreat_height_c: float
    teach_points: dict[int, np.ndarray]
    planning_margin: float = DEFAULT_PLANNING_MARGIN
    #: The numeric IK's settings (``ik:`` in cell.yaml): the posture it is pulled towards (rad;
    #: None: the UR5's elbow-up posture on a UR5, the middle of the joint limits otherwise),
    #: how many initial guesses it tries and their spread around that posture (rad).
    ik_nominal: np.ndarray | None = None
    ik_seeds: int = DEFAULT_IK_SEEDS
    ik_seed_spread: float = DEFAULT_IK_SEED_SPREAD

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
            f"cell data file not found: {path}. Pass the folder that holds cell.yaml, "
            f"{'ur5_claw.urdf'} and textile_cell.sdf (the shipped one is {DEFAULT_MODEL_DIR})."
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

    return CellConfig(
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
        bobbin=bobbin,
        region_1=_region(_require(data, "region_1", path), "region_1", path),
        region_2=_region(_require(data, "region_2", path), "region_2", path),
        approach_height_b=_positive(_require(data, "approach_height_b", path), "approach_height_b", path),
        approach_height_c=_positive(_require(data, "approach_height_c", path), "approach_height_c", path),
        retreat_height_c=_positive(_require(data, "retreat_height_c", path), "retreat_height_c", path),
        teach_points=teach,
        planning_margin=_margin(data.get("planning_margin", DEFAULT_PLANNING_MARGIN), path),
        **_ik_settings(data.get("ik"), path),
    )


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
