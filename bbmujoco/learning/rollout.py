"""Episodes of the Gymnasium environment, one per policy, stepped in lock step on ``mujoco.batch``.

Each episode is set up by the environment itself (:meth:`BallBeamEnv.reset` with its seed:
the drawn machine, the initial ball position, the reference, the motor noise and the
sensors' generator), so it is the episode ``env.reset(seed=s)`` starts. Its physics then runs
in a ``mujoco.batch.Batch`` with every other episode of the call, each on its own drawn model
(``set_models``), and the per-period Python work (features, policy, costs) is done once for
all of them in numpy: the references are tabulated ahead, the encoders quantized at once
(:class:`~bbmujoco.simulation.sensors.SensorBank`). Only the ball readings due are drawn per
episode, from the episode's own sensor model and generator, so the readings, the voltages
and the rewards are the environment's, bit for bit (``tests/test_ars.py``).

The environment must use the native motor (the batch runs no Python callbacks).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import mujoco.batch
import numpy as np
from numpy.typing import NDArray

from bbmujoco.analysis.metrics import (
    FAILURE_PENALTY,
    TRACKING_WEIGHT_R,
    TRACKING_WEIGHT_U,
    failure_rule,
    tracking_cost,
)
from bbmujoco.envs.ball_beam import BallBeamEnv
from bbmujoco.errors import SimulationDiverged
from bbmujoco.learning.policy import FEATURES, Features, voltages
from bbmujoco.machine.motor import callbacks_suspended
from bbmujoco.simulation.plant import steps_per
from bbmujoco.simulation.sensors import SensorBank


@dataclass(frozen=True)
class Episodes:
    """What a call of :func:`rollout` returns, one entry per episode.

    Attributes
    ----------
    env_return : ndarray (n,)
        The sum of the environment's rewards (its failure penalty included).
    J : ndarray (n,)
        The episode's J, the benchmark's score on its ``periods`` instants: the mean
        tracking cost, each instant after the ball left the beam charged the most an
        instant on the beam can cost (:func:`worst_cost`), plus the failure penalty if
        the run failed by the rig's rule.
    periods : ndarray (n,)
        Control periods stepped before the episode ended.
    sums, squares : ndarray (n, 5)
        Sums of the raw features and of their squares over the instants seen.
    """

    env_return: NDArray[np.float64]
    J: NDArray[np.float64]
    periods: NDArray[np.int64]
    sums: NDArray[np.float64]
    squares: NDArray[np.float64]


def worst_cost(beam_length: float, rated_voltage: float) -> float:
    """The most one instant on the beam can cost: the whole beam off, full voltage."""
    return TRACKING_WEIGHT_R * beam_length**2 + TRACKING_WEIGHT_U * rated_voltage**2


def make_env(rig: str, randomize: bool = True, noise: float = 0.0) -> BallBeamEnv:
    """The training environment: ``rig``'s machine, drawn anew at each reset, native motor."""
    return BallBeamEnv(rig=rig, randomize=randomize, noise=noise, motor="native")


