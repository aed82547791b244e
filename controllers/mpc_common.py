"""What the linear and the nonlinear MPC share: OSQP, the held rate, the angle-bounded QP.

* :func:`osqp`, :func:`usable_statuses`, :func:`osqp_settings`: the solver, imported on
  first use, the statuses whose solution is used and the settings both MPCs solve with.
* :func:`hold_of`: the number of control periods an MPC period holds its move.
* :class:`AngleBoundedQp`: a QP with hard gear-angle bounds and its softened twin, solved
  when the hard one has no solution (see :mod:`controllers.mpc`'s notes).
* :class:`HeldMpc`: the loop's protocol of an MPC that solves once per period and holds
  its first move, with the input-disturbance and solver bookkeeping.
"""

from __future__ import annotations

from abc import abstractmethod
from types import ModuleType
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from controllers.base import Controller, Observation
from controllers.errors import DesignError
from controllers.validation import I_THETA, N_STATES, finite_scalar, state_vector

__all__ = [
    "MULTIPLE_RTOL",
    "RHO0",
    "AngleBoundedQp",
    "HeldMpc",
    "disturbance_gain_of",
    "hold_of",
    "osqp",
    "osqp_settings",
    "shifted_duals",
    "usable_statuses",
]

#: OSQP's ADMM step size at set-up and after each reset (OSQP's default).
RHO0 = 0.1

#: Relative tolerance of the check that ``period`` is a whole multiple of the control period.
MULTIPLE_RTOL = 1e-9


def osqp() -> ModuleType:
    """OSQP, imported on first use: its import costs a command that runs no MPC most of a second."""
    import osqp as module

    return module


def usable_statuses() -> frozenset:
    """Return the OSQP statuses whose solution is used.

    SOLVED_INACCURATE also ends a run that reached the iteration limit with residuals
    within ten times the tolerances.
    """
    status = osqp().SolverStatus
    return frozenset(
        {status.OSQP_SOLVED, status.OSQP_SOLVED_INACCURATE, status.OSQP_MAX_ITER_REACHED}
    )


def osqp_settings(tolerance: float, max_iter: int, polish: bool) -> dict[str, Any]:
    """OSQP's settings for an MPC: tolerances, iteration limit, warm start, fixed rho interval."""
    return {
        "verbose": False,
        "rho": RHO0,
        "eps_abs": tolerance,
        "eps_rel": tolerance,
        "max_iter": max_iter,
        "warm_starting": True,
        "polishing": polish,
        # a fixed interval: OSQP's default 0 would adapt rho by wall time, not reproducibly
        "adaptive_rho_interval": 25,
        "check_termination": 5,
    }


def disturbance_gain_of(value: float) -> float:
    """``value`` as the gain of a disturbance update, in [0, 1], or a one-line DesignError."""
    gain = finite_scalar(value, "disturbance_gain")
    if not 0.0 <= gain <= 1.0:
        raise DesignError(f"disturbance_gain must be in [0, 1], got {gain:g}")
    return gain


def hold_of(period: float, dt: float) -> int:
    """The control periods ``dt`` (s) in one MPC ``period`` (s), or a one-line DesignError."""
    ratio = period / dt
    hold = round(ratio)
    if hold < 1 or abs(ratio - hold) > MULTIPLE_RTOL * ratio:
        raise DesignError(
            f"period must be a whole multiple of the control period {dt:g} s, "
            f"got {period:g} s ({ratio:.6g} control periods)"
        )
    return hold


