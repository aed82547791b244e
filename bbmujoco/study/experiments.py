"""The study's experiments E1-E20 as declarative definitions.

Each :class:`~bbmujoco.study.definitions.Experiment` names what it measures, the report's
published value for each quantity, the function that measures them on a model ("ode" or
"mujoco") and the builder of its figures. The report, the tests and the command line all
read these definitions; the measuring functions live in :mod:`bbmujoco.study.open_loop`,
:mod:`bbmujoco.study.closed_loop`, :mod:`bbmujoco.study.noise`, :mod:`bbmujoco.study.tracking`,
:mod:`bbmujoco.study.robustness`, :mod:`bbmujoco.study.slip`,
:mod:`bbmujoco.study.bb01_lab`, :mod:`bbmujoco.study.identification` and
:mod:`bbmujoco.study.control_families`. E18 is written for the BB01
(:attr:`~bbmujoco.study.definitions.Experiment.rig`), the others for the report's rig
(its published numbers); E19 and E20 run on MuJoCo only.
"""

from __future__ import annotations

from bbmujoco.analysis.design import FINAL_Q
from bbmujoco.study import bb01_lab, control_families, identification, robustness, slip
from bbmujoco.study import figures as fig
from bbmujoco.study.closed_loop import (
    kalman_estimate_errors,
    lqg_against_lqr,
    lqr_rho_sweep,
    rho_sweep_quantities,
    tracking_linear_vs_nonlinear,
)
from bbmujoco.study.definitions import Experiment, Quantity
from bbmujoco.study.noise import (
    covariance_against_lyapunov,
    covariance_quantities,
    noise_level_spread,
)
from bbmujoco.study.open_loop import (
    drift_at_the_trim,
    fall_from_level,
    linearization_at_mid_beam,
    motor_step_response,
    step_below_the_trim,
    trim_curve,
)
from bbmujoco.study.published import PUBLISHED_NOISE_10PCT
from bbmujoco.study.tracking import E15_CONTROLLERS, comparison, tracking_controllers

E7_RHOS = (1.0, 0.1, 0.01, 0.001)
E8_RHOS = (1.0, 0.1, 0.01)
E9_RHOS = (1.0, 0.1, 0.01)


#: E6's quantities: the entries of A and B and the eigenvalues of A that the report prints.
LINEARIZATION_QUANTITIES = (
    Quantity("A11", "A[θ̇, θ̇], 1/s", "-9.0169"),
    Quantity("A12", "A[θ̇, r], 1/(m s^2)", "-14.818"),
    Quantity("A30", "A[ṙ, θ], m/s^2", "-0.20967"),
    Quantity("A33", "A[ṙ, ṙ] (no rolling damping), 1/s", "0"),
    Quantity("B1", "B[θ̇], 1/(V s^2)", "52.913"),
    Quantity("eig_unstable", "unstable eigenvalue, 1/s", "0.68"),
    Quantity("eig_complex_re", "complex pair, real part, 1/s", "-0.34"),
    Quantity("eig_complex_im", "complex pair, imaginary part, 1/s", "0.63"),
    Quantity("eig_fast", "fast eigenvalue, 1/s", "-9.0"),
)

EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        id="E1",
        title="Motor validation",
        published_figure="4",
        description=(
            "The motor alone (linkage removed) on a 4 V step: no-load speed and the time to "
            "63 % of it, with the report's motor-inertia formula and with the physical one. The "
            "report's 20 ms is the rotor's own time constant (the datasheet's 21 ms, motor side, "
            "no gearbox); the geared motor's, JM / kb, is far shorter with the report's JM formula "
            "and longer with the physical G² reflection."
        ),
        quantities=(
            Quantity("no_load_rpm_published", "no-load speed, rpm", "11800 (datasheet 11500)"),
            Quantity("tau_ms_published", "time constant, the report's JM (JM / kb), ms", "—"),
            Quantity("tau_ms_physical", "time constant, physical JM (JM / kb), ms", "—"),
            Quantity(
                "tau_ms_rotor",
                "rotor alone, J_rotor RM / (k_M0 k_E0), ms",
                "about 20 (datasheet 21)",
            ),
        ),
        measure=motor_step_response,
        figures=fig.motor,
    ),
    Experiment(
        id="E2",
        title="Open loop from rest, V = 0",
        published_figure="7, 8",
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
        measure=fall_from_level,
        figures=fig.compare_models("open_loop_v0", "open loop from rest, V = 0"),
        video="open_loop_v0",
    ),
    Experiment(
        id="E3",
        title="Trim voltage against ball position",
        published_figure="—",
        description=(
            "The voltage that holds the beam level with the ball at rest, over r (the report's "
            "bbtrim). On MuJoCo it is solved on mj_forward's accelerations."
        ),
        quantities=(
            Quantity("u0_r0.1", "u0 at r = 0.1 m, V", "—"),
            Quantity("u0_r0.5", "u0 at r = 0.5 m, V", "0.68772 (0.69 in the text)"),
            Quantity("u0_r0.9", "u0 at r = 0.9 m, V", "—"),
            Quantity("slope", "d u0 / d r, V/m", "rises with r"),
        ),
        measure=trim_curve,
        figures=fig.trim_curve,
    ),
    Experiment(
        id="E4",
        title="Open loop at the trim voltage; linear against nonlinear",
        published_figure="9, 11",
        description=(
            "At the model's own trim the ball drifts only slowly (the loop is unstable); at the "
            "report's rounded offset 0.68772 V it drifts to the free end and leaves (Fig. 11), "
            "while the linear model at the same voltage barely moves; at 0.688 V (Fig. 9) it "
            "drifts the other way and leaves, and the unloaded gear passes top dead centre."
        ),
        quantities=(
            Quantity("r_drift_own_trim", "own trim: largest ball drift on the beam, m", "—"),
            Quantity("t_ball_off_own_trim", "own trim: ball leaves at, s", "— (unstable)"),
            Quantity(
                "t_ball_off_published_offset",
                "0.68772 V: ball leaves the free end at, s",
                "about 17",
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
        measure=drift_at_the_trim,
        figures=fig.compare_models(
            "published_offset", "open loop at 0.68772 V", with_linear="linear"
        ),
        video="v0688",
    ),
    Experiment(
        id="E5",
        title="Open loop, trim - 0.02 V step",
        published_figure="12",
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
        measure=step_below_the_trim,
        figures=fig.compare_models(
            "trim_step", "trim − 0.02 V step", with_linear="trim_step_linear"
        ),
        video="trim_step",
    ),
    Experiment(
        id="E6",
        title="Linearization at r = 0.5 m",
        published_figure="—",
        description="A, B and the eigenvalues of A about the trimmed mid-beam point.",
        quantities=LINEARIZATION_QUANTITIES,
        measure=linearization_at_mid_beam,
        figures=fig.linearization(LINEARIZATION_QUANTITIES),
    ),
    Experiment(
        id="E7",
        title="LQR on r only, ρ sweep, step 0.5 → 0.4 m",
        published_figure="13",
        description=(
            "R1 = diag(0, 0, 1, 0), designed at r = 0.5 m, no voltage limit (as the report). "
            "Large ρ converges slowly; on the nonlinear model small ρ drives the gear toward "
            "top dead centre."
        ),
        quantities=rho_sweep_quantities(E7_RHOS, {"r1": "slow"}),
        measure=lqr_rho_sweep((0.0, 0.0, 1.0, 0.0), E7_RHOS, 0.5, 0.4, 20.0),
        figures=fig.sweep("LQR on r only, step 0.5 → 0.4 m"),
        video="rho0.001",
    ),
    Experiment(
        id="E8",
        title="LQR, R1 = diag(1, 0, 2.2, 0), ρ sweep, step 0.2 → 0.8 m",
        published_figure="14",
        description="θ in the cost: no over-centre motion; the ball converges slowly, overshoots.",
        quantities=rho_sweep_quantities(E8_RHOS, {}),
        measure=lqr_rho_sweep((1.0, 0.0, 2.2, 0.0), E8_RHOS, 0.2, 0.8, 15.0),
        figures=fig.sweep("LQR R1 = diag(1, 0, 2.2, 0), step 0.2 → 0.8 m"),
    ),
    Experiment(
        id="E9",
        title="LQR, R1 = diag(1, 0, 4, 0), ρ sweep: the 4 V limit",
        published_figure="15",
        description=(
            "The report's final weights; ρ is limited to 0.1 by the motor's 4 V (unsaturated runs "
            "show the voltage each ρ asks for)."
        ),
        quantities=rho_sweep_quantities(E9_RHOS, {"V0.1": "≤ 4 (the limit)", "V0.01": "> 4"}),
        measure=lqr_rho_sweep(FINAL_Q, E9_RHOS, 0.2, 0.8, 15.0),
        figures=fig.sweep("LQR R1 = diag(1, 0, 4, 0), step 0.2 → 0.8 m"),
    ),
    Experiment(
        id="E10",
        title="Final LQR, linear against nonlinear",
        published_figure="16, 17",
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
        measure=tracking_linear_vs_nonlinear,
        figures=fig.linear_vs_nonlinear,
        video="step_0.2_0.8",
    ),
    Experiment(
        id="E11",
        title="Closed-loop covariance: Lyapunov against Monte Carlo, 1 % motor noise",
        published_figure="—",
        description=(
            "The report's regulator at mid-beam under 1 % band-limited motor noise. The "
            "continuous Lyapunov solution is the report's Σ; the sampled one is exact for the loop "
            "that runs (100 Hz hold, noise held 6 ms); the Monte Carlo runs seeded copies in "
            "lock step and gives a 95 % interval on each entry."
        ),
        quantities=covariance_quantities(),
        measure=covariance_against_lyapunov,
        figures=fig.covariance,
    ),
    Experiment(
        id="E12",
        title="Closed loop with 1 % and 10 % motor noise",
        published_figure="18, 19",
        description="Standard deviations of r, θ and the voltage (batched Monte Carlo, 4 V limit).",
        quantities=(
            Quantity("std_r_mm_1pct", "1 %: std r, mm", "3 (Lyapunov); 1.7 (Simulink)"),
            Quantity("std_theta_deg_1pct", "1 %: std θ, deg", "1.4"),
            Quantity("std_u_1pct", "1 %: std V, V", "—"),
            Quantity("std_r_mm_10pct", "10 %: std r, mm", f"{PUBLISHED_NOISE_10PCT[0]:g}"),
            Quantity("std_theta_deg_10pct", "10 %: std θ, deg", f"{PUBLISHED_NOISE_10PCT[1]:g}"),
            Quantity("std_u_10pct", "10 %: std V, V", f"about {PUBLISHED_NOISE_10PCT[2]:g}"),
            Quantity("saturated_10pct", "10 %: fraction of time at 4 V", "routinely reaches 4 V"),
        ),
        measure=noise_level_spread,
        figures=fig.noise_levels,
        video="noise_10pct",
    ),
    Experiment(
        id="E13",
        title="Kalman observer, step 0.5 → 0.8 m, noisy quantized measurements",
        published_figure="20",
        description=(
            "The multi-rate Kalman filter (encoder 2π/512 at 100 Hz, ultrasonic every 0.1 s "
            "with its 110 ms lag and 1 % error) inside LQG, 1 % motor noise; errors after 2 s."
        ),
        quantities=(
            Quantity("r_estimate_error_max", "largest |r̂ − r|, m", '"working correctly"'),
            Quantity("r_estimate_error_rms", "RMS r̂ − r, m", "—"),
            Quantity("theta_estimate_error_rms", "RMS θ̂ − θ, rad", "—"),
        ),
        measure=kalman_estimate_errors,
        figures=fig.observer,
    ),
    Experiment(
        id="E14",
        title="Output feedback (LQG) against state feedback",
        published_figure="21",
        description="The same step, noise and seed under LQG and under LQR on the true state.",
        quantities=(
            Quantity("r_final_lqg", "LQG: mean r over the last 2 s, m", "≈ LQR"),
            Quantity("r_final_lqr", "LQR: mean r over the last 2 s, m", "≈ 0.813"),
            Quantity(
                "max_r_difference", "largest |r_LQG − r_LQR|, m", "no large visible difference"
            ),
            Quantity("max_V_lqg", "LQG: largest |V|, V", "—"),
        ),
        measure=lqg_against_lqr,
        figures=fig.lqg_vs_lqr,
        video="lqg",
    ),
    Experiment(
        id="E15",
        title="Tracking near the limit: the report's LQR against tvlqr, scheduled and mpc",
        published_figure="none: beyond the report",
        description=(
            "The benchmark's 0.2 → 0.8 m step and 0.3 ↔ 0.7 m square wave under the 4 V limit, "
            "each controller designed on the model it runs on: on the true state without "
            "noise, and on the rig's Kalman estimate with 1 % motor noise. Settling is into "
            "±2 % of the step (±1.2 cm) and staying; the time-optimal move takes "
            "2 √(Δr / a_max). J is the course's tracking score on the square wave."
        ),
        quantities=(
            Quantity("bound", "time-optimal 0.6 m move, s", "—"),
            Quantity("settle_own_lqr_state", "LQR: settling to its own final value, s", "—"),
            *(
                Quantity(f"{metric}_{name}_{feedback}", f"{name}, {feedback}: {label}", shown)
                for name in E15_CONTROLLERS
                for feedback in ("state", "output")
                for metric, label, shown in (
                    ("settle", "settling, s", "never" if name == "lqr" else "—"),
                    ("overshoot", "overshoot, %", "peaks near 0.84 m" if name == "lqr" else "—"),
                    ("ss_mm", "|steady-state error|, mm", "about 20" if name == "lqr" else "—"),
                    ("theta_max", "largest |θ|, rad", "—"),
                    ("J", "square-wave score J", "—"),
                )
            ),
        ),
        measure=tracking_controllers,
        figures=fig.tracking,
        compare=comparison,
    ),
    Experiment(
        id="E16",
        title="Is output feedback more robust? Margins predicted and measured, parameter study",
        published_figure="none: the report's conclusion",
        description=(
            "The loop broken at the motor voltage, for the report's LQR (true state), its LQG "
            "(the rig's multi-rate Kalman filter) and tvlqr at rest. Predicted on the sampled "
            "100 Hz loop with the ultrasonic's lag: python-control's stability_margins and "
            "disk_margins on L(z) (for LQG, on its time-invariant equivalent: an ultrasonic "
            "reading every period at ten times the variance), and the exact margins of the "
            "periodic loop by bisection on its monodromy matrix. Measured on MuJoCo by "
            "bisection: an input gain k (about the resting voltage, as in the linear loop, "
            "and on the whole voltage) and an input delay at which the loop stops holding "
            "the ball within 30 s of a 0.5 → 0.55 m step, with no voltage limit. Then every "
            "built-in controller, designed on the nominal machine, runs the 0.2 → 0.8 m "
            "step (4 V limit) on machines drawn from the uncertain parameters: ball mass "
            "±50 % (half of them hollow), torque constant and resistance ±20 %, gearbox "
            "efficiency 0.4-0.8, beam inertia ±30 % about its centre of mass. Measured and drawn "
            "on MuJoCo only."
        ),
        quantities=robustness.quantities(),
        measure=robustness.margins_and_parameters,
        figures=fig.robustness,
        notes=robustness.verdict,
    ),
    Experiment(
        id="E17",
        title="How close the ball comes to slipping",
        published_figure="none: the report assumes rolling without slipping",
        description=(
            "The friction the ball uses, |f_t| / f_n at the ball-beam contact from MuJoCo's "
            "contact force, is recorded in every run (its largest value is `mu_required`, "
            "the smallest friction coefficient for which the ball never slips). Checked "
            "against rolling theory on a beam held still at a tilt α: (2/7) tan α for the "
            "solid ball, (2/5) tan α for a hollow one (the analytic column is the theory). "
            "Then the report's final-LQR 0.2 → 0.8 m step and E12's 10 % noise run, and "
            "every experiment's runs, against steel on aluminium's static coefficient, "
            "0.61 (clean and dry; Marks' Standard Handbook for Mechanical Engineers)."
        ),
        quantities=slip.quantities(),
        measure=slip.slip_margin,
        figures=fig.slip,
        notes=slip.per_experiment,
    ),
    Experiment(
        id="E18",
        title="The BB01 lab: Quanser's cascade and our controllers on the MuJoCo BB01",
        published_figure="none: Quanser's SRV02 experiment #4",
        description=(
            "Quanser's ball-and-beam laboratory (setup_srv02_exp04_bb01.m) on the BB01 preset: "
            "the servo's PV position loop designed to a 0.15 s peak time and 5 % overshoot "
            "(d_pv_design, from the first-order K and τ of d_model_param), and the ball's PD "
            "loop to settle within 4 % in 3.5 s with 10 % overshoot (d_bb01_specs and the "
            "ideal d_bb01_pd, from K_bb), run on the measurements with the courseware's "
            "velocity filters (50 Hz on the servo, 1 Hz on the ball) at the 100 Hz control "
            "period, plus the trim that holds our beam's weight. The servo is stepped alone "
            "(the linkage removed, as in the bump test) by 0.5 rad; the ball from mid-beam "
            "by 0.2 L. Beside it, our LQR, tvlqr, scheduled and mpc, designed for the BB01 by "
            "the same code as for the report's rig, and the tracking benchmark on the BB01 "
            "(its suite at the BB01's beam and the course's failure rule: |θ| ≥ 60° or the "
            "ball within its radius of an end). The published column holds the specs. In a "
            "study of another rig it runs on the BB01 preset."
        ),
        quantities=bb01_lab.quantities(),
        measure=bb01_lab.bb01_lab,
        figures=fig.bb01_lab,
        notes=bb01_lab.verdict,
        rig=bb01_lab.RIG,
    ),
    Experiment(
        id="E19",
        title="Identification round trip: fit a machine that is not the nominal one, use the fit",
        published_figure="none: the issue's must-show",
        description=(
            "The report's rig with the torque constant ×1.2, the speed constant ×0.85, the "
            "ball mass ×1.25 and the beam inertia ×0.8 logs `excite` (the ultrasonic sensor, "
            "1 % motor noise): 60 s to fit (seed 1) and 30 s held out (seed 2). `identify`'s "
            "fit of the four (prediction error through the Kalman filter, from the nominal "
            "parameters; docs/identification.md) gives each value's error and 95 % interval; "
            "the fitted model predicts the held-out log's ball 0.5 s ahead (`validate`, beside "
            "the nominal model and a constant-velocity guess); an LQG designed on the fit and "
            "one designed on the truth run the benchmark's suite on the true machine. A quick "
            "study logs 20 s and 10 s and runs two of the suite's cases. MuJoCo only."
        ),
        quantities=identification.quantities(),
        measure=identification.identification_round_trip,
        figures=identification.figure,
    ),
    Experiment(
        id="E20",
        title="Linear, nonlinear and learned control against the oracle",
        published_figure="none: beyond the report",
        description=(
            "Every built-in controller on the true state, by family: linear or linearized "
            "(the report's LQR, tvlqr, scheduled, mpc), nonlinear (hauser, Hauser's "
            "approximate input-output linearization; nmpc, nonlinear MPC by real-time "
            "iterations) and learned (ars, a linear policy on the sensors trained by "
            "Augmented Random Search on drawn machines), on the benchmark's 0.2 → 0.8 m step, "
            "its square wave and the hidden trajectory of seed 20, 90 s, under the 4 V limit, "
            "scored as `bbmujoco score` scores them (a quick study: the step and 10 s of the "
            "hidden trajectory, and no oracle). "
            "The oracle (IPOPT on the machine's Lagrangian, knowing the whole reference) "
            "bounds each case: J / J_oracle says how far each controller is from the best "
            "any could do. The learning curve is the shipped policy's record of its training, "
            "with the LQR's J on the suite (and, in a full study, the oracle's) as lines; the "
            "video shows the best of each family on the step. MuJoCo only: the learned policy "
            "and the oracle are MuJoCo's."
        ),
        quantities=control_families.quantities(),
        measure=control_families.control_families,
        figures=control_families.figures,
        compare=control_families.comparison,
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
