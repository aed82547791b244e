"""E19, the identification round trip: log a machine that is not the nominal one, fit it, use it.

A machine whose torque constant, speed constant, ball mass and beam inertia differ from the
report's (:data:`TRUTH_FACTORS`) logs :data:`FIT_DURATION` s of ``excite`` with the real
sensors and 1 % motor noise; ``identify``'s fit (:func:`~bbmujoco.analysis.identification.
fit`) starts from the nominal parameters. The fitted model then predicts a held-out
:data:`HELD_OUT_DURATION` s log (another seed) :data:`HORIZON` s ahead (``validate``), and
an LQG designed on the fitted parameters runs the benchmark's suite on the true machine
beside one designed on the true parameters.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bbmujoco.analysis.benchmark.suite import SUITE, run_on
from bbmujoco.analysis.design import FINAL_Q, FINAL_RHO, design
from bbmujoco.analysis.excite import excite, write_csv
from bbmujoco.analysis.identification import DEFAULT_FIT, Fit, fit
from bbmujoco.analysis.metrics import run_metrics
from bbmujoco.analysis.rig_log import RigLog, read_log
from bbmujoco.analysis.validation import Validation, validate
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.rendering.plots import bar_figure
from bbmujoco.simulation.mujoco_plant import MujocoPlant
from bbmujoco.study.definitions import Outcome, Quantity

#: The true machine: these parameters of the report's, times these factors.
TRUTH_FACTORS = {
    "motor_torque_constant": 1.2,
    "motor_speed_constant": 0.85,
    "ball_mass": 1.25,
    "beam_inertia": 0.8,
}
#: The log fitted and the held-out log, s, their seeds, and the motor noise.
FIT_DURATION, HELD_OUT_DURATION = 60.0, 30.0
FIT_SEED, HELD_OUT_SEED = 1, 2
NOISE = 0.01
#: validate's horizon for the held-out log, s.
HORIZON = 0.5


@dataclass(frozen=True)
class RoundTrip:
    """The numbers of the round trip.

    Attributes
    ----------
    result : Fit
        The fit.
    errors : dict
        Each fitted value's relative error against the truth.
    held_out : Validation
        The fitted model's (``rms_model``) and the nominal one's prediction of the held-out
        log at :data:`HORIZON`.
    J_fitted, J_true : float
        The mean benchmark score J on the true machine of the LQG designed on the fitted and
        on the true parameters.
    """

    result: Fit
    errors: dict[str, float]
    held_out: Validation
    J_fitted: float
    J_true: float


def _log(truth: BallBeamParams, duration: float, seed: int, folder: Path, name: str) -> RigLog:
    plant = MujocoPlant(truth)
    run = excite(plant, design(plant, truth.beam_length / 2.0), duration, noise=NOISE, seed=seed)
    if not math.isnan(run.t_ball_off):
        raise RuntimeError(f"the ball left the beam in the {name} log")
    return read_log(write_csv(run, folder / f"{name}.csv"), truth)


def suite_score(
    designed_on: BallBeamParams, truth: BallBeamParams, cases: tuple[str, ...] | None = None
) -> float:
    """Mean J on ``truth`` of the LQG designed on ``designed_on``: the suite, or its ``cases``."""
    loop = design(MujocoPlant(designed_on), designed_on.beam_length / 2.0, FINAL_Q, FINAL_RHO)
    plant = MujocoPlant(truth)
    chosen = [c for c in SUITE if cases is None or c.name in cases]
    return float(np.mean([run_metrics(run_on(c, plant, loop.lqg(designed_on))).J for c in chosen]))


def round_trip(
    folder: Path,
    nominal: BallBeamParams | None = None,
    durations: tuple[float, float] = (FIT_DURATION, HELD_OUT_DURATION),
    cases: tuple[str, ...] | None = None,
) -> RoundTrip:
    """Run the round trip, writing its logs in ``folder``.

    ``durations``: of the fitted and the held-out log, s (the issue's 60 s and 30 s);
    ``cases``: the benchmark's cases the two LQGs run (default: the whole suite).
    """
    nominal = nominal or BallBeamParams()
    truth = nominal.replace(**{n: getattr(nominal, n) * f for n, f in TRUTH_FACTORS.items()})
    log = _log(truth, durations[0], FIT_SEED, folder, "fit")
    held = _log(truth, durations[1], HELD_OUT_SEED, folder, "held-out")
    result = fit(log, nominal, DEFAULT_FIT["report"])
    errors = {n: v / getattr(truth, n) - 1.0 for n, v in result.overrides().items()}
    return RoundTrip(
        result=result,
        errors=errors,
        held_out=validate(held, result.params, nominal, HORIZON),
        J_fitted=suite_score(result.params, truth, cases),
        J_true=suite_score(truth, truth, cases),
    )


#: A quick study's round trip: shorter logs, s, and two of the benchmark's cases.
QUICK_DURATIONS = (20.0, 10.0)
QUICK_CASES = ("step-0.2-0.8", "square")


def identification_round_trip(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E19 on MuJoCo (the fit simulates the MuJoCo machine; nothing on the ODE model).

    Values: ``err_{name}`` (fitted over true, minus 1, %) and ``width_{name}`` (the 95 %
    interval's high over low) of each parameter fitted; ``rms_{model}_mm`` of the held-out
    log at :data:`HORIZON` for the fitted, nominal and constant-velocity models;
    ``J_fitted``, ``J_true`` and ``J_ratio_pct``; ``evaluations``. ``quick``: the logs of
    :data:`QUICK_DURATIONS` and the benchmark's :data:`QUICK_CASES` (else the issue's 60 s
    and 30 s and the whole suite).
    """
    if model != "mujoco":
        return Outcome(values={})
    with tempfile.TemporaryDirectory() as folder:
        trip = round_trip(
            Path(folder),
            p,
            QUICK_DURATIONS if quick else (FIT_DURATION, HELD_OUT_DURATION),
            QUICK_CASES if quick else None,
        )
    r = trip.result
    values = {f"err_{n}": 100.0 * e for n, e in trip.errors.items()}
    values.update({f"width_{n}": h / lo for n, lo, h in zip(r.names, r.low, r.high, strict=True)})
    held = trip.held_out
    values.update(
        rms_fitted_mm=1e3 * held.rms_model,
        rms_nominal_mm=1e3 * held.rms_nominal,
        rms_guess_mm=1e3 * held.rms_constant_velocity,
        J_fitted=trip.J_fitted,
        J_true=trip.J_true,
        J_ratio_pct=100.0 * (trip.J_fitted / trip.J_true - 1.0),
        evaluations=float(r.evaluations),
    )
    return Outcome(values=values)


def quantities() -> tuple[Quantity, ...]:
    """E19's rows: each fitted value's error and interval, the held-out log, the LQGs."""
    held = f"held-out r at {HORIZON:g} s, mm RMS"
    return (
        *(Quantity(f"err_{n}", f"{n}: fitted / true - 1, %", "±5 (issue)") for n in TRUTH_FACTORS),
        *(Quantity(f"width_{n}", f"{n}: 95 % interval, high / low", "—") for n in TRUTH_FACTORS),
        Quantity("rms_fitted_mm", f"{held}, fitted model", "< 5 (issue)"),
        Quantity("rms_nominal_mm", f"{held}, nominal model", "—"),
        Quantity("rms_guess_mm", f"{held}, constant velocity", "—"),
        Quantity("J_fitted", "benchmark J on the truth, LQG designed on the fit", "—"),
        Quantity("J_true", "benchmark J on the truth, LQG designed on the truth", "—"),
        Quantity("J_ratio_pct", "J fitted / J true - 1, %", "±5 (issue)"),
        Quantity("evaluations", "the fit's evaluations (machines simulated)", "—"),
    )


def figure(outcomes: dict[str, Outcome], folder: Path, exp_id: str) -> list[Path]:
    """E19: each fitted value's error against the truth, %, MuJoCo."""
    v = outcomes["mujoco"].values
    return [
        bar_figure(
            list(TRUTH_FACTORS),
            {"fitted / true - 1": [v[f"err_{n}"] for n in TRUTH_FACTORS]},
            "%",
            f"{exp_id}: the identification round trip (MuJoCo)",
            folder / f"{exp_id}.png",
        )
    ]
