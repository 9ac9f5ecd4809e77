"""The textile cell's own layout (the paper's cell), read from its ``cell.yaml`` keys.

The textile layout names no moves: one bobbin (a cylinder with a bore), Region 1 on the table
where it stands (spot B), Region 2 on the platform where it is placed (spot C), the approach
and retreat heights, and the teach points by segment. :func:`read_layout` turns them
into what every other cell lists itself: one carried object, two spot boxes and three moves
(:func:`textile_moves`). The rest of the toolkit knows the bobbin only as the carried object
:data:`OBJECT` of these moves.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planning.cell.moves import CarriedObject, Endpoint, Move, SpotBox
from planning.cell.query import ObjectPose, Shape

if TYPE_CHECKING:
    from planning.cell.schema import CellFile

#: The name of the textile layout's one object, the carried and standing bobbin.
OBJECT = "bobbin"


@dataclass(frozen=True)
class TextileLayout:
    """The textile layout's own data (m): the bobbin's size and bore, how deep the claw grips
    it, Regions 1 and 2 (the spot boxes of B and C, W), the approach and retreat heights and
    the teach points by segment (W, m)."""

    bobbin_radius: float
    bobbin_height: float
    bore_radius: float
    grip_depth: float
    region_1: SpotBox
    region_2: SpotBox
    approach_height_b: float
    approach_height_c: float
    retreat_height_c: float
    teach_points: dict[int, np.ndarray]


def read_layout(spec: CellFile) -> tuple[TextileLayout, dict[str, CarriedObject], dict[str, SpotBox], tuple[Move, ...]]:
    """The layout of a validated textile ``cell.yaml`` (the schema has checked that every key
    is there), and the objects, spots and moves it stands for."""
    assert spec.bobbin and spec.region_1 and spec.region_2 and spec.teach_points  # the schema's layout check
    assert spec.approach_height_b and spec.approach_height_c and spec.retreat_height_c
    b = spec.bobbin
    layout = TextileLayout(
        bobbin_radius=b.radius,
        bobbin_height=b.height,
        bore_radius=b.bore_radius,
        grip_depth=b.grip_depth,
        region_1=SpotBox(np.array(spec.region_1.low), np.array(spec.region_1.high)),
        region_2=SpotBox(np.array(spec.region_2.low), np.array(spec.region_2.high)),
        approach_height_b=spec.approach_height_b,
        approach_height_c=spec.approach_height_c,
        retreat_height_c=spec.retreat_height_c,
        teach_points={seg: np.array(spec.teach_points[seg], dtype=float).reshape(-1, 3) for seg in (1, 2, 3)},
    )
    shape = Shape("cylinder", (layout.bobbin_radius, layout.bobbin_height))
    half = layout.bobbin_height / 2
    objects = {OBJECT: CarriedObject(OBJECT, shape, ObjectPose((0.0, 0.0, half)), ObjectPose((0.0, 0.0, half - layout.grip_depth)))}
    moves = textile_moves(
        bobbin_height=layout.bobbin_height,
        grip_depth=layout.grip_depth,
        approach_b=layout.approach_height_b,
        approach_c=layout.approach_height_c,
        retreat_c=layout.retreat_height_c,
        teach_points=layout.teach_points,
    )
    return layout, objects, {"B": layout.region_1, "C": layout.region_2}, moves


#: The textile cell's frozen test sets' seeds, by segment (move number).
TEXTILE_TEST_SET_SEEDS = {1: 1_000_001, 2: 1_000_002, 3: 1_000_003}


def textile_moves(
    *, bobbin_height: float, grip_depth: float, approach_b: float, approach_c: float, retreat_c: float, teach_points: dict[int, np.ndarray]
) -> tuple[Move, ...]:
    """The textile cell's three segments as moves: the bobbin's spot B in Region 1 and C in
    Region 2; B is the TCP ``approach_b`` above the standing bobbin's top, C puts the carried
    bobbin's base ``approach_c`` above its spot, and segment 3 starts ``retreat_c`` above the
    placed bobbin's top."""
    above_top_b = ((0.0, 0.0, bobbin_height), (0.0, 0.0, approach_b))
    carried_at_c = ((0.0, 0.0, approach_c + bobbin_height - grip_depth),)
    above_top_c = ((0.0, 0.0, bobbin_height), (0.0, 0.0, retreat_c))
    home = Endpoint(configuration="home")
    return (
        Move(
            1,
            "A-to-B",
            home,
            Endpoint(spot="B", offsets=above_top_b),
            standing=((OBJECT, "B"),),
            teach_points=teach_points[1],
            test_set_seed=TEXTILE_TEST_SET_SEEDS[1],
        ),
        Move(
            2,
            "B-to-C",
            Endpoint(spot="B", offsets=above_top_b),
            Endpoint(spot="C", offsets=carried_at_c),
            carried=OBJECT,
            teach_points=teach_points[2],
            test_set_seed=TEXTILE_TEST_SET_SEEDS[2],
        ),
        Move(
            3,
            "C-to-A",
            Endpoint(spot="C", offsets=above_top_c),
            home,
            standing=((OBJECT, "C"),),
            teach_points=teach_points[3],
            test_set_seed=TEXTILE_TEST_SET_SEEDS[3],
            reward_route="straight",
        ),
    )
