"""Noise covariance: Lyapunov predictions against batched Monte Carlo (E11, E12)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from cli_runner import run_in_process
from published import PUBLISHED_A, PUBLISHED_B_COLUMN, PUBLISHED_K

from bbmujoco.analysis.covariance import monte_carlo, predict
from bbmujoco.analysis.design import design
from bbmujoco.simulation.batch import make_batch
from bbmujoco.simulation.models import make_plant
from controllers import lyapunov_covariance


@pytest.fixture(scope="module")
def designs(params):
    return {m: design(make_plant(m, params), 0.5) for m in ("mujoco", "ode")}


def test_lyapunov_with_the_published_k_equals_an_independent_solution():
    """Solve A_cl S + S A_cl' + B Sw B' = 0 by Kronecker vectorization; and the report's Sigma."""
    Sw = (0.01 * 4.0) ** 2
    S = lyapunov_covariance(PUBLISHED_A, PUBLISHED_B_COLUMN, PUBLISHED_K, Sw)
    Acl = PUBLISHED_A - PUBLISHED_B_COLUMN @ PUBLISHED_K[None, :]
    eye = np.eye(4)
    vec = np.linalg.solve(
        np.kron(eye, Acl) + np.kron(Acl, eye),
        -(PUBLISHED_B_COLUMN @ PUBLISHED_B_COLUMN.T * Sw).ravel(),
    )
    np.testing.assert_allclose(S, vec.reshape(4, 4), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(np.diag(S), [6.2e-4, 0.11, 9.1e-6, 3.6e-6], rtol=0.02)
    assert S[0, 2] == pytest.approx(1.7e-5, rel=0.03)
    assert S[1, 3] == pytest.approx(1.3e-4, rel=0.03)


def test_sampling_at_100hz_raises_the_theta_dot_variance_by_about_a_tenth(params, designs):
    pred = predict(designs["ode"], params, 0.01)
    ratio = pred.sampled[1, 1] / pred.continuous[1, 1]
    assert 1.05 < ratio < 1.15  # 1.076
    for i in (0, 2, 3):  # the slow states barely change
        assert pred.sampled[i, i] == pytest.approx(pred.continuous[i, i], rel=0.06)


@pytest.mark.slow
def test_monte_carlo_on_mujoco_matches_the_sampled_prediction(params, designs):
    d = designs["mujoco"]
    pred = predict(d, params, 0.01)
    batch = make_batch("mujoco", params, 64)
    # one wave of 64 runs: the r variance's interval 8.4 %, its error 6.9 % (128 runs: 8.6, 4.6)
    mc = monte_carlo(batch, d, 0.01, seed=5, runs=64, duration=40.0, saturation=4.0)
    diag, ci, ref = np.diag(mc.covariance), np.diag(mc.ci), np.diag(pred.sampled)
    np.testing.assert_allclose(diag, ref, rtol=0.10)
    assert np.all(ci < 0.10 * ref)  # the interval is narrower than the tolerance
    assert np.all(np.abs(diag - ref) < ci + 0.05 * ref)  # and consistent with the prediction
    assert mc.saturated_fraction == 0.0 and mc.runs == 64


@pytest.mark.slow
def test_same_seed_same_covariance_whatever_the_threads_and_wave(params, designs):
    d = designs["mujoco"]
    results = []
    for nthread, wave in ((1, 8), (2, 8), (2, 4)):
        batch = make_batch("mujoco", params, wave, nthread=nthread)
        mc = monte_carlo(batch, d, 0.01, seed=9, runs=8, duration=4.0, settle=1.0)
        results.append(mc.covariance)
    assert all(np.array_equal(results[0], r) for r in results[1:])
    other = monte_carlo(
        make_batch("mujoco", params, 8), d, 0.01, seed=10, runs=8, duration=4.0, settle=1.0
    )
    assert not np.array_equal(results[0], other.covariance)


@pytest.mark.parametrize("model", ["ode", "mujoco"])
def test_batch_copies_match_single_plants(params, model):
    """Each copy of a batch follows the single plant from the same state and voltage."""
    x0 = np.array([[0.0, 0.0, 0.5, 0.0], [0.2, -1.0, 0.3, 0.1], [-0.4, 2.0, 0.7, -0.2]])
    volts = np.array([0.7, 1.5, -0.5])
    batch = make_batch(model, params, 3)
    batch.reset(x0, volts)
    batch.advance(volts, 200)
    for k in range(3):
        plant = make_plant(model, params, motor="native")
        plant.reset(x0[k], volts[k])
        plant.advance(volts[k], 200)
        np.testing.assert_allclose(batch.states()[k], plant.state(), rtol=1e-9, atol=1e-12)


@pytest.mark.slow
def test_ctrl_c_keeps_the_finished_waves(params, designs):
    d = designs["ode"]
    batch = make_batch("ode", params, 2)

    def interrupt(fraction):
        if fraction > 0.6:
            raise KeyboardInterrupt

    mc = monte_carlo(batch, d, 0.01, seed=1, runs=6, duration=2.0, settle=0.5, progress=interrupt)
    assert mc.runs == 2 and mc.interrupted  # stopped in the second wave: the first one counts


@pytest.mark.slow
def test_covariance_cli_json():
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "bbmujoco",
            "covariance",
            "--model",
            "ode",
            "--noise",
            "0.1",
            "--seed",
            "3",
            "--runs",
            "8",
            "--duration",
            "10",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    keys = {
        "lyapunov",
        "lyapunov_sampled",
        "monte_carlo",
        "ci",
        "K",
        "runs",
        "duration",
        "std",
        "saturated_fraction",
    }
    assert keys <= set(doc) and set(doc["std"]) == {"theta", "r", "u"}
    assert np.array(doc["monte_carlo"]).shape == (4, 4) and doc["runs"] == 8
    assert 0.5 < doc["std"]["u"] < 2.0  # 10 % noise: about a volt (the seed)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--noise", "0"], "--noise must be in (0, 1]"),
        (["--runs", "1"], "--runs: must be >= 2"),
        (["--duration", "3"], "--duration must exceed"),
    ],
)
def test_covariance_bad_input(args, message):
    res = run_in_process("covariance", "--model", "ode", *args)
    assert res.returncode == 2 and message in res.stderr
