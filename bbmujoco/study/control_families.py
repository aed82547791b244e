"""E20: linear, nonlinear and learned control against the oracle, on MuJoCo.

Every built-in controller on the true state (the report's LQR, the tracking controllers,
Hauser's approximate linearization, the nonlinear MPC and the policy learned by random
search) runs the benchmark's 0.2 -> 0.8 step, its square wave and one hidden trajectory
under the rig's voltage limit, scored as ``bbmujoco score`` scores them; the oracle
(:mod:`bbmujoco.analysis.oracle`) bounds each case, so each J comes with J / J_oracle. The
learning curve is the shipped policy's own record of its training
(:mod:`bbmujoco.learning`), with the LQR's J and the oracle's on the same suite as lines.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bbmujoco.analysis import benchmark
from bbmujoco.analysis.benchmark.hidden import trajectory
from bbmujoco.analysis.benchmark.scoring import board_cases
from bbmujoco.analysis.benchmark.suite import Case
from bbmujoco.analysis.catalog import build
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.models import make_plant
from bbmujoco.study.definitions import Outcome, Quantity

#: The controllers, by family: linear or linearized, nonlinear, learned (lqg is lqr's
#: output-feedback form, not another law).
FAMILIES = {
    "linear": ("lqr", "tvlqr", "scheduled", "mpc"),
    "nonlinear": ("hauser", "nmpc"),
    "learned": ("ars",),
}
E20_CONTROLLERS = tuple(name for names in FAMILIES.values() for name in names)
#: The benchmark cases E20 runs (quick, full), and the hidden trajectory's seed and length
#: (quick, full), s. A quick study runs the step and a short hidden trajectory and leaves the
#: oracle out (its solves take minutes): its table has J but no J / J_oracle.
E20_CASES = {True: ("step-0.2-0.8",), False: ("step-0.2-0.8", "square")}
HIDDEN_SEED = 20
HIDDEN_DURATION = {True: 10.0, False: 90.0}
#: The case whose runs the comparison video shows.
VIDEO_CASE = "step-0.2-0.8"
#: Every case label E20's table may show.
LABELS = ("step", "square", "hidden")


def _label(case: str) -> str:
    return "hidden" if case.startswith("hidden") else case.split("-")[0]


def control_families(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E20 on MuJoCo (the learned policy and the oracle are MuJoCo's; the ODE gets none).

    Values per controller ``c`` and case label ``k`` (``step``, ``square``, ``hidden``):
    ``J_{c}_{k}`` and, in a full study, ``ratio_{c}_{k}`` (J / J_oracle); per case (full
    study) ``oracle_{k}`` (the oracle's J on its model) and ``floor_{k}`` (the acceleration
    floor), and the learning curve's lines (:func:`_curve_lines`); per family
    ``best_{family}``, the index in :data:`E20_CONTROLLERS` of the one with the lowest mean
    J. Runs: each family's best on the step, for the video.
    """
    if model != "mujoco":
        return Outcome({})
    traj = trajectory(HIDDEN_SEED, p, HIDDEN_DURATION[quick])
    board = benchmark.score(
        E20_CONTROLLERS, params=p, cases=E20_CASES[quick], trajectory=traj, jobs=1
    )
    cases = {c.name: c for c in board_cases(p, E20_CASES[quick], traj)}
    values: dict[str, float] = {}
    for row in board.rows:
        for c in row.cases:
            values[f"J_{row.spec}_{_label(c.case)}"] = c.J if c.finished else math.nan
    if not quick:
        values.update(_oracle_values(p, cases, values))
    for family, names in FAMILIES.items():
        means = [np.mean([values[f"J_{n}_{_label(c)}"] for c in cases]) for n in names]
        values[f"best_{family}"] = float(E20_CONTROLLERS.index(names[int(np.nanargmin(means))]))
    outcome = Outcome(values)
    plant = make_plant("mujoco", p)
    step = cases[VIDEO_CASE]
    for family in FAMILIES:
        name = best(outcome, family)
        outcome.runs[name] = benchmark.run_on(step, plant, build(name, plant))
    return outcome


