"""The simulation loop: a plant, a controller, sensors, noise, saturation, a reference.

Once per control period the loop reads the plant, produces the sensor readings, asks the
controller for a voltage, saturates it and holds it; the motor noise (a new sample every
:data:`~bbmujoco.simulation.noise.NOISE_HOLD` s) is added on top, so the plant is
advanced in chunks split at the noise boundaries. Sampling, hold, saturation, noise and
sensors live here, not in the plant or the controller; what the plant reports about itself
(:meth:`~bbmujoco.simulation.plant.Plant.diagnostics`) and the controller's estimate
(:meth:`~controllers.Controller.estimate`) go into the run.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.machine.analytic import on_beam
from bbmujoco.simulation.noise import NOISE_HOLD, HoldSchedule, noise_samples
from bbmujoco.simulation.plant import Plant, steps_per
from bbmujoco.simulation.reference import Reference
from bbmujoco.simulation.run import Run
from bbmujoco.simulation.sensors import CONTROL_PERIOD, SensorConfig, SensorModel
from controllers import Controller, Observation

SAMPLE_PERIOD = CONTROL_PERIOD  # s: runs are sampled at every control period (100 Hz)


class ConstantVoltage(Controller):
    """Open loop: hold ``voltage`` (V) whatever is measured."""

    def __init__(self, voltage: float) -> None:
        self.value = float(voltage)

    def reset(self, x0: ArrayLike) -> None:
        """Nothing to reset."""

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """Return the constant voltage."""
        return self.value


def constant(voltage: float) -> ConstantVoltage:
    """Open-loop controller holding ``voltage`` (V)."""
    return ConstantVoltage(voltage)


def simulate(
    plant: Plant,
    controller: Controller,
    x0: ArrayLike,
    duration: float,
    *,
    reference: Reference | None = None,
    noise: float = 0.0,
    saturation: float | None = None,
    seed: int = 0,
    sensors: SensorConfig | None = None,
) -> Run:
    """Run ``plant`` under ``controller`` from ``x0`` for ``duration`` s.

    Parameters
    ----------
    plant : Plant
        The plant (MuJoCo, analytic or linear).
    controller : controllers.Controller
        Called once per control period with the true state and the sensor readings.
    x0 : array_like, shape (4,)
        Initial state.
    duration : float
        Length of the run, s.
    reference : Reference, optional
        Ball reference (default: the initial ball position).
    noise : float
        Motor noise as a fraction of the rated voltage (0.01 is the report's 1 %).
    saturation : float or None
        Voltage limit, V (None or 0: none).
    seed : int
        Seed of the motor noise and the sensor errors.
    sensors : SensorConfig, optional
        Sensor timing and resolution (default: the report's).

    Returns
    -------
    Run
        Sampled every control period: ``t``, ``x``, ``u`` (the saturated command, noise
        excluded), ``t_ball_off`` (the first sample off the beam; the run goes on to the
        end); ``extra`` holds ``r_ref``, ``y`` (encoder and ultrasonic
        readings, NaN where none arrived), ``w`` (motor noise at each sample) and, for a
        controller with an estimate, ``x_hat``; ``meta`` holds the plant's diagnostics
        (MuJoCo: ``max_loop_gap``) and the controller's.
    """
    sensors = sensors or SensorConfig.for_params(plant.params)
    x0 = np.array(x0, dtype=float)  # a copy: the run's first sample
    reference = reference or Reference.constant(float(x0[2]))
    period = sensors.control_period
    n_sub = steps_per(period, plant.timestep)
    n_hold = steps_per(NOISE_HOLD, plant.timestep) if noise > 0 else n_sub
    n = int(math.floor(duration / period + 1e-9)) + 1
    noise_rng, sensor_rng = np.random.default_rng(seed).spawn(2)
    schedule = HoldSchedule(n_sub, n_hold)
    w = noise_samples(plant.params, noise, schedule.samples_for(n), noise_rng)
    sensor = SensorModel(plant.params, sensors, sensor_rng)
    limit = saturation if saturation else math.inf

    t = np.arange(n) * period
    r_ref = reference.at(t)

    # the loop runs once per control period: it works on Python floats, appends to lists
    # and leaves to numpy, after it, whatever needs no feedback (arrays, noise log, ball-off)
    noise_list, r_ref_list = w.tolist(), r_ref.tolist()
    x: list[NDArray[np.float64]] = []
    u: list[float] = []
    y: list[tuple[float, float]] = []  # encoder, ultrasonic (NaN where none arrived)
    x_hat: list[NDArray[np.float64]] = []
    r_history: list[float] = []  # true r at each control instant, for the ultrasonic's delay
    u_prev = 0.0
    # the methods called every period, looked up once
    read_state, read_sensors, advance = plant.state, sensor.read, plant.advance
    command, estimate_of, period_chunks = controller.command, controller.estimate, schedule.period
    for k in range(n):
        state = read_state() if k else x0  # the plant is set up after the first command
        x.append(state)
        theta, _, r, _ = state.tolist()
        r_history.append(r)
        theta_reading, r_reading = read_sensors(k, theta, r_history)
        y.append((theta_reading, math.nan if r_reading is None else r_reading))
        if k == 0:
            # what a rig knows at start: its first readings, and that it starts at rest
            controller.reset(np.array([theta_reading, 0.0, r_reading, 0.0]))
        observation = Observation(state, theta_reading, r_reading)
        u_prev = min(max(command(observation, r_ref_list[k], u_prev), -limit), limit)
        u.append(u_prev)
        if k == 0:
            # start at x0 (MuJoCo: in the contact equilibrium under the first voltage)
            plant.reset(x0, u_prev)
        estimate = estimate_of()
        if estimate is not None:
            x_hat.append(estimate)
        if k == n - 1:
            break
        first, chunks = period_chunks(k)  # without noise: one chunk, samples all zero
        for offset, steps in chunks:
            advance(u_prev + noise_list[first + offset], steps)
    x_log = np.array(x)
    off = np.flatnonzero(~on_beam(plant.params, x_log[:, 2]))
    w_log = w[schedule.held(n)]  # the sample held at each control instant
    w_log[-1] = 0.0  # nothing is held after the last sample
    extra = {"r_ref": r_ref, "y": np.array(y), "w": w_log}
    if x_hat:  # the controller keeps a state estimate
        extra["x_hat"] = np.array(x_hat)
    meta = {"period": period, "timestep": plant.timestep, "noise": noise, "seed": seed}
    meta["saturation"] = saturation if saturation else None
    meta.update(plant.diagnostics())
    meta.update(controller.diagnostics())
    t_off = float(t[off[0]]) if off.size else math.nan
    return Run(t=t, x=x_log, u=np.array(u), t_ball_off=t_off, extra=extra, meta=meta)
