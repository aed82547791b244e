"""The study's experiments (SPEC section 6) as declarative definitions.

Each :class:`Experiment` names what it measures, the seed's value for each quantity and one
function that measures them on a model ("ode" or "mujoco"). The report, the tests and the
command line all read these definitions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bbmujoco import motor_test_rig
from bbmujoco.operating_point import Linearization, linearize, trim
from bbmujoco.params import BallBeamParams
from bbmujoco.plants import LinearPlant, make_plant
from bbmujoco.run import Run
from bbmujoco.sim import constant, simulate


@dataclass
class Outcome:
    """What one experiment measured on one model: named numbers and the runs behind them."""

    values: dict[str, float]
    runs: dict[str, Run] = field(default_factory=dict)


@dataclass(frozen=True)
class Quantity:
    """A measured quantity: its key, a label with unit, and the seed's value (text)."""

    key: str
    label: str
    seed: str


@dataclass(frozen=True)
class Experiment:
    """One experiment of the study."""

    id: str
    title: str
    seed_figure: str
    description: str
    quantities: tuple[Quantity, ...]
    measure: Callable[[BallBeamParams, str, bool], Outcome]


def _e1(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    values: dict[str, float] = {}
    for inertia in ("seed", "physical"):
        q = p.replace(motor_inertia_model=inertia)
        step = (
            motor_test_rig.closed_form(q, 4.0)
            if model == "ode"
            else motor_test_rig.simulate_mujoco(q, 4.0)
        )
        values[f"no_load_rpm_{inertia}"] = step.no_load_speed_rpm
        values[f"tau_ms_{inertia}"] = 1e3 * step.time_constant
    return Outcome(values)


def _time_to_fraction(t: np.ndarray, y: np.ndarray, target: float, fraction: float) -> float:
    """First time y reaches ``fraction`` of the way from y[0] to ``target``."""
    level = y[0] + fraction * (target - y[0])
    reached = np.nonzero((y - level) * np.sign(target - y[0]) >= 0)[0]
    return float(t[reached[0]]) if reached.size else math.nan


def _e2(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    run = simulate(make_plant(model, p), constant(0.0), [0.0, 0.0, 0.5, 0.0], 3.0 if quick else 5.0)
    t90 = _time_to_fraction(run.t, run.x[:, 0], -math.pi / 2, 0.9)
    values = {"t90": t90, "t_ball_off": run.t_ball_off, "theta_final": float(run.x[-1, 0])}
    if "max_loop_gap" in run.meta:
        values["max_loop_gap"] = run.meta["max_loop_gap"]
    return Outcome(values, {"open_loop_v0": run})


def _linear_about(
    p: BallBeamParams, model: str, r: float = 0.5
) -> tuple[Linearization, LinearPlant]:
    lin = linearize(make_plant(model, p), r)
    return lin, LinearPlant(p, lin.A, lin.B, lin.x0, lin.u0)


def _first_departure(t: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float) -> float:
    """First time |a - b| exceeds ``tol``; NaN if never."""
    over = np.nonzero(np.abs(a - b) > tol)[0]
    return float(t[over[0]]) if over.size else math.nan


def _e3(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    plant = make_plant(model, p)
    rs = np.linspace(0.1, 0.9, 5 if quick else 9)
    u0 = np.array([trim(plant, r).u0 for r in rs])
    values = {f"u0_r{r:.1f}": u for r, u in zip(rs, u0, strict=True) if r in (0.1, 0.5, 0.9)}
    values["slope"] = float(np.polyfit(rs, u0, 1)[0])
    curve = Run(
        t=rs, x=np.column_stack([np.zeros_like(rs), np.zeros_like(rs), rs, np.zeros_like(rs)]), u=u0
    )
    curve.meta["note"] = "t holds r (m): the trim curve u0(r)"
    return Outcome(values, {"trim_curve": curve})


def _e4(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    lin, linear = _linear_about(p, model)
    duration = 6.0 if quick else 20.0
    nonlinear = simulate(make_plant(model, p), constant(lin.u0), lin.x0, duration)
    lin_run = simulate(linear, constant(lin.u0), lin.x0, duration)
    seed_offset = simulate(
        make_plant(model, p), constant(SEED_OFFSET_V), lin.x0, 22.0 if not quick else 6.0
    )
    values = {
        "r_drift_own_trim": float(np.abs(nonlinear.x[:, 2] - 0.5).max()),
        "r_linear_max": float(np.abs(lin_run.x[:, 2] - 0.5).max()),
        "t_ball_off_seed_offset": seed_offset.t_ball_off,
    }
    return Outcome(values, {"own_trim": nonlinear, "linear": lin_run, "seed_offset": seed_offset})


def _e5(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    lin, linear = _linear_about(p, model)
    duration = 2.5 if quick else 6.0
    run = simulate(make_plant(model, p), constant(lin.u0 - 0.02), lin.x0, duration)
    lin_run = simulate(linear, constant(lin.u0 - 0.02), lin.x0, duration)
    values = {
        "u0": lin.u0,
        "theta_at_1s": float(np.interp(1.0, run.t, run.x[:, 0])),
        "theta_error_at_1s": float(abs(np.interp(1.0, run.t, run.x[:, 0] - lin_run.x[:, 0]))),
        "t_linear_departs": _first_departure(run.t, run.x[:, 2], lin_run.x[:, 2], 1e-3),
        "r_at_2_5s": float(np.interp(2.5, run.t, run.x[:, 2])),
        "t_ball_off": run.t_ball_off,
    }
    return Outcome(values, {"trim_step": run, "trim_step_linear": lin_run})


def _e6(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    lin = linearize(make_plant(model, p), 0.5)
    ev = lin.eigenvalues
    complex_pair = ev[np.argmax(np.abs(ev.imag))]
    values = {
        "A11": lin.A[1, 1],
        "A12": lin.A[1, 2],
        "A30": lin.A[3, 0],
        "A33": lin.A[3, 3],
        "B1": lin.B[1, 0],
        "eig_unstable": float(ev.real.max()),
        "eig_complex_re": float(complex_pair.real),
        "eig_complex_im": float(abs(complex_pair.imag)),
        "eig_fast": float(ev.real.min()),
    }
    return Outcome(values)


#: The seed's rounded trim voltage (its bbsetup.m ``Uoffset``): E4 runs at it as the seed did.
SEED_OFFSET_V = 0.68772

EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        id="E1",
        title="Motor validation",
        seed_figure="4",
        description=(
            "The motor alone (linkage removed) on a 4 V step: no-load speed and the time to "
            "63 % of it, with the seed's motor-inertia formula and with the physical one."
        ),
        quantities=(
            Quantity("no_load_rpm_seed", "no-load speed, rpm", "11800 (datasheet 11500)"),
            Quantity("tau_ms_seed", "time constant (seed JM), ms", "about 20 (datasheet 21)"),
            Quantity("tau_ms_physical", "time constant (physical JM), ms", "—"),
        ),
        measure=_e1,
    ),
    Experiment(
        id="E2",
        title="Open loop from rest, V = 0",
        seed_figure="7, 8",
        description=(
            "Level beam, ball at rest at r = 0.5 m, no voltage: the gear falls toward -pi/2 "
            "and the ball rolls off the free end."
        ),
        quantities=(
            Quantity("t90", "time to 90 % of the fall to -pi/2, s", "about 2/3"),
            Quantity("theta_final", "final gear angle, rad", "-1.57"),
            Quantity("t_ball_off", "ball leaves the beam at, s", "rolls off the free end"),
            Quantity("max_loop_gap", "largest loop-closure error, m", "—"),
        ),
        measure=_e2,
    ),
    Experiment(
        id="E3",
        title="Trim voltage against ball position",
        seed_figure="—",
        description=(
            "The voltage that holds the beam level with the ball at rest, over r (the seed's "
            "bbtrim). On MuJoCo it is solved on mj_forward's accelerations."
        ),
        quantities=(
            Quantity("u0_r0.1", "u0 at r = 0.1 m, V", "—"),
            Quantity("u0_r0.5", "u0 at r = 0.5 m, V", "0.68772 (0.69 in the text)"),
            Quantity("u0_r0.9", "u0 at r = 0.9 m, V", "—"),
            Quantity("slope", "d u0 / d r, V/m", "rises with r"),
        ),
        measure=_e3,
    ),
    Experiment(
        id="E4",
        title="Open loop at the trim voltage; linear against nonlinear",
        seed_figure="9, 11",
        description=(
            "At the model's own trim the ball drifts only slowly; the linear model stays at "
            "rest. At the seed's rounded offset 0.68772 V the ball drifts to the free end and "
            "leaves (Fig. 11)."
        ),
        quantities=(
            Quantity("r_drift_own_trim", "largest ball drift at the own trim, m", "—"),
            Quantity("r_linear_max", "largest ball drift, linear model, m", "0 (stays)"),
            Quantity("t_ball_off_seed_offset", "ball leaves at 0.68772 V at, s", "about 17"),
        ),
        measure=_e4,
    ),
    Experiment(
        id="E5",
        title="Open loop, trim - 0.02 V step",
        seed_figure="12",
        description=(
            "From the trimmed level beam at r = 0.5 m the voltage drops 0.02 V below the trim: "
            "the gear angle falls and the ball rolls toward the free end."
        ),
        quantities=(
            Quantity("u0", "trim voltage at r = 0.5 m, V", "0.68772"),
            Quantity("theta_at_1s", "gear angle at 1 s, rad", "falls (Fig. 12)"),
            Quantity("theta_error_at_1s", "linear vs nonlinear theta at 1 s, rad", "≈ 0"),
            Quantity("t_linear_departs", "linear r departs by 1 mm at, s", "about 1"),
            Quantity("r_at_2_5s", "ball position at 2.5 s, m", "rolls toward the free end"),
            Quantity("t_ball_off", "ball leaves the beam at, s", "rolls off the far end"),
        ),
        measure=_e5,
    ),
    Experiment(
        id="E6",
        title="Linearization at r = 0.5 m",
        seed_figure="—",
        description="A, B and the eigenvalues of A about the trimmed mid-beam point.",
        quantities=(
            Quantity("A11", "A[θ̇, θ̇], 1/s", "-9.0169"),
            Quantity("A12", "A[θ̇, r], 1/(m s^2)", "-14.818"),
            Quantity("A30", "A[ṙ, θ], m/s^2", "-0.20967"),
            Quantity("A33", "A[ṙ, ṙ] (no rolling damping), 1/s", "0"),
            Quantity("B1", "B[θ̇], 1/(V s^2)", "52.913"),
            Quantity("eig_unstable", "unstable eigenvalue, 1/s", "0.68"),
            Quantity("eig_complex_re", "complex pair, real part, 1/s", "-0.34"),
            Quantity("eig_complex_im", "complex pair, imaginary part, 1/s", "0.63"),
            Quantity("eig_fast", "fast eigenvalue, 1/s", "-9.0"),
        ),
        measure=_e6,
    ),
)


def by_id(experiment_id: str) -> Experiment:
    """Look an experiment up by its id (``"E2"``)."""
    for exp in EXPERIMENTS:
        if exp.id == experiment_id:
            return exp
    raise KeyError(
        f"no experiment {experiment_id!r}; known: {', '.join(e.id for e in EXPERIMENTS)}"
    )
