"""E18, the BB01 lab: Quanser's design formulas, the cascade, our designs on the BB01, the
study per rig."""

import math

import numpy as np
import pytest

from bbmujoco.analysis.catalog import BUILT_IN, TRACKING, build, mid_beam
from bbmujoco.analysis.measured_margins import hold_step
from bbmujoco.machine.params import BallBeamParams, load_params
from bbmujoco.machine.servo import first_order
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.reference import Reference
from bbmujoco.study import bb01_lab
from bbmujoco.study.definitions import Outcome
from bbmujoco.study.experiments import EXPERIMENTS
from bbmujoco.study.report import study_plan
from controllers import DesignError
from controllers.cascade import (
    bb_pd_design,
    damping_for_overshoot,
    peak_time_specs,
    pv_design,
    settling_specs,
)

BB01 = load_params(rig="bb01")


def _damping_and_frequency(poly: np.ndarray) -> tuple[float, float]:
    """(zeta, omega_n) of a monic quadratic s^2 + a s + b."""
    omega = math.sqrt(poly[2])
    return poly[1] / (2.0 * omega), omega


def test_the_pv_loop_closes_to_the_specified_second_order():
    gain, tau = first_order(BB01)
    omega_n, zeta = peak_time_specs(5.0, 0.15)
    # a second-order step peaks at pi / omega_d with exp(-pi zeta / sqrt(1 - zeta^2))
    assert math.pi / (omega_n * math.sqrt(1 - zeta**2)) == pytest.approx(0.15)
    assert 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)) == pytest.approx(5.0)
    kp, kv = pv_design(gain, tau, omega_n, zeta)
    # K/(s (tau s + 1)) under V = kp (theta_ref - theta) - kv theta_dot
    poly = np.array([1.0, (1.0 + gain * kv) / tau, gain * kp / tau])
    assert _damping_and_frequency(poly) == pytest.approx((zeta, omega_n))
    assert kp == pytest.approx(11.558, rel=1e-4) and kv < 0  # the servo alone is more damped


def test_the_ball_pd_settles_as_specified():
    omega_n, zeta = settling_specs(10.0, 3.5, 0.04)
    assert zeta == pytest.approx(damping_for_overshoot(10.0))
    # the envelope exp(-zeta omega_n t) / sqrt(1 - zeta^2) is down to 4 % at 3.5 s
    assert math.exp(-zeta * omega_n * 3.5) / math.sqrt(1 - zeta**2) == pytest.approx(0.04)
    kc, z = bb_pd_design(bb01_lab.k_bb(BB01), omega_n, zeta)
    k_bb = bb01_lab.k_bb(BB01)
    poly = np.array([1.0, k_bb * kc, k_bb * kc * z])
    assert _damping_and_frequency(poly) == pytest.approx((zeta, omega_n))
    assert z == pytest.approx(1.4, abs=0.01)  # the courseware's manual z


def test_the_lab_gain_is_the_courseware_formula():
    assert bb01_lab.k_bb(BB01) == pytest.approx(5 / 7 * 9.81 * 0.0254 / 0.42545)  # solid ball


@pytest.mark.parametrize("bad", [0.0, 100.0, -1.0])
def test_a_bad_overshoot_is_refused(bad):
    with pytest.raises(DesignError, match="overshoot"):
        damping_for_overshoot(bad)


def test_the_report_rigs_design_points_are_the_old_literals():
    p = BallBeamParams()
    assert mid_beam(p) == 0.5 and hold_step(p) == (0.5, 0.55)
    assert TRACKING.r_grid_of(p) == tuple(np.round(np.linspace(0.1, 0.9, 9), 12))
    assert TRACKING.theta_grid_of(p) == tuple(np.round(np.linspace(-1.4, 1.4, 15), 12))
    assert TRACKING.theta_max_of(p) == 1.0
    assert TRACKING.acceleration_of(p) == p.max_ball_acceleration


