"""Tables and curves from a sweep's folders, in the layout of the paper's Tables 4 and 5.

Table 4: training success per window of episodes (paper: 250 of 1000) and test-set success,
one row per method, mean and standard deviation over seeds. Table 5: average episode steps
and their SD under each noise on the test set, DDPG against HM-DDPG per segment. Both as
Markdown and CSV; curves as Fig. 6 / Fig. 7 (seed-averaged per method).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Method names of the paper for our algorithm names, in the paper's row order.
METHOD_NAMES = {"ddpg": "ORI", "ppo": "PPO", "sac": "SAC", "hm1": "HM1", "hm2": "HM2", "hm3": "HM3", "hm4": "HM4", "hm5": "HM5", "hm-ddpg": "HM"}


@dataclass
class RunData:
    algo: str
    segment: int
    seed: int
    noise: str
    episodes: list[dict]
    result: dict | None


def load_sweep(root: Path) -> list[RunData]:
    """Every run folder of a sweep that has an ``episodes.csv`` (finished or not)."""
    runs = []
    for folder in sorted(p for p in Path(root).iterdir() if p.is_dir() and (p / "episodes.csv").is_file()):
        cfg = json.loads((folder / "config.json").read_text())
        with (folder / "episodes.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        result = json.loads((folder / "result.json").read_text()) if (folder / "result.json").is_file() else None
        runs.append(RunData(cfg["algo"], int(cfg["segment"]), int(cfg["seed"]), cfg["noise"], rows, result))
    return runs


def _fmt(values: list[float]) -> str:
    if not values:
        return "-"
    m = 100 * float(np.mean(values))
    if len(values) == 1:
        return f"{m:.1f}%"
    return f"{m:.1f} ± {100 * float(np.std(values, ddof=1)):.1f}%"


def table4(runs: list[RunData], segment: int, window: int, episodes: int | None = None) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table 4 layout for one segment (training noise as recorded)."""
    runs = [r for r in runs if r.segment == segment]
    n_ep = episodes or max((len(r.episodes) for r in runs), default=0)
    windows = [(a, min(a + window, n_ep)) for a in range(0, n_ep, window)]
    header = ["Method", *[f"{a + 1}-{b}" for a, b in windows], "Test set", "seeds"]
    rows = []
    for algo, name in METHOD_NAMES.items():
        mine = [r for r in runs if r.algo == algo]
        if not mine:
            continue
        cols = [name]
        for a, b in windows:
            vals = [np.mean([float(e["success"]) for e in r.episodes[a:b]]) for r in mine if len(r.episodes) >= b]
            cols.append(_fmt(vals))
        tests = [r.result["test_set"]["success_rate"] for r in mine if r.result and "test_set" in r.result]
        cols.append(_fmt(tests))
        cols.append(str(len({r.seed for r in mine})))
        rows.append(cols)
    return header, rows


def table5(runs: list[RunData]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table 5 layout: steps mean (SD) per noise, DDPG vs HM-DDPG per segment."""
    noises = ["none", "ou", "ou-large", "gaussian"]
    header = ["Segment", "Method", *[f"{n}: steps (SD)" for n in noises], *[f"{n}: success" for n in noises]]
    rows = []
    for seg in sorted({r.segment for r in runs}):
        for algo in ("ddpg", "hm-ddpg"):
            mine = [r for r in runs if r.segment == seg and r.algo == algo and r.result and "noise_robustness" in r.result]
            if not mine:
                continue
            steps, succ = [], []
            for n in noises:
                entries = [e for r in mine for e in r.result["noise_robustness"] if e["noise"] == n]
                steps.append(f"{np.mean([e['steps_mean'] for e in entries]):.1f} ({np.mean([e['steps_sd'] for e in entries]):.1f})" if entries else "-")
                succ.append(_fmt([e["success_rate"] for e in entries]))
            rows.append([str(seg), METHOD_NAMES[algo], *steps, *succ])
    return header, rows


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def write_csv(header: list[str], rows: list[list[str]], path: Path) -> None:
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def mean_curves(runs: list[RunData], segment: int, out_dir: Path) -> dict[str, Path]:
    """Seed-averaged ``episodes.csv`` per method (episode-wise mean over the seeds that have it)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for algo, name in METHOD_NAMES.items():
        mine = [r for r in runs if r.segment == segment and r.algo == algo and r.episodes]
        if not mine:
            continue
        n = min(len(r.episodes) for r in mine)
        path = out_dir / f"mean-{algo}-segment{segment}.csv"
        with path.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=["episode", "steps", "return", "success"])
            w.writeheader()
            for i in range(n):
                w.writerow({"episode": i + 1, **{k: float(np.mean([float(r.episodes[i][k]) for r in mine])) for k in ("steps", "return", "success")}})
        paths[name] = path
    return paths


def write_report(root: Path, out: Path, *, window: int = 250) -> dict[str, Path]:
    """Write table4_segment<N>.{md,csv}, table5.{md,csv} and curves_segment<N>.png under ``out``."""
    from planning.plots import plot_learning_curves

    runs = load_sweep(root)
    if not runs:
        raise FileNotFoundError(f"no run folders with an episodes.csv under {root}.")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    md = []
    for seg in sorted({r.segment for r in runs}):
        h, rows = table4(runs, seg, window)
        write_csv(h, rows, out / f"table4_segment{seg}.csv")
        (out / f"table4_segment{seg}.md").write_text(markdown(h, rows) + "\n")
        md.append(f"### Table 4 layout, segment {seg} (training success per {window}-episode window, test-set success; mean ± SD over seeds)\n\n" + markdown(h, rows))
        curves = mean_curves(runs, seg, out / "curves")
        written[f"curves_segment{seg}"] = plot_learning_curves(curves, out / f"curves_segment{seg}.png", window=max(1, window // 5),
                                                                title=f"segment {seg}, mean over seeds")
        written[f"table4_segment{seg}"] = out / f"table4_segment{seg}.md"
    h, rows = table5(runs)
    if rows:
        write_csv(h, rows, out / "table5.csv")
        (out / "table5.md").write_text(markdown(h, rows) + "\n")
        md.append("### Table 5 layout (test set: average episode steps and SD under each noise)\n\n" + markdown(h, rows))
        written["table5"] = out / "table5.md"
    (out / "report.md").write_text("\n\n".join(md) + "\n")
    written["report"] = out / "report.md"
    return written
