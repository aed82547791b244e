"""Plot primitives of the study's figures (matplotlib, headless Agg backend).

State histories with units, the voltage, comparisons overlaid (MuJoCo / analytic / linear),
grouped bars and curves.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bbmujoco.simulation.run import Run  # noqa: E402

PANELS = (
    ("θ (rad)", lambda run: run.x[:, 0]),
    ("θ̇ (rad/s)", lambda run: run.x[:, 1]),
    ("r (m)", lambda run: run.x[:, 2]),
    ("ṙ (m/s)", lambda run: run.x[:, 3]),
    ("V (V)", lambda run: run.u),
)


def state_figure(
    runs: Sequence[tuple[str, Run]],
    title: str,
    out: Path,
    *,
    show_ref: bool = True,
    show_estimate: bool = False,
    t_max: float | None = None,
) -> Path:
    """Five stacked panels (θ, θ̇, r, ṙ, V) of one or more labelled runs, saved to ``out``."""
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(8, 9), sharex=True)
    for label, run in runs:
        for ax, (_, series) in zip(axes, PANELS, strict=True):
            ax.plot(run.t, series(run), label=label, linewidth=1.2)
        if show_estimate and "x_hat" in run.extra:
            for j, ax in zip((0, 1, 2, 3), axes, strict=False):
                ax.plot(
                    run.t, run.extra["x_hat"][:, j], "--", linewidth=0.9, label=f"{label} estimate"
                )
        if show_ref and "r_ref" in run.extra:
            axes[2].plot(run.t, run.extra["r_ref"], "k:", linewidth=1.0)
        if "y" in run.extra and show_estimate:
            y = run.extra["y"]
            axes[2].plot(run.t, y[:, 1], ".", markersize=2.5, label=f"{label} ultrasonic")
    for ax, (name, _) in zip(axes, PANELS, strict=True):
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    if t_max is not None:
        axes[-1].set_xlim(0, t_max)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out)


def bar_figure(
    labels: Sequence[str],
    series: dict[str, Sequence[float]],
    ylabel: str,
    title: str,
    out: Path,
    *,
    log: bool = False,
    errors: dict[str, Sequence[float]] | None = None,
) -> Path:
    """Grouped bars: one group per label, one bar per series (published, analytic, MuJoCo)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(labels))
    for i, (name, values) in enumerate(series.items()):
        err = errors.get(name) if errors else None
        ax.bar(x + i * width, values, width, label=name, yerr=err, capsize=3)
    ax.set_xticks(x + 0.4 - width / 2, labels)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, out)


def curve_figure(
    x: np.ndarray, curves: dict[str, np.ndarray], xlabel: str, ylabel: str, title: str, out: Path
) -> Path:
    """Line plot of several curves over one abscissa."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, y in curves.items():
        ax.plot(x, y, marker="o", label=name)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, out)


def _save(fig: plt.Figure, out: Path) -> Path:
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