def test_the_bb01_design_points_follow_its_beam_and_stops():
    L = BB01.beam_length
    assert mid_beam(BB01) == L / 2
    assert TRACKING.r_grid_of(BB01)[0] == pytest.approx(0.1 * L)
    assert max(TRACKING.theta_grid_of(BB01)) == pytest.approx(0.9 * BB01.servo_range)
    assert TRACKING.theta_max_of(BB01) == pytest.approx(0.9 * BB01.servo_range)
    reach = math.sin(0.9 * BB01.servo_range)
    assert TRACKING.acceleration_of(BB01) == pytest.approx(reach * BB01.max_ball_acceleration)


#: A known defect, kept visible (issue 22): the BB01's learned policy holds the ball but,
#: a static law on the sensors without integral action, ends this step 14.7 mm short.
NOT_FOLLOWING = pytest.mark.xfail(
    reason="ars on the BB01 ends the step 14.7 mm off (limit 8.5 mm): no integral action",
    strict=True,
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=NOT_FOLLOWING) if n == "ars" else n for n in BUILT_IN]
)
def test_every_built_in_designs_and_holds_the_ball_on_the_bb01(name):
    plant = make_plant("mujoco", BB01)
    L = BB01.beam_length
    run = simulate(
        plant,
        build(name, plant),
        [0.0, 0.0, 0.3 * L, 0.0],
        12.0,
        reference=Reference.constant(0.6 * L),
        saturation=BB01.rated_voltage,
    )
    assert math.isnan(run.t_ball_off)
    assert np.abs(run.x[:, 0]).max() < BB01.servo_range
    assert abs(run.x[-1, 2] - 0.6 * L) < 0.02 * L, run.x[-1]


@pytest.mark.slow
@pytest.mark.xdist_group("study")
def test_e18_measures_the_lab_on_mujoco(quick_values):
    """Read from the quick study, whose E18 runs on the BB01 preset (the study plan's test)."""
    v = quick_values["E18"]["mujoco"]
    outcome = Outcome(values=v)
    assert {q.key for q in bb01_lab.quantities()} <= set(v)
    assert 0.1 < v["servo_tp"] <= bb01_lab.SERVO_PEAK_TIME  # met
    assert 0 < v["servo_overshoot"] < 2 * bb01_lab.SERVO_OVERSHOOT  # missed, by the sampling
    assert v["ball_ts"] <= bb01_lab.BALL_SETTLING_TIME
    assert 0 < v["ball_overshoot"] <= bb01_lab.BALL_OVERSHOOT
    assert abs(v["ball_error_mm"]) < 1.0
    assert all(v[f"failed_{name}"] == 0 for name in bb01_lab.SCORED)
    lines = bb01_lab.verdict({"E18": {"mujoco": outcome}})
    assert sum("**met**" in line for line in lines) == 3
    assert sum("**missed**" in line for line in lines) == 1


def test_the_study_plans_its_experiments_per_rig():
    report, skipped = study_plan(BallBeamParams(), "report")
    assert [e.id for e, _ in report] == [e.id for e in EXPERIMENTS] and not skipped
    machines = dict((e.id, p) for e, p in report)
    assert machines["E18"] == BB01 and machines["E1"] == BallBeamParams()
    bb01, skipped = study_plan(BB01, "bb01")
    assert [e.id for e, _ in bb01] == ["E18"]
    assert [e.id for e in skipped] == [*(f"E{k}" for k in range(1, 18)), "E19", "E20"]


@pytest.mark.slow
def test_reproduce_on_the_bb01_runs_end_to_end(tmp_path):
    from bbmujoco.cli import main

    out = tmp_path / "study"
    assert main(["reproduce", "--rig", "bb01", "--quick", "--out", str(out), "--jobs", "1"]) == 0
    report = (out / "report.md").read_text()
    assert "## E18:" in report and "## E1:" not in report
    assert "Skipped: E1, E2" in report and "(figures/E18.png)" in report
    assert "under the 10 V limit" in report and "LabCascade" in report
    assert (out / "figures" / "E18.png").is_file()
