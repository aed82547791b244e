"""Robustness (issue 12): margins predicted and measured, the perturbed input, the
parameter study (deterministic at any process count, Ctrl-C keeps the draws) and its ranges."""

import dataclasses
import math

import numpy as np
import pytest
from cli_runner import run_in_process
from interrupt import interrupted_montecarlo

from bbmujoco.analysis import measured_margins as measured
from bbmujoco.analysis import parameter_study
from bbmujoco.analysis.design import design
from bbmujoco.analysis.uncertainty import HOLLOW, SOLID, Bounds, Uncertainty
from bbmujoco.errors import UserError
from bbmujoco.machine.params import load_params
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.perturbed import PerturbedInput
from bbmujoco.study.definitions import Outcome
from bbmujoco.study.robustness import linear_loops, verdict
from controllers import margins as lin


@pytest.fixture(scope="module")
def mujoco_design(params):
    plant = make_plant("mujoco", params)
    return plant, design(plant, 0.5)


@pytest.fixture(scope="module")
def loops(params, mujoco_design):
    return linear_loops(params, mujoco_design[0])


# --- predicted ---------------------------------------------------------------------------
def test_python_control_margins_equal_the_exact_ones_on_a_time_invariant_loop(loops):
    """On the LQR's loop both methods are exact for the gains; the delay margin differs
    only by pm / w_gc against the sampled loop's fractional hold (under 1 %)."""
    invariant, exact = loops["lqr"]
    pc = lin.loop_margins(lin.loop_transfer(invariant))
    ex = lin.periodic_margins(exact)
    assert pc.gain_up == pytest.approx(ex.gain_up, rel=1e-4)  # at z = -1 (Nyquist)
    assert pc.gain_down == pytest.approx(ex.gain_down, rel=1e-4)  # at z = 1 (DC)
    assert pc.delay == pytest.approx(ex.delay, rel=0.01)
    assert 0.0 < ex.gain_down < 1.0 < ex.gain_up < math.inf
    # the sampled loop keeps most of continuous LQR's guarantees: PM >= 60 deg, k_down <= 1/2
    assert pc.phase >= 60.0 and pc.gain_down <= 0.5
    assert pc.disk_gain[0] < 1.0 < pc.disk_gain[1]


def test_the_periodic_filter_and_its_time_invariant_equivalent_have_the_same_margins(loops):
    """The LQG's multi-rate filter leans on its model: its loop's margins are those of the
    equivalent filter with a reading every period (same information per second), to 0.1 %."""
    invariant, exact = loops["lqg"]
    assert exact.phases == 10 and invariant.phases == 1
    pc = lin.loop_margins(lin.loop_transfer(invariant))
    ex = lin.periodic_margins(exact)
    for key in ("gain_down", "gain_up", "delay"):
        assert getattr(pc, key) == pytest.approx(getattr(ex, key), rel=1e-3), key


def test_a_periodic_loop_has_no_transfer_function(loops):
    with pytest.raises(ValueError, match="periodic"):
        lin.loop_transfer(loops["lqg"][1])


def test_the_spectral_radius_crosses_one_at_the_margins(loops):
    _, exact = loops["lqr"]
    m = lin.periodic_margins(exact)
    assert lin.spectral_radius(exact, gain=0.99 * m.gain_up) < 1.0
    assert lin.spectral_radius(exact, gain=1.01 * m.gain_up) > 1.0
    assert lin.spectral_radius(exact, delay=0.99 * m.delay) < 1.0
    assert lin.spectral_radius(exact, delay=1.01 * m.delay) > 1.0


# --- the perturbed input -----------------------------------------------------------------
class _Recorder:
    """A plant that records the voltage of every physics step."""

    def __init__(self, params):
        self.params, self.timestep, self.applied = params, 0.001, []

    def reset(self, x0, voltage=0.0):
        self.applied, self.reset_voltage = [], voltage

    def advance(self, voltage, nsteps):
        self.applied += [voltage] * nsteps


