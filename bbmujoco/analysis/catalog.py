"""The built-in controllers by name, each designed on a plant and run on a chosen estimator.

``build(name, plant, estimator)`` designs the controller on the plant's own model (its
trim, linearization and, for ``tvlqr``, its nonlinear ball acceleration) and returns a
:class:`~controllers.Controller` ready for :func:`~bbmujoco.simulation.loop.simulate`.
``estimator="true"`` feeds it the true state; ``"kalman"`` the rig's multi-rate Kalman
estimate (its LQG form).

Every design point follows the machine: ball positions are fractions of its beam length
(mid-beam, :data:`MID_BEAM`, for the LQR and the Kalman filter), the voltage bound is its
rated voltage and the gear-angle bounds stay inside its stops. On the report's 1 m beam the
fractions are the metres they were (a fraction times 1.0 is itself, exactly).
"""

from __future__ import annotations

import functools
import math
import shutil
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from bbmujoco.analysis.design import FINAL_Q, FINAL_RHO, design
from bbmujoco.analysis.metrics import FAILURE_ANGLE, TRACKING_WEIGHT_R, TRACKING_WEIGHT_U
from bbmujoco.analysis.model_map import ModelTables
from bbmujoco.errors import UserError
from bbmujoco.machine import analytic
from bbmujoco.machine import kinematics as kin
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.plant import PlantModel
from bbmujoco.simulation.sensors import CONTROL_PERIOD, SensorConfig
from controllers import Controller, MultiRateEstimator, OnEstimate

if TYPE_CHECKING:
    from controllers.hauser import HauserLinearization
    from controllers.mpc import LinearMpc
    from controllers.nmpc import NonlinearMpc
    from controllers.schedule import GainSchedule, ScheduledLqr
    from controllers.tvlqr import TimeVaryingLqr

# The tracking controllers' modules are imported where they are built: their solver and
# spline imports cost a command that builds none of them (a trim, a replay) a second.

#: The built-in controllers: the report's LQR (and its LQG form), the tracking ones, Hauser's
#: approximate linearization, the nonlinear MPC and the policy learned by random search
#: (``ars``, docs/ars.md).
BUILT_IN = ("lqr", "lqg", "tvlqr", "scheduled", "mpc", "hauser", "nmpc", "ars")
#: What a controller may feed on: the true state, or the rig's Kalman estimate.
ESTIMATORS = ("true", "kalman")
#: The linearization point of the report's design and of the rig's Kalman filter, a
#: fraction of the beam length (0.5 m on the report's 1 m beam).
MID_BEAM = 0.5


def mid_beam(p: BallBeamParams) -> float:
    """The design point of the LQR and the Kalman filter on machine ``p``, m: L/2."""
    return MID_BEAM * p.beam_length


def default_estimator(name: str) -> str:
    """``"kalman"`` for ``lqg`` (the report's output feedback), ``"true"`` for the others."""
    return "kalman" if name == "lqg" else "true"


def check(name: str, estimator: str | None) -> str:
    """Return the estimator ``name`` runs on, or raise :class:`UserError` for a bad pair."""
    if name not in BUILT_IN:
        raise UserError(f"controller must be one of {', '.join(BUILT_IN)}, got {name!r}")
    if estimator is None:
        return default_estimator(name)
    if estimator not in ESTIMATORS:
        raise UserError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    if name == "lqg" and estimator != "kalman":
        raise UserError("lqg is the report's LQR on the Kalman estimate; use lqr for true state")
    return estimator


