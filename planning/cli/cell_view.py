"""``cell-view``: show the cell, its regions and a sampled task in Drake's Meshcat.

Serves the scene on 127.0.0.1 (``--host`` to choose another address) and prints the URL
(Ctrl-C ends), or with ``--html FILE`` writes one self-contained page and exits.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.meshcat_options import add_meshcat_options
from planning.cli.options import add_model_dir_option, path_arg
from planning.errors import CellModelError, UnknownMoveError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cell-view", description=__doc__.splitlines()[0])
    p.add_argument(
        "--segment",
        default="1",
        help="the move of the sampled task: its number or name (the textile cell: 1 A->B, 2 B->C, 3 C->A); default 1",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the sampled task (default 0)")
    p.add_argument("--html", type=path_arg, default=None, help="write a self-contained HTML page here instead of serving")
    p.add_argument("--at", choices=["start", "goal"], default="start", help="draw the arm at the task's start or goal")
    p.add_argument(
        "--spheres",
        action="store_true",
        help="also draw the sphere model rrtconnect-fast searches with (translucent orange; the carried object's included)",
    )
    add_model_dir_option(p)
    add_meshcat_options(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        from planning.cell.model import Cell
        from planning.cell.viz import draw_cell_data, draw_frame, draw_task_objects, set_overview_camera, start_meshcat
        from planning.files import OutputError, check_writable_file
        from planning.tasks import TaskSampler

        if args.html is not None:
            check_writable_file(args.html, what="--html file")
        meshcat = start_meshcat(args.host, args.port)
        cell = Cell(args.models, meshcat=meshcat)
        segment = cell.config.move(args.segment).number
        task = TaskSampler(cell, args.seed).sample(segment)
    except (CellModelError, UnknownMoveError, OutputError, ValueError, RuntimeError) as exc:
        print(f"cell-view: error: {exc}", file=sys.stderr)
        return 2
    q = task.start_q if args.at == "start" else task.goal_q
    set_overview_camera(meshcat)
    draw_cell_data(cell, meshcat)
    draw_task_objects(cell, meshcat, q, task)
    draw_frame(meshcat, "/cell/goal", task.goal_pose)
    cell.publish(q)
    if args.spheres:
        from planning.spheres import sphere_model
        from planning.spheres.viz import draw_spheres

        model = sphere_model(cell)
        drawn = draw_spheres(meshcat, model.scene(task.query(cell)), q)
        print(
            f"sphere model: {drawn} spheres (covering tolerance {model.tolerance * 1e3:g} mm), cached in {cell.config.model_dir / '.cache' / 'spheres'}"
        )
    spots = ", ".join(f"({s[0]:+.3f}, {s[1]:+.3f}, {s[2]:+.3f})" for s in task.spots)
    print(f"task {task.task_id}: segment {int(segment)} ({cell.config.move(int(segment)).name}), spot(s) {spots} m (W)")
    if args.html is not None:
        from planning.files import write_atomic

        write_atomic(args.html, meshcat.StaticHtml())
        print(f"wrote {args.html} (open it in a browser; it needs no server)")
        return 0
    print(f"Meshcat is serving the cell at {meshcat.web_url()}  (Ctrl-C to stop)")
    from planning.cell.viz import serve_until_interrupted

    serve_until_interrupted()
    return 0


if __name__ == "__main__":
    sys.exit(main())
