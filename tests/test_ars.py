"""The ARS policy: batched rollouts against the environment, its features, its training's
reproducibility, the shipped policy as the built-in ``ars``, and the ``train`` command."""

import math

import gymnasium  # noqa: F401  (the env extra: these tests need it)
import numpy as np
import pytest

from bbmujoco.analysis import catalog
from bbmujoco.envs import ControllerPolicy
from bbmujoco.errors import UserError
from bbmujoco.learning import ars
from bbmujoco.learning.policy import (
    FEATURES,
    Features,
    LearnedPolicy,
    LinearPolicy,
    for_machine,
    shipped,
    voltages,
)
from bbmujoco.learning.rollout import Trace, make_env, replay, rollout
from bbmujoco.machine.params import load_params
from bbmujoco.simulation.models import make_plant
from tests.cli_runner import run_in_process

SHIPPED = shipped("report")
F = len(FEATURES)


def _env_return(rig, gains, scale, seed, periods, policy_like):
    """One episode through the Gymnasium env, the policy as a controller."""
    env = make_env(rig, noise=0.01)
    policy = LinearPolicy(gains, scale, **policy_like)
    adapter = ControllerPolicy(LearnedPolicy(policy), env)
    observation, info = env.reset(seed=seed)
    adapter.reset(observation, info)
    total, steps = 0.0, 0
    for _ in range(periods):
        observation, reward, terminated, _, info = env.step(adapter(observation, info))
        total, steps = total + reward, steps + 1
        if terminated:
            break
    return total, steps


@pytest.mark.parametrize("rig", ["report", "bb01"])
def test_batched_rollout_gives_the_env_rewards_bit_for_bit(rig):
    """Same policy, same seed, same (drawn) machine: the same return and length, exactly,
    for the shipped policy and for one with every sign flipped. The report's ultrasonic
    sensor reads every tenth period, the BB01's analog one every period; the drawn machines
    carry the sensors' flaws."""
    policy = shipped(rig)
    held = policy.gains
    # a seed twice, as a training iteration lays them out: one machine, two episodes
    gains, seeds, periods = np.array([held, -held, -held]), [5, 6, 5], 150
    env = make_env(rig, noise=0.01)
    episodes = rollout(env, seeds, gains, policy.scale(), periods, end_at_failure=False)
    like = {
        "period": policy.period,
        "ball_period": policy.ball_period,
        "centre": policy.centre,
        "rated_voltage": policy.rated_voltage,
        "meta": {},
    }
    for i in range(3):
        total, steps = _env_return(rig, gains[i], policy.std, seeds[i], periods, like)
        assert episodes.env_return[i] == total
        assert episodes.periods[i] == steps
    assert episodes.env_return[0] > episodes.env_return[1]
    assert env._stepper.plant is env._drawn_plant(env._stepper.plant.params)  # kept, not rebuilt


def test_bare_stepping_of_a_traced_rollout_replays_its_episodes_bit_for_bit():
    """``bench`` sets the rollout against bare ``mj_step`` doing the same work: a trace
    changes no episode, and its replay, one episode at a time on the recorded controls,
    ends every episode where the batch did, an early-ended one included."""
    held = SHIPPED.gains
    gains, seeds, periods = np.array([held, -3.0 * held, 1.1 * held]), [5, 6, 5], 120
    env = make_env("report", noise=0.01)
    plain = rollout(env, seeds, gains, SHIPPED.scale(), periods)
    trace = Trace()
    traced = rollout(env, seeds, gains, SHIPPED.scale(), periods, trace=trace)
    assert traced.J.tolist() == plain.J.tolist()
    assert traced.periods.tolist() == plain.periods.tolist()
    assert plain.periods.min() < periods == plain.periods.max()  # one ended early
    assert (trace.steps == 10 * plain.periods).all() and trace.physics > 0
    assert np.unique(trace.controls[0, :10]).size > 1  # a new noise sample within the period
    seconds, finals = replay(trace)
    assert seconds > 0
    np.testing.assert_array_equal(finals, trace.finals)
    assert not np.array_equal(finals[0], finals[2])  # one machine, two policies' controls


def test_an_episode_does_not_depend_on_its_batch():
    """Two episodes alone and together: the same numbers (workers split batches freely)."""
    env = make_env("report")
    gains = SHIPPED.gains + 0.05 * np.random.default_rng(0).standard_normal((2, F))
    both = rollout(env, [3, 4], gains, SHIPPED.scale(), 60)
    alone = [rollout(env, [s], gains[i : i + 1], SHIPPED.scale(), 60) for i, s in enumerate([3, 4])]
    assert both.J.tolist() == [a.J[0] for a in alone]
    assert both.sums.tolist() == [a.sums[0].tolist() for a in alone]


def test_the_batched_rollout_refuses_an_environment_on_the_callback_motor():
    from bbmujoco.envs.ball_beam import BallBeamEnv

    env = BallBeamEnv(rig="report", randomize=True, motor="callback")
    with pytest.raises(ValueError, match="native motor only.*motor='callback'"):
        rollout(env, [3], SHIPPED.gains[None, :], SHIPPED.scale(), 5)


