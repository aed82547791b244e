"""The simulation loop: drive a plant with a voltage law and record a :class:`Run`."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from bbmujoco.analytic import on_beam
from bbmujoco.plants import MujocoPlant, Plant, steps_per
from bbmujoco.run import Run

#: A voltage law: (time s, true state) -> voltage V, evaluated once per control period.
VoltageLaw = Callable[[float, np.ndarray], float]

SAMPLE_PERIOD = 0.01  # s: the control period and the 100 Hz sampling of runs


def constant(voltage: float) -> VoltageLaw:
    """A law that holds ``voltage`` (V)."""
    return lambda t, x: voltage


def simulate(
    plant: Plant,
    law: VoltageLaw,
    x0: ArrayLike,
    duration: float,
    *,
    period: float = SAMPLE_PERIOD,
    on_ball_off: Callable[[float], None] | None = None,
) -> Run:
    """Run ``plant`` from ``x0`` for ``duration`` s, the voltage updated every ``period`` s.

    The run is sampled at every control period. When the ball leaves the beam the run records
    ``t_ball_off``, calls ``on_ball_off(t)`` once and goes on to the end (on MuJoCo the ball
    falls). MuJoCo runs record the largest loop-closure error in ``meta["max_loop_gap"]``.
    """
    n_sub = steps_per(period, plant.timestep)
    n = int(math.floor(duration / period + 1e-9)) + 1
    t = np.arange(n) * period
    x = np.empty((n, 4))
    u = np.empty(n)
    t_off = float("nan")
    plant.reset(x0, law(0.0, np.asarray(x0, dtype=float)))
    gap = 0.0
    measure_gap = isinstance(plant, MujocoPlant)
    for k in range(n):
        x[k] = plant.state()
        u[k] = law(t[k], x[k])
        if measure_gap:
            gap = max(gap, plant.loop_gap())
        if math.isnan(t_off) and not on_beam(plant.params, x[k, 2]):
            t_off = float(t[k])
            if on_ball_off is not None:
                on_ball_off(t_off)
        if k < n - 1:
            plant.advance(u[k], n_sub)
    meta = {"period": period, "timestep": plant.timestep}
    if measure_gap:
        meta["max_loop_gap"] = gap
    return Run(t=t, x=x, u=u, t_ball_off=t_off, meta=meta)
