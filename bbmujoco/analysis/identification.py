"""Fit a machine's parameters to a rig's log: MuJoCo's predictions from the filter's states.

The machine is unstable open loop, so a long log cannot be replayed from its first state,
and the log comes from a closed loop whose voltage reacts to the motor noise, so an
output-error fit over many periods is biased. The fit is a prediction-error one: for each
candidate machine the rig's Kalman filter (:func:`~bbmujoco.analysis.validation.
estimate_states`, on the candidate's own MuJoCo linearization) runs over the log, and from
its estimate at the start of each window (:data:`WINDOW`, one control period, every
:data:`STRIDE` periods) MuJoCo is driven by the logged voltage; the residuals are the
encoder's and the ball sensor's readings against the predicted ones, each over the
robust spread of the start model's errors there (at least its sensor's deviation).
scipy's ``least_squares`` (trust region, finite-difference Jacobian, a soft-L1
loss that lets the rare outlier pass) fits the logarithms of the named parameters
(:class:`Coordinates`: a parameter that starts at zero moves by steps instead).

The 95 % intervals come from the Jacobian at the solution, as the cluster-robust sandwich
over windows, (J'J)^-1 (sum_w J_w' e_w e_w' J_w) (J'J)^-1. Parameters the log cannot
separate show as a singular value of the Jacobian below :data:`RANK_TOL` of the largest:
their right singular vector names the product of powers that the log leaves free, and the
fit reports the combinations it did determine instead (docs/identification.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import median_filter
from scipy.optimize import least_squares

from bbmujoco.analysis.rig_log import RigLog
from bbmujoco.analysis.validation import estimate_states
from bbmujoco.errors import ParameterError, SimulationDiverged, UserError
from bbmujoco.files import atomic_file
from bbmujoco.machine.params import RANGES, BallBeamParams, field_names
from bbmujoco.simulation.mujoco_plant import MujocoPlant
from bbmujoco.simulation.plant import steps_per
from bbmujoco.simulation.sensors import CONTROL_PERIOD, SensorConfig

#: Each rig's default set of parameters to fit (``identify`` without ``--fit``).
#: The report's: the four a rig is least sure of; the BB01's: the servo's gain (torque
#: constant), its damping, and the ball's acceleration per radian through the arm's length.
DEFAULT_FIT: dict[str, tuple[str, ...]] = {
    "report": ("motor_torque_constant", "motor_speed_constant", "ball_mass", "beam_inertia"),
    "bb01": ("motor_torque_constant", "load_damping", "gear_length"),
}
#: Parameters that can be fitted: the numbers of :class:`BallBeamParams` that change the
#: dynamics (not the sensors' nor the limits).
FITTABLE = tuple(
    name
    for name in field_names()
    if name in RANGES
    and not name.startswith(("ball_sensor", "sensor_"))
    and name not in ("encoder_counts", "rated_voltage", "servo_range", "g")
)
#: Window length, s: one control period, a one-step-ahead prediction (docs/identification.md).
WINDOW = CONTROL_PERIOD
#: Windows start every this many control periods.
STRIDE = 2
#: Passes of the fit, each weighing every lead by the spread of the previous pass's errors.
PASSES = 1
#: A singular value below this share of the largest is a direction the log does not fix.
RANK_TOL = 1e-4
#: Relative finite-difference step of the Jacobian (in log parameters).
DIFF_STEP = 1e-4
#: A window the simulation cannot finish counts as this many standard deviations per reading.
DIVERGED = 1e3
#: The soft-L1 loss's scale, in standard deviations: residuals beyond it count linearly.
LOSS_SCALE = 3.0
#: Each parameter is searched within this factor of its start (and its :data:`RANGES`).
SEARCH = 4.0
#: The step of a parameter that starts at zero, per unit of the fit's coordinate.
STEP = {
    "tilt": 0.01,
    "load_damping": 0.01,
    "drive_friction": 0.01,
    "rolling_friction": 1e-4,
    "gearbox_inertia": 1e-6,
}
#: A ball reading this many sensor deviations from the median of its five neighbours
#: (itself included) is an outlier, left out of the fit (the BB01's log has about 1 %).
OUTLIER_SIGMAS = 10.0
#: z of a two-sided 95 % interval.
Z95 = 1.959963984540054


def without_outliers(log: RigLog, p: BallBeamParams) -> tuple[RigLog, int]:
    """``log`` with its ball outliers (:data:`OUTLIER_SIGMAS`) made missing, and their count.

    The Kalman filter has no outlier rejection: one reading across the beam would throw its
    estimate, and the fit with it.
    """
    sensors = SensorConfig.for_params(p)
    limit = OUTLIER_SIGMAS * math.sqrt(sensors.ultrasonic_variance(p))
    index = np.flatnonzero(np.isfinite(log.r))
    readings = log.r[index]
    outliers = index[np.abs(readings - median_filter(readings, size=5, mode="nearest")) > limit]
    r = log.r.copy()
    r[outliers] = np.nan
    return RigLog(log.t, log.V, log.theta, r), int(outliers.size)


def check_names(names: Sequence[str]) -> tuple[str, ...]:
    """Refuse an empty, repeated or unknown name to fit, in one line."""
    if not names:
        raise UserError("--fit needs at least one parameter name")
    for name in names:
        if name not in FITTABLE:
            raise UserError(f"cannot fit {name!r}; fittable: {', '.join(FITTABLE)}")
    if len(set(names)) != len(names):
        raise UserError(f"--fit names a parameter twice: {','.join(names)}")
    return tuple(names)


@dataclass(frozen=True)
class Windows:
    """The log cut into windows: starts, voltages and readings to compare with.

    Attributes
    ----------
    starts : ndarray (W,)
        Sample index of each window's start.
    periods : int
        Control periods per window.
    delay : int
        The ball sensor's delay, control periods.
    """

    starts: NDArray[np.int64]
    periods: int
    delay: int


def windows(log: RigLog, p: BallBeamParams, window: float = WINDOW) -> Windows:
    """Windows of ``window`` s along ``log``, starting every ``max(n, STRIDE)`` periods."""
    sensors = SensorConfig.for_params(p)
    delay = sensors.steps(sensors.ultrasonic_delay)
    n = max(1, round(window / CONTROL_PERIOD))
    starts = np.arange(0, log.t.size - n - delay, max(n, STRIDE))
    if starts.size < 2:
        raise UserError(f"the log is too short for two windows of {window:g} s")
    return Windows(starts, n, delay)


def simulate_windows(
    p: BallBeamParams, log: RigLog, w: Windows, starts: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The model's gear angle and ball position after each period of each window.

    ``starts`` (W, 4): each window's start state. Returns (W, periods, 2), NaN after a
    divergence.
    """
    plant = MujocoPlant(p, motor="native")
    steps = steps_per(CONTROL_PERIOD, plant.timestep)
    out = np.full((w.starts.size, w.periods, 2), np.nan)
    for i, k in enumerate(w.starts):
        try:
            plant.reset(starts[i], float(log.V[k]))
            for j in range(w.periods):
                plant.advance(float(log.V[k + j]), steps)
                x = plant.state()
                out[i, j] = x[0], x[2]
        except SimulationDiverged:
            continue
    return out


