"""Open-loop experiments and the model at one point (E1-E6).

The motor alone (E1), the fall from a level beam (E2), the trim curve (E3), the drift at
the trim (E4), a step below it (E5) and the linearization at mid-beam (E6).
"""

from __future__ import annotations

import math

import numpy as np

from bbmujoco.analysis.operating_point import Linearization, linearize, trim
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.linear_plant import LinearPlant
from bbmujoco.simulation.loop import constant, simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.run import Run
from bbmujoco.study import motor_test_rig
from bbmujoco.study.definitions import Outcome
from bbmujoco.study.published import FIG9_OFFSET_V, PUBLISHED_OFFSET_V


def motor_step_response(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E1: the motor alone on a 4 V step, with both motor-inertia models."""
    values: dict[str, float] = {}
    runs: dict[str, Run] = {}
    for inertia in ("published", "physical"):
        q = p.replace(motor_inertia_model=inertia)
        step = (
            motor_test_rig.closed_form(q, 4.0)
            if model == "ode"
            else motor_test_rig.simulate_mujoco(q, 4.0)
        )
        values[f"no_load_rpm_{inertia}"] = step.no_load_speed_rpm
        values[f"tau_ms_{inertia}"] = 1e3 * step.time_constant
        zeros = np.zeros_like(step.t)
        run = Run(t=step.t, x=np.column_stack([zeros, step.speed, zeros, zeros]), u=zeros + 4.0)
        run.meta.update(
            note="the motor alone: x[:, 1] is the gear speed, rad/s", gear_ratio=q.gear_ratio
        )
        runs[f"step_{inertia}"] = run
    values["tau_ms_rotor"] = 1e3 * motor_test_rig.rotor_time_constant(p)
    return Outcome(values, runs)


def _time_to_fraction(t: np.ndarray, y: np.ndarray, target: float, fraction: float) -> float:
    """First time y reaches ``fraction`` of the way from y[0] to ``target``."""
    level = y[0] + fraction * (target - y[0])
    reached = np.nonzero((y - level) * np.sign(target - y[0]) >= 0)[0]
    return float(t[reached[0]]) if reached.size else math.nan


def fall_from_level(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E2: open loop at 0 V from a level beam, ball at rest at 0.5 m: the gear falls."""
    run = simulate(make_plant(model, p), constant(0.0), [0.0, 0.0, 0.5, 0.0], 3.0 if quick else 5.0)
    t90 = _time_to_fraction(run.t, run.x[:, 0], -math.pi / 2, 0.9)
    values = {"t90": t90, "t_ball_off": run.t_ball_off, "theta_final": float(run.x[-1, 0])}
    if "max_loop_gap" in run.meta:
        values["max_loop_gap"] = run.meta["max_loop_gap"]
    return Outcome(values, {"open_loop_v0": run})


def linear_about(
    p: BallBeamParams, model: str, r: float = 0.5
) -> tuple[Linearization, LinearPlant]:
    """The linearization of ``model`` at ``r`` (m) and the linear plant about it."""
    lin = linearize(make_plant(model, p), r)
    return lin, LinearPlant(p, lin.A, lin.B, lin.x0, lin.u0)


def _first_departure(t: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float) -> float:
    """First time |a - b| exceeds ``tol``; NaN if never."""
    over = np.nonzero(np.abs(a - b) > tol)[0]
    return float(t[over[0]]) if over.size else math.nan


def trim_curve(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E3: the trim voltage over the beam, and its slope."""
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


def drift_at_the_trim(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E4: open loop at the model's trim, at the report's rounded offset and above it.

    The report's linear model (linearized at the offset voltage itself) beside the one
    about the true trim.
    """
    lin, linear = linear_about(p, model)
    duration = 18.0 if quick else 22.0  # the 0.68772 V ball leaves at about 17 s
    own = simulate(make_plant(model, p), constant(lin.u0), lin.x0, duration)
    published_offset = simulate(
        make_plant(model, p), constant(PUBLISHED_OFFSET_V), lin.x0, duration
    )
    # the report's linmod took its linearization at the offset voltage itself, so its linear
    # model sits still there by construction (Fig. 11: "wrongly indicates that the system is
    # stable"); about the true trim the linear model drifts away too
    published_linmod = LinearPlant(p, lin.A, lin.B, lin.x0, PUBLISHED_OFFSET_V)
    published_linear = simulate(published_linmod, constant(PUBLISHED_OFFSET_V), lin.x0, duration)
    trim_linear = simulate(linear, constant(PUBLISHED_OFFSET_V), lin.x0, duration)
    above = simulate(make_plant(model, p), constant(FIG9_OFFSET_V), lin.x0, duration)
    on = own.t < own.t_ball_off if math.isfinite(own.t_ball_off) else np.ones(own.t.size, bool)
    values = {
        "r_drift_own_trim": float(np.abs(own.x[on, 2] - lin.r).max()),
        "t_ball_off_own_trim": own.t_ball_off,
        "t_ball_off_published_offset": published_offset.t_ball_off,
        "t_linear_trim_leaves": trim_linear.t_ball_off,
        "t_ball_off_0688": above.t_ball_off,
        "r_off_0688": float(np.interp(above.t_ball_off, above.t, above.x[:, 2]))
        if math.isfinite(above.t_ball_off)
        else math.nan,
        "theta_max_0688": float(above.x[:, 0].max()),
    }
    runs = {
        "own_trim": own,
        "published_offset": published_offset,
        "linear": published_linear,
        "linear_about_trim": trim_linear,
        "v0688": above,
    }
    return Outcome(values, runs)


def step_below_the_trim(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E5: 0.02 V below the trim, nonlinear against linear: when they part."""
    lin, linear = linear_about(p, model)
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


def linearization_at_mid_beam(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E6: the entries of A, B and the eigenvalues of A at r = 0.5 m."""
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
