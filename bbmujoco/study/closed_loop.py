"""Closed-loop experiments: LQR sweeps, tracking, the Kalman estimate, LQG against LQR.

The LQR weight sweeps (E7-E9), tracking on the nonlinear and the linear model (E10), the
Kalman estimate (E13) and output against state feedback (E14).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from bbmujoco.analysis.design import design
from bbmujoco.analysis.metrics import final_value
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.linear_plant import LinearPlant
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.plant import Plant
from bbmujoco.simulation.reference import Reference
from bbmujoco.simulation.run import Run
from bbmujoco.study.definitions import Outcome, Quantity
from controllers import Controller


def step_run(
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
    """A closed-loop run from rest at ``r0`` toward the constant reference ``r_ref`` (m)."""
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


def lqr_rho_sweep(
    q: tuple[float, ...], rhos: tuple[float, ...], r0: float, r_ref: float, duration: float
) -> Callable[[BallBeamParams, str, bool], Outcome]:
    """An LQR step-response sweep over rho on the nonlinear model, unsaturated as the report."""

    def measure(p: BallBeamParams, model: str, quick: bool) -> Outcome:
        plant = make_plant(model, p)
        values: dict[str, float] = {}
        runs: dict[str, Run] = {}
        for rho in rhos:
            d = design(plant, 0.5, q, rho)
            run = step_run(plant, d.state_feedback(), r0, r_ref, duration / (3 if quick else 1))
            key = _rho_key(rho)
            runs[f"rho{key}"] = run
            values[f"max_V_rho{key}"] = float(np.abs(run.u).max())
            values[f"max_theta_rho{key}"] = float(np.abs(run.x[:, 0]).max())
            values[f"r_final_rho{key}"] = float(run.x[-1, 2])
        return Outcome(values, runs)

    return measure


def rho_sweep_quantities(
    rhos: tuple[float, ...], published: dict[str, str]
) -> tuple[Quantity, ...]:
    """The quantities of a rho sweep, with the report's values where it gives them."""
    out = []
    for rho in rhos:
        key = _rho_key(rho)
        out += [
            Quantity(
                f"max_V_rho{key}", f"ρ = {key}: largest |V|, V", published.get(f"V{key}", "—")
            ),
            Quantity(
                f"max_theta_rho{key}",
                f"ρ = {key}: largest |θ|, rad (π/2: top dead centre)",
                published.get(f"theta{key}", "—"),
            ),
            Quantity(f"r_final_rho{key}", f"ρ = {key}: final r, m", published.get(f"r{key}", "—")),
        ]
    return tuple(out)


def tracking_linear_vs_nonlinear(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E10: the final LQR under the 4 V limit on two steps, nonlinear against linear."""
    plant = make_plant(model, p)
    d = design(plant, 0.5)
    linear = LinearPlant(p, d.lin.A, d.lin.B, d.lin.x0, d.lin.u0)
    duration = 5.0 if quick else 10.0
    values: dict[str, float] = {}
    runs: dict[str, Run] = {}
    for r0, r_ref in ((0.5, 0.6), (0.2, 0.8)):
        tag = f"{r0:g}_{r_ref:g}"
        kw = {"saturation": p.rated_voltage}
        nl = step_run(plant, d.state_feedback(), r0, r_ref, duration, **kw)
        lin = step_run(linear, d.state_feedback(), r0, r_ref, duration, **kw)
        err = np.abs(nl.x[:, 2] - lin.x[:, 2])
        values[f"max_r_error_{tag}"] = float(err.max())
        values[f"t_max_r_error_{tag}"] = float(nl.t[np.argmax(err)])
        values[f"max_V_{tag}"] = float(np.abs(nl.u).max())
        values[f"max_theta_{tag}"] = float(np.abs(nl.x[:, 0]).max())
        values[f"r_final_{tag}"] = float(nl.x[-1, 2])
        runs[f"step_{tag}"], runs[f"step_{tag}_linear"] = nl, lin
    return Outcome(values, runs)


@functools.lru_cache(maxsize=4)
def lqg_and_lqr_runs(p: BallBeamParams, model: str, quick: bool) -> tuple[Run, Run]:
    """E13/E14: LQG and state feedback, step 0.5 -> 0.8, 1 % motor noise, the same seed."""
    plant = make_plant(model, p)
    d = design(plant, 0.5)
    duration = 5.0 if quick else 10.0
    kw = {"saturation": p.rated_voltage, "noise": 0.01, "seed": 1}
    lqg = step_run(plant, d.lqg(p), 0.5, 0.8, duration, **kw)
    lqr = step_run(plant, d.state_feedback(), 0.5, 0.8, duration, **kw)
    return lqg, lqr


def kalman_estimate_errors(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E13: the multi-rate Kalman estimate against the true state after 2 s."""
    lqg, _ = lqg_and_lqr_runs(p, model, quick)
    settled = lqg.t >= 2.0
    err = lqg.extra["x_hat"] - lqg.x
    values = {
        "r_estimate_error_max": float(np.abs(err[settled, 2]).max()),
        "r_estimate_error_rms": float(np.sqrt(np.mean(err[settled, 2] ** 2))),
        "theta_estimate_error_rms": float(np.sqrt(np.mean(err[settled, 0] ** 2))),
    }
    return Outcome(values, {"lqg": lqg})


def lqg_against_lqr(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E14: output feedback against state feedback on the same step, noise and seed."""
    lqg, lqr = lqg_and_lqr_runs(p, model, quick)
    values = {
        "r_final_lqg": final_value(lqg.t, lqg.x[:, 2]),
        "r_final_lqr": final_value(lqr.t, lqr.x[:, 2]),
        "max_r_difference": float(np.abs(lqg.x[:, 2] - lqr.x[:, 2]).max()),
        "max_V_lqg": float(np.abs(lqg.u).max()),
    }
    return Outcome(values, {"lqg": lqg, "lqr": lqr})