def test_the_perturbed_input_scales_and_delays_each_command(params):
    rec = _Recorder(params)
    plant = PerturbedInput(rec, gain=2.0, delay=0.013, about=0.5)
    plant.reset(np.zeros(4), 0.2)  # held before any command arrives: 0.5 + 2 (0.2 - 0.5)
    assert rec.reset_voltage == pytest.approx(-0.1)
    for volts in (1.0, 2.0, 3.0):
        plant.advance(volts, 10)
    # command j (at step 10 j) arrives at step 10 j + 13: 1 V -> 1.5 V at 13, 2 V -> 3.5 V at 23
    expected = [-0.1] * 13 + [1.5] * 10 + [3.5] * 7
    np.testing.assert_allclose(rec.applied, expected, rtol=0, atol=1e-15)
    assert plant.delay == pytest.approx(0.013)


@pytest.mark.parametrize(
    "kw, message", [({"gain": 0.0}, "gain"), ({"gain": math.nan}, "gain"), ({"delay": -1}, "delay")]
)
def test_the_perturbed_input_refuses_bad_values(params, kw, message):
    with pytest.raises(UserError, match=message):
        PerturbedInput(_Recorder(params), **kw)


# --- measured on MuJoCo ------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.xdist_group("margins")
def test_the_report_lqr_margins_measured_on_mujoco_agree_with_the_prediction(mujoco_design, loops):
    """Bisection on 30 s MuJoCo runs, the gain about the resting voltage as in the linear
    loop: the upper gain margin within 10 %, the delay margin within 15 % of the exact
    prediction. The lower margin within 15 %: near it the slowest closed-loop mode has a
    time constant of 20 s or more (the spectral radius at 0.9 k_down is 1.0005 per period),
    so a 30 s run tells a stable loop from an unstable one only to about 10 %."""
    plant, d = mujoco_design
    predicted = lin.periodic_margins(loops["lqr"][1])
    controller = d.state_feedback()
    rest = d.lin.u0  # the LQR rests near its design trim after the 5 cm step
    down, up = measured.measured_gains(plant, controller, predicted, about=rest, rtol=0.02)
    assert up == pytest.approx(predicted.gain_up, rel=0.10)
    assert down == pytest.approx(predicted.gain_down, rel=0.15)
    delay = measured.measured_delay(plant, controller, predicted, rtol=0.02)
    assert delay == pytest.approx(predicted.delay, rel=0.15)


@pytest.mark.slow
@pytest.mark.xdist_group("margins")
def test_the_report_lqg_upper_gain_margin_measured_on_mujoco_agrees(params, mujoco_design, loops):
    plant, d = mujoco_design
    predicted = lin.periodic_margins(loops["lqg"][1])
    down, up = measured.measured_gains(plant, d.lqg(params), predicted, about=d.lin.u0, rtol=0.02)
    assert up == pytest.approx(predicted.gain_up, rel=0.10)
    assert predicted.gain_up < lin.periodic_margins(loops["lqr"][1]).gain_up  # less robust


def test_the_nominal_loop_holds_and_a_far_too_strong_one_does_not(mujoco_design):
    plant, d = mujoco_design
    assert measured.holds(plant, d.state_feedback(), duration=15.0)
    assert not measured.holds(plant, d.state_feedback(), gain=40.0, about=d.lin.u0, duration=15.0)


# --- the parameter study -----------------------------------------------------------------
def test_a_draw_depends_on_its_seed_and_index_only(params):
    u = Uncertainty()
    first = u.draw(params, 3, 7)
    assert u.draw(params, 3, 7) == first
    assert u.draw(params, 3, 8) != first and u.draw(params, 4, 7) != first
    draws = [u.draw(params, 0, i) for i in range(200)]
    masses = np.array([q.ball_mass for q in draws]) / params.ball_mass
    assert 0.5 <= masses.min() < 0.6 and 1.4 < masses.max() <= 1.5
    eta = np.array([q.gearbox_efficiency for q in draws])
    assert 0.4 <= eta.min() and eta.max() <= 0.8
    offset = params.beam_mass * (params.beam_length / 2) ** 2  # the parallel-axis part stays
    centroidal = (np.array([q.beam_inertia for q in draws]) - offset) / (
        params.beam_inertia - offset
    )
    assert 0.7 <= centroidal.min() and centroidal.max() <= 1.3
    hollow = [Uncertainty.is_hollow(q) for q in draws]
    assert 0.4 < np.mean(hollow) < 0.6
    for q, h in zip(draws, hollow, strict=True):
        share = HOLLOW if h else SOLID
        assert q.ball_inertia == pytest.approx(share * q.ball_mass * q.ball_radius**2)