def _oracle_values(
    p: BallBeamParams, cases: dict[str, Case], J: dict[str, float]
) -> dict[str, float]:
    """The oracle and the floor of each case, each J over the oracle's, the curve's lines.

    The lines are on the whole suite, as the curve is: the LQR's mean J (all cases, those
    without noise) and the oracle's mean J over the cases without noise.
    """
    from bbmujoco.analysis import oracle  # CasADi's IPOPT: only where E20 runs

    solved: dict[str, float] = {}  # by name: the step and the square are quiet suite cases

    def oracle_J(case: Case) -> float:
        if case.name not in solved:
            solved[case.name] = oracle.solve_case(p, case).J
        return solved[case.name]

    values: dict[str, float] = {}
    for name, case in cases.items():
        k = _label(name)
        t, r_ref, x0 = oracle.case_arrays(case)
        values[f"oracle_{k}"] = oracle_J(case)
        values[f"floor_{k}"] = oracle.acceleration_floor(p, t, r_ref, x0[2])
        for c in E20_CONTROLLERS:
            values[f"ratio_{c}_{k}"] = J[f"J_{c}_{k}"] / values[f"oracle_{k}"]
    (lqr,) = benchmark.score(["lqr"], params=p, jobs=1).rows
    quiet = [c for c in board_cases(p, None, None) if c.noise == 0]
    values["curve_lqr"], values["curve_lqr_quiet"] = lqr.J, lqr.J_quiet
    values["curve_oracle"] = float(np.mean([oracle_J(c) for c in quiet]))
    return values


def figures(outcomes: dict[str, Outcome], folder: Path, exp_id: str) -> list[Path]:
    """E20's figures: the learning curve and each family's best on the step (MuJoCo).

    The curve is the shipped policy's, with the LQR's J and (in a full study) J_oracle.
    """
    from bbmujoco.learning.policy import shipped
    from bbmujoco.rendering.learning_curve import learning_curve
    from bbmujoco.rendering.plots import state_figure

    outcome = outcomes["mujoco"]
    curve = np.asarray(shipped("report").meta["curve"], dtype=float).reshape(-1, 5)
    v = outcome.values
    lines = {}
    if "curve_oracle" in v:  # a full study
        lines = {
            "LQR, suite": v["curve_lqr"],
            "LQR, without noise": v["curve_lqr_quiet"],
            "J_oracle (without noise)": v["curve_oracle"],
        }
    title = f"{exp_id}: ARS on the report's rig, drawn machines (MuJoCo)"
    path = folder / f"{exp_id}_learning_curve.png"
    paths = [learning_curve(curve[:, 1], curve[:, 2], curve[:, 3], lines, title, path)]
    shown = [(f"{family}: {name}", outcome.runs[name]) for family, name in _bests(outcome)]
    title = f"{exp_id}: the best of each family on {VIDEO_CASE} (MuJoCo, true state)"
    paths.append(state_figure(shown, title, folder / f"{exp_id}_step.png"))
    return paths


def _bests(outcome: Outcome) -> list[tuple[str, str]]:
    return [(family, best(outcome, family)) for family in FAMILIES]


def best(outcome: Outcome, family: str) -> str:
    """The controller of ``family`` with the lowest mean J over E20's cases."""
    return E20_CONTROLLERS[int(outcome.values[f"best_{family}"])]


def comparison(outcome: Outcome) -> list[tuple[str, str]]:
    """E20's video: the best linear, the best nonlinear and the learned controller, one frame."""
    return [(f"{family}: {name}", name) for family, name in _bests(outcome)]


def quantities() -> tuple[Quantity, ...]:
    """E20's rows: the oracle and the floor per case, then J and J / J_oracle per controller."""
    rows = [Quantity(f"oracle_{k}", f"oracle J, {k}", "—") for k in LABELS]
    rows += [Quantity(f"floor_{k}", f"acceleration floor J, {k}", "—") for k in LABELS]
    for name in E20_CONTROLLERS:
        for k in LABELS:
            rows.append(Quantity(f"J_{name}_{k}", f"{name}: J, {k}", "—"))
            rows.append(Quantity(f"ratio_{name}_{k}", f"{name}: J / J_oracle, {k}", "—"))
    return tuple(rows)
