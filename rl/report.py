"""Tables, statistics and curves from a sweep's folders, in the layout of the paper's Tables 4 and 5.

- Table 4: training success per window of episodes (paper: 250 of 1000) and test-set success,
  one row per method, mean and standard deviation over seeds.
- Table 5: average episode steps and their SD under each noise on the test set, per segment
  and method (the paper shows DDPG against HM-DDPG; every method with the test is listed).
- Statistics that need no normality and few seeds (Agarwal et al., *Deep RL at the edge of
  the statistical precipice*, with their ``rliable`` package): the interquartile mean (IQM)
  over seeds of the test-set success and of the last window's training success, with 95 %
  stratified-bootstrap intervals; episodes until the windowed training success first reaches
  90 % (IQM and interval; a run that never does counts as the budget plus one, and the count
  is given); and two probabilities of improvement over ORI with their intervals: of the
  test-set success, P(method > ORI), and of learning speed, P(method reaches 90 % in fewer
  episodes than ORI) (the paper claims HM is both better and faster).
- Curves as Fig. 6: per method, the seed mean of the windowed success and of the episode
  reward, with a band from the lowest to the highest seed.

Runs are grouped by segment, by training noise and by routing rule (the HM family's), never
pooled: a sweep with two noises gets one table per noise. Markdown and CSV files.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planning.files import write_atomic

#: Windowed training success that counts as learnt, and the window (episodes) it is taken over.
LEARNT_SUCCESS = 0.9
LEARNT_WINDOW = 100
#: Bootstrap resamples for the intervals (fixed generator seed: the report is reproducible).
BOOTSTRAP_REPS = 5000


@dataclass
class RunData:
    algo: str
    segment: int
    seed: int
    noise: str
    episodes: list[dict]
    result: dict | None
    routing: str = ""  # the HM family's routing rule ("" for other algorithms)

    @property
    def method(self) -> tuple[str, str]:
        return self.algo, self.routing


class ReportInputError(ValueError):
    """A file of a sweep cannot be read; the message names it."""


def _mapping(value):
    if not isinstance(value, dict):
        raise ValueError(f"expected a JSON object, got {type(value).__name__}")
    return value


def load_sweep(root: Path) -> list[RunData]:
    """Every run folder of a sweep that has an ``episodes.csv`` (finished or not).

    Raises:
        FileNotFoundError: ``root`` is not a folder.
        ReportInputError: a run's ``config.json``, ``episodes.csv`` or ``result.json`` cannot be
            read; the message names the file.
    """
    from rl.algorithms import uses_replay_memory
    from rl.training import TrainConfig, read_episodes

    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root} is not a folder: give the sweep folder (rl-sweep --out).")

    def read(path: Path, reader):
        try:
            return reader(path)
        except (OSError, ValueError, TypeError, KeyError) as exc:
            raise ReportInputError(
                f"{path} cannot be read ({type(exc).__name__}: {exc}); repair or delete that run "
                f"folder (rl-sweep reruns it), then report again."
            ) from exc

    runs = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and (p / "episodes.csv").is_file()):
        cfg = read(folder / "config.json", lambda f: TrainConfig.from_dict(json.loads(f.read_text())))
        rows = read(folder / "episodes.csv", read_episodes)
        result = None
        if (folder / "result.json").is_file():
            result = read(folder / "result.json", lambda f: _mapping(json.loads(f.read_text())))
        routing = cfg.hp.routing if uses_replay_memory(cfg.algo) else ""
        runs.append(RunData(cfg.algo, int(cfg.segment), int(cfg.seed), cfg.noise, rows, result, routing))
    return runs


def method_label(method: tuple[str, str], runs: list[RunData]) -> str:
    """The paper's name of a method, with its routing rule when the runs use several."""
    from rl.algorithms import algorithm_spec

    algo, routing = method
    several = len({r.routing for r in runs if r.routing}) > 1
    return algorithm_spec(algo).paper_name + (f" ({routing})" if routing and several else "")


def _methods(runs: list[RunData]) -> list[tuple[str, str]]:
    """The methods of ``runs`` in the paper's row order (:data:`rl.algorithms.ALGORITHM_SPECS`)."""
    from rl.algorithms import ALGORITHMS

    return sorted({r.method for r in runs}, key=lambda m: (ALGORITHMS.index(m[0]), m[1]))


def groups(runs: list[RunData]) -> list[tuple[int, str]]:
    """The (segment, training noise) pairs the runs cover, each reported on its own."""
    return sorted({(r.segment, r.noise) for r in runs})