def test_the_gearbox_efficiency_range_scales_with_the_rigs_nominal():
    # the report's 0.4-0.8 is for its 0.60; the BB01's 0.9 draws 0.6-1.0 (at most 1)
    u, bb01 = Uncertainty(), load_params(rig="bb01")
    u.check(bb01)
    eta = np.array([u.draw(bb01, 0, i).gearbox_efficiency for i in range(200)])
    assert 0.6 <= eta.min() < 0.65 and 0.95 < eta.max() <= 1.0


@pytest.mark.parametrize(
    "bounds, message",
    [
        ({"ball_mass": Bounds(-0.5, 1.5)}, "must be positive"),
        ({"ball_mass": Bounds(1.5, 0.5)}, "inverted"),
        ({"ball_mass": Bounds(math.nan, 1.5)}, "finite"),
        ({"ball_mass": Bounds(0.5, math.inf)}, "finite"),
        ({"ball_colour": Bounds(0.5, 1.5)}, "not a BallBeamParams number"),
        ({"gear_ratio": Bounds(0.5, 1.5, centroidal=True)}, "centroidal"),
    ],
)
def test_bad_uncertainty_ranges_are_refused(bounds, message):
    with pytest.raises(UserError, match=message):
        Uncertainty(bounds)


def test_a_range_that_makes_an_impossible_machine_is_refused(params):
    with pytest.raises(UserError, match="beam_inertia reaches 0.5, an impossible machine"):
        Uncertainty({"beam_inertia": Bounds(0.5, 1.0)}).check(params)
    with pytest.raises(UserError, match="hollow_share"):
        Uncertainty(hollow_share=math.nan)


@pytest.mark.slow
def test_the_parameter_study_is_bit_identical_at_any_process_count(params):
    one = parameter_study.monte_carlo(["lqr"], params, 3, seed=5, jobs=1)
    two = parameter_study.monte_carlo(["lqr"], params, 3, seed=5, jobs=2)
    assert one.params == two.params
    assert one.results == two.results  # DrawResult holds floats: equal means bit-equal
    assert not one.interrupted
    assert all(r["lqr"].stable for r in one.results)
    assert all(0 < r["lqr"].mu_required < 0.05 for r in one.results)


@pytest.mark.slow
def test_ctrl_c_keeps_the_draws_finished_so_far(tmp_path, params):
    # far more draws than can finish before the Ctrl-C lands (a draw takes about 0.1 s)
    meta, z = interrupted_montecarlo(tmp_path / "mc.npz", 1000, 3, "--jobs", "2")
    stable, settle = z["lqr_stable"], z["lqr_settle"]
    finished = meta["finished"]
    assert 3 <= finished < 1000 and meta["requested"] == 1000 and stable.shape == (finished,)
    again = parameter_study.monte_carlo(["lqr"], params, finished, seed=2, jobs=1)
    np.testing.assert_array_equal(settle, again.column("lqr", "settle"))


@pytest.mark.parametrize(
    "flag, message",
    [
        ("ball_mass=1.5:0.5", "inverted"),
        ("ball_mass=-1:2", "positive"),
        ("ball_mass=nan:2", "finite"),
        ("gearbox_efficiency=0.4:1.2:abs", "impossible machine"),
        ("ball_mass=0.5", "NAME=LOW:HIGH"),
    ],
)
def test_the_command_line_refuses_bad_ranges_in_one_line(tmp_path, flag, message):
    out = tmp_path / "mc.npz"
    res = run_in_process("montecarlo", "--range", flag, "--out", out)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in res.stderr
    assert not out.exists()


