"""Operating point: trim and linearization, on MuJoCo and on the analytic model.

On MuJoCo the trim is solved on ``mj_forward``'s gear acceleration through the state mapping
(gear and ball at rest, the ball at its contact equilibrium), never by the analytic formula,
and the linearization is centred finite differences of ``mj_forward`` through the same
mapping. The analytic model uses its derived Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from bbmujoco import analytic
from bbmujoco.errors import UserError
from bbmujoco.params import BallBeamParams
from bbmujoco.plants import AnalyticPlant, MujocoPlant, Plant
from controllers import C_MEASURED


@dataclass(frozen=True)
class Trim:
    """A trimmed operating point.

    Attributes
    ----------
    r : float
        Ball position, m.
    u0 : float
        Trim voltage, V.
    x0 : ndarray (4,)
        Trimmed state ``[0, 0, r, 0]``.
    residual : float
        Gear acceleration left at the trim, rad/s^2.
    """

    r: float
    u0: float
    x0: NDArray[np.float64]
    residual: float


def state_derivative(plant: Plant, x: ArrayLike, voltage: float) -> NDArray[np.float64]:
    """Minimal state derivative of ``plant`` at state ``x`` and voltage V.

    MuJoCo: the state is set through the state mapping (loop closed, ball at contact
    equilibrium) and ``mj_forward``'s accelerations are mapped back; the analytic model:
    its ODE right-hand side.
    """
    if isinstance(plant, MujocoPlant):
        plant.map.set(plant.data, x, voltage)
        return plant.map.derivative(plant.data)
    if isinstance(plant, AnalyticPlant):
        return analytic.derivatives(plant.params, x, voltage, plant.kinematics)
    raise TypeError(f"no accelerations for plant {type(plant).__name__}")


def gear_acceleration(plant: Plant, x: ArrayLike, voltage: float) -> float:
    """Gear acceleration theta_dd (rad/s^2) of ``plant`` at state ``x`` and voltage V."""
    return float(state_derivative(plant, x, voltage)[1])


def check_r(p: BallBeamParams, r: float) -> None:
    """A trim or linearization point must have the ball strictly on the beam, 0 < r < L."""
    if not (np.isfinite(r) and 0.0 < r < p.beam_length):
        raise UserError(f"r must be in (0, {p.beam_length}) m, got {r}")


def trim(plant: Plant, r: float, tol: float = 1e-11, max_iter: int = 30) -> Trim:
    """Find the voltage holding the beam level with the ball at rest at ``r`` (secant method).

    Raises
    ------
    UserError
        If ``r`` is off the beam or the iteration does not converge.
    """
    check_r(plant.params, r)
    x0 = np.array([0.0, 0.0, r, 0.0])
    u_prev, u = 0.0, 1.0
    a_prev, a = gear_acceleration(plant, x0, u_prev), gear_acceleration(plant, x0, u)
    for _ in range(max_iter):
        if abs(a) < tol:
            return Trim(r=r, u0=u, x0=x0, residual=a)
        if a == a_prev:
            break
        u_prev, u = u, u - a * (u - u_prev) / (a - a_prev)
        a_prev, a = a, gear_acceleration(plant, x0, u)
    raise UserError(
        f"the trim at r={r} m did not converge (gear acceleration {a:.3g} rad/s^2 at u={u:.6g} V)"
    )


@dataclass(frozen=True)
class Linearization:
    """Continuous-time linear model about a trimmed point, in minimal coordinates.

    ``x_dot = A (x - x0) + B (u - u0)``, ``y = C x`` with y = [theta, r].

    Attributes
    ----------
    r, u0, x0 : float, float, ndarray (4,)
        The trimmed point (m, V, state).
    A : ndarray (4, 4)
        State matrix, 1/s (mixed units by the state order).
    B : ndarray (4, 1)
        Input matrix per volt.
    C : ndarray (2, 4)
        Output matrix of the encoder and the ball sensor.
    """

    r: float
    u0: float
    x0: NDArray[np.float64]
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]

    @property
    def eigenvalues(self) -> NDArray[np.complex128]:
        """Eigenvalues of A, sorted by decreasing real part."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, -ev.real))]


