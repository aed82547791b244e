"""One control period at a time: the plant under a held, saturated voltage, motor noise, sensors.

:class:`LoopStepper` is the per-period work of the closed loop without the controller:
whoever drives it (:func:`~bbmujoco.simulation.loop.simulate` with a controller, the
Gymnasium environment with a policy) reads the instant's state and sensor readings, hands
back a voltage, and advances. Both share this code, so the same seed gives the same
trajectory through either, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.simulation.noise import NOISE_HOLD, HoldSchedule, noise_samples
from bbmujoco.simulation.plant import Plant, steps_per
from bbmujoco.simulation.sensors import SensorConfig, SensorModel

#: Control periods of motor noise drawn at a time when the run's length is not known.
NOISE_BLOCK = 600


class LoopStepper:
    """The plant, its sensors and its motor noise, stepped one control period at a time.

    At control instant ``k`` the stepper holds the true :attr:`state` and the readings
    :attr:`theta_reading` (encoder, rad) and :attr:`r_reading` (ultrasonic, m, or None
    when none arrived). :meth:`hold` takes the voltage for the coming period and saturates
    it; :meth:`advance` steps the plant over the period under it plus the held motor noise
    and reads instant ``k + 1``. The plant is reset at ``x0`` by the first :meth:`hold`,
    under its voltage (MuJoCo: the ball's contact equilibrium depends on it).

    Parameters
    ----------
    plant : Plant
        The plant (MuJoCo, analytic or linear).
    x0 : array_like, shape (4,)
        Initial state ``[theta, theta_dot, r, r_dot]``, SI units.
    rng : numpy.random.Generator
        Source of all randomness: two children are spawned from it, the motor noise's and
        the sensors' (as ``default_rng(seed).spawn(2)`` in :func:`simulate`).
    noise : float
        Motor noise as a fraction of the rated voltage (0.01 is the report's 1 %).
    saturation : float or None
        Voltage limit, V (None or 0: none).
    sensors : SensorConfig, optional
        Sensor timing and resolution (default: the report's).
    periods : int, optional
        How many control periods the run will have, if known: its motor noise is drawn at
        once (otherwise in blocks of :data:`NOISE_BLOCK` periods; the samples are the same).
    """

    def __init__(
        self,
        plant: Plant,
        x0: ArrayLike,
        rng: np.random.Generator,
        *,
        noise: float = 0.0,
        saturation: float | None = None,
        sensors: SensorConfig | None = None,
        periods: int | None = None,
    ) -> None:
        self.plant = plant
        self.sensors = sensors or SensorConfig.for_params(plant.params)
        self.x0 = np.array(x0, dtype=float)  # a copy: the first instant's state
        self.noise = noise
        self.limit = saturation if saturation else math.inf
        n_sub = steps_per(self.sensors.control_period, plant.timestep)
        n_hold = steps_per(NOISE_HOLD, plant.timestep) if noise > 0 else n_sub
        self.schedule = HoldSchedule(n_sub, n_hold)
        self._noise_rng, sensor_rng = rng.spawn(2)
        #: the held motor-noise samples drawn so far, V (sample i from step i * n_hold)
        self.noise_samples: list[float] = []
        self._draw_noise(periods or NOISE_BLOCK)
        self._sensor = SensorModel(plant.params, self.sensors, sensor_rng)
        self._advance, self._read_state = plant.advance, plant.state
        self._chunks = self.schedule.period
        self.k = 0  # the control instant
        self.voltage = 0.0  # V, the saturated voltage held over the current period
        self.state: NDArray[np.float64] = self.x0
        self.r_history: list[float] = []  # true r at each control instant, for the delay
        self.theta_reading, self.r_reading = self._read(self.x0)

    def _draw_noise(self, periods: int) -> None:
        """Draw the motor noise of the first ``periods`` periods (those not drawn yet)."""
        missing = self.schedule.samples_for(periods) - len(self.noise_samples)
        if missing > 0:
            p = self.plant.params
            self.noise_samples += noise_samples(p, self.noise, missing, self._noise_rng).tolist()

    def _read(self, state: NDArray[np.float64]) -> tuple[float, float | None]:
        """Log ``state``'s r and take the sensor readings of instant :attr:`k`."""
        theta, _, r, _ = state.tolist()
        self.r_history.append(r)
        return self._sensor.read(self.k, theta, self.r_history)

    def hold(self, voltage: float) -> float:
        """Saturate ``voltage`` (V) and hold it over the coming period; return what is held.

        At the first instant this also resets the plant at ``x0`` under it.
        """
        limit = self.limit
        self.voltage = u = min(max(voltage, -limit), limit)
        if self.k == 0:
            self.plant.reset(self.x0, u)
        return u

    def advance(self) -> NDArray[np.float64]:
        """Step the plant over the period under the held voltage and the noise.

        Then read the next instant: its state (returned, and kept in :attr:`state`) and
        its sensor readings.
        """
        first, chunks = self._chunks(self.k)  # without noise: one chunk, samples all zero
        samples, u, advance = self.noise_samples, self.voltage, self._advance
        if first + chunks[-1][0] >= len(samples):
            self._draw_noise(self.k + NOISE_BLOCK)
        for offset, steps in chunks:
            advance(u + samples[first + offset], steps)
        self.k += 1
        self.state = state = self._read_state()
        self.theta_reading, self.r_reading = self._read(state)
        return state

    def held_noise(self, periods: int) -> NDArray[np.float64]:
        """The noise sample held at the start of each of the first ``periods`` periods, V."""
        return np.asarray(self.noise_samples)[self.schedule.held(periods)]