# --- the verdict -------------------------------------------------------------------------
def _outcome(lqg_better: bool) -> dict:
    names = ("gain_up", "delay_ms", "disk")
    v = {}
    for source in ("pred", "meas"):
        for name in names:
            v[f"{source}_lqr_{name}"] = 1.0
            v[f"{source}_lqg_{name}"] = 2.0 if lqg_better else 0.5
        v[f"{source}_lqr_gain_down"] = 0.1
        v[f"{source}_lqg_gain_down"] = 0.05 if lqg_better else 0.2
    v.update(mc_lqr_stable=0.5, mc_lqg_stable=0.9 if lqg_better else 0.1, mc_draws=10)
    return {"E16": {"mujoco": Outcome(v)}}


def test_the_verdict_is_computed_from_the_numbers():
    assert "holds: LQG is at least as robust" in verdict(_outcome(True))[0]
    text = verdict(_outcome(False))[0]
    assert "is not borne out" in text and "upper gain margin 0.5 against 1" in text


def test_is_hollow_tells_the_two_balls_apart(params):
    hollow = dataclasses.replace(params, ball_inertia=HOLLOW * params.ball_mass * 0.015 * 0.015)
    assert Uncertainty.is_hollow(hollow) and not Uncertainty.is_hollow(params)


def test_a_hold_too_short_to_compare_two_windows_is_refused(mujoco_design):
    plant, d = mujoco_design
    with pytest.raises(UserError, match="at least 15 s"):
        measured.holds(plant, d.state_feedback(), duration=5.0)


def test_a_relative_beam_inertia_range_is_about_the_centre_of_mass(tmp_path):
    """The default's own range on the command line is accepted, not an impossible beam."""
    out = tmp_path / "mc.npz"
    res = run_in_process(
        "montecarlo", "--draws", "1", "--jobs", "1", "--controllers", "lqr",
        "--range", "beam_inertia=0.7:1.3", "--out", out,
    )
    assert res.returncode == 0, res.stderr
    with np.load(out) as z:
        import json

        meta = json.loads(str(z["meta"]))
        assert meta["finished"] == 1 and z["params"].shape == (1, len(meta["param_names"]))
        assert "beam_inertia" in meta["param_names"] and "motor_inertia" not in meta["param_names"]


# --- what the commands print ---------------------------------------------------------------
def test_montecarlo_prints_words_for_never_and_rounded_numbers():
    from bbmujoco.analysis.parameter_study import DrawResult, ParameterMonteCarlo
    from bbmujoco.cli.robustness import _held

    held = DrawResult(True, 4.8500000000000005, 0.001, 0.01)
    lost = DrawResult(False, math.nan, math.nan, math.nan)
    stuck = DrawResult(True, math.inf, 0.02, 0.01)
    results = [{"a": held, "b": stuck}] * 7 + [{"a": lost, "b": stuck}] * 2
    mc = ParameterMonteCarlo(("a", "b"), [None] * 9, results, 9)
    assert _held(mc, "a") == "held 78 % (7/9), settles on 7/9, settling median 4.85 s"
    assert _held(mc, "b") == "held 100 % (9/9), never settles"
    mostly = ParameterMonteCarlo(("b",), [None] * 3, [{"b": held}] + [{"b": stuck}] * 2, 3)
    assert _held(mostly, "b").endswith("settles on 1/3, settling median never")
    assert _held(ParameterMonteCarlo(("a",), [], [], 9), "a") == "no draw finished"


def test_margins_prints_a_sign_for_unbounded_and_a_dash_for_not_measured():
    from bbmujoco.cli.robustness import _shown

    assert _shown(math.inf, 8, 4) == "       ∞" and _shown(math.nan, 7, 3) == "      —"
    assert _shown(1.23456, 8, 4) == "   1.235"
