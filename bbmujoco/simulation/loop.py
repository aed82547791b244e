"""The simulation loop: a plant, a controller, sensors, noise, saturation, a reference.

Once per control period the loop reads the plant, produces the sensor readings, asks the
controller for a voltage, saturates it and holds it; the motor noise (a new sample every
:data:`~bbmujoco.simulation.noise.NOISE_HOLD` s) is added on top, so the plant is
advanced in chunks split at the noise boundaries. Sampling, hold, saturation, noise and
sensors live here and in :class:`~bbmujoco.simulation.stepper.LoopStepper` (the per-period
work, which the Gymnasium environment shares), not in the plant or the controller; what
the plant reports about itself
(:meth:`~bbmujoco.simulation.plant.Plant.diagnostics`) and the controller's estimate
(:meth:`~controllers.Controller.estimate`) go into the run.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.machine.analytic import on_beam
from bbmujoco.simulation.plant import Plant
from bbmujoco.simulation.reference import Reference
from bbmujoco.simulation.run import Run
from bbmujoco.simulation.sensors import CONTROL_PERIOD, SensorConfig
from bbmujoco.simulation.stepper import LoopStepper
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

    def diagnostics(self) -> dict[str, float]:
        """Say the run was open loop: ``open_loop_voltage`` (V); it follows no reference."""
        return {"open_loop_voltage": self.value}


def constant(voltage: float) -> ConstantVoltage:
    """Open-loop controller holding ``voltage`` (V)."""
    return ConstantVoltage(voltage)


def required_friction(mu: NDArray[np.float64]) -> float | None:
    """The smallest friction coefficient for which the ball never slips: max |f_t| / f_n.

    ``mu`` is the run's ``mu`` series, NaN where the ball is past an end of the beam; None
    where nothing was measured (an analytic run, or a ball that never pressed on the beam).
    """
    measured = mu[np.isfinite(mu)]
    return float(measured.max()) if measured.size else None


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
        readings, NaN where none arrived), ``w`` (motor noise at each sample), ``mu`` (the
        friction the ball uses, :meth:`~bbmujoco.simulation.plant.Plant.contact_friction`)
        and, for a controller with an estimate, ``x_hat``; ``meta`` holds ``mu_required``
        (:func:`required_friction`), the plant's diagnostics (MuJoCo: ``max_loop_gap``)
        and the controller's.
    """
    x0 = np.array(x0, dtype=float)  # a copy: the run's first sample
    reference = reference or Reference.constant(float(x0[2]))
    sensors = sensors or SensorConfig.for_params(plant.params)
    period = sensors.control_period
    n = int(math.floor(duration / period + 1e-9)) + 1
    stepper = LoopStepper(
        plant,
        x0,
        np.random.default_rng(seed),
        noise=noise,
        saturation=saturation,
        sensors=sensors,
        periods=n,
    )
    t = np.arange(n) * period
    r_ref = reference.at(t)

    # the loop runs once per control period: it works on Python floats, appends to lists
    # and leaves to numpy, after it, whatever needs no feedback (arrays, noise log, ball-off)
    r_ref_list = r_ref.tolist()
    x: list[NDArray[np.float64]] = []
    u: list[float] = []
    y: list[tuple[float, float]] = []  # encoder, ultrasonic (NaN where none arrived)
    x_hat: list[NDArray[np.float64]] = []
    mu: list[float] = []  # the friction the ball uses, |f_t| / f_n (NaN: not measured)
    u_prev = 0.0
    # the methods called every period, looked up once
    hold, advance, friction = stepper.hold, stepper.advance, plant.contact_friction
    command, estimate_of = controller.command, controller.estimate
    state = x0
    for k in range(n):
        x.append(state)
        theta_reading, r_reading = stepper.theta_reading, stepper.r_reading
        y.append((theta_reading, math.nan if r_reading is None else r_reading))
        if k == 0:
            # what a rig knows at start: its first readings, and that it starts at rest
            controller.reset(np.array([theta_reading, 0.0, r_reading, 0.0]))
        observation = Observation(state, theta_reading, r_reading)
        # the first hold starts the plant at x0 (MuJoCo: in the contact equilibrium under it)
        u_prev = hold(command(observation, r_ref_list[k], u_prev))
        u.append(u_prev)
        mu.append(friction())
        estimate = estimate_of()
        if estimate is not None:
            x_hat.append(estimate)
        if k == n - 1:
            break
        state = advance()
    x_log = np.array(x)
    off = np.flatnonzero(~on_beam(plant.params, x_log[:, 2]))
    w_log = stepper.held_noise(n)  # the sample held at each control instant
    w_log[-1] = 0.0  # nothing is held after the last sample
    mu_log = np.array(mu)
    mu_log[off] = math.nan  # over an end the ball rolls over the beam's edge, not along it
    extra = {"r_ref": r_ref, "y": np.array(y), "w": w_log, "mu": mu_log}
    if x_hat:  # the controller keeps a state estimate
        extra["x_hat"] = np.array(x_hat)
    meta = {"period": period, "timestep": plant.timestep, "noise": noise, "seed": seed}
    meta["saturation"] = saturation if saturation else None
    meta["mu_required"] = required_friction(mu_log)
    meta.update(plant.diagnostics())
    meta.update(controller.diagnostics())
    t_off = float(t[off[0]]) if off.size else math.nan
    return Run(t=t, x=x_log, u=np.array(u), t_ball_off=t_off, extra=extra, meta=meta)
