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

import numpy as np

from bbmujoco.analysis import benchmark
from bbmujoco.analysis.benchmark.hidden import trajectory
from bbmujoco.analysis.benchmark.scoring import board_cases
from bbmujoco.analysis.catalog import BUILT_IN, build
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
#: The benchmark cases E20 runs, and the hidden trajectory's seed and length (quick, full), s.
E20_CASES = ("step-0.2-0.8", "square")
HIDDEN_SEED = 20
HIDDEN_DURATION = {True: 20.0, False: 90.0}
#: The case whose runs the comparison video shows.
VIDEO_CASE = "step-0.2-0.8"


def _label(case: str) -> str:
    return case.split("-")[0] if case in E20_CASES else "hidden"


def control_families(p: BallBeamParams, model: str, quick: bool) -> Outcome:
    """E20 on MuJoCo (the learned policy and the oracle are MuJoCo's; the ODE gets none).

    Values per controller ``c`` and case label ``k`` (``step``, ``square``, ``hidden``):
    ``J_{c}_{k}`` and ``ratio_{c}_{k}`` (J / J_oracle); per case ``oracle_{k}`` (the
    oracle's J on its model) and ``floor_{k}`` (the acceleration floor); per family
    ``best_{family}``, the index in :data:`E20_CONTROLLERS` of the one with the lowest
    mean J. Runs: each family's best on the step, for the video.
    """
    if model != "mujoco":
        return Outcome({})
    from bbmujoco.analysis import oracle  # CasADi's IPOPT: only where E20 runs

    assert set(E20_CONTROLLERS) <= set(BUILT_IN), "E20 names a controller that is not built in"
    traj = trajectory(HIDDEN_SEED, p, HIDDEN_DURATION[quick])
    board = benchmark.score(
        E20_CONTROLLERS, params=p, cases=E20_CASES, trajectory=traj, jobs=1
    )
    cases = {c.name: c for c in board_cases(p, E20_CASES, traj)}
    values: dict[str, float] = {}
    for name, case in cases.items():
        plan = oracle.solve_case(p, case)
        t, r_ref, x0 = oracle.case_arrays(case)
        values[f"oracle_{_label(name)}"] = plan.J
        values[f"floor_{_label(name)}"] = oracle.acceleration_floor(p, t, r_ref, x0[2])
    for row in board.rows:
        for c in row.cases:
            k = _label(c.case)
            J = c.J if c.finished else math.nan
            values[f"J_{row.spec}_{k}"] = J
            values[f"ratio_{row.spec}_{k}"] = J / values[f"oracle_{k}"]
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


def best(outcome: Outcome, family: str) -> str:
    """The controller of ``family`` with the lowest mean J over E20's cases."""
    return E20_CONTROLLERS[int(outcome.values[f"best_{family}"])]


def comparison(outcome: Outcome) -> list[tuple[str, str]]:
    """E20's video: the best linear, the best nonlinear and the learned controller, one frame."""
    return [(best(outcome, family), best(outcome, family)) for family in FAMILIES]


def quantities() -> tuple[Quantity, ...]:
    """E20's rows: the oracle and the floor per case, then J and J / J_oracle per controller."""
    labels = (*(_label(c) for c in E20_CASES), "hidden")
    rows = [Quantity(f"oracle_{k}", f"oracle J, {k}", "—") for k in labels]
    rows += [Quantity(f"floor_{k}", f"acceleration floor J, {k}", "—") for k in labels]
    for name in E20_CONTROLLERS:
        for k in labels:
            rows.append(Quantity(f"J_{name}_{k}", f"{name}: J, {k}", "—"))
            rows.append(Quantity(f"ratio_{name}_{k}", f"{name}: J / J_oracle, {k}", "—"))
    return tuple(rows)