def build(
    name: str, plant: PlantModel, estimator: str | None = None, *, r_lin: float | None = None
) -> Controller:
    """Design the built-in controller ``name`` on ``plant``'s model.

    Parameters
    ----------
    name : str
        One of :data:`BUILT_IN`.
    plant : PlantModel
        The model the design linearizes (it is not run here).
    estimator : str, optional
        ``"true"`` or ``"kalman"`` (default: :func:`default_estimator`); ``ars`` reads
        the sensors whatever it is.
    r_lin : float, optional
        Ball position of the report's design and of the Kalman filter's linearization, m
        (default :func:`mid_beam`).

    Returns
    -------
    Controller

    Raises
    ------
    UserError
        For an unknown name or estimator.
    """
    estimator = check(name, estimator)
    if name == "ars":  # the shipped policy of the machine's rig; it reads the sensors itself
        from bbmujoco.learning.policy import LearnedPolicy, for_machine

        return LearnedPolicy(for_machine(plant.params))
    r_lin = mid_beam(plant.params) if r_lin is None else r_lin
    if name in ("lqr", "lqg"):
        d = design(plant, r_lin, FINAL_Q, FINAL_RHO)
        return d.lqg(plant.params) if estimator == "kalman" else d.state_feedback()
    s = TRACKING
    tables = s.tables(plant)
    if name == "tvlqr":
        inner: Controller = tvlqr(plant, tables, s)
    elif name == "scheduled":
        inner = scheduled(plant, tables, s)
    elif name == "hauser":
        inner = hauser(plant, s)
    elif name == "nmpc":
        inner = nmpc(plant, s)
    else:
        inner = mpc(plant, s)
    if estimator == "true":
        return inner
    return OnEstimate(inner, extended_estimator(plant, tables, r_lin))


def extended_estimator(plant: PlantModel, tables: ModelTables, r_lin: float) -> MultiRateEstimator:
    """The rig's fixed-gain Kalman filter at ``r_lin`` with an extended prediction.

    Its gains are the report's filter's; its prediction adds what the linearization at
    ``r_lin`` misses of the plant's dynamics map
    (:class:`~controllers.estimation.extended.ModelResidual`), so the estimate does not drift
    during a fast move far from the linearization.
    """
    from controllers.estimation.extended import ModelResidual

    estimator = design(plant, r_lin).estimator(plant.params)
    estimator.set_prediction_correction(ModelResidual(tables.dynamics, estimator.rig))
    return estimator


