"""Sensor models of the rig (docs/machine.md#sensors), all seeded.

The motor noise is in :mod:`bbmujoco.simulation.noise`.

* Encoder on the gear: quantized to ``encoder_quantum`` (round to the nearest count, so the
  error is uniform over one count), read every control period.
* Ball sensor: every ``ultrasonic_period`` it delivers the ball position of
  ``ultrasonic_delay`` earlier (its response time), plus a uniform error of total width
  ``ultrasonic_error`` (the report: 1 % of the beam) and a Gaussian one of standard deviation
  ``ball_noise``, quantized to its resolution. The report's is ultrasonic (every 100 ms,
  110 ms late, uniform error); an analog one (the BB01's track, ``ball_sensor = "analog"``)
  reads every control period with no delay and Gaussian noise.
* Flaws (off by default): a reading due does not come with probability ``dropout_rate``;
  one that comes is an outlier, a position drawn uniformly over the whole beam, with
  probability ``outlier_rate``. Both draw from the sensor's generator only when their rate is
  not zero, so the readings of a rig without them are unchanged.

The white-noise intensities a continuous observer is designed for are the per-sample
variances times the sampling period: Sv = diag(q^2/12 * T_enc, width^2/12 * T_us).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams
from controllers import ENCODER_QUANTUM, quantization_variance

#: The control period and the encoder's sampling period, s (100 Hz).
CONTROL_PERIOD = 0.01


@dataclass(frozen=True)
class SensorConfig:
    """Timing and resolution of the encoder and the ultrasonic sensor (SI units).

    Attributes
    ----------
    encoder_quantum : float
        One encoder count at the gear, rad (the report: 2 pi / 512).
    control_period : float
        Encoder sampling and control period, s.
    ultrasonic_period : float
        Ultrasonic sampling period, s.
    ultrasonic_delay : float
        Ultrasonic response time, s (a pure delay).
    ultrasonic_resolution : float
        Ultrasonic resolution, m.
    ultrasonic_error_fraction : float
        Total width of the uniform ultrasonic error as a fraction of the beam length.
    ball_noise : float
        Standard deviation of the ball sensor's Gaussian error, m (0 for the ultrasonic one).
    dropout_rate : float
        Probability that a ball reading due does not come, 0..1.
    outlier_rate : float
        Probability that a ball reading is an outlier (uniform over the beam), 0..1.
    """

    encoder_quantum: float = ENCODER_QUANTUM
    control_period: float = CONTROL_PERIOD
    ultrasonic_period: float = 0.1
    ultrasonic_delay: float = 0.11
    ultrasonic_resolution: float = 0.36e-3
    ultrasonic_error_fraction: float = 0.01
    ball_noise: float = 0.0
    dropout_rate: float = 0.0
    outlier_rate: float = 0.0

    @classmethod
    def for_params(cls, p: BallBeamParams) -> SensorConfig:
        """The sensors of ``p``: its encoder resolution, its ball sensor and its flaws.

        The ultrasonic ball sensor is the report's; the analog one reads every control
        period, with no delay, ``p.ball_sensor_noise`` and ``p.ball_sensor_resolution``.
        """
        flaws = {"dropout_rate": p.sensor_dropout_rate, "outlier_rate": p.sensor_outlier_rate}
        quantum = 2.0 * math.pi / p.encoder_counts
        if p.ball_sensor == "ultrasonic":
            return cls(encoder_quantum=quantum, **flaws)
        return cls(
            encoder_quantum=quantum,
            ultrasonic_period=CONTROL_PERIOD,
            ultrasonic_delay=0.0,
            ultrasonic_resolution=p.ball_sensor_resolution,
            ultrasonic_error_fraction=0.0,
            ball_noise=p.ball_sensor_noise,
            **flaws,
        )

    def steps(self, period: float) -> int:
        """Whole control periods in ``period``."""
        n = round(period / self.control_period)
        if n < 0 or not math.isclose(n * self.control_period, period, abs_tol=1e-12):
            raise UserError(
                f"sensor period {period} s is not a whole number of {self.control_period} s"
            )
        return n

    def encoder_variance(self) -> float:
        """Variance of one encoder reading, rad^2 (uniform over a count)."""
        return quantization_variance(self.encoder_quantum)

    def ultrasonic_variance(self, p: BallBeamParams) -> float:
        """Variance of one ball reading, m^2: uniform and Gaussian error (the report's 8.3e-6)."""
        width = self.ultrasonic_error_fraction * p.beam_length
        uniform = quantization_variance(width) if width > 0 else 0.0
        return uniform + self.ball_noise * self.ball_noise

    def intensities(self, p: BallBeamParams) -> NDArray[np.float64]:
        """White-noise intensities [encoder, ultrasonic] for a continuous observer."""
        return np.array(
            [
                self.encoder_variance() * self.control_period,
                self.ultrasonic_variance(p) * self.ultrasonic_period,
            ]
        )


class SensorModel:
    """Produces the rig's readings from the true state, one control period at a time.

    Parameters
    ----------
    p : BallBeamParams
        Parameters (beam length, for the ultrasonic error and the outliers).
    config : SensorConfig
        Timing and resolution.
    rng : numpy.random.Generator
        Source of the ball sensor's error, dropouts and outliers.
    """

    def __init__(self, p: BallBeamParams, config: SensorConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.half_width = 0.5 * config.ultrasonic_error_fraction * p.beam_length
        self.beam_length = p.beam_length
        self.quantum = config.encoder_quantum  # rad, one encoder count
        self.period_steps = max(config.steps(config.ultrasonic_period), 1)
        self.delay_steps = config.steps(config.ultrasonic_delay)

    def read(self, k: int, theta: float, r_history: Sequence[float]) -> tuple[float, float | None]:
        """The readings at control step ``k``: encoder (rad) and ultrasonic (m, or None).

        The encoder reads gear angle ``theta``; the ultrasonic delivers a reading only every
        ``period_steps`` steps, of ``r_history[k - delay_steps]``: ``r_history[j]`` is the
        true r at step j (j <= k), and before the run it is r at step 0.
        """
        q = self.quantum
        return q * round(theta / q), self.ball(k, r_history)

    def ball(self, k: int, r_history: Sequence[float]) -> float | None:
        """The ball sensor's reading at control step ``k`` (m), or None when none arrives.

        ``r_history`` as for :meth:`read`. A reading due draws from the sensor's generator
        (its flaws, then its errors), so the readings depend on the seed only.
        """
        if k % self.period_steps:
            return None
        c, rng = self.config, self.rng
        if c.dropout_rate and rng.uniform() < c.dropout_rate:
            return None
        if c.outlier_rate and rng.uniform() < c.outlier_rate:
            noisy = rng.uniform(0.0, self.beam_length)
        else:
            noisy = r_history[max(k - self.delay_steps, 0)]
            if self.half_width:
                noisy += rng.uniform(-self.half_width, self.half_width)
            if c.ball_noise:
                noisy += rng.normal(0.0, c.ball_noise)
        res = c.ultrasonic_resolution
        return res * round(noisy / res) if res > 0 else noisy


class SensorBank:
    """The sensors of many runs read at once, each run's exactly as its own model reads them.

    The encoders are quantized in numpy and the true r of every instant is kept in one
    array; each ball reading due is drawn by its run's :meth:`SensorModel.ball`, from that
    run's generator, so a run's readings are those of its model alone, bit for bit.

    Parameters
    ----------
    models : sequence of SensorModel
        One per run, with its generator where the run's sensors left it.
    r_history : sequence of list of float
        Each run's true r at the instants read so far (instant 0 first), m; the runs have
        read the same instants.
    periods : int
        Control instants the runs can reach beyond the last one read.
    """

    def __init__(
        self, models: Sequence[SensorModel], r_history: Sequence[Sequence[float]], periods: int
    ) -> None:
        self.models = list(models)
        self.quantum = np.array([m.quantum for m in self.models])
        self.period_steps = np.array([m.period_steps for m in self.models])
        self.k = len(r_history[0]) - 1  # the last instant read
        if any(len(h) != self.k + 1 for h in r_history):
            raise ValueError("the runs of a sensor bank must have read the same instants")
        self.r_history = np.empty((len(self.models), self.k + 1 + periods))
        self.r_history[:, : self.k + 1] = r_history

    def read(
        self, theta: NDArray[np.float64], r: NDArray[np.float64], runs: NDArray[np.bool_]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Read the next instant of every run.

        Parameters
        ----------
        theta : ndarray (n,)
            The gear angles, rad.
        r : ndarray (n,)
            The true ball positions, m (kept for the ball sensors' delay).
        runs : ndarray (n,) of bool
            The runs whose ball sensor reads; the others' generators are not touched.

        Returns
        -------
        encoder : ndarray (n,)
            The encoder readings, rad.
        ball : ndarray (n,)
            The ball readings, m: NaN where none arrived, and for the runs not selected.
        """
        self.k = k = self.k + 1
        self.r_history[:, k] = r
        q = self.quantum
        encoder = q * np.round(theta / q) + 0.0  # + 0.0: a zero count reads +0.0, as round() does
        ball = np.full(len(self.models), np.nan)
        due = runs & (k % self.period_steps == 0)  # the others would return None at once
        for i in np.flatnonzero(due).tolist():
            reading = self.models[i].ball(k, self.r_history[i])
            if reading is not None:
                ball[i] = reading
        return encoder, ball
