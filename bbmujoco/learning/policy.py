"""The learned linear policy: features of the sensors' readings, the policy, its file.

The policy sees what the rig's controller sees, the sensors, with a short history
(docs/ars.md#observation): at control instant k the encoder readings theta_k, theta_k-1
and the last two ball readings m0, m1 that arrived (newest first), and the reference. Its
raw features are

    [theta_k, (theta_k - theta_k-1)/T, m0 - r_ref, (m0 - m1)/T_b, r_ref - L/2, 1]

(rad, rad/s, m, m/s, m, and a constant for the trim voltage), with T the control period,
T_b the ball sensor's period and L/2 mid-beam. Before a ball reading has arrived the ball
terms are zero; the first readings fill the history (a machine at rest). The voltage is
the rated voltage times ``gains . z / std``: V2's normalization by the running standard
deviation, frozen with the policy, without its mean (docs/ars.md#normalization says why).

:class:`Features` works on ``n`` copies at once, elementwise, so a batched rollout and the
controller compute the same numbers bit for bit. This module is below the benchmark (the
catalog builds ``ars`` from it) and needs numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams, load_params, rig_names
from controllers import Controller, Observation

__all__ = [
    "FEATURES",
    "Features",
    "LearnedPolicy",
    "LinearPolicy",
    "feature_scale",
    "for_machine",
    "policy_file",
]

#: The raw features' names, in order.
FEATURES = ("theta", "theta_rate", "ball_error", "ball_rate", "r_ref", "bias")
#: A feature whose running standard deviation is below this is not scaled.
MIN_STD = 1e-8


def feature_scale(std: NDArray[np.float64]) -> NDArray[np.float64]:
    """The divisors of the raw features: their standard deviations.

    With 1 for those at :data:`MIN_STD` and below (the constant feature, a feature never
    seen).
    """
    return np.where(std < MIN_STD, 1.0, std)


class Features:
    """The raw features of ``n`` copies, one control instant at a time.

    Parameters
    ----------
    n : int
        Copies (1 for a controller).
    period, ball_period : float
        The control period and the ball sensor's period, s.
    centre : float
        Mid-beam, m: the reference's feature is its offset from it.
    """

    def __init__(self, n: int, period: float, ball_period: float, centre: float) -> None:
        self.n = n
        self.period, self.ball_period, self.centre = period, ball_period, centre
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next instant is a run's first."""
        self._theta = np.full((2, self.n), np.nan)  # newest first
        self._ball = np.full((2, self.n), np.nan)

    def __call__(
        self,
        theta: NDArray[np.float64],
        ball: NDArray[np.float64],
        r_ref: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The features (n, 6) of this instant.

        ``theta`` are the encoder readings (rad), ``ball`` the ball readings that arrived
        (m, NaN where none did), ``r_ref`` the references (m), each (n,).
        """
        h = self._theta
        h[1:] = h[:-1].copy()
        h[0] = theta
        np.copyto(h, h[0], where=np.isnan(h))  # the first reading fills the history
        b = self._ball
        fresh = ~np.isnan(ball)
        b[1:, fresh] = b[:-1, fresh]
        b[0, fresh] = ball[fresh]
        np.copyto(b, b[0], where=np.isnan(b))
        seen = ~np.isnan(b[0])
        T, Tb = self.period, self.ball_period
        zero = np.zeros(self.n)
        return np.stack(
            [
                h[0],
                (h[0] - h[1]) / T,
                np.where(seen, b[0] - r_ref, zero),
                np.where(seen, (b[0] - b[1]) / Tb, zero),
                r_ref - self.centre,
                np.ones(self.n),
            ],
            axis=1,
        )


def voltages(
    gains: NDArray[np.float64], z: NDArray[np.float64], scale: NDArray[np.float64], rated: float
) -> NDArray[np.float64]:
    """``rated * gains . z / scale`` per copy: gains (n, 6) or (6,), z (n, 6); V.

    The sum runs feature by feature, in order, so one copy gets the same bits alone as
    in a batch (a matrix product's summation order depends on its size).
    """
    zn = z / scale
    g = np.broadcast_to(gains, zn.shape)
    total = g[:, 0] * zn[:, 0]
    for j in range(1, zn.shape[1]):
        total = total + g[:, j] * zn[:, j]
    return rated * total


@dataclass(frozen=True)
class LinearPolicy:
    """A linear policy on normalized features, for one machine's sensors.

    Attributes
    ----------
    gains : ndarray (6,)
        Per normalized feature, a fraction of the rated voltage.
    std : ndarray (6,)
        The features' running standard deviation (V2's normalization).
    period, ball_period : float
        Control period and ball sensor period the features are for, s.
    centre : float
        Mid-beam of the machine it is for, m.
    rated_voltage : float
        Volts per unit of ``gains . z``.
    meta : dict
        What the file holds beside: the training's settings, digests and curve.
    """

    gains: NDArray[np.float64]
    std: NDArray[np.float64]
    period: float
    ball_period: float
    centre: float
    rated_voltage: float
    meta: dict[str, Any]

    def scale(self) -> NDArray[np.float64]:
        """The standard deviations used (:func:`feature_scale`)."""
        return feature_scale(self.std)

    def save(self, path: Path, arrays: dict[str, ArrayLike]) -> None:
        """Write the policy and ``arrays`` (the training's record) to ``path`` (.npz)."""
        np.savez(
            path,
            gains=self.gains,
            std=self.std,
            constants=np.array([self.period, self.ball_period, self.centre, self.rated_voltage]),
            **arrays,
        )

    @classmethod
    def load(cls, path: Path | Any) -> LinearPolicy:
        """The policy in ``path`` (a .npz of :meth:`save`); its other arrays in ``meta``."""
        with np.load(path) as f:
            arrays = {k: f[k] for k in f.files}
        period, ball_period, centre, rated = arrays.pop("constants").tolist()
        return cls(
            gains=arrays.pop("gains"),
            std=arrays.pop("std"),
            period=period,
            ball_period=ball_period,
            centre=centre,
            rated_voltage=rated,
            meta=arrays,
        )


def policy_file(rig: str) -> Any:
    """The shipped policy of ``rig`` (package data), a traversable path."""
    return resources.files("bbmujoco.learning").joinpath("policies", f"ars-{rig}.npz")


class LearnedPolicy(Controller):
    """A :class:`LinearPolicy` as a controller on the rig's sensors.

    It ignores the true state: it reads the encoder and the ball sensor only.
    """

    def __init__(self, policy: LinearPolicy) -> None:
        self.policy = policy
        self._features = Features(1, policy.period, policy.ball_period, policy.centre)
        self._scale = policy.scale()

    def reset(self, x0: ArrayLike) -> None:
        """Forget the readings (a run starts with its first readings)."""
        self._features.reset()

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """The policy's voltage for this instant, V (the loop saturates it)."""
        ball = math.nan if observation.r is None else observation.r
        z = self._features(np.array([observation.theta]), np.array([ball]), np.array([r_ref]))
        p = self.policy
        return float(voltages(p.gains, z, self._scale, p.rated_voltage)[0])


def shipped(rig: str) -> LinearPolicy:
    """The shipped policy of ``rig``.

    Raises
    ------
    UserError
        If none was trained for it.
    """
    path = policy_file(rig)
    if not path.is_file():
        raise UserError(f"no ARS policy is shipped for the {rig} rig (bbmujoco train --algo ars)")
    with resources.as_file(path) as p:
        return LinearPolicy.load(p)


def rig_of(p: BallBeamParams) -> str | None:
    """The preset ``p`` is a machine of: same beam, ball sensor and rated voltage (or None).

    A drawn machine of a preset (other masses, motor constants, flaws) counts as the
    preset's: its policy was trained on such draws.
    """
    for rig in rig_names():
        q = load_params(None, rig=rig)
        if (q.beam_length, q.ball_sensor, q.rated_voltage) == (
            p.beam_length,
            p.ball_sensor,
            p.rated_voltage,
        ):
            return rig
    return None


def for_machine(p: BallBeamParams) -> LinearPolicy:
    """The shipped policy for machine ``p`` (its preset's, :func:`rig_of`).

    Raises
    ------
    UserError
        If ``p`` is no preset's machine or none was trained for its preset.
    """
    rig = rig_of(p)
    if rig is None:
        raise UserError(
            "ars runs only on a preset's machine (its beam, ball sensor and rated voltage): "
            "train a policy for this one with bbmujoco train --algo ars"
        )
    return shipped(rig)
