"""The study's experiments (SPEC section 6) as declarative definitions.

Each :class:`Experiment` names what it measures, the seed's value for each quantity and one
function that measures them on a model ("ode" or "mujoco"). The report, the tests and the
command line all read these definitions.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bbmujoco import figures as fig
from bbmujoco import motor_test_rig
from bbmujoco.batch import make_batch
from bbmujoco.covariance import MonteCarlo, monte_carlo, predict
from bbmujoco.design import FINAL_Q, Design, design
from bbmujoco.operating_point import Linearization, linearize, trim
from bbmujoco.params import BallBeamParams
from bbmujoco.plants import LinearPlant, Plant, make_plant
from bbmujoco.run import Run
from bbmujoco.sim import Reference, constant, simulate
from controllers import Controller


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
    #: builds the figures from both models' outcomes (see :mod:`bbmujoco.figures`)
    figures: Callable[[dict[str, Outcome], Path, str], list[Path]]
    #: the MuJoCo run replayed as this experiment's video, if motion matters
    video: str | None = None


def _e1(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    values: dict[str, float] = {}
    runs: dict[str, Run] = {}
    for inertia in ("seed", "physical"):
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
    duration = 18.0 if quick else 22.0  # the 0.68772 V ball leaves at about 17 s
    own = simulate(make_plant(model, p), constant(lin.u0), lin.x0, duration)
    seed_offset = simulate(make_plant(model, p), constant(SEED_OFFSET_V), lin.x0, duration)
    # the seed's linmod took its linearization at the offset voltage itself, so its linear
    # model sits still there by construction (Fig. 11: "wrongly indicates that the system is
    # stable"); about the true trim the linear model drifts away too
    seed_linmod = LinearPlant(p, lin.A, lin.B, lin.x0, SEED_OFFSET_V)
    seed_linear = simulate(seed_linmod, constant(SEED_OFFSET_V), lin.x0, duration)
    trim_linear = simulate(linear, constant(SEED_OFFSET_V), lin.x0, duration)
    above = simulate(make_plant(model, p), constant(FIG9_OFFSET_V), lin.x0, duration)
    on = own.t < own.t_ball_off if math.isfinite(own.t_ball_off) else np.ones(own.t.size, bool)
    values = {
        "r_drift_own_trim": float(np.abs(own.x[on, 2] - lin.r).max()),
        "t_ball_off_own_trim": own.t_ball_off,
        "t_ball_off_seed_offset": seed_offset.t_ball_off,
        "t_linear_trim_leaves": trim_linear.t_ball_off,
        "t_ball_off_0688": above.t_ball_off,
        "r_off_0688": float(np.interp(above.t_ball_off, above.t, above.x[:, 2]))
        if math.isfinite(above.t_ball_off)
        else math.nan,
        "theta_max_0688": float(above.x[:, 0].max()),
    }
    runs = {
        "own_trim": own,
        "seed_offset": seed_offset,
        "linear": seed_linear,
        "linear_about_trim": trim_linear,
        "v0688": above,
    }
    return Outcome(values, runs)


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


def _closed_loop_run(
    plant: Plant,
    controller: Controller,
    r0: float,
    r_ref: float,
    duration: float,
    *,
    saturation: float | None = None,
    noise: float = 0.0,
    seed: int = 0,
) -> Run:
    return simulate(
        plant,
        controller,
        [0.0, 0.0, r0, 0.0],
        duration,
        reference=Reference.constant(r_ref),
        saturation=saturation,
        noise=noise,
        seed=seed,
    )


def _rho_key(rho: float) -> str:
    return f"{rho:g}"


def _lqr_sweep(
    q: tuple[float, ...], rhos: tuple[float, ...], r0: float, r_ref: float, duration: float
) -> Callable[[BallBeamParams, str, bool], Outcome]:
    """An LQR step-response sweep over rho on the nonlinear model, unsaturated as the seed."""

    def measure(p: BallBeamParams, model: str, quick: bool) -> Outcome:
        plant = make_plant(model, p)
        values: dict[str, float] = {}
        runs: dict[str, Run] = {}
        for rho in rhos:
            d = design(plant, 0.5, q, rho)
            run = _closed_loop_run(
                plant, d.state_feedback(), r0, r_ref, duration / (3 if quick else 1)
            )
            key = _rho_key(rho)
            runs[f"rho{key}"] = run
            values[f"max_V_rho{key}"] = float(np.abs(run.u).max())
            values[f"max_theta_rho{key}"] = float(np.abs(run.x[:, 0]).max())
            values[f"r_final_rho{key}"] = float(run.x[-1, 2])
        return Outcome(values, runs)

    return measure


def _sweep_quantities(rhos: tuple[float, ...], seed: dict[str, str]) -> tuple[Quantity, ...]:
    out = []
    for rho in rhos:
        key = _rho_key(rho)
        out += [
            Quantity(f"max_V_rho{key}", f"ρ = {key}: largest |V|, V", seed.get(f"V{key}", "—")),
            Quantity(
                f"max_theta_rho{key}",
                f"ρ = {key}: largest |θ|, rad (π/2: top dead centre)",
                seed.get(f"theta{key}", "—"),
            ),
            Quantity(f"r_final_rho{key}", f"ρ = {key}: final r, m", seed.get(f"r{key}", "—")),
        ]
    return tuple(out)


def _e10(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    plant = make_plant(model, p)
    d = design(plant, 0.5)
    linear = LinearPlant(p, d.lin.A, d.lin.B, d.lin.x0, d.lin.u0)
    duration = 5.0 if quick else 10.0
    values: dict[str, float] = {}
    runs: dict[str, Run] = {}
    for r0, r_ref in ((0.5, 0.6), (0.2, 0.8)):
        tag = f"{r0:g}_{r_ref:g}"
        kw = {"saturation": p.rated_voltage}
        nl = _closed_loop_run(plant, d.state_feedback(), r0, r_ref, duration, **kw)
        lin = _closed_loop_run(linear, d.state_feedback(), r0, r_ref, duration, **kw)
        err = np.abs(nl.x[:, 2] - lin.x[:, 2])
        values[f"max_r_error_{tag}"] = float(err.max())
        values[f"t_max_r_error_{tag}"] = float(nl.t[np.argmax(err)])
        values[f"max_V_{tag}"] = float(np.abs(nl.u).max())
        values[f"max_theta_{tag}"] = float(np.abs(nl.x[:, 0]).max())
        values[f"r_final_{tag}"] = float(nl.x[-1, 2])
        runs[f"step_{tag}"], runs[f"step_{tag}_linear"] = nl, lin
    return Outcome(values, runs)


@functools.lru_cache(maxsize=4)
def _lqg_runs(p: BallBeamParams, model: str, quick: bool) -> tuple[Run, Run]:
    """E13/E14: LQG and state feedback, step 0.5 -> 0.8, 1 % motor noise, the same seed."""
    plant = make_plant(model, p)
    d = design(plant, 0.5)
    duration = 5.0 if quick else 10.0
    kw = {"saturation": p.rated_voltage, "noise": 0.01, "seed": 1}
    lqg = _closed_loop_run(plant, d.lqg(p), 0.5, 0.8, duration, **kw)
    lqr = _closed_loop_run(plant, d.state_feedback(), 0.5, 0.8, duration, **kw)
    return lqg, lqr


def _e13(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    lqg, _ = _lqg_runs(p, model, quick)
    settled = lqg.t >= 2.0
    err = lqg.extra["x_hat"] - lqg.x
    values = {
        "r_estimate_error_max": float(np.abs(err[settled, 2]).max()),
        "r_estimate_error_rms": float(np.sqrt(np.mean(err[settled, 2] ** 2))),
        "theta_estimate_error_rms": float(np.sqrt(np.mean(err[settled, 0] ** 2))),
    }
    return Outcome(values, {"lqg": lqg})


def _e14(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    lqg, lqr = _lqg_runs(p, model, quick)
    last = lqg.t >= lqg.t[-1] - 2.0
    values = {
        "r_final_lqg": float(lqg.x[last, 2].mean()),
        "r_final_lqr": float(lqr.x[last, 2].mean()),
        "max_r_difference": float(np.abs(lqg.x[:, 2] - lqr.x[:, 2]).max()),
        "max_V_lqg": float(np.abs(lqg.u).max()),
    }
    return Outcome(values, {"lqg": lqg, "lqr": lqr})


STATE_NAMES = ("theta", "theta_dot", "r", "r_dot")
SEED_LYAPUNOV = ("6.2e-4", "0.11", "9.1e-6", "3.6e-6")
SEED_SIMULINK = ("5.2e-4", "0.097", "2.9e-6", "2.0e-6")
#: The seed's 10 % noise run: std of r (mm), theta (deg), V (V, "about 1")
SEED_NOISE_10PCT = (16.0, 13.0, 1.0)


def _monte_carlo(
    p: BallBeamParams, model: str, d: Design, noise: float, runs: int, duration: float
) -> MonteCarlo:
    batch = make_batch(model, p, min(64, runs))
    return monte_carlo(
        batch, d, noise, seed=11, runs=runs, duration=duration, saturation=p.rated_voltage
    )


def _e11(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    d = design(make_plant(model, p), 0.5)
    mc = _monte_carlo(p, model, d, 0.01, 32 if quick else 128, 20.0 if quick else 40.0)
    pred = predict(d, p, 0.01)
    values: dict[str, float] = {"runs": mc.runs}
    for i, name in enumerate(STATE_NAMES):
        values[f"lyapunov_{name}"] = pred.continuous[i, i]
        values[f"sampled_{name}"] = pred.sampled[i, i]
        values[f"mc_{name}"] = mc.covariance[i, i]
        values[f"ci_{name}"] = mc.ci[i, i]
        values[f"ratio_{name}"] = mc.covariance[i, i] / pred.sampled[i, i]
    values["theta_dot_sampled_over_continuous"] = pred.sampled[1, 1] / pred.continuous[1, 1]
    return Outcome(values)


def _e11_quantities() -> tuple[Quantity, ...]:
    out = []
    for i, name in enumerate(STATE_NAMES):
        out += [
            Quantity(f"lyapunov_{name}", f"Σ[{name}] continuous Lyapunov", SEED_LYAPUNOV[i]),
            Quantity(f"sampled_{name}", f"Σ[{name}] sampled loop (100 Hz, held noise)", "—"),
            Quantity(f"mc_{name}", f"Σ[{name}] Monte Carlo", f"{SEED_SIMULINK[i]} (Simulink)"),
            Quantity(f"ci_{name}", f"Σ[{name}] Monte Carlo 95 % half-width", "—"),
            Quantity(f"ratio_{name}", f"Σ[{name}] Monte Carlo / sampled", "—"),
        ]
    out.append(
        Quantity("theta_dot_sampled_over_continuous", "θ̇ variance, sampled / continuous", "—")
    )
    out.append(Quantity("runs", "Monte Carlo runs", "1"))
    return tuple(out)


def _e12(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    values: dict[str, float] = {}
    runs: dict[str, Run] = {}
    plant = make_plant(model, p)
    d = design(plant, 0.5)
    for noise in (0.01, 0.1):
        mc = _monte_carlo(p, model, d, noise, 16 if quick else 64, 15.0 if quick else 30.0)
        tag = f"{round(100 * noise)}pct"
        values[f"std_r_mm_{tag}"] = 1e3 * math.sqrt(mc.covariance[2, 2])
        values[f"std_theta_deg_{tag}"] = math.degrees(math.sqrt(mc.covariance[0, 0]))
        values[f"std_u_{tag}"] = mc.std_u
        values[f"saturated_{tag}"] = mc.saturated_fraction
        runs[f"noise_{tag}"] = _closed_loop_run(
            plant,
            d.state_feedback(),
            0.5,
            0.5,
            10.0,
            saturation=p.rated_voltage,
            noise=noise,
            seed=12,
        )
    return Outcome(values, runs)


E7_RHOS = (1.0, 0.1, 0.01, 0.001)
E8_RHOS = (1.0, 0.1, 0.01)
E9_RHOS = (1.0, 0.1, 0.01)

#: The seed's rounded trim voltage (its bbsetup.m ``Uoffset``): E4 runs at it as the seed did.
SEED_OFFSET_V = 0.68772
#: The offset of the seed's Fig. 9, a little above the trim.
FIG9_OFFSET_V = 0.688

EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        id="E1",
        title="Motor validation",
        seed_figure="4",
        description=(
            "The motor alone (linkage removed) on a 4 V step: no-load speed and the time to "
            "63 % of it, with the seed's motor-inertia formula and with the physical one. The "
            "seed's 20 ms is the rotor's own time constant (the datasheet's 21 ms, motor side, "
            "no gearbox); the geared motor's, JM / kb, is far shorter with the seed's JM formula "
            "and longer with the physical G² reflection."
        ),
        quantities=(
            Quantity("no_load_rpm_seed", "no-load speed, rpm", "11800 (datasheet 11500)"),
            Quantity("tau_ms_seed", "time constant, seed JM (JM / kb), ms", "—"),
            Quantity("tau_ms_physical", "time constant, physical JM (JM / kb), ms", "—"),
            Quantity(
                "tau_ms_rotor",
                "rotor alone, J_rotor RM / (k_M0 k_E0), ms",
                "about 20 (datasheet 21)",
            ),
        ),
        measure=_e1,
        figures=fig.motor,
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
        figures=fig.compare_models("open_loop_v0", "open loop from rest, V = 0"),
        video="open_loop_v0",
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
        figures=fig.trim_curve,
    ),
    Experiment(
        id="E4",
        title="Open loop at the trim voltage; linear against nonlinear",
        seed_figure="9, 11",
        description=(
            "At the model's own trim the ball drifts only slowly (the loop is unstable); at the "
            "seed's rounded offset 0.68772 V it drifts to the free end and leaves (Fig. 11), "
            "while the linear model at the same voltage barely moves; at 0.688 V (Fig. 9) it "
            "drifts the other way and leaves, and the unloaded gear passes top dead centre."
        ),
        quantities=(
            Quantity("r_drift_own_trim", "own trim: largest ball drift on the beam, m", "—"),
            Quantity("t_ball_off_own_trim", "own trim: ball leaves at, s", "— (unstable)"),
            Quantity(
                "t_ball_off_seed_offset", "0.68772 V: ball leaves the free end at, s", "about 17"
            ),
            Quantity(
                "t_linear_trim_leaves",
                "0.68772 V: linear model about the true trim, r leaves [0, L] at, s",
                "—",
            ),
            Quantity("t_ball_off_0688", "0.688 V: ball leaves at, s", "leaves (Fig. 9)"),
            Quantity("r_off_0688", "0.688 V: at r, m (0: the pivot end)", "the other way"),
            Quantity(
                "theta_max_0688",
                "0.688 V: largest θ, rad (π/2: top dead centre)",
                "passes top dead centre",
            ),
        ),
        measure=_e4,
        figures=fig.compare_models("seed_offset", "open loop at 0.68772 V", with_linear="linear"),
        video="v0688",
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
        figures=fig.compare_models(
            "trim_step", "trim − 0.02 V step", with_linear="trim_step_linear"
        ),
        video="trim_step",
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
        figures=fig.linearization,
    ),
    Experiment(
        id="E7",
        title="LQR on r only, ρ sweep, step 0.5 → 0.4 m",
        seed_figure="13",
        description=(
            "R1 = diag(0, 0, 1, 0), designed at r = 0.5 m, no voltage limit (as the seed). "
            "Large ρ converges slowly; on the nonlinear model small ρ drives the gear toward "
            "top dead centre."
        ),
        quantities=_sweep_quantities(E7_RHOS, {"r1": "slow"}),
        measure=_lqr_sweep((0.0, 0.0, 1.0, 0.0), E7_RHOS, 0.5, 0.4, 20.0),
        figures=fig.sweep("LQR on r only, step 0.5 → 0.4 m"),
        video="rho0.001",
    ),
    Experiment(
        id="E8",
        title="LQR, R1 = diag(1, 0, 2.2, 0), ρ sweep, step 0.2 → 0.8 m",
        seed_figure="14",
        description="θ in the cost: no over-centre motion; the ball converges slowly, overshoots.",
        quantities=_sweep_quantities(E8_RHOS, {}),
        measure=_lqr_sweep((1.0, 0.0, 2.2, 0.0), E8_RHOS, 0.2, 0.8, 15.0),
        figures=fig.sweep("LQR R1 = diag(1, 0, 2.2, 0), step 0.2 → 0.8 m"),
    ),
    Experiment(
        id="E9",
        title="LQR, R1 = diag(1, 0, 4, 0), ρ sweep: the 4 V limit",
        seed_figure="15",
        description=(
            "The seed's final weights; ρ is limited to 0.1 by the motor's 4 V (unsaturated runs "
            "show the voltage each ρ asks for)."
        ),
        quantities=_sweep_quantities(E9_RHOS, {"V0.1": "≤ 4 (the limit)", "V0.01": "> 4"}),
        measure=_lqr_sweep(FINAL_Q, E9_RHOS, 0.2, 0.8, 15.0),
        figures=fig.sweep("LQR R1 = diag(1, 0, 4, 0), step 0.2 → 0.8 m"),
    ),
    Experiment(
        id="E10",
        title="Final LQR, linear against nonlinear",
        seed_figure="16, 17",
        description=(
            "R1 = diag(1, 0, 4, 0), ρ = 0.1, the 4 V limit, steps 0.5 → 0.6 and 0.2 → 0.8 m, "
            "on the nonlinear model and on its linearization at 0.5 m."
        ),
        quantities=(
            Quantity("max_r_error_0.2_0.8", "0.2 → 0.8: largest |r_nl − r_lin|, m", "about 0.02"),
            Quantity("t_max_r_error_0.2_0.8", "0.2 → 0.8: at, s", "about 2.5"),
            Quantity("max_V_0.2_0.8", "0.2 → 0.8: largest |V|, V", "≤ 4"),
            Quantity("max_theta_0.2_0.8", "0.2 → 0.8: largest |θ|, rad", "< π/2"),
            Quantity("r_final_0.2_0.8", "0.2 → 0.8: final r, m", "offset from the fixed trim"),
            Quantity("max_r_error_0.5_0.6", "0.5 → 0.6: largest |r_nl − r_lin|, m", "small"),
        ),
        measure=_e10,
        figures=fig.linear_vs_nonlinear,
        video="step_0.2_0.8",
    ),
    Experiment(
        id="E11",
        title="Closed-loop covariance: Lyapunov against Monte Carlo, 1 % motor noise",
        seed_figure="—",
        description=(
            "The seed's regulator at mid-beam under 1 % band-limited motor noise. The "
            "continuous Lyapunov solution is the seed's Σ; the sampled one is exact for the loop "
            "that runs (100 Hz hold, noise held 6 ms); the Monte Carlo runs seeded copies in "
            "lock step and gives a 95 % interval on each entry."
        ),
        quantities=_e11_quantities(),
        measure=_e11,
        figures=fig.covariance,
    ),
    Experiment(
        id="E12",
        title="Closed loop with 1 % and 10 % motor noise",
        seed_figure="18, 19",
        description="Standard deviations of r, θ and the voltage (batched Monte Carlo, 4 V limit).",
        quantities=(
            Quantity("std_r_mm_1pct", "1 %: std r, mm", "3 (Lyapunov); 1.7 (Simulink)"),
            Quantity("std_theta_deg_1pct", "1 %: std θ, deg", "1.4"),
            Quantity("std_u_1pct", "1 %: std V, V", "—"),
            Quantity("std_r_mm_10pct", "10 %: std r, mm", f"{SEED_NOISE_10PCT[0]:g}"),
            Quantity("std_theta_deg_10pct", "10 %: std θ, deg", f"{SEED_NOISE_10PCT[1]:g}"),
            Quantity("std_u_10pct", "10 %: std V, V", f"about {SEED_NOISE_10PCT[2]:g}"),
            Quantity("saturated_10pct", "10 %: fraction of time at 4 V", "routinely reaches 4 V"),
        ),
        measure=_e12,
        figures=fig.noise_levels,
        video="noise_10pct",
    ),
    Experiment(
        id="E13",
        title="Kalman observer, step 0.5 → 0.8 m, noisy quantized measurements",
        seed_figure="20",
        description=(
            "The multi-rate Kalman filter (encoder 2π/512 at 100 Hz, ultrasonic every 0.1 s "
            "with its 110 ms lag and 1 % error) inside LQG, 1 % motor noise; errors after 2 s."
        ),
        quantities=(
            Quantity("r_estimate_error_max", "largest |r̂ − r|, m", '"working correctly"'),
            Quantity("r_estimate_error_rms", "RMS r̂ − r, m", "—"),
            Quantity("theta_estimate_error_rms", "RMS θ̂ − θ, rad", "—"),
        ),
        measure=_e13,
        figures=fig.observer,
    ),
    Experiment(
        id="E14",
        title="Output feedback (LQG) against state feedback",
        seed_figure="21",
        description="The same step, noise and seed under LQG and under LQR on the true state.",
        quantities=(
            Quantity("r_final_lqg", "LQG: mean r over the last 2 s, m", "≈ LQR"),
            Quantity("r_final_lqr", "LQR: mean r over the last 2 s, m", "≈ 0.813"),
            Quantity(
                "max_r_difference", "largest |r_LQG − r_LQR|, m", "no large visible difference"
            ),
            Quantity("max_V_lqg", "LQG: largest |V|, V", "—"),
        ),
        measure=_e14,
        figures=fig.lqg_vs_lqr,
        video="lqg",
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
