"""The study's experiments (SPEC section 6) as declarative definitions.

Each :class:`Experiment` names what it measures, the seed's value for each quantity and one
function that measures them on a model ("ode" or "mujoco"). The report, the tests and the
command line all read these definitions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bbmujoco import motor_test_rig
from bbmujoco.operating_point import trim
from bbmujoco.params import BallBeamParams
from bbmujoco.plants import make_plant
from bbmujoco.run import Run
from bbmujoco.sim import constant, simulate


@dataclass
class Outcome:
    """What one experiment measured on one model: named numbers and the runs behind them."""

    values: dict[str, float]
    runs: dict[str, Run] = field(default_factory=dict)


@dataclass(frozen=True)
class Quantity:
    """A measured quantity: its key, a label with unit, and the seed's value (text)."""

    key: str
    label: str
    seed: str


@dataclass(frozen=True)
class Experiment:
    """One experiment of the study."""

    id: str
    title: str
    seed_figure: str
    description: str
    quantities: tuple[Quantity, ...]
    measure: Callable[[BallBeamParams, str, bool], Outcome]


def _e1(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    values: dict[str, float] = {}
    for inertia in ("seed", "physical"):
        q = p.replace(motor_inertia_model=inertia)
        step = (
            motor_test_rig.closed_form(q, 4.0)
            if model == "ode"
            else motor_test_rig.simulate_mujoco(q, 4.0)
        )
        values[f"no_load_rpm_{inertia}"] = step.no_load_speed_rpm
        values[f"tau_ms_{inertia}"] = 1e3 * step.time_constant
    return Outcome(values)


def _time_to_fraction(t: np.ndarray, y: np.ndarray, target: float, fraction: float) -> float:
    """First time y reaches ``fraction`` of the way from y[0] to ``target``."""
    level = y[0] + fraction * (target - y[0])
    reached = np.nonzero((y - level) * np.sign(target - y[0]) >= 0)[0]
    return float(t[reached[0]]) if reached.size else math.nan


def _e2(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    run = simulate(make_plant(model, p), constant(0.0), [0.0, 0.0, 0.5, 0.0], 3.0 if quick else 5.0)
    t90 = _time_to_fraction(run.t, run.x[:, 0], -math.pi / 2, 0.9)
    values = {"t90": t90, "t_ball_off": run.t_ball_off, "theta_final": float(run.x[-1, 0])}
    if "max_loop_gap" in run.meta:
        values["max_loop_gap"] = run.meta["max_loop_gap"]
    return Outcome(values, {"open_loop_v0": run})


def _e5(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    plant = make_plant(model, p)
    op = trim(plant, 0.5)
    run = simulate(plant, constant(op.u0 - 0.02), op.x0, 2.5 if quick else 6.0)
    values = {
        "u0": op.u0,
        "theta_at_1s": float(np.interp(1.0, run.t, run.x[:, 0])),
        "r_at_2_5s": float(np.interp(2.5, run.t, run.x[:, 2])),
        "t_ball_off": run.t_ball_off,
    }
    return Outcome(values, {"trim_step": run})


EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        id="E1",
        title="Motor validation",
        seed_figure="4",
        description=(
            "The motor alone (linkage removed) on a 4 V step: no-load speed and the time to "
            "63 % of it, with the seed's motor-inertia formula and with the physical one."
        ),
        quantities=(
            Quantity("no_load_rpm_seed", "no-load speed, rpm", "11800 (datasheet 11500)"),
            Quantity("tau_ms_seed", "time constant (seed JM), ms", "about 20 (datasheet 21)"),
            Quantity("tau_ms_physical", "time constant (physical JM), ms", "—"),
        ),
        measure=_e1,
    ),
    Experiment(
        id="E2",
        title="Open loop from rest, V = 0",
        seed_figure="7, 8",
        description=(
            "Level beam, ball at rest at r = 0.5 m, no voltage: the gear falls toward -pi/2 "
            "and the ball rolls off the free end."
        ),
        quantities=(
            Quantity("t90", "time to 90 % of the fall to -pi/2, s", "about 2/3"),
            Quantity("theta_final", "final gear angle, rad", "-1.57"),
            Quantity("t_ball_off", "ball leaves the beam at, s", "rolls off the free end"),
            Quantity("max_loop_gap", "largest loop-closure error, m", "—"),
        ),
        measure=_e2,
    ),
    Experiment(
        id="E5",
        title="Open loop, trim - 0.02 V step",
        seed_figure="12",
        description=(
            "From the trimmed level beam at r = 0.5 m the voltage drops 0.02 V below the trim: "
            "the gear angle falls and the ball rolls toward the free end."
        ),
        quantities=(
            Quantity("u0", "trim voltage at r = 0.5 m, V", "0.68772"),
            Quantity("theta_at_1s", "gear angle at 1 s, rad", "falls (Fig. 12)"),
            Quantity("r_at_2_5s", "ball position at 2.5 s, m", "rolls toward the free end"),
            Quantity("t_ball_off", "ball leaves the beam at, s", "rolls off the far end"),
        ),
        measure=_e5,
    ),
)


def by_id(experiment_id: str) -> Experiment:
    """Look an experiment up by its id (``"E2"``)."""
    for exp in EXPERIMENTS:
        if exp.id == experiment_id:
            return exp
    raise KeyError(
        f"no experiment {experiment_id!r}; known: {', '.join(e.id for e in EXPERIMENTS)}"
    )
