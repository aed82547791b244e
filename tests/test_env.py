"""The Gymnasium environment: the API checker, the same machine as simulate, seeds, refusals."""

import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bbmujoco.envs as envs
from bbmujoco.analysis import catalog
from bbmujoco.analysis.benchmark import score
from bbmujoco.analysis.metrics import tracking_cost
from bbmujoco.envs.episodes import random_episodes
from bbmujoco.envs.options import FAILURE_COST
from bbmujoco.errors import UserError
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.loop import simulate
from bbmujoco.simulation.mujoco_plant import MujocoPlant
from bbmujoco.simulation.reference import Reference
from bbmujoco.simulation.sensors import SensorConfig

ROOT = Path(__file__).resolve().parent.parent


def test_check_env_passes_without_a_warning_raw_and_made():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning of the checker fails the test
        raw = envs.BallBeamEnv(render_mode="rgb_array", noise=0.01)
        check_env(raw)  # the render check included: its spec remakes it in each mode
        raw.close()
        made = gymnasium.make(envs.ENV_ID, render_mode="rgb_array")
        # the one warning check_env gives any wrapped env, whatever the env
        warnings.filterwarnings("ignore", message=".*is different from the unwrapped version")
        check_env(made)
        made.close()
    assert made.spec.max_episode_steps == 500
    assert raw.action_space.dtype == np.float32
    assert np.all(np.isfinite(raw.observation_space.low))
    assert np.all(np.isfinite(raw.observation_space.high))


def test_the_core_package_imports_without_gymnasium():
    code = (
        "import sys; sys.modules['gymnasium'] = None\n"
        "import bbmujoco, bbmujoco.cli, bbmujoco.bench, bbmujoco.simulation.loop\n"
        "try:\n"
        "    import bbmujoco.envs\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "pip install 'bbmujoco[gym]'" in res.stdout


def test_lqg_through_the_env_equals_simulate_bit_for_bit():
    """The report's LQG through simulate and through the env: same machine, reference, seed."""
    p = BallBeamParams()
    plant = MujocoPlant(p)
    controller = catalog.build("lqg", plant)
    steps, seed = 400, 7
    run = simulate(
        plant,
        controller,
        [0.0, 0.0, 0.3, 0.0],
        steps * 0.01,
        reference=Reference.constant(0.7),
        noise=0.01,
        saturation=p.rated_voltage,
        seed=seed,
    )
    env = gymnasium.make(envs.ENV_ID, r0=0.3, reference=0.7, noise=0.01)
    policy = envs.ControllerPolicy(controller, env)
    observation, info = env.reset(seed=seed)
    policy.reset(observation, info)
    states, voltages, rewards, observations = [info["state"]], [], [], [observation]
    for _ in range(steps):
        observation, reward, terminated, truncated, info = env.step(policy(observation, info))
        assert not (terminated or truncated)  # 400 steps: inside the registered 500
        states.append(info["state"])
        voltages.append(info["voltage"])
        rewards.append(reward)
        observations.append(observation)
    observations = np.array(observations)
    assert np.array_equal(np.array(states), run.x)  # every state, to the last bit
    assert np.array_equal(voltages, run.u[:-1])
    assert np.ptp(run.x[:, 2]) > 0.2  # it moved the ball: the equality is not of two rests
    # the reward is minus the score's per-step cost, at the instant each voltage is applied
    cost = tracking_cost(run.x[:-1, 2], run.extra["r_ref"][:-1], run.u[:-1])
    assert np.array_equal(rewards, -cost)
    # the observation is the rig's: its encoder readings and, every 10th, the ultrasonic
    encoder, ultrasonic = run.extra["y"].T
    assert np.array_equal(observations[:, 0], encoder)
    fresh = ~np.isnan(ultrasonic)
    assert np.array_equal(observations[:, 2] == 1.0, fresh)
    assert np.array_equal(observations[fresh, 1], ultrasonic[fresh])
    assert np.array_equal(np.flatnonzero(fresh), np.arange(0, len(fresh), 10))
    assert np.all(observations[:, 3] == 0.7)


def _episode(env, seed, policy, steps):
    observation, info = env.reset(seed=seed)
    observations, states = [observation], [info["state"]]
    for _ in range(steps):
        action = np.array([policy(observation)], dtype=np.float32)
        observation, _, terminated, _, info = env.step(action)
        assert not terminated
        observations.append(observation)
        states.append(info["state"])
    return np.array(observations), np.array(states)


def _cascade(observation):
    """The PD cascade of examples/ on the true-state observation, as an action."""
    theta, theta_dot, r, r_dot, r_ref = observation.tolist()
    theta_ref = min(max(1.7 * (r - r_ref) + 5.2 * r_dot, -0.9), 0.9)
    return (0.69 + 7.6 * (theta_ref - theta) - 0.43 * theta_dot) / 4.0


def test_a_seed_repeats_the_whole_episode_and_another_seed_does_not():
    env = envs.BallBeamEnv(noise=0.02, observe="state")  # random start and reference
    first, second = _episode(env, 11, _cascade, 700), _episode(env, 11, _cascade, 700)
    assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])
    other = _episode(env, 12, _cascade, 700)
    assert first[1][0, 2] != other[1][0, 2]  # another start
    references = np.unique(first[0][:, 4])
    assert len(references) >= 2  # the random reference stepped within the 7 s
    assert np.all((references >= 0.2) & (references <= 0.8))
    # the true-state observation is the state itself
    assert np.array_equal(first[0][:, :4], first[1])