@dataclass(frozen=True)
class TrackingDesign:
    """The settings of the tracking controllers (docs/decisions.md#the-tracking-controllers).

    Lengths are fractions of the beam length and angles are capped by the machine's stops
    (``servo_range``): the methods give them in metres and radians for a machine.

    Attributes
    ----------
    r_grid : tuple of float
        Ball positions of the trim table and gain schedule, fractions of the beam.
    theta_grid : tuple of float
        Gear angles of ``tvlqr``'s dynamics map, rad (inside top dead centre, pi/2), scaled
        into the stops where the machine has them (:meth:`theta_grid_of`).
    plan_acceleration : float
        Share of the machine's ball-acceleration bound a ``tvlqr`` plan uses.
    setpoint_acceleration : float
        Share of the bound the ``scheduled`` controller's setpoint moves use (its gains
        know nothing of the plan, so its setpoint moves more gently).
    ramp : float
        Time a plan's acceleration takes to reach its peak, s.
    step_threshold : float
        Reference change that starts a planned move, a fraction of the beam.
    tvlqr_q, scheduled_q, mpc_q : tuple of 4 floats
        State weights of each design (``theta, theta_dot, r, r_dot``).
    rho : float
        Voltage weight of every design, 1/V^2.
    q_integral : float
        Weight on the ball error's integral (``scheduled``), 1/(m^2 s^2).
    integral_band : float
        Ball error below which ``scheduled`` integrates, a fraction of the beam.
    mpc_period : float
        The MPC's and the NMPC's own period, s (a multiple of the 10 ms control period).
    mpc_horizon : int
        Their prediction horizon, MPC periods.
    theta_max : float
        The MPC's hard bound on the gear angle, rad (a margin below top dead centre, where
        the linear model's ball acceleration is still within 20 % of the machine's, and
        inside the course score's 60 degrees); at most :attr:`stop_share` of the stops.
    nmpc_theta_margin : float
        The NMPC's bound on the gear angle lies this far inside the score's failure angle
        (60 degrees), rad, and at most :attr:`stop_share` of the stops: its model holds
        up to the failure angle, so the margin is for what it does not see between its
        instants (the gear passed a 1.0 rad bound by 0.05 rad on the Kalman estimate with
        1 % motor noise, and reached the failure angle).
    stop_share : float
        Share of the machine's stops (``servo_range``) the gear-angle grid and bound keep.
    disturbance_gain : float
        Share of each period's prediction error the MPC's and the NMPC's input-disturbance
        estimates take.
    """

    r_grid: tuple[float, ...] = tuple(np.round(np.linspace(0.1, 0.9, 9), 12))
    theta_grid: tuple[float, ...] = tuple(np.round(np.linspace(-1.4, 1.4, 15), 12))
    plan_acceleration: float = 0.8
    setpoint_acceleration: float = 0.7
    ramp: float = 0.5
    step_threshold: float = 0.005
    tvlqr_q: tuple[float, ...] = (1.0, 0.0, 10.0, 0.0)
    scheduled_q: tuple[float, ...] = (1.0, 0.0, 10.0, 10.0)
    mpc_q: tuple[float, ...] = (1.0, 0.0, 20.0, 20.0)
    rho: float = 0.1
    q_integral: float = 10.0
    integral_band: float = 0.03
    mpc_period: float = 0.05
    mpc_horizon: int = 80
    theta_max: float = 1.0
    nmpc_theta_margin: float = 0.08
    disturbance_gain: float = 0.5
    stop_share: float = 0.9

    def r_grid_of(self, p: BallBeamParams) -> tuple[float, ...]:
        """:attr:`r_grid` on machine ``p``, m."""
        return tuple(x * p.beam_length for x in self.r_grid)

    def theta_grid_of(self, p: BallBeamParams) -> tuple[float, ...]:
        """:attr:`theta_grid` on machine ``p``, rad: scaled into its stops if it has them."""
        top = max(abs(x) for x in self.theta_grid)
        scale = min(1.0, self.stop_share * p.servo_range / top)
        return self.theta_grid if scale == 1.0 else tuple(x * scale for x in self.theta_grid)

    def theta_max_of(self, p: BallBeamParams) -> float:
        """:attr:`theta_max` on machine ``p``, rad: inside its stops."""
        return min(self.theta_max, self.stop_share * p.servo_range)

    def nmpc_theta_max_of(self, p: BallBeamParams) -> float:
        """The NMPC's gear-angle bound on machine ``p``, rad (:attr:`nmpc_theta_margin`)."""
        return min(FAILURE_ANGLE - self.nmpc_theta_margin, self.stop_share * p.servo_range)

    def acceleration_of(self, p: BallBeamParams) -> float:
        """The ball acceleration the machine reaches inside its stops, m/s^2.

        ``max_ball_acceleration`` (the gear arm at top dead centre) where the stops allow
        it; with stops short of it, the beam's slope at :attr:`stop_share` of them, the
        linkage's ``sin`` of the gear angle.
        """
        reach = self.stop_share * p.servo_range
        share = 1.0 if reach >= math.pi / 2 else math.sin(reach)
        return share * p.max_ball_acceleration

    def tables(self, plant: PlantModel) -> ModelTables:
        """The trim table and dynamics map of ``plant`` on these grids.

        One object per plant and grid, so that every design on a plant shares its tables
        (the dynamics map takes about 2 s of ``mj_forward`` on MuJoCo): they are functions of
        the plant's model alone, computed at rest whatever state the plant is in.
        """
        p = plant.params
        grids = (self.r_grid_of(p), self.theta_grid_of(p))
        try:
            per_grid = _TABLES.setdefault(plant, {})
        except TypeError:  # a plant of the user's that is no weak key (a dataclass's __eq__)
            return ModelTables(plant, *grids)
        if grids not in per_grid:
            per_grid[grids] = ModelTables(plant, *grids)
        return per_grid[grids]


#: Each plant's model tables by grid (:meth:`TrackingDesign.tables`), kept while it lives.
_TABLES: weakref.WeakKeyDictionary[PlantModel, dict[tuple, ModelTables]] = (
    weakref.WeakKeyDictionary()
)


#: The tracking controllers' settings.
TRACKING = TrackingDesign()


def tvlqr(plant: PlantModel, tables: ModelTables, s: TrackingDesign) -> TimeVaryingLqr:
    """Time-varying LQR along planned moves, on ``plant``'s dynamics map and trims."""
    from controllers.schedule import GainSchedule
    from controllers.trajectory import StepPlanner
    from controllers.tvlqr import TimeVaryingLqr

    p = plant.params
    planner = StepPlanner(
        s.plan_acceleration * s.acceleration_of(p), s.ramp, s.step_threshold * p.beam_length
    )
    schedule = GainSchedule(tables.trims, s.tvlqr_q, s.rho, CONTROL_PERIOD)
    return TimeVaryingLqr(tables.dynamics, schedule, planner)