class AngleBoundedQp:
    """An MPC's QP with hard gear-angle rows, and the same QP with those rows softened.

    Variables ``z = [x_0, ..., x_N, u_0, ..., u_{N-1}]`` (``nx = 4 (N + 1)`` states
    first); rows ``nx ... nx + N - 1`` of ``C`` bound ``theta`` of ``x_1 ... x_N``. The
    softened QP appends the excesses ``e_1 ... e_N`` (rad) to ``z``, weighted
    ``theta_penalty * e_k^2``, and its angle rows bound ``theta_k - e_k``; it has the same
    rows and bounds, so it is always feasible where the moves' bounds are. It is solved
    only when the hard QP has no solution.

    Parameters
    ----------
    H, q, C, lower, upper
        OSQP's data of the hard QP (``H`` upper triangular, CSC; ``C`` CSC).
    horizon : int
        N, the moves.
    theta_max : float
        The angle bound, rad, that the softened start's excess is measured against.
    theta_penalty : float
        The excess's weight, 1/rad^2.
    settings : dict
        OSQP's settings (:func:`osqp_settings`).
    """

    def __init__(
        self,
        H: sp.csc_matrix,
        q: NDArray[np.float64],
        C: sp.csc_matrix,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        *,
        horizon: int,
        theta_max: float,
        theta_penalty: float,
        settings: dict[str, Any],
    ) -> None:
        N = horizon
        nx = C.shape[1] - N
        self._N, self._nx, self._m = N, nx, C.shape[0]
        self._theta_max = theta_max
        self._usable = usable_statuses()
        self._max_iter = settings["max_iter"]
        self._max_iter_status = osqp().SolverStatus.OSQP_MAX_ITER_REACHED
        self.hard = osqp().OSQP()
        self.hard.setup(H, q, C, lower, upper, **settings)
        eye_N = sp.identity(N, format="csc")
        excess = sp.vstack(
            [sp.csc_matrix((nx, N)), -eye_N, sp.csc_matrix((self._m - nx - N, N))], format="csc"
        )
        H_soft = sp.block_diag([H, 2.0 * theta_penalty * eye_N], format="csc")
        C_soft = sp.hstack([C, excess], format="csc")
        self._excess_data = excess.data  # C_soft's data is C's, then these (CSC, by column)
        self.soft = osqp().OSQP()
        self.soft.setup(H_soft, np.r_[q, np.zeros(N)], C_soft, lower, upper, **settings)
        self._pending: dict[str, NDArray[np.float64]] = {}

    def restart(self, rho: float) -> None:
        """OSQP's first ``rho`` and a zero start on both QPs (a run as from set-up)."""
        N, nz = self._N, self._nx + self._N
        for prob, size in ((self.hard, nz), (self.soft, nz + N)):
            prob.update_settings(rho=rho)
            prob.warm_start(x=np.zeros(size), y=np.zeros(self._m))

    def update(self, **data: NDArray[np.float64]) -> None:
        """OSQP's ``update`` (``q``, ``Ax``, ``l``, ``u``) of the hard QP; the soft one's waits."""
        self.hard.update(**data)
        self._pending = data

    def solved(self, result: Any) -> bool:
        """Whether an OSQP result's solution is used: a usable status, a finite ``x``."""
        z = result.x
        usable = result.info.status_val in self._usable
        return usable and z is not None and bool(np.all(np.isfinite(z)))

    def reached_limit(self, result: Any) -> bool:
        """Whether an OSQP result stopped at the iteration limit."""
        info = result.info
        return info.iter >= self._max_iter or info.status_val == self._max_iter_status

    def solve(
        self, z0: NDArray[np.float64] | None, y0: NDArray[np.float64], theta_offset: float = 0.0
    ) -> tuple[Any, int, bool]:
        """Solve the hard QP, and the softened one if the hard one has no solution.

        Parameters
        ----------
        z0 : ndarray or None
            The warm start of the hard QP's variables (None: OSQP's own last iterate).
        y0 : ndarray
            The warm start of the duals (with ``z0``).
        theta_offset : float
            What the angle rows add to ``theta`` of ``z0`` to give the absolute angle, rad.

        Returns
        -------
        result
            The last OSQP result (the softened QP's if it was solved).
        iterations : int
            OSQP's iterations of both.
        softened : bool
            Whether the result is the softened QP's, solved.
        """
        n, nx = N_STATES, self._nx
        if z0 is not None:
            self.hard.warm_start(x=z0, y=y0)
        result = self.hard.solve(raise_error=False)
        iterations = int(result.info.iter)
        if self.solved(result):
            return result, iterations, False
        data = dict(self._pending)
        if "q" in data:
            data["q"] = np.r_[data["q"], np.zeros(self._N)]
        if "Ax" in data:
            data["Ax"] = np.r_[data["Ax"], self._excess_data]
        self.soft.update(**data)
        if z0 is not None:
            theta = z0[I_THETA + n : nx : n] + theta_offset
            excess = theta - np.clip(theta, -self._theta_max, self._theta_max)
            self.soft.warm_start(x=np.r_[z0, excess], y=y0)
        result = self.soft.solve(raise_error=False)
        iterations += int(result.info.iter)
        return result, iterations, self.solved(result)