def finite_difference_jacobian(
    plant: Plant, x0: ArrayLike, u0: float, eps: float = 1e-6
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centred finite differences of :func:`state_derivative`: (A, B), step ``eps``."""
    x0 = np.asarray(x0, dtype=float)
    A = np.empty((4, 4))
    for i in range(4):
        step = np.zeros(4)
        step[i] = eps
        A[:, i] = (
            state_derivative(plant, x0 + step, u0) - state_derivative(plant, x0 - step, u0)
        ) / (2 * eps)
    B = (state_derivative(plant, x0, u0 + eps) - state_derivative(plant, x0, u0 - eps)) / (2 * eps)
    return A, B.reshape(4, 1)


def output_matrix(
    plant: MujocoPlant, x0: ArrayLike, u0: float, eps: float = 1e-6
) -> NDArray[np.float64]:
    """C = d[encoder, ball_position x]/dx from MuJoCo's ``sensordata`` by centred differences."""
    m, d = plant.model, plant.data
    enc = m.sensor("encoder").adr[0]
    ball = m.sensor("ball_position").adr[0]

    def outputs(x: NDArray[np.float64]) -> NDArray[np.float64]:
        plant.map.set(d, x, u0)
        return np.array([d.sensordata[enc], d.sensordata[ball]])

    x0 = np.asarray(x0, dtype=float)
    C = np.empty((2, 4))
    for i in range(4):
        step = np.zeros(4)
        step[i] = eps
        C[:, i] = (outputs(x0 + step) - outputs(x0 - step)) / (2 * eps)
    return C


def linearize(plant: Plant, r: float, eps: float = 1e-6) -> Linearization:
    """Trim ``plant`` at ``r`` and linearize it there.

    MuJoCo: centred finite differences of ``mj_forward`` through the state mapping, and C
    from ``sensordata``. Analytic model: its derived Jacobian, and the ideal sensors' C.
    """
    op = trim(plant, r)
    if isinstance(plant, MujocoPlant):
        A, B = finite_difference_jacobian(plant, op.x0, op.u0, eps)
        C = output_matrix(plant, op.x0, op.u0, eps)
    elif isinstance(plant, AnalyticPlant):
        A, B = analytic.jacobian(plant.params, op.x0, op.u0, plant.kinematics)
        C = C_MEASURED.copy()  # the ideal sensors: the encoder reads theta, the ultrasonic r
    else:
        raise TypeError(f"cannot linearize plant {type(plant).__name__}")
    return Linearization(r=r, u0=op.u0, x0=op.x0, A=A, B=B, C=C)


def transition_fd_minimal(
    plant: MujocoPlant, x0: ArrayLike, u0: float, eps: float = 1e-9
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """MuJoCo's one-step ``mjd_transitionFD`` reduced to minimal coordinates: (Ad, Bd).

    The full tangent state is (dqpos, qvel) of size 2 nv; the embedding E = d x_full / d z of
    the minimal state z comes from centred differences of the state mapping, and
    Ad = pinv(E) A_full E, Bd = pinv(E) B_full. The step ``eps`` must stay below the ball's
    contact penetration (a few nm): ``mjd_transitionFD`` perturbs each coordinate alone, and
    a larger step lifts the ball off the beam on one side of the difference.
    """
    m, d = plant.model, plant.data
    x0 = np.asarray(x0, dtype=float)
    nv = m.nv

    def full_state(z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        plant.map.set(d, z, u0)
        return d.qpos.copy(), d.qvel.copy()

    q0, _ = full_state(x0)
    E = np.empty((2 * nv, 4))
    for i in range(4):
        step = np.zeros(4)
        step[i] = eps
        qp, vp = full_state(x0 + step)
        qm, vm = full_state(x0 - step)
        dq = np.zeros(nv)
        mujoco.mj_differentiatePos(m, dq, 2 * eps, qm, qp)
        E[:nv, i], E[nv:, i] = dq, (vp - vm) / (2 * eps)
    plant.map.set(d, x0, u0)
    A_full = np.zeros((2 * nv + m.na, 2 * nv + m.na))
    B_full = np.zeros((2 * nv + m.na, m.nu))
    mujoco.mjd_transitionFD(m, d, eps, True, A_full, B_full, None, None)
    E_pinv = np.linalg.pinv(E)
    return E_pinv @ A_full[: 2 * nv, : 2 * nv] @ E, E_pinv @ B_full[: 2 * nv]