def scheduled(plant: PlantModel, tables: ModelTables, s: TrackingDesign) -> ScheduledLqr:
    """Gain-scheduled LQR with integral action on ``plant``'s trims."""
    from controllers.schedule import GainSchedule, ScheduledLqr
    from controllers.trajectory import StepPlanner

    p = plant.params
    schedule = GainSchedule(
        tables.trims, s.scheduled_q, s.rho, CONTROL_PERIOD, q_integral=s.q_integral
    )
    planner = StepPlanner(
        s.setpoint_acceleration * s.acceleration_of(p), s.ramp, s.step_threshold * p.beam_length
    )
    return ScheduledLqr(
        schedule, planner, u_max=p.rated_voltage, integral_band=s.integral_band * p.beam_length
    )


def mpc(plant: PlantModel, s: TrackingDesign) -> LinearMpc:
    """Constrained linear MPC on ``plant``'s linearization at mid-beam."""
    from controllers.mpc import LinearMpc

    p = plant.params
    return LinearMpc(
        design(plant, mid_beam(p)).rig_model(p),
        q=s.mpc_q,
        rho=s.rho,
        period=s.mpc_period,
        horizon=s.mpc_horizon,
        u_max=p.rated_voltage,
        theta_max=s.theta_max_of(p),
        disturbance_gain=s.disturbance_gain,
    )


def hauser(plant: PlantModel, s: TrackingDesign) -> HauserLinearization:
    """Approximate input-output linearization on the analytic model with the exact four-bar.

    The law (:mod:`controllers.hauser`) gets the machine as numbers and functions: the
    ball's gain, the four-bar's slope and the gear's equation of ``plant``'s parameters
    (:mod:`bbmujoco.machine.analytic`), with the gear angle kept inside the MPC's bound and
    the plan's ramp and braking distance set by the machine's ball sensor and beam.
    """
    from controllers.hauser import ApproximateModel, HauserDesign, HauserLinearization

    p = plant.params
    rolling = p.ball_mass + p.ball_inertia / p.ball_radius**2
    model = ApproximateModel(
        p.ball_mass * p.g / rolling, functools.partial(_slope, p), functools.partial(_gear, p)
    )
    ramp = HAUSER_RAMP + SensorConfig.for_params(p).ultrasonic_delay
    return HauserLinearization(
        model,
        HauserDesign(ramp=ramp),
        dt=CONTROL_PERIOD,
        u_max=p.rated_voltage,
        theta_max=s.theta_max_of(p),
        step_threshold=s.step_threshold * p.beam_length,
        brake_distance=HAUSER_BRAKE * p.beam_length,
    )


#: ``hauser``'s plan ramp, s, before the ball sensor's delay is added to it (0.36 s on the
#: report's rig with its 110 ms ultrasonic, 0.25 s on the BB01's): a sharper move leaves
#: the delayed sensor's Kalman estimate further off (docs/hauser.md#the-settings).
HAUSER_RAMP = 0.25
#: The distance ``hauser``'s ball may need to stop from the speed it asks for off a plan, a
#: fraction of the beam.
HAUSER_BRAKE = 0.1


def _slope(p: BallBeamParams, theta: float) -> tuple[float, float, float]:
    """sin(alpha) of the exact four-bar and its first two theta-derivatives (1, 1/rad, 1/rad^2)."""
    lk = kin.exact(p, theta, kin.SCALAR)
    s, c = math.sin(lk.alpha), math.cos(lk.alpha)
    return s, lk.dsin_alpha, c * lk.ddalpha - s * lk.dalpha**2


def _gear(p: BallBeamParams, theta: float, theta_dot: float, r: float) -> tuple[float, float]:
    """``(a, b)`` of the analytic gear equation ``theta_dd = a + b V`` (exact four-bar)."""
    x = (theta, theta_dot, r, 0.0)
    a = analytic.rates(p, x, 0.0, "exact", kin.SCALAR)[1]
    return a, analytic.rates(p, x, 1.0, "exact", kin.SCALAR)[1] - a


