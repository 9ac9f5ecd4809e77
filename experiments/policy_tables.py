"""The tables of the shipped policies, from their own files:

    python experiments/policy_tables.py > docs/results/policies.md

The test-set tables read each ``models/policies/*.json`` and ``models/machine_tending/policies/*.json``
(the result ``rl-train`` recorded in it and its provenance); the noise tables read the
``rl-eval --noise-test`` outputs in ``docs/results/<policy>.json`` and
``docs/results/machine-tending/<policy>.json`` (the paper's Table 5: episodes under each
exploration noise added to every action).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOISES = (("none", "none"), ("ou", "ou (+-0.5)"), ("ou-large", "ou-large (+-1)"), ("gaussian", "gaussian (var 0.5)"))
ARROWS = {1: "1 (A -> B)", 2: "2 (B -> C)", 3: "3 (C -> A)"}


def test_set_table(policies: Path, arrows: dict[int, str] = ARROWS) -> str:
    """One row per shipped policy in ``policies``: its test-set result and how it was trained
    (``arrows``: how a segment is named)."""
    lines = [
        "| policy | segment | test set | collisions | steps, mean ± SD | training |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for path in sorted(policies.glob("*.json")):
        prov = json.loads(path.read_text())["provenance"]
        t, sel, hp = prov["test_set"], prov.get("selected_iterate", {}), prov.get("hyperparameters", {})
        chosen = (
            f"iterate of episode {sel['episode']}, the best validated on {sel['episodes']} tasks"
            if sel.get("rule") != "last" and "episodes" in sel
            else "last iterate"
        )
        lines.append(
            f"| `{path.stem}` | {arrows.get(prov['segment'], prov['segment'])} | **{100 * t['success_rate']:.1f} %** "
            f"({t['episodes']} tasks) | {100 * t['collision_rate']:.1f} % | {t['steps_mean']:.1f} ± {t['steps_sd']:.1f} | "
            f"{prov['episodes']} episodes of at most {prov['max_steps']} steps, seed {prov['seed']}, gamma {hp.get('gamma')}; {chosen} |"
        )
    return "\n".join(lines)


def noise_table(results: Path) -> str:
    """One row per policy with an ``rl-eval --noise-test`` output: success and mean steps per noise."""
    lines = ["| policy | " + " | ".join(label for _, label in NOISES) + " |", "| --- |" + " --- |" * len(NOISES)]
    for path in sorted(results.glob("*-segment[123].json")):
        by_noise = {r["noise"]: r for r in json.loads(path.read_text())["results"]}
        cells = [
            f"{100 * by_noise[n]['success_rate']:.0f} % ({by_noise[n]['steps_mean']:.0f} steps, {by_noise[n]['episodes']} ep.)"
            if n in by_noise
            else "-"
            for n, _ in NOISES
        ]
        lines.append(f"| `{path.stem}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) > 1:
        sys.exit(__doc__)
    print("# The shipped policies\n")
    print("Made by `python experiments/policy_tables.py` from `models/policies/*.json` and `docs/results/*-segmentN.json`.\n")
    print("## On the frozen test set (no noise, the training step limit)\n")
    print(test_set_table(ROOT / "models" / "policies") + "\n")
    print("## Under exploration noise (the paper's Table 5)\n")
    print(noise_table(ROOT / "docs" / "results") + "\n")
    from planning.cell.config import SHIPPED_CELLS, load_cell_config

    cell = SHIPPED_CELLS["machine-tending"]
    moves = {m.number: f"{m.number} ({m.name})" for m in load_cell_config(cell).moves}
    print("## The machine-tending cell's policies\n")
    print(
        "From `models/machine_tending/policies/*.json` and `docs/results/machine-tending/*-segmentN.json` "
        "([the cell](../machine-tending.md)).\n"
    )
    print(test_set_table(cell / "policies", moves) + "\n")
    noise_results = ROOT / "docs" / "results" / "machine-tending"
    if list(noise_results.glob("*-segment[123].json")):
        print(noise_table(noise_results))
    else:
        print(
            "Not yet tested under noise: `rl-eval --policy models/machine_tending/policies/<policy> --max-steps 400 "
            "--noise-test --json docs/results/machine-tending/<policy>.json` adds them here."
        )