def test_a_schedule_reference_and_the_sensor_settings():
    sensors = {"ultrasonic_period": 0.05, "ultrasonic_delay": 0.05}
    env = envs.BallBeamEnv(reference=[(0.4, 0.0), (0.6, 0.5)], sensors=sensors, r0=0.5)
    observations, _ = _episode(env, 0, lambda _: 0.17, 100)
    assert np.all(observations[:50, 3] == 0.4) and np.all(observations[50:, 3] == 0.6)
    assert np.array_equal(np.flatnonzero(observations[:, 2]), np.arange(0, 101, 5))
    q = SensorConfig().encoder_quantum
    assert np.allclose(observations[:, 0] / q, np.round(observations[:, 0] / q))


def test_the_ball_off_the_beam_terminates_with_the_penalty():
    env = envs.BallBeamEnv(r0=0.97, reference=0.5)
    env.reset(seed=0)
    for _ in range(1000):
        _, reward, terminated, _, info = env.step(np.array([-0.2], dtype=np.float32))
        if terminated:
            break
    assert terminated and info["state"][2] > 1.0
    assert reward < -FAILURE_COST


def test_random_action_episodes_end_cleanly():
    summary = random_episodes(6, seed=3, noise=0.01)
    assert summary.clean, summary
    assert summary.terminated >= 1  # some balls did leave the beam, and each one ended it


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"nosie": 0.01}, "unknown environment option 'nosie'"),
        ({"reference": 1.5}, "reference 1.5 m must be in (0, 1.0) m"),
        ({"reference": [(0.5, 1.0)]}, "must start at 0 s"),
        ({"noise": -0.01}, "noise must be finite and >= 0"),
        ({"r0": 0.0}, "r0 0.0 m must be in (0, 1.0) m"),
        ({"sensors": {"delay": 0.1}}, "unknown sensor setting 'delay'"),
        ({"sensors": {"ultrasonic_delay": 0.015}}, "is not a whole number of 0.01 s"),
        ({"sensors": {"encoder_quantum": -1.0}}, "encoder_quantum must be finite and > 0"),
        ({"observe": "pixels"}, "observe must be one of sensors, state"),
        ({"params": "missing.toml"}, "parameter file 'missing.toml' does not exist"),
    ],
)
def test_bad_options_are_refused_in_one_line(options, message):
    with pytest.raises(UserError) as caught:
        envs.BallBeamEnv(**options)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(ValueError, match=re.escape(message)):  # UserError is a ValueError
        gymnasium.make(envs.ENV_ID, **options)


def test_bad_reset_options_and_actions_are_refused():
    env = envs.BallBeamEnv()
    with pytest.raises(UserError, match="unknown reset option 'noise'"):
        env.reset(options={"noise": 0.1})
    with pytest.raises(UserError, match="reference -0.1 m must be in"):
        env.reset(options={"reference": -0.1})
    with pytest.raises(UserError, match="call reset"):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(UserError, match="the action must be finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    for action in (np.zeros(2), np.zeros((1, 1)), np.float32(0.5), np.array(["0.5"]), [True]):
        with pytest.raises(UserError, match=r"one real number, shape \(1,\), got shape") as caught:
            env.step(action)
        assert "\n" not in str(caught.value)
    env.step([0.5])  # a list of one number is an action
    env.step(np.array([1], dtype=np.int64))  # so is an integer


def test_a_parameter_file_changes_the_machine(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text("ball_mass = 0.2\n")
    env = envs.BallBeamEnv(params=str(path))
    assert env.options.params.ball_mass == 0.2
    assert env.plant.params.ball_mass == 0.2


@pytest.mark.slow  # over 2 s: the dev loop skips it
def test_render_draws_the_machine_and_the_readme_example_runs(tmp_path):
    env = envs.BallBeamEnv(render_mode="rgb_array", width=320, height=240, r0=0.5)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50  # a scene, not a blank
    env.close()
    env.close()  # twice is fine
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## The Gymnasium environment", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(code.strip().splitlines()) <= 12
    res = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "frame.png").stat().st_size > 1000


@pytest.mark.slow
def test_the_pd_cascade_runs_through_the_env_and_the_score(monkeypatch):
    from examples.pd_cascade import PdCascade

    env = gymnasium.make(envs.ENV_ID, r0=0.5, reference=0.3, max_episode_steps=1000)
    policy = envs.ControllerPolicy(PdCascade(), env)
    observation, info = env.reset(seed=0)
    policy.reset(observation, info)
    truncated = False
    while not truncated:
        observation, _, terminated, truncated, info = env.step(policy(observation, info))
        assert not terminated
    assert info["state"][2] == pytest.approx(0.3, abs=0.02)  # settled near the reference
    monkeypatch.chdir(ROOT)  # the module:Class form imports from the working folder
    board = score(["examples.pd_cascade:PdCascade"], cases=["step-0.5-0.3"], jobs=1)
    (row,) = board.rows
    assert row.spec == "examples.pd_cascade:PdCascade" and row.failures == 0
    assert 0 < row.J < 100
