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
from dataclasses import dataclass, field

import mujoco
import mujoco.batch
import mujoco.rollout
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
    sums, squares : ndarray (n, 6)
        Sums of the raw features and of their squares over the instants seen.
    """

    env_return: NDArray[np.float64]
    J: NDArray[np.float64]
    periods: NDArray[np.int64]
    sums: NDArray[np.float64]
    squares: NDArray[np.float64]


@dataclass
class Trace:
    """What a :func:`rollout`'s batch stepped, recorded for ``bench`` to time it again.

    :func:`replay` steps the same episodes bare, on one core, so the batched rollout
    can be set against bare ``mj_step`` doing the very same work.

    Attributes
    ----------
    physics : float
        Wall time spent in the batch's steps, s.
    models : list of MjModel
        Each episode's drawn machine.
    starts : ndarray (n, nstate)
        Each episode's full physics state (``mjSTATE_FULLPHYSICS``) at its first step.
    warmstarts : ndarray (n, nv)
        Each episode's ``qacc_warmstart`` at its first step.
    controls : ndarray (n, periods * steps per period, nu)
        The controls (voltage plus motor noise) each episode held at each physics step, V;
        episode ``i`` took the first ``steps[i]`` of them.
    steps : ndarray (n,)
        Physics steps each episode took.
    finals : ndarray (n, nq + nv)
        Each episode's ``qpos`` and ``qvel`` at its end.
    """

    physics: float = 0.0
    models: list[mujoco.MjModel] = field(default_factory=list)
    starts: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0)))
    warmstarts: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0)))
    controls: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0, 0)))
    steps: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    finals: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 0)))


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
    trace: Trace | None = None,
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
    trace : Trace, optional
        If given, filled with what the batch stepped and the time its steps took (``bench``
        sets the physics alone beside the whole, and replays the episodes bare); its
        recording costs the call a little time, which ``train`` does not pay.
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
            if trace is not None:
                _trace_start(trace, batch, models, periods * first.schedule.n_sub)
        cost = tracking_cost(states[:, 2], r_ref, u)
        cost_sum += np.where(alive, cost, 0.0)
        start, chunks = first.schedule.period(k)
        ids = np.flatnonzero(alive).astype(np.int32)
        with callbacks_suspended():
            for offset, nstep in chunks:
                ctrl[:, 0] = u + noise[:, start + offset]
                if trace is None:
                    _step(batch, ids, nstep)
                else:
                    step = int(trace.steps[ids[0]])  # episodes alive are in lock step
                    trace.controls[ids, step : step + nstep] = ctrl[ids, None, :]
                    started = time.perf_counter()
                    _step(batch, ids, nstep)
                    trace.physics += time.perf_counter() - started
                    trace.steps[ids] += nstep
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
    if trace is not None:
        trace.finals = np.concatenate([qpos, qvel], axis=1)
    worst = worst_cost(p.beam_length, volts)
    J = (cost_sum + (periods - steps) * worst) / periods + np.where(failed, FAILURE_PENALTY, 0.0)
    return Episodes(env_return, J, steps, sums, squares)


def _step(batch: mujoco.batch.Batch, ids: NDArray[np.int32], nstep: int) -> None:
    """``nstep`` physics steps of episodes ``ids``; a diverging one raises SimulationDiverged."""
    try:
        batch.step(ids=ids, nstep=nstep)
    except mujoco.batch.SimulationError as exc:
        raise SimulationDiverged(str(exc)) from None


def _trace_start(
    trace: Trace, batch: mujoco.batch.Batch, models: list[mujoco.MjModel], most_steps: int
) -> None:
    """Record each episode's machine and its state at the first step; size the controls."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
    starts, warmstarts = [], []
    for i, model in enumerate(models):
        data = batch.get_data(i)
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        starts.append(state)
        warmstarts.append(data.qacc_warmstart.copy())
    trace.models = list(models)
    trace.starts, trace.warmstarts = np.array(starts), np.array(warmstarts)
    trace.controls = np.zeros((len(models), most_steps, models[0].nu))
    trace.steps = np.zeros(len(models), dtype=np.int64)
    trace.physics = 0.0


def replay(trace: Trace) -> tuple[float, NDArray[np.float64]]:
    """The traced episodes stepped again by bare ``mj_step``, on one core.

    Each episode runs from its first state with its recorded controls applied step by step,
    in C (``mujoco.rollout`` on the calling thread, no Python between steps, nothing
    recorded): the work the rollout's batch did, without the batch, its threads or the
    Python around them.

    Parameters
    ----------
    trace : Trace
        What a :func:`rollout` recorded.

    Returns
    -------
    seconds : float
        Wall time of the stepping alone, s.
    finals : ndarray (n, nq + nv)
        Each episode's ``qpos`` and ``qvel`` at its end, as :attr:`Trace.finals`.
    """
    spec = mujoco.mjtState.mjSTATE_CTRL.value
    seconds, finals = 0.0, []
    runner = mujoco.rollout.Rollout(nthread=0)  # no pool: the calling thread steps
    try:
        for i, model in enumerate(trace.models):
            n = int(trace.steps[i])
            data = mujoco.MjData(model)
            controls = np.ascontiguousarray(trace.controls[i : i + 1, :n])
            start = np.ascontiguousarray(trace.starts[i : i + 1])
            warmstart = np.ascontiguousarray(trace.warmstarts[i : i + 1])
            with callbacks_suspended():  # as the batch's: C stepping runs no Python callbacks
                started = time.perf_counter()
                runner.rollout(
                    [model],
                    [data],
                    start,
                    controls,
                    control_spec=spec,
                    skip_checks=True,
                    nstep=n,
                    initial_warmstart=warmstart,
                )
                seconds += time.perf_counter() - started
            finals.append(np.concatenate([data.qpos, data.qvel]))  # left at its last step
    finally:
        runner.close()
    return seconds, np.array(finals)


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