def _readings(log: RigLog, w: Windows) -> NDArray[np.float64]:
    """The readings to compare with (W, periods, 2): encoder at k+j+1, ball at k+j+1+delay."""
    j = w.starts[:, None] + np.arange(1, w.periods + 1)[None, :]
    return np.stack([log.theta[j], log.r[j + w.delay]], axis=-1)


@dataclass(frozen=True)
class Fit:
    """A fit: the values, their intervals and what the log could not separate.

    Attributes
    ----------
    names : tuple of str
        The parameters fitted.
    start, values : ndarray
        Their values before and after the fit (SI units of :class:`BallBeamParams`).
    low, high : ndarray
        The 95 % interval of each value.
    params : BallBeamParams
        The fitted machine.
    singular_values : ndarray
        Of the Jacobian in log parameters, relative to the largest.
    free : list of dict
        Each direction the log does not fix: its relative singular value and the exponents
        of the product of the parameters that can change without changing the fit.
    fitted : list of dict
        When some direction is free: the combinations (exponents) the log did fix.
    rms_theta, rms_r : float
        RMS of the windows' errors at the fit, rad and m.
    rms_theta_start, rms_r_start : float
        The same for the starting parameters.
    windows : int
        Windows fitted.
    evaluations : int
        Evaluations of a machine: its filter and the simulations of every window.
    outliers : int
        Ball readings left out as outliers (:func:`without_outliers`).
    """

    names: tuple[str, ...]
    start: NDArray[np.float64]
    values: NDArray[np.float64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    params: BallBeamParams
    singular_values: NDArray[np.float64]
    free: list[dict[str, object]]
    fitted: list[dict[str, object]]
    rms_theta: float
    rms_r: float
    rms_theta_start: float
    rms_r_start: float
    windows: int
    evaluations: int
    outliers: int

    def overrides(self) -> dict[str, float]:
        """The fitted values by name: a ``--params`` file's contents."""
        return {n: float(v) for n, v in zip(self.names, self.values, strict=True)}


@dataclass(frozen=True)
class Coordinates:
    """How the fit moves each parameter: by a factor (log) or, from zero or across it, by a step.

    A parameter whose range reaches zero and that starts at zero (a tilt, a damping) moves by
    ``z`` times its :data:`STEP`; any other by ``exp(z)`` times its start.
    """

    names: tuple[str, ...]
    start: NDArray[np.float64]
    linear: NDArray[np.bool_]
    unit: NDArray[np.float64]

    @classmethod
    def of(cls, start: BallBeamParams, names: Sequence[str]) -> Coordinates:
        """The coordinates of ``names`` about ``start``."""
        values = np.array([float(getattr(start, n)) for n in names])
        pairs = zip(names, values, strict=True)
        linear = np.array([RANGES[n][0] <= 0.0 and v == 0.0 for n, v in pairs])
        unit = np.array([STEP.get(n, 1.0) for n in names])
        return cls(tuple(names), values, linear, unit)

    def values(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """The parameters' values at ``z``."""
        return np.where(self.linear, self.start + z * self.unit, self.start * np.exp(z))

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``z``'s bounds: the :data:`RANGES`, at most a factor :data:`SEARCH` from the start."""
        low = np.array([RANGES[n][0] for n in self.names])
        high = np.array([RANGES[n][1] for n in self.names])
        reach = math.log(SEARCH)
        with np.errstate(divide="ignore", invalid="ignore"):
            log_low = np.maximum(np.log(np.maximum(low, 0.0) / self.start), -reach)
            log_high = np.minimum(np.log(high / self.start), reach)
        return (
            np.where(self.linear, (low - self.start) / self.unit, log_low),
            np.where(self.linear, (high - self.start) / self.unit, log_high),
        )

    def interval(
        self, values: NDArray[np.float64], spread: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The interval ``z +- spread`` about ``values``."""
        with np.errstate(invalid="ignore"):
            step = spread * self.unit
            return (
                np.where(self.linear, values - step, values * np.exp(-spread)),
                np.where(self.linear, values + step, values * np.exp(spread)),
            )

    def machine(self, start: BallBeamParams, z: NDArray[np.float64]) -> BallBeamParams:
        """``start`` with the parameters at ``z``; UserError if that machine is not valid."""
        values = {n: float(v) for n, v in zip(self.names, self.values(z), strict=True)}
        try:
            return start.replace(**values)
        except ParameterError as exc:
            raise UserError(f"the fit left the valid machines: {exc}") from None


def _rms(errors: NDArray[np.float64]) -> float:
    finite = errors[np.isfinite(errors)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan


def _combination(names: Sequence[str], vector: NDArray[np.float64]) -> dict[str, float]:
    """Exponents of a product of powers: the largest 1 in size, the first positive.

    Exponents below 0.01 in size are left out.
    """
    v = vector / np.max(np.abs(vector))
    v = v * np.sign(v[np.flatnonzero(np.abs(v) >= 0.01)[0]])
    return {n: round(float(e), 3) for n, e in zip(names, v, strict=True) if abs(e) >= 0.01}


def fit(
    log: RigLog,
    start: BallBeamParams,
    names: Sequence[str],
    *,
    window: float = WINDOW,
    passes: int = PASSES,
) -> Fit:
    """Fit ``names`` of ``start`` to ``log``: MuJoCo's predictions from the filter's states.

    Each evaluation runs the rig's Kalman filter on the candidate machine over the log and
    simulates each window from the filter's state at its start (a prediction-error fit).
    Each of ``passes`` weighs each residual by the robust spread, over the windows, of the
    previous model's errors at that lead and output (the start model's for the first), at
    least its sensor's standard deviation.

    Raises
    ------
    UserError
        For a name that cannot be fitted, a log too short for the windows, or a fit that
        leaves the valid machines.
    """
    names = check_names(names)
    log, outliers = without_outliers(log, start)
    w = windows(log, start, window)
    seen = _readings(log, w)
    mask = np.isfinite(seen)
    sensors = SensorConfig.for_params(start)
    sigma = np.broadcast_to(
        [math.sqrt(sensors.encoder_variance()), math.sqrt(sensors.ultrasonic_variance(start))],
        seen.shape,
    )
    coordinates = Coordinates.of(start, names)
    bounds = coordinates.bounds()
    evaluations = 0
    seen_before: dict[BallBeamParams, NDArray[np.float64]] = {}

    def errors(p: BallBeamParams) -> NDArray[np.float64]:
        # the start, where least_squares begins, and the solution, where it ends and the
        # intervals start, are each asked for more than once: simulated once
        nonlocal evaluations
        if p not in seen_before:
            evaluations += 1
            seen_before[p] = simulate_windows(p, log, w, estimate_states(log, p)[w.starts]) - seen
        return seen_before[p]

    def residuals(z: NDArray[np.float64], scale: NDArray[np.float64]) -> NDArray[np.float64]:
        try:
            e = np.where(mask, errors(coordinates.machine(start, z)) / scale, 0.0)
        except UserError:  # a step out of the valid machines: as bad as a divergence
            return np.where(mask, DIVERGED, 0.0).ravel()
        return np.where(np.isfinite(e), e, DIVERGED).ravel()

    z = np.zeros(len(names))
    first = errors(start)
    current, scale, last = start, sigma, first
    for _ in range(passes):
        scale = _spread(last, sigma, mask)  # weigh each lead by the spread of its errors
        result = least_squares(
            residuals,
            z,
            args=(scale,),
            bounds=bounds,
            diff_step=DIFF_STEP,
            loss="soft_l1",
            f_scale=LOSS_SCALE,
        )
        z = result.x
        current = coordinates.machine(start, z)
        last = errors(current)
    count = w.starts.size
    base = residuals(z, scale)
    jac = np.empty((base.size, len(names)))
    for i in range(len(names)):  # forward differences of the weighed residuals, loss aside
        step = np.zeros_like(z)
        step[i] = DIFF_STEP
        jac[:, i] = (residuals(z + step, scale) - base) / DIFF_STEP
    per_window = jac.reshape(count, -1, len(names))
    variance, singular, vt = _covariance(per_window, base.reshape(count, -1))
    kept = singular >= RANK_TOL
    free = [
        {"singular_value": float(s), "exponents": _combination(names, v)}
        for s, v in zip(singular, vt, strict=True)
        if s < RANK_TOL
    ]
    fitted = (
        [
            {"singular_value": float(s), "exponents": _combination(names, v)}
            for s, v in zip(singular[kept], vt[kept], strict=True)
        ]
        if free
        else []
    )
    values = np.array([getattr(current, n) for n in names], dtype=float)
    low, high = coordinates.interval(values, Z95 * np.sqrt(variance))
    return Fit(
        names=names,
        start=np.array([getattr(start, n) for n in names], dtype=float),
        values=values,
        low=low,
        high=high,
        params=current,
        singular_values=singular,
        free=free,
        fitted=fitted,
        rms_theta=_rms(last[..., 0]),
        rms_r=_rms(last[..., 1]),
        rms_theta_start=_rms(first[..., 0]),
        rms_r_start=_rms(first[..., 1]),
        windows=int(count),
        evaluations=evaluations,
        outliers=outliers,
    )


def _spread(
    errors: NDArray[np.float64], floor: NDArray[np.float64], mask: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """Robust spread (1.4826 MAD over windows) of each lead's and output's error, >= floor."""
    spread = np.array(floor, dtype=float)
    for j in range(errors.shape[1]):
        for c in range(2):
            e = errors[mask[:, j, c] & np.isfinite(errors[:, j, c]), j, c]
            if e.size > 1:
                mad = 1.4826 * float(np.median(np.abs(e - np.median(e))))
                spread[:, j, c] = max(mad, floor[0, j, c])
    return spread


def _covariance(
    jac: NDArray[np.float64], e: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Cluster-robust variances of the log parameters, and the relative SVD of their Jacobian.

    ``jac`` (W, rows, m): the residuals' Jacobian in the log parameters, window by window;
    ``e`` (W, rows): the residuals. Parameters moving along a direction of relative
    singular value below :data:`RANK_TOL` get an infinite variance.
    """
    _, s, vt = np.linalg.svd(jac.reshape(-1, jac.shape[2]), full_matrices=False)
    relative = s / s[0] if s[0] > 0 else np.zeros_like(s)
    kept = relative >= RANK_TOL
    inverse = (vt[kept].T / s[kept] ** 2) @ vt[kept]  # the pseudo-inverse of J'J
    scores = np.einsum("wri,wr->wi", jac, e)
    variance = np.diag(inverse @ (scores.T @ scores) @ inverse).copy()
    if not kept.all():  # a parameter that moves along a free direction is not determined
        variance[np.abs(vt[~kept]).max(axis=0) >= 0.01] = np.inf
    return variance, relative, vt


def write_params(result: Fit, path: str | Path) -> Path:
    """Write the fitted values as a ``--params`` file (``[params]`` table), atomically.

    The values are written with ``repr``, so they read back bit for bit; each line says the
    value it started from and its 95 % interval.
    """
    lines = ["# bbmujoco identify: fitted parameters (95 % intervals beside them)", "[params]"]
    for n, s, v, lo, hi in zip(
        result.names, result.start, result.values, result.low, result.high, strict=True
    ):
        lines.append(f"{n} = {float(v)!r}  # from {float(s)!r}, 95 % [{lo:.6g}, {hi:.6g}]")
    with atomic_file(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)