def test_features_start_from_the_first_readings():
    f = Features(2, 0.01, 0.1, 0.5)
    z = f(np.array([0.1, 0.2]), np.array([0.3, np.nan]), np.array([0.5, 0.5]))
    assert z[:, 1].tolist() == [0.0, 0.0]  # no rate from the first reading
    assert z[0, 2] == pytest.approx(-0.2) and z[1, 2:4].tolist() == [0.0, 0.0]  # none yet
    z = f(np.array([0.11, 0.2]), np.array([np.nan, 0.4]), np.array([0.5, 0.6]))
    assert z[0, 1] == pytest.approx(1.0)  # (0.11 - 0.1) / 0.01
    assert z[0, 3] == 0.0 and z[1, 2] == pytest.approx(-0.2)  # held, then the first
    assert z[:, 4].tolist() == pytest.approx([0.0, 0.1]) and z[:, 5].tolist() == [1.0, 1.0]


def test_a_seed_gives_the_same_iterates_and_another_seed_others():
    settings = ars.ArsSettings(iterations=2, directions=2, episodes=1, top=1, periods=40)
    first, again, other = (ars.train("report", seed, settings) for seed in (7, 7, 8))
    assert first.digests == again.digests and len(first.digests) == 2
    assert first.digests[0] != other.digests[0]


@pytest.mark.slow
def test_retraining_reproduces_the_shipped_iterates():
    """The first iteration of the shipped training, redone: its digest, bit for bit."""
    settings = ars.settings_of(SHIPPED)
    seed = int(SHIPPED.meta["seed"])
    quiet = ars.ArsSettings(**{**vars(settings), "eval_every": 0})
    again = ars.train("report", seed, quiet, until=1)
    assert again.digests == SHIPPED.meta["digests"][:1].tolist()
    assert len(SHIPPED.meta["digests"]) == settings.iterations


def test_ars_is_a_built_in_on_the_presets_machines():
    report = load_params(None, rig="report")
    controller = catalog.build("ars", make_plant("mujoco", report))
    assert isinstance(controller, LearnedPolicy)
    assert controller.policy.gains.tolist() == SHIPPED.gains.tolist()
    drawn = ars.make_env("report").unwrapped
    drawn.reset(seed=1)  # a drawn machine of the preset gets the preset's policy
    assert for_machine(drawn.plant.params).gains.tolist() == SHIPPED.gains.tolist()
    other = load_params(None, rig="report").__class__(beam_length=0.9)
    with pytest.raises(UserError, match="preset"):
        for_machine(other)


def test_ars_reads_the_sensors_not_the_state():
    controller = LearnedPolicy(SHIPPED)
    controller.reset(np.zeros(4))
    from controllers import Observation

    u = controller.command(Observation(np.array([9.0, 9.0, 9.0, 9.0]), 0.0, 0.5), 0.5, 0.0)
    controller.reset(np.zeros(4))
    assert controller.command(Observation(None, 0.0, 0.5), 0.5, 0.0) == u
    assert math.isfinite(u)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--figure", "x.png"), "--figure needs --baseline"),
        (("--replot", "p.npz"), "--replot needs --figure"),
        (("--baseline", "missing.json", "--replot", "p.npz", "--figure", "x.png"), "--baseline"),
    ],
)
def test_train_refuses_bad_input_in_one_line(tmp_path, args, message):
    res = run_in_process("train", "--algo", "ars", *args)
    assert res.returncode == 2
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_the_learning_curve_is_drawn_from_the_shipped_record(tmp_path):
    out = tmp_path / "curve.png"
    baseline = tmp_path / "lqr.json"
    baseline.write_text(
        '{"rig": "report", "controllers": [{"controller": "lqr", "J": 60.0, "J_quiet": 61.0}],'
        ' "oracle": {"cases": [{"J_model": 30.0}, {"J_model": 40.0}]}}'
    )
    policy = tmp_path / "p.npz"
    from bbmujoco.learning.policy import policy_file

    policy.write_bytes(policy_file("report").read_bytes())
    res = run_in_process("train", "--replot", policy, "--figure", out, "--baseline", baseline)
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 10_000


def test_the_shipped_iterate_is_the_best_bounded_one_on_the_curve():
    scores = iter([(5.0, 5.0, False), (9.0, 9.0, True), (7.0, 7.0, True)])
    settings = ars.ArsSettings(
        iterations=2, directions=2, episodes=1, top=1, periods=20, eval_every=1
    )
    training = ars.train("report", 3, settings, evaluate=lambda policy: next(scores))
    assert training.policy.meta["iteration"] == 2  # bounded, and below the other bounded one
    assert [point[0] for point in training.curve] == [0, 1, 2] and len(training.digests) == 2


def test_the_warm_start_is_the_lqr_on_the_features():
    """Iterate 0 of a warm-started training applies the built-in lqr's law to the features:
    the normalization rescales the gains, not the voltages; a cold start is zero."""
    settings = ars.ArsSettings(iterations=1, directions=1, episodes=1, top=1, periods=20)
    warm = ars.train("report", 0, settings, until=0).policy
    cold_settings = ars.ArsSettings(**{**vars(settings), "warm_start": False})
    cold = ars.train("report", 0, cold_settings, until=0).policy
    lqr = catalog.build("lqr", make_plant("mujoco", load_params(None, rig="report")), "true")
    z = np.array([[0.05, -0.3, 0.1, 0.2, 0.1, 1.0]])  # theta, rate, r - r_ref, rate, ref, 1
    x = np.array([0.05, -0.3, 0.6 + 0.1, 0.2])
    u = voltages(warm.gains, z, warm.scale(), warm.rated_voltage)[0]
    assert u == pytest.approx(lqr.voltage(x, 0.6), rel=1e-12)
    assert not np.all(warm.std == 1.0)  # seeded by the warm start's episodes
    assert cold.gains.tolist() == [0.0] * F and cold.std.tolist() == [1.0] * F
