"""The learning curve of a trained policy: environment steps against the benchmark's J."""

from __future__ import annotations

from pathlib import Path

from numpy.typing import ArrayLike

from bbmujoco.rendering.plots import plt


def learning_curve(
    steps: ArrayLike,
    J: ArrayLike,
    J_quiet: ArrayLike,
    lines: dict[str, float],
    title: str,
    out: Path,
) -> Path:
    """The suite's mean J (all cases, and those without noise) against physics steps.

    ``lines`` are horizontal references, label to J (the LQR's, J_oracle); the J axis is
    logarithmic (a failing iterate scores orders of magnitude above a tracking one).
    Saved to ``out``.
    """
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.plot(steps, J, "o-", label="ARS: mean J over the suite")
    ax.plot(steps, J_quiet, "s--", label="ARS: cases without noise")
    for (label, value), style in zip(lines.items(), (":", "-.", "--", "-"), strict=False):
        ax.axhline(value, linestyle=style, color="k", linewidth=1.0, label=f"{label}: {value:.3g}")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps (1 ms physics steps)")
    ax.set_ylabel("J")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