def _fmt(values: list[float]) -> str:
    if not values:
        return "-"
    m = 100 * float(np.mean(values))
    if len(values) == 1:
        return f"{m:.1f}%"
    return f"{m:.1f} ± {100 * float(np.std(values, ddof=1)):.1f}%"


def _test_success(r: RunData) -> float | None:
    return r.result["test_set"]["success_rate"] if r.result and "test_set" in r.result else None


def table4(
    runs: list[RunData], segment: int, window: int, episodes: int | None = None, noise: str | None = None
) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table 4 layout for one segment and training noise (default: the
    runs' only noise; several raise ValueError rather than being pooled)."""
    runs = _select(runs, segment, noise)
    n_ep = episodes or max((len(r.episodes) for r in runs), default=0)
    windows = [(a, min(a + window, n_ep)) for a in range(0, n_ep, window)]
    header = ["Method", *[f"{a + 1}-{b}" for a, b in windows], "Test set", "seeds"]
    rows = []
    for method in _methods(runs):
        mine = [r for r in runs if r.method == method]
        cols = [method_label(method, runs)]
        for a, b in windows:
            vals = [np.mean([float(e["success"]) for e in r.episodes[a:b]]) for r in mine if len(r.episodes) >= b]
            cols.append(_fmt([float(v) for v in vals]))
        cols.append(_fmt([t for r in mine if (t := _test_success(r)) is not None]))
        cols.append(str(len({r.seed for r in mine})))
        rows.append(cols)
    return header, rows


def _select(runs: list[RunData], segment: int, noise: str | None) -> list[RunData]:
    runs = [r for r in runs if r.segment == segment]
    noises = sorted({r.noise for r in runs})
    if noise is None and len(noises) > 1:
        raise ValueError(f"segment {segment} has runs with training noises {noises}: name one (they are not pooled).")
    return [r for r in runs if noise is None or r.noise == noise]


def table5(runs: list[RunData]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the Table 5 layout: steps mean (SD) per test noise, per segment,
    training noise and method (those whose runs have the robustness test)."""
    noises = ["none", "ou", "ou-large", "gaussian"]
    header = ["Segment", "Trained with", "Method", *[f"{n}: steps (SD)" for n in noises], *[f"{n}: success" for n in noises]]
    rows = []
    for seg, train_noise in groups(runs):
        for method in _methods(runs):
            mine = [
                r
                for r in runs
                if r.segment == seg and r.noise == train_noise and r.method == method and r.result and "noise_robustness" in r.result
            ]
            if not mine:
                continue
            steps, succ = [], []
            for n in noises:
                entries = [e for r in mine for e in (r.result or {})["noise_robustness"] if e["noise"] == n]
                steps.append(
                    f"{np.mean([e['steps_mean'] for e in entries]):.1f} ({np.mean([e['steps_sd'] for e in entries]):.1f})"
                    if entries
                    else "-"
                )
                succ.append(_fmt([e["success_rate"] for e in entries]))
            rows.append([str(seg), train_noise, method_label(method, runs), *steps, *succ])
    return header, rows


# ---------------------------------------------------------------------- statistics


def episodes_to_learn(run: RunData, threshold: float = LEARNT_SUCCESS, window: int = LEARNT_WINDOW) -> int | None:
    """First episode at which the success over the last ``window`` episodes reaches
    ``threshold``; None if it never does."""
    succ = np.array([float(e["success"]) for e in run.episodes])
    if len(succ) < window:
        return None
    rate = np.convolve(succ, np.ones(window) / window, mode="valid")
    hit = np.flatnonzero(rate >= threshold)
    return int(hit[0] + window) if hit.size else None


def _last_window_success(run: RunData, window: int) -> float:
    return float(np.mean([float(e["success"]) for e in run.episodes[-window:]]))


def _iqm_interval(scores: np.ndarray, rng_seed: int = 0, reps: int = BOOTSTRAP_REPS) -> tuple[float, float, float]:
    """IQM of ``scores`` (one per seed) and its 95 % stratified-bootstrap interval (rliable,
    ``reps`` resamples)."""
    from rliable import library as rly
    from rliable import metrics

    with _seeded_bootstrap(rng_seed) as rs:
        point, ci = rly.get_interval_estimates(
            {"m": scores.reshape(-1, 1)}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps, random_state=rs
        )
    return float(point["m"][0]), float(ci["m"][0, 0]), float(ci["m"][1, 0])


@contextlib.contextmanager
def _seeded_bootstrap(rng_seed: int):
    """Make rliable's bootstrap reproducible, leaving the caller's generators as they were.

    rliable 1.2 accepts a ``random_state`` but its stratified resampling draws from numpy's
    global generator (``np.random.choice``), so the intervals changed from one report to the
    next; the global generator is seeded here and restored afterwards. arch 7 also warns
    about the RandomState rliable hands it; that warning is silenced.
    """
    saved = np.random.get_state()
    np.random.seed(rng_seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield np.random.RandomState(rng_seed)
    finally:
        np.random.set_state(saved)


def probability_of_improvement(x: np.ndarray, y: np.ndarray, rng_seed: int = 0, reps: int = BOOTSTRAP_REPS) -> tuple[float, float, float]:
    """P(X > Y) (ties count half) of per-seed scores ``x`` and ``y``, with its 95 %
    stratified-bootstrap interval (rliable, ``reps`` resamples)."""
    from rliable import library as rly
    from rliable import metrics

    with _seeded_bootstrap(rng_seed) as rs:
        point, ci = rly.get_interval_estimates(
            {"p": (x.reshape(-1, 1), y.reshape(-1, 1))}, metrics.probability_of_improvement, reps=reps, random_state=rs
        )
    lo, hi = np.asarray(ci["p"]).reshape(-1)[:2]
    return float(point["p"]), float(lo), float(hi)


def _pct(t: tuple[float, float, float]) -> str:
    return f"{100 * t[0]:.1f}% [{100 * t[1]:.1f}, {100 * t[2]:.1f}]"


def stats_table(
    runs: list[RunData], segment: int, noise: str, window: int, reps: int = BOOTSTRAP_REPS
) -> tuple[list[str], list[list[str]]]:
    """IQM and 95 % intervals per method (see the module docstring), P(method > ORI) on test
    success and P(method learns faster than ORI); ``reps`` bootstrap resamples per interval."""
    runs = _select(runs, segment, noise)
    header = [
        "Method",
        "seeds",
        "test success IQM [95% CI]",
        f"last {window} ep. training success IQM [95% CI]",
        f"episodes to {LEARNT_SUCCESS:.0%} ({LEARNT_WINDOW}-ep. window) IQM [95% CI]",
        "P(> ORI) on test success [95% CI]",
        f"P(faster than ORI to {LEARNT_SUCCESS:.0%}) [95% CI]",
    ]
    finished = [r for r in runs if _test_success(r) is not None]
    budget = max((len(r.episodes) for r in finished), default=0)
    ori_runs = [r for r in finished if r.algo == "ddpg"]
    ori_test = np.array([_test_success(r) for r in ori_runs])
    ori_learn = episodes_to_learn_scores(ori_runs, budget)
    rows = []
    for method in _methods(finished):
        mine = [r for r in finished if r.method == method]
        test = np.array([_test_success(r) for r in mine])
        train = np.array([_last_window_success(r, window) for r in mine])
        to_learn = episodes_to_learn_scores(mine, budget)
        never = int(np.sum(to_learn > budget))
        t = _iqm_interval(to_learn, reps=reps)
        learn_txt = f"{t[0]:.0f} [{t[1]:.0f}, {t[2]:.0f}]" + (f" ({never} never)" if never else "")
        better, faster = "-", "-"
        if method[0] != "ddpg" and len(ori_runs) > 0:
            better = "{:.2f} [{:.2f}, {:.2f}]".format(*probability_of_improvement(test, ori_test, reps=reps))
            faster = "{:.2f} [{:.2f}, {:.2f}]".format(*probability_of_improvement(-to_learn, -ori_learn, reps=reps))
        rows.append(
            [
                method_label(method, runs),
                str(len(mine)),
                _pct(_iqm_interval(test, reps=reps)),
                _pct(_iqm_interval(train, reps=reps)),
                learn_txt,
                better,
                faster,
            ]
        )
    return header, rows


def episodes_to_learn_scores(runs: list[RunData], budget: int) -> np.ndarray:
    """:func:`episodes_to_learn` of each run, a run that never learnt counting as ``budget`` + 1
    (so it ranks behind every run that did)."""
    learnt = [episodes_to_learn(r) for r in runs]
    return np.array([n if n is not None else budget + 1 for n in learnt], dtype=float)


# ---------------------------------------------------------------------- files and figures


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def write_csv(header: list[str], rows: list[list[str]], path: Path) -> None:
    """A table as CSV, atomically."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    write_atomic(path, buf.getvalue())


def plot_band_curves(runs: list[RunData], segment: int, noise: str, path: Path, *, window: int = 50) -> Path:
    """Fig. 6 with bands: per method, windowed success and episode reward (means of ``window``
    episodes), seed mean as a line and lowest-to-highest seed as a band."""
    from matplotlib.figure import Figure

    from planning.compare.plots import save_figure

    runs = _select(runs, segment, noise)
    fig = Figure(figsize=(12, 3.8))
    axes = fig.subplots(1, 2)
    for method in _methods(runs):
        mine = [r for r in runs if r.method == method and len(r.episodes) >= window]
        if not mine:
            continue
        n = min(len(r.episodes) for r in mine)
        kernel = np.ones(window) / window
        x = np.arange(window, n + 1)
        for ax, key, scale in ((axes[0], "success", 100.0), (axes[1], "return", 1.0)):
            ys = np.array([scale * np.convolve([float(e[key]) for e in r.episodes[:n]], kernel, mode="valid") for r in mine])
            line = ax.plot(x, ys.mean(axis=0), label=f"{method_label(method, runs)} ({len(mine)} seeds)")[0]
            ax.fill_between(x, ys.min(axis=0), ys.max(axis=0), color=line.get_color(), alpha=0.2)
    axes[0].set_ylabel(f"training success, last {window} episodes (%)")
    axes[1].set_ylabel(f"episode reward, mean of {window}")
    for ax in axes:
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return save_figure(fig, path, f"segment {segment}, trained with {noise} noise: seed mean, band = lowest to highest seed")


def write_report(root: Path, out: Path, *, window: int = 250) -> dict[str, Path]:
    """Write, per segment and training noise, ``table4_segment<N>[_<noise>].{md,csv}``,
    ``stats_...`` and ``curves_...png``, plus ``summary.{md,csv}`` (every statistics row, with
    its segment and training noise: the README's table), ``table5.{md,csv}`` and ``report.md``
    under ``out``."""
    runs = load_sweep(root)
    if not runs:
        raise FileNotFoundError(f"no run folders with an episodes.csv under {root}.")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    md = []
    summary_header, summary_rows = None, []
    several_noises = len({r.noise for r in runs}) > 1
    for seg, noise in groups(runs):
        tag = f"segment{seg}" + (f"_{noise}" if several_noises else "")
        what = f"segment {seg}, trained with {noise} noise"
        h, rows = table4(runs, seg, window, noise=noise)
        write_csv(h, rows, out / f"table4_{tag}.csv")
        write_atomic(out / f"table4_{tag}.md", markdown(h, rows) + "\n")
        md.append(
            f"### Table 4 layout, {what} (training success per {window}-episode window, test-set success; mean ± SD over seeds)\n\n"
            + markdown(h, rows)
        )
        h, rows = stats_table(runs, seg, noise, window)
        if rows:
            write_csv(h, rows, out / f"stats_{tag}.csv")
            write_atomic(out / f"stats_{tag}.md", markdown(h, rows) + "\n")
            md.append(f"### Statistics, {what} (IQM over seeds, 95 % stratified-bootstrap intervals, rliable)\n\n" + markdown(h, rows))
            written[f"stats_{tag}"] = out / f"stats_{tag}.md"
            summary_header = ["Segment", "Trained with", *h]
            summary_rows += [[str(seg), noise, *row] for row in rows]
        written[f"curves_{tag}"] = plot_band_curves(runs, seg, noise, out / f"curves_{tag}.png", window=max(1, window // 5))
        written[f"table4_{tag}"] = out / f"table4_{tag}.md"
    if summary_rows and summary_header is not None:
        write_csv(summary_header, summary_rows, out / "summary.csv")
        write_atomic(out / "summary.md", markdown(summary_header, summary_rows) + "\n")
        md.insert(
            0,
            "### Summary: the statistics of every segment (IQM over seeds, 95 % stratified-bootstrap intervals)\n\n"
            + markdown(summary_header, summary_rows),
        )
        written["summary"] = out / "summary.md"
    h, rows = table5(runs)
    if rows:
        write_csv(h, rows, out / "table5.csv")
        write_atomic(out / "table5.md", markdown(h, rows) + "\n")
        md.append("### Table 5 layout (test set: average episode steps and SD under each noise)\n\n" + markdown(h, rows))
        written["table5"] = out / "table5.md"
    write_atomic(out / "report.md", "\n\n".join(md) + "\n")
    written["report"] = out / "report.md"
    return written
