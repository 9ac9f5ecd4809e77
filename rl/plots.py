"""Learning-curve figures of training runs (``episodes.csv``), like the paper's Fig. 6 and 7."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from planning.compare.plots import save_figure
from rl.training import read_episodes


def _windows(values: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Episode index at each window's end and the window means."""
    n = len(values) // window
    if n == 0:
        return np.array([len(values)]), np.array([values.mean()]) if len(values) else np.array([np.nan])
    v = values[: n * window].reshape(n, window).mean(axis=1)
    return (np.arange(1, n + 1) * window), v


def plot_learning_curves(runs: dict[str, Path], path: Path, *, window: int = 25, smooth: int | None = None, title: str = "") -> Path:
    """Learning curves of training CSVs (``episodes.csv``), one line per labelled run.

    Panels: episode reward and episode steps (moving average over ``smooth`` episodes, default
    ``window``) and the success rate per window of ``window`` episodes (the paper's Table 4
    uses 250). ``runs`` maps a label to a CSV path. Returns the PNG's path.
    """
    fig = Figure(figsize=(15, 3.8))
    axes = fig.subplots(1, 3)
    for label, csv_path in runs.items():
        rows = read_episodes(csv_path)
        if not rows:
            continue
        ep, ret, steps, succ = (np.array([r[k] for r in rows], dtype=float) for k in ("episode", "return", "steps", "success"))
        k = max(1, min(smooth or window, len(rows)))
        kernel = np.ones(k) / k
        axes[0].plot(ep[k - 1 :], np.convolve(ret, kernel, mode="valid"), label=label)
        axes[1].plot(ep[k - 1 :], np.convolve(steps, kernel, mode="valid"), label=label)
        x, y = _windows(succ, window)
        axes[2].plot(x, 100 * y, marker="o", label=label)
    axes[0].set_ylabel(f"episode reward (mean of {smooth or window})")
    axes[1].set_ylabel(f"episode steps (mean of {smooth or window})")
    axes[2].set_ylabel(f"success per {window}-episode window (%)")
    axes[2].set_ylim(-2, 102)
    for ax in axes:
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
    axes[0].legend()
    return save_figure(fig, path, title)
