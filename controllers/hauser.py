"""Approximate input-output linearization of the ball and beam (Hauser, Sastry, Kokotovic 1992).

The output is the ball position ``y = r``. The ball's equation is

    r_dd = B (r alpha_dot^2 - g sin alpha(theta)),    B = M / (M + J / R^2),

and the gear's ``theta_dd = a(x) + b(x) V`` (the motor has no inductance, so the voltage sets
the gear's acceleration directly; ``b = kv / J_theta > 0``). Neglecting the centripetal term
``B r alpha_dot^2`` (the approximate model), the Lie derivatives of ``y`` along the model are

    y      = r                         = xi1
    y'     = r_dot                     = xi2
    y''    = -Bg s(theta)              = xi3     (s = sin alpha, Bg = B g)
    y'''   = -Bg s'(theta) theta_dot   = xi4
    y''''  = -Bg (s'' theta_dot^2 + s' a(x)) - Bg s' b(x) V = f(x) + g(x) V

with ``s' = d sin(alpha)/d theta`` and ``s''`` its derivative along the four-bar. ``g(x)``
vanishes only where ``s' = 0``, the gear arm at top dead centre: away from it the relative
degree is 4, the whole state, and ``V = (v - f) / g`` turns the approximate model into the
chain of four integrators ``y'''' = v``.

The outer loop places the chain's poles as two pairs, nested: the ball's pair sets the ball
acceleration wanted, ``a_d = r_dd_ref - kb2 (e_dot + sigma_v(c e))`` (``e = r - r_ref``,
``c = kb1 / kb2``; unsaturated, ``r_dd_ref - kb1 e - kb2 e_dot``), and the beam's pair makes
``xi3`` follow ``sigma_a(a_d)``: ``v = a_d'' - ka2 (xi4 - a_d') - ka1 (xi3 - a_d)`` (``a_d'``
and ``a_d''`` differentiated along the model, so the closed loop is exactly linear: its
poles are the roots of ``s^2 + kb2 s + kb1`` and of ``s^2 + ka2 s + ka1``). Nesting them
lets both be saturated (:func:`smooth_clip`, the identity over most of its range, Teel's
nested saturations): ``sigma_a`` at the ball accelerations the gear reaches inside its
angle limit, so that the ball loop is a double integrator under a bounded input, and
``sigma_v`` at a speed from which the ball can still stop on the beam.

Near the singular configurations the law saturates instead of dividing by zero: ``s'`` is
floored at a share of its level value (so ``|1 / g|`` is bounded), the gear angle is held
inside ``+-theta_max`` by a guard on its acceleration, and the voltage is clipped to the rig's
limit. The reference and its first four derivatives come from a rest-to-rest plan of each
step (:class:`~controllers.trajectory.StepPlanner`), at a share of the ball acceleration
the gear reaches at ``theta_max``; a slowly moving reference is regulated at directly.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from controllers.base import Controller, Observation
from controllers.errors import DesignError
from controllers.trajectory import RestToRest, StepPlanner
from controllers.validation import I_R, finite_scalar, positive_scalar, state_vector

__all__ = ["ApproximateModel", "HauserDesign", "HauserLinearization", "smooth_clip"]

#: ``theta -> (s, s', s'')``: sin(alpha) of the beam and its first two derivatives with
#: respect to the gear angle (dimensionless, 1/rad, 1/rad^2).
Slope = Callable[[float], tuple[float, float, float]]
#: ``(theta, theta_dot, r) -> (a, b)``: the gear's acceleration ``theta_dd = a + b V``,
#: ``a`` in rad/s^2 and ``b`` in rad/(V s^2), ``b > 0``.
Gear = Callable[[float, float, float], tuple[float, float]]


@dataclass(frozen=True)
class ApproximateModel:
    """The machine as the law sees it: the ball's gain, the linkage's slope and the gear.

    Attributes
    ----------
    ball_gain : float
        ``B g = M g / (M + J / R^2)``, m/s^2: the approximate ball acceleration is
        ``-ball_gain sin(alpha)``.
    slope : callable
        ``theta -> (s, s', s'')`` (:data:`Slope`), the exact four-bar's.
    gear : callable
        ``(theta, theta_dot, r) -> (a, b)`` (:data:`Gear`), the gear's equation through
        the motor: ``theta_dd = a + b V``.
    """

    ball_gain: float
    slope: Slope
    gear: Gear

    def __post_init__(self) -> None:
        positive_scalar(self.ball_gain, "ball_gain")
        for name in ("slope", "gear"):
            if not callable(getattr(self, name)):
                raise DesignError(f"{name} must be callable, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class HauserDesign:
    """The settings of the law (docs/hauser.md#the-settings).

    Attributes
    ----------
    ball_frequency, ball_damping : float
        Natural frequency (rad/s) and damping ratio of the ball's pole pair.
    beam_frequency, beam_damping : float
        Natural frequency (rad/s) and damping ratio of the beam's pole pair.
    linear_share : float
        Share of each of its limits up to which the wanted ball acceleration passes
        unchanged (beyond, it bends smoothly to the limit), 0..1.
    plan_share : float
        Share of the smaller of the two limits a plan's peak acceleration uses, 0..1
        (at most ``linear_share``, so a plan passes unsaturated).
    ramp : float
        Time a plan's acceleration takes to reach its peak, s.
    guard_frequency : float
        Natural frequency of the gear-angle guard, rad/s: the gear's acceleration is
        held below that of a critically damped approach to ``+-theta_max``.
    slope_floor : float
        Share of the level slope ``s'(0)`` below which ``s'`` is floored in ``g(x)``, 0..1.
    """

    ball_frequency: float = 3.0
    ball_damping: float = 0.9
    beam_frequency: float = 20.0
    beam_damping: float = 0.9
    linear_share: float = 0.95
    plan_share: float = 0.9
    ramp: float = 0.25
    guard_frequency: float = 20.0
    slope_floor: float = 0.2

    def __post_init__(self) -> None:
        for name in ("ball_frequency", "ball_damping", "beam_frequency", "beam_damping"):
            positive_scalar(getattr(self, name), name)
        positive_scalar(self.ramp, "ramp")
        positive_scalar(self.guard_frequency, "guard_frequency")
        for name in ("linear_share", "plan_share", "slope_floor"):
            value = finite_scalar(getattr(self, name), name)
            if not 0.0 < value <= 1.0:
                raise DesignError(f"{name} must be in (0, 1], got {value:g}")
        if self.plan_share > self.linear_share:
            raise DesignError(
                f"plan_share ({self.plan_share:g}) must be at most linear_share "
                f"({self.linear_share:g})"
            )

    def poles(self) -> np.ndarray:
        """The closed-loop chain's four poles, 1/s: the ball's pair, then the beam's."""
        return np.concatenate(
            [
                np.roots([1.0, 2.0 * zeta * omega, omega * omega])
                for omega, zeta in (
                    (self.ball_frequency, self.ball_damping),
                    (self.beam_frequency, self.beam_damping),
                )
            ]
        )


def smooth_clip(x: float, low: float, high: float, share: float) -> tuple[float, float, float]:
    """A saturation smooth to its second derivative, and those derivatives.

    The identity on ``[share low, share high]``; beyond, a tanh bends it to ``low`` or
    ``high``, which it approaches but never reaches.

    Parameters
    ----------
    x : float
        The value (any unit).
    low, high : float
        The limits, ``low < 0 < high``, in the unit of ``x``.
    share : float
        Share of each limit passed unchanged, 0..1.

    Returns
    -------
    tuple of 3 floats
        ``sigma(x)``, ``sigma'(x)`` and ``sigma''(x)``.
    """
    limit = high if x > 0.0 else low
    knee = share * limit
    if abs(x) <= abs(knee):
        return x, 1.0, 0.0
    width = limit - knee  # signed, like the limit
    t = math.tanh((x - knee) / width)
    return knee + width * t, 1.0 - t * t, -2.0 * t * (1.0 - t * t) / width


class HauserLinearization(Controller):
    """Track planned ball moves by approximate input-output linearization.

    Parameters
    ----------
    model : ApproximateModel
        The machine's ball gain, linkage slope and gear equation.
    design : HauserDesign
        Poles, saturations and plan settings.
    dt : float
        Control period, s (the plans are sampled at it).
    u_max : float
        The rig's voltage limit, V: the command never exceeds it.
    theta_max : float
        Gear-angle limit, rad (inside top dead centre and the stops).
    step_threshold : float
        Smallest reference change that starts a planned move, m.
    brake_distance : float
        Distance the ball may need to stop, m: the speed the ball loop asks for off a plan
        is held to ``v_max = sqrt(2 a distance)``, ``a`` the smaller acceleration limit's
        unsaturated share (:attr:`speed_limit`).

    Raises
    ------
    DesignError
        For a non-positive number, or a ``theta_max`` at which ``g(x)`` is not positive or
        the beam slope does not reach both ways.
    """

    def __init__(
        self,
        model: ApproximateModel,
        design: HauserDesign,
        *,
        dt: float,
        u_max: float,
        theta_max: float,
        step_threshold: float,
        brake_distance: float,
    ) -> None:
        self._model, self._design = model, design
        self._dt = positive_scalar(dt, "dt")
        self._u_max = positive_scalar(u_max, "u_max")
        self._theta_max = positive_scalar(theta_max, "theta_max")
        s_high, ds_high, _ = model.slope(self._theta_max)
        s_low, ds_low, _ = model.slope(-self._theta_max)
        _, ds_level, _ = model.slope(0.0)
        if not (ds_level > 0.0 and ds_high > 0.0 and ds_low > 0.0 and s_low < 0.0 < s_high):
            raise DesignError(
                f"theta_max = {self._theta_max:g} rad reaches top dead centre: the beam's "
                "slope must rise through the whole range"
            )
        # r_dd = -Bg s: the gear at +theta_max drives the ball to the pivot, -theta_max away
        self._a_low = -model.ball_gain * s_high
        self._a_high = -model.ball_gain * s_low
        self._slope_min = design.slope_floor * ds_level
        self._kb1 = design.ball_frequency**2
        self._kb2 = 2.0 * design.ball_damping * design.ball_frequency
        self._ka1 = design.beam_frequency**2
        self._ka2 = 2.0 * design.beam_damping * design.beam_frequency
        self._kg1 = design.guard_frequency**2
        self._kg2 = 2.0 * design.guard_frequency
        smaller = min(-self._a_low, self._a_high)
        brake = positive_scalar(brake_distance, "brake_distance")
        self._v_max = math.sqrt(2.0 * design.linear_share * smaller * brake)
        peak = design.plan_share * smaller
        self._planner = StepPlanner(peak, design.ramp, positive_scalar(step_threshold, "step"))
        self._plans: dict[RestToRest, list[tuple[float, ...]]] = {}
        self.reset(np.zeros(4))

    @property
    def design(self) -> HauserDesign:
        """The poles, saturations and plan settings."""
        return self._design

    @property
    def planner(self) -> StepPlanner:
        """What turns reference steps into moves."""
        return self._planner

    @property
    def acceleration_limits(self) -> tuple[float, float]:
        """The ball accelerations the gear reaches at ``-+theta_max``, m/s^2 (low < 0 < high)."""
        return self._a_low, self._a_high

    @property
    def speed_limit(self) -> float:
        """The largest ball speed the ball loop asks for off a plan, m/s (``v_max``)."""
        return self._v_max

    @property
    def gains(self) -> tuple[float, float, float, float]:
        """The chain's gains ``(k1, k2, k3, k4)``: ``v = -k1 e - k2 e' - k3 e'' - k4 e'''``.

        The coefficients of the product of the two pairs' polynomials (unsaturated).
        """
        kb1, kb2, ka1, ka2 = self._kb1, self._kb2, self._ka1, self._ka2
        return (ka1 * kb1, ka1 * kb2 + ka2 * kb1, ka1 + ka2 * kb2 + kb1, ka2 + kb2)

    def plan(self, move: RestToRest) -> list[tuple[float, ...]]:
        """``move``'s ``(r, r', r'', r''', r'''')`` at each control instant, computed once."""
        table = self._plans.get(move)
        if table is None:
            steps = math.ceil(move.duration / self._dt) + 1
            rows = move.derivatives(self._dt * np.arange(steps))
            table = self._plans[move] = [tuple(row) for row in rows.tolist()]
        return table

    def reset(self, x0: ArrayLike) -> None:
        """Rest at the ball position of ``x0``: no move under way (the plans are kept)."""
        self._planner.reset(float(state_vector(x0, "x0")[I_R]))
        self._move: RestToRest | None = None
        self._move_plan: list[tuple[float, ...]] = []
        self._periods = 0
        self._guarded = 0
        self._clipped = 0

    def reference(self, r_ref: float) -> tuple[float, ...]:
        """Return ``(r, r', r'', r''', r'''')`` to track this period, for ``r_ref`` (m).

        Along a planned move, the plan's; otherwise the goal at rest.
        """
        move, k = self._planner.advance(r_ref)
        if move is not None:
            if move is not self._move:
                self._move, self._move_plan = move, self.plan(move)
            if k < len(self._move_plan):
                return self._move_plan[k]
            self._planner.finish()
        return (self._planner.goal, 0.0, 0.0, 0.0, 0.0)

    def voltage(self, x: ArrayLike, reference: tuple[float, ...]) -> float:
        """The law's voltage at state ``x`` tracking ``reference``, V (within the limit).

        Parameters
        ----------
        x : array_like, shape (4,)
            State ``[theta, theta_dot, r, r_dot]``, rad, rad/s, m, m/s.
        reference : tuple of 5 floats
            ``(r, r', r'', r''', r'''')`` of the reference, m, m/s, ..., m/s^4.

        Returns
        -------
        float
            The voltage, V, in ``[-u_max, u_max]``.
        """
        theta, theta_dot, r, r_dot = (float(v) for v in x)
        ref, ref_d, ref_dd, ref_ddd, ref_dddd = reference
        bg = self._model.ball_gain
        s, ds, dds = self._model.slope(theta)
        a, b = self._model.gear(theta, theta_dot, r)
        xi3, xi4 = -bg * s, -bg * ds * theta_dot
        # the ball's pair: the wanted acceleration and its derivatives along the model,
        # a_d = r_dd_ref - kb2 (e_dot + sigma_v(c e)) with c = kb1 / kb2, then sigma_a(a_d)
        share, c = self._design.linear_share, self._kb1 / self._kb2
        e, e_d, e_dd, e_ddd = r - ref, r_dot - ref_d, xi3 - ref_dd, xi4 - ref_ddd
        speed, dspeed, ddspeed = smooth_clip(c * e, -self._v_max, self._v_max, share)
        speed_d = dspeed * c * e_d
        speed_dd = ddspeed * (c * e_d) ** 2 + dspeed * c * e_dd
        wanted = ref_dd - self._kb2 * (e_d + speed)
        wanted_d = ref_ddd - self._kb2 * (e_dd + speed_d)
        wanted_dd = ref_dddd - self._kb2 * (e_ddd + speed_dd)
        sat, dsat, ddsat = smooth_clip(wanted, self._a_low, self._a_high, share)
        sat_d = dsat * wanted_d
        sat_dd = ddsat * wanted_d * wanted_d + dsat * wanted_dd
        # the beam's pair: xi3 follows the (saturated) wanted acceleration
        v = sat_dd - self._ka2 * (xi4 - sat_d) - self._ka1 * (xi3 - sat)
        f = -bg * (dds * theta_dot * theta_dot + ds * a)
        g = -bg * max(ds, self._slope_min) * b  # bounded away from 0: never divides by it
        u = (v - f) / g
        # the guard: theta_dd at most a critically damped approach to +-theta_max
        brake = -self._kg2 * theta_dot - a
        u_high = (brake - self._kg1 * (theta - self._theta_max)) / b
        u_low = (brake - self._kg1 * (theta + self._theta_max)) / b
        guarded = min(max(u, u_low), u_high)
        out = min(max(guarded, -self._u_max), self._u_max)
        self._guarded += guarded != u
        self._clipped += out != guarded
        return out

    def command(self, observation: Observation, r_ref: float, u_applied_prev: float) -> float:
        """Follow the plan under way (or regulate at the goal) on the state, V."""
        if observation.state is None:
            raise DesignError("HauserLinearization needs observation.state, got None")
        x = state_vector(observation.state, "state")
        self._periods += 1
        return self.voltage(x, self.reference(finite_scalar(r_ref, "r_ref")))

    def diagnostics(self) -> dict[str, float]:
        """The shares of the run's periods the guard held and the voltage limit clipped."""
        periods = max(self._periods, 1)
        return {"guarded_share": self._guarded / periods, "clipped_share": self._clipped / periods}
