"""What an experiment is: the quantities it measures and what one model's run of it found."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.run import Run

#: Names of the state's entries, in the state's order.
STATE_NAMES = ("theta", "theta_dot", "r", "r_dot")


@dataclass
class Outcome:
    """What one experiment measured on one model: named numbers and the runs behind them."""

    values: dict[str, float]
    runs: dict[str, Run] = field(default_factory=dict)


@dataclass(frozen=True)
class Quantity:
    """A measured quantity: its key, a label with unit, and the report's value (text)."""

    key: str
    label: str
    published: str


@dataclass(frozen=True)
class Experiment:
    """One experiment of the study."""

    id: str
    title: str
    published_figure: str
    description: str
    quantities: tuple[Quantity, ...]
    measure: Callable[[BallBeamParams, str, bool], Outcome]
    #: builds the figures from both models' outcomes (see :mod:`bbmujoco.study.figures`)
    figures: Callable[[dict[str, Outcome], Path, str], list[Path]]
    #: the MuJoCo run replayed as this experiment's video, if motion matters
    video: str | None = None