def rollout(
    env: BallBeamEnv,
    seeds: Sequence[int],
    gains: NDArray[np.float64],
    scale: NDArray[np.float64],
    periods: int,
    nthread: int = 0,
    end_at_failure: bool = True,
    timings: dict[str, float] | None = None,
) -> Episodes:
    """Run episode ``env.reset(seed=seeds[i])`` under policy ``gains[i]``, all in lock step.

    Parameters
    ----------
    env : BallBeamEnv
        Sets each episode up; its own plant is not stepped. Its motor must be the native
        one (:func:`make_env`).
    seeds : sequence of int
        One per episode.
    gains : ndarray (n, 6)
        Each episode's policy gains (:func:`~bbmujoco.learning.policy.voltages`).
    scale : ndarray (6,)
        The features' scales they share (the standard deviations used).
    periods : int
        Control periods an episode lasts unless the ball leaves the beam first.
    nthread : int
        Threads of the batch (0: every core).
    end_at_failure : bool
        End an episode when its run fails by the rig's rule (the gear angle's limit, the
        BB01's margins), not only when the ball leaves the beam as the environment does:
        the rest is charged as failed, and the features' statistics never see a gear
        spinning round. False: the environment's episodes exactly.
    timings : dict, optional
        If given, the wall time spent in the batch's steps, s, is added to its
        ``"physics"`` entry (``bench`` sets the physics alone beside the whole).
    """
    if env.options.motor != "native":
        raise ValueError(
            "the batched rollout steps the native motor only (a batch runs no Python "
            f"callbacks), got an environment with motor={env.options.motor!r}"
        )
    n = len(seeds)
    steppers, references, models = [], [], []
    for seed in seeds:
        env.reset(seed=int(seed))
        steppers.append(env._stepper)  # the episode's own: its sensors, noise and start
        references.append(env._reference)
        models.append(env.plant.model)
    first = steppers[0]
    p, volts, period = env.options.params, env.voltage_scale, env.period
    batch = mujoco.batch.Batch(models[0], n, nthread)
    batch.set_models(models)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    state_map = env.plant.map  # reads only the model's addresses, the same for every draw
    for s in steppers:
        s._draw_noise(periods)
    noise = np.array([s.noise_samples[: first.schedule.samples_for(periods)] for s in steppers])
    instants = np.arange(periods) * period
    r_refs = np.array([c.at_each(instants) for c in references])  # (n, periods)
    sensors = SensorBank([s._sensor for s in steppers], [s.r_history for s in steppers], periods)
    features = Features(n, period, first.sensors.ultrasonic_period, 0.5 * p.beam_length)
    rule = failure_rule(env.options.rig, p)
    limit = first.limit

    theta = np.array([s.theta_reading for s in steppers])
    ball = np.array([np.nan if s.r_reading is None else s.r_reading for s in steppers])
    states = np.array([s.x0 for s in steppers])
    alive = np.ones(n, dtype=bool)
    cost_sum, env_return = np.zeros(n), np.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    failed = np.zeros(n, dtype=bool)
    sums, squares = np.zeros((n, len(FEATURES))), np.zeros((n, len(FEATURES)))
    for k in range(periods):
        r_ref = r_refs[:, k]
        z = features(theta, ball, r_ref)
        live = alive[:, None]
        sums += np.where(live, z, 0.0)
        squares += np.where(live, z * z, 0.0)
        u = np.minimum(np.maximum(voltages(gains, z, scale, volts), -limit), limit)
        if k == 0:
            _start(batch, steppers, u, qpos, qvel, ctrl)
        cost = tracking_cost(states[:, 2], r_ref, u)
        cost_sum += np.where(alive, cost, 0.0)
        start, chunks = first.schedule.period(k)
        ids = np.flatnonzero(alive).astype(np.int32)
        with callbacks_suspended():
            for offset, nstep in chunks:
                ctrl[:, 0] = u + noise[:, start + offset]
                started = time.perf_counter()
                try:
                    batch.step(ids=ids, nstep=nstep)
                except mujoco.batch.SimulationError as exc:
                    raise SimulationDiverged(str(exc)) from None
                if timings is not None:
                    timings["physics"] = timings.get("physics", 0.0) + (
                        time.perf_counter() - started
                    )
        new = state_map.minimal(qpos, qvel)
        states = np.where(alive[:, None], new, states)
        steps += alive
        off = alive & ((states[:, 2] < 0.0) | (states[:, 2] > p.beam_length))
        env_return += np.where(alive, -cost, 0.0) - np.where(off, env.options.failure_penalty, 0.0)
        out = (states[:, 2] <= rule.r_low) | (states[:, 2] >= rule.r_high)
        out |= np.abs(states[:, 0]) >= rule.angle
        failed |= off | (alive & out)
        alive &= ~(off | (out & end_at_failure))
        if not alive.any():
            break
        theta, ball = sensors.read(states[:, 0], states[:, 2], alive)
    worst = worst_cost(p.beam_length, volts)
    J = (cost_sum + (periods - steps) * worst) / periods + np.where(failed, FAILURE_PENALTY, 0.0)
    return Episodes(env_return, J, steps, sums, squares)


def _start(batch, steppers, u, qpos, qvel, ctrl) -> None:
    """Put each episode's machine at its x0 under its first voltage, as the env's first step."""
    with callbacks_suspended():
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE.value)
    for i, s in enumerate(steppers):
        plant = s.plant
        plant.map.set(plant.data, s.x0, float(u[i]))
        qpos[i], qvel[i] = plant.data.qpos, plant.data.qvel
    ctrl[:, 0] = u
    with callbacks_suspended():
        batch.forward()


def physics_steps(episodes: Episodes, env: BallBeamEnv) -> int:
    """The physics steps the episodes took."""
    return int(episodes.periods.sum()) * steps_per(env.period, env.plant.timestep)