def shifted_duals(y: NDArray[np.float64] | None, m: int, horizon: int) -> NDArray[np.float64]:
    """An MPC QP's dual variables ``y`` (``m`` rows) advanced one step, zeros appended.

    The rows: the dynamics ``4 (N + 1)``, the angles ``N``, the moves ``N``; zeros if
    ``y`` is None.
    """
    out = np.zeros(m)
    if y is None:
        return out
    n, N = N_STATES, horizon
    nx = n * (N + 1)
    out[: nx - n] = y[n:nx]
    out[nx : nx + N - 1] = y[nx + 1 : nx + N]
    out[nx + N : -1] = y[nx + N + 1 :]
    return out


class HeldMpc(Controller):
    """An MPC that solves once per period and holds its first move over it.

    Subclasses set ``_period``, ``_hold``, ``_N`` and implement :meth:`_state` (the
    state the MPC works in), :meth:`_update_disturbance` and :meth:`_solve`; :meth:`_restart`
    clears the bookkeeping.
    """

    _period: float
    _hold: int
    _N: int

    @property
    def period(self) -> float:
        """The MPC's sampling period, s."""
        return self._period

    @property
    def horizon(self) -> int:
        """The number of moves predicted."""
        return self._N

    @property
    def disturbance(self) -> float:
        """The current input-disturbance estimate ``d``, V."""
        return self._d

    def _restart(self, u_hold: float) -> None:
        """Clear the disturbance estimate, the plan, the hold and the counters."""
        self._d = 0.0
        self._x_prev: NDArray[np.float64] | None = None  # the state at the last solve
        self._u_sum = 0.0
        self._countdown = 0
        self._u_hold = u_hold
        self._plan_x: NDArray[np.float64] | None = None
        self._plan_u: NDArray[np.float64] | None = None
        self._y: NDArray[np.float64] | None = None
        self._solve_times: list[float] = []
        self._solve_iterations: list[int] = []
        self._limit_hits = 0
        self._softened = 0
        self._failures = 0

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """Return the voltage to hold over the coming control period, V.

        Solves every ``period / dt``-th call (the first after :meth:`reset` included) and
        returns the held first move in between.

        Parameters
        ----------
        observation : Observation
            Its ``state`` (the absolute state, SI units) is required.
        r_ref : float
            Ball-position reference, m (read at the solving calls).
        u_applied_prev : float
            Voltage applied over the control period just ended, V; their average over an
            MPC period drives the disturbance estimate.

        Returns
        -------
        float
            The voltage, V, within ``[-u_max, u_max]``.

        Raises
        ------
        DesignError
            If ``observation.state`` is None or not finite, ``r_ref`` or the applied
            voltages are not finite, or (the nonlinear MPC) no steady state holds the ball
            at ``r_ref``.
        """
        if observation.state is None:
            raise DesignError(
                f"{type(self).__name__} needs observation.state (full-state feedback), got None"
            )
        if self._x_prev is not None:
            self._u_sum += u_applied_prev
        if self._countdown > 0:
            self._countdown -= 1
            return self._u_hold
        x = self._state(state_vector(observation.state, "observation.state"))
        r_ref = finite_scalar(r_ref, "r_ref")
        if self._x_prev is not None:
            u_prev = finite_scalar(self._u_sum / self._hold, "the applied voltage")
            self._update_disturbance(x, u_prev)
        self._x_prev = x
        self._u_sum = 0.0
        self._countdown = self._hold - 1
        self._u_hold = self._solve(x, r_ref)
        return self._u_hold

    @abstractmethod
    def _state(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The state the MPC works in, from the absolute one."""

    @abstractmethod
    def _update_disturbance(self, x: NDArray[np.float64], u_prev: float) -> None:
        """Update ``_d`` from the state ``x`` and the last period's average voltage, V."""

    @abstractmethod
    def _solve(self, x: NDArray[np.float64], r_ref: float) -> float:
        """Solve from the state ``x`` and return the move, V."""