def nmpc(plant: PlantModel, s: TrackingDesign) -> NonlinearMpc:
    """Nonlinear MPC on the oracle's model of ``plant``'s machine, its cost the score's.

    The model is :func:`bbmujoco.machine.symbolic.dynamics` of the machine (the plant is
    not linearized: the NMPC's model is the machine's own), its prediction compiled to C
    when a C compiler is on the PATH (once per machine in a process). The cost weighs the
    ball error and the voltage as the score does (``TRACKING_WEIGHT_R``,
    ``TRACKING_WEIGHT_U``), about the steady state.
    """
    from bbmujoco.machine.symbolic import dynamics
    from controllers.nmpc import NonlinearMpc

    p = plant.params
    return NonlinearMpc(
        dynamics(p),
        dt=CONTROL_PERIOD,
        q=(0.0, 0.0, TRACKING_WEIGHT_R, 0.0),
        rho=TRACKING_WEIGHT_U,
        period=s.mpc_period,
        horizon=s.mpc_horizon,
        u_max=p.rated_voltage,
        theta_max=s.nmpc_theta_max_of(p),
        r_lin=mid_beam(p),
        disturbance_gain=s.disturbance_gain,
        compile=shutil.which("cc") is not None,
    )


#: The move ``design`` shows a ``tvlqr`` plan and a ``scheduled`` setpoint for, fractions
#: of the beam.
SHOWN_MOVE = (0.2, 0.8)


def describe(name: str, plant: PlantModel) -> dict:
    """What the tracking controller ``name`` designs on ``plant``, as JSON-ready numbers.

    ``tvlqr``: its trims, regulation gains and the plan of :data:`SHOWN_MOVE` (duration,
    peaks, the gains at its start, middle and end). ``scheduled``: its trims and gains
    over the grid. ``mpc``, ``nmpc``: the rate, horizon, constraints and the LQR law the
    cost comes from (the NMPC's at mid-beam, its terminal cost's).
    """
    s, p = TRACKING, plant.params
    tables = s.tables(plant)
    if name == "tvlqr":
        controller = tvlqr(plant, tables, s)
        r_from, r_to = (x * p.beam_length for x in SHOWN_MOVE)
        plan = controller.plan(controller.planner.move(r_from, r_to))
        middle = len(plan.u) // 2
        return {
            "schedule": _schedule_doc(controller.schedule),
            "plan": {
                "r_from": r_from,
                "r_to": r_to,
                "duration": plan.move.duration,
                "time_optimal_bound": p.rest_to_rest_time(r_to - r_from),
                "peak_acceleration": plan.move.peak,
                "max_abs_theta": float(np.abs(plan.x[:, 0]).max()),
                "max_abs_voltage": float(np.abs(plan.u).max()),
                "K_start": plan.K[0].tolist(),
                "K_middle": plan.K[middle].tolist(),
                "K_end": plan.K[-1].tolist(),
            },
        }
    if name == "scheduled":
        return {"schedule": _schedule_doc(scheduled(plant, tables, s).schedule)}
    if name in ("mpc", "nmpc"):
        controller = mpc(plant, s) if name == "mpc" else nmpc(plant, s)
        return {
            "period": controller.period,
            "horizon": controller.horizon,
            "horizon_seconds": controller.period * controller.horizon,
            "u_max": p.rated_voltage,
            "theta_max": s.theta_max_of(p) if name == "mpc" else s.nmpc_theta_max_of(p),
            "K": controller.lqr.K.tolist(),
        }
    if name == "hauser":
        controller = hauser(plant, s)
        r_from, r_to = (x * p.beam_length for x in SHOWN_MOVE)
        low, high = controller.acceleration_limits
        return {
            "poles": [[float(z.real), float(z.imag)] for z in controller.design.poles()],
            "gains": list(controller.gains),
            "theta_max": s.theta_max_of(p),
            "acceleration_limits": [low, high],
            "speed_limit": controller.speed_limit,
            "u_max": p.rated_voltage,
            "plan": {
                "r_from": r_from,
                "r_to": r_to,
                "duration": controller.planner.move(r_from, r_to).duration,
                "time_optimal_bound": p.rest_to_rest_time(r_to - r_from),
            },
        }
    raise UserError(f"describe takes tvlqr, scheduled, mpc, hauser or nmpc, got {name!r}")


def _schedule_doc(schedule: GainSchedule) -> dict:
    table = schedule.table
    return {
        "q": list(schedule.q),
        "rho": schedule.rho,
        "q_integral": schedule.q_integral,
        "r": table.r.tolist(),
        "u0": table.u0.tolist(),
        "K": schedule.K.tolist(),
        "K_integral": schedule.K_integral.tolist(),
    }
