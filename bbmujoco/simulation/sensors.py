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

#: What a ball reading due turned out to be (:meth:`SensorModel.ball_draws`).
MEASURED, DROPPED, OUTLIER = 0, 1, 2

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
        (:meth:`ball_draws`), so the readings depend on the seed only.
        """
        if k % self.period_steps:
            return None
        kind, a, b = self._draw()
        if kind == DROPPED:
            return None
        noisy = a if kind == OUTLIER else r_history[max(k - self.delay_steps, 0)] + a + b
        res = self.config.ultrasonic_resolution
        return res * round(noisy / res) if res > 0 else noisy

    def ball_draws(self, count: int) -> NDArray[np.float64]:
        """The random part of the next ``count`` ball readings due, drawn as :meth:`ball` does.

        Row ``j`` is ``(kind, a, b)``: :data:`MEASURED` with the uniform error and the
        Gaussian noise added to the true r (m, zero for an error the sensor lacks),
        :data:`OUTLIER` with its reading (m, uniform over the beam) or :data:`DROPPED`.
        Drawing ahead leaves the generator where ``count`` calls of :meth:`ball` would.
        """
        return np.array([self._draw() for _ in range(count)], dtype=float).reshape(count, 3)

    def _draw(self) -> tuple[int, float, float]:
        """One reading's draws: its flaws first (a dropout, an outlier), then its errors.

        ``rng.uniform(low, high)`` and ``rng.normal(0, s)`` written out as numpy computes
        them, ``low + (high - low) * random()`` and ``0 + s * standard_normal()``: the same
        numbers (``tests/test_sensor_bank.py``) at a third of the calls' cost.
        """
        c, rng = self.config, self.rng
        if c.dropout_rate and rng.random() < c.dropout_rate:
            return DROPPED, 0.0, 0.0
        if c.outlier_rate and rng.random() < c.outlier_rate:
            return OUTLIER, 0.0 + (self.beam_length - 0.0) * rng.random(), 0.0
        hw = self.half_width
        error = -hw + (hw - -hw) * rng.random() if hw else 0.0
        noise = 0.0 + c.ball_noise * rng.standard_normal() if c.ball_noise else 0.0
        return MEASURED, error, noise


class SensorBank:
    """The sensors of many runs read at once, each run's exactly as its own model reads them.

    The encoders are quantized in numpy and the true r of every instant is kept in one
    array. Each run's ball readings are drawn ahead, at construction, by its run's
    :meth:`SensorModel.ball_draws` from that run's generator, in the order its model draws
    them one reading at a time, and completed in numpy as the instants come, so a run's
    readings are those of its model alone, bit for bit. The generators are left past the
    ``periods`` instants.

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
        self.quantum = np.array([m.quantum for m in models])
        self.period_steps = np.array([m.period_steps for m in models])
        self.delay_steps = np.array([m.delay_steps for m in models])
        self.resolution = np.array([m.config.ultrasonic_resolution for m in models])
        self.k = len(r_history[0]) - 1  # the last instant read
        if any(len(h) != self.k + 1 for h in r_history):
            raise ValueError("the runs of a sensor bank must have read the same instants")
        self.r_history = np.empty((len(models), self.k + 1 + periods))
        self.r_history[:, : self.k + 1] = r_history
        # reading j is due at instant j * period: draw those after the last instant read
        self._first_due = self.k // self.period_steps + 1
        counts = (self.k + periods) // self.period_steps - self._first_due + 1
        self._draws = np.zeros((len(models), int(counts.max(initial=0)), 3))
        for i, (model, count) in enumerate(zip(models, counts.tolist(), strict=True)):
            self._draws[i, :count] = model.ball_draws(count)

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
            The runs whose ball sensor reads.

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
        ball = np.full(len(q), np.nan)
        due = np.flatnonzero(runs & (k % self.period_steps == 0))
        if due.size:
            kind, a, b = self._draws[due, k // self.period_steps[due] - self._first_due[due]].T
            true = self.r_history[due, np.maximum(k - self.delay_steps[due], 0)]
            noisy = np.where(kind == OUTLIER, a, true + a + b)
            res = self.resolution[due]
            rounded = res * np.round(noisy / np.where(res > 0, res, 1.0)) + 0.0  # as round()
            ball[due] = np.where(kind == DROPPED, np.nan, np.where(res > 0, rounded, noisy))
        return encoder, ball
