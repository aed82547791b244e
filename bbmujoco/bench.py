"""``bbmujoco bench``: steps per second of each way of running the machine, side by side.

Every figure is measured in the same run on the same machine, so the ratios are what
matters: the closed loop against bare stepping in C (what the controller, the sensors and
the logging cost), the batch against bare stepping (what the second core brings), the
Gymnasium environment against the closed loop (the same run, one ``step`` per period), an
ARS training iteration's batched episodes against bare stepping of the nominal machine and
of the very same episodes replayed on one core.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from bbmujoco.analysis import benchmark, catalog
from bbmujoco.analysis.benchmark import suite
from bbmujoco.analysis.covariance import monte_carlo
from bbmujoco.analysis.design import design
from bbmujoco.analysis.operating_point import trim
from bbmujoco.errors import RenderUnavailable
from bbmujoco.machine.params import BallBeamParams
from bbmujoco.simulation.batch import make_batch
from bbmujoco.simulation.loop import SAMPLE_PERIOD, simulate
from bbmujoco.simulation.models import make_plant
from bbmujoco.simulation.mujoco_plant import MujocoPlant
from bbmujoco.simulation.plant import steps_per
from bbmujoco.simulation.reference import Reference
from controllers import Controller

if TYPE_CHECKING:
    from bbmujoco.learning.rollout import Trace


def _best_rates(works: dict[str, Callable[[], int]], rounds: int) -> dict[str, float]:
    """Best rate of each ``work`` (which returns its step count) over ``rounds``, steps/s.

    The works run in turn within each round, so a slow spell of the machine falls on all
    of them alike rather than on whichever was being timed: the ratios stay fair.
    """
    best = dict.fromkeys(works, 0.0)
    for _ in range(rounds):
        for name, work in works.items():
            start = time.perf_counter()
            steps = work()
            best[name] = max(best[name], steps / (time.perf_counter() - start))
    return best


def _bare(plant: MujocoPlant, nstep: int, r: float) -> Callable[[], int]:
    """Bare stepping in C of ``plant`` from its trim at ``r`` m."""
    op = trim(plant, r)
    m, d = plant.model, plant.data

    def work() -> int:
        plant.reset(op.x0, op.u0)
        mujoco.mj_step(m, d, nstep=nstep)
        return nstep

    return work


def bare_rate(p: BallBeamParams, nstep: int = 2000, rounds: int = 3) -> float:
    """Bare ``mj_step`` on one core, steps/s: machine ``p``, native motor, from mid-beam."""
    plant = MujocoPlant(p, motor="native")
    work = _bare(plant, nstep, 0.5 * p.beam_length)
    return _best_rates({"bare": work}, rounds)["bare"]


def _ars_rollout(
    p: BallBeamParams, timestep: float, quick: bool
) -> Callable[[Trace | None], int] | None:
    """One ARS iteration's episodes, batched: the shipped policy, perturbed as in training.

    As :func:`~bbmujoco.learning.ars.train` lays them out: every direction, plus and minus,
    on each of the iteration's episodes (64 by default; ``quick``: a quarter of the directions).

    Timed whole, the episodes' set-up (a drawn machine compiled for each) included; the work
    fills the :class:`~bbmujoco.learning.rollout.Trace` it is handed, if one is (its batch's
    stepping time, and what it stepped). None without the ``gym`` extra or a shipped policy
    for ``p``'s rig.
    """
    try:
        from bbmujoco.learning.ars import ArsSettings
        from bbmujoco.learning.policy import rig_of, shipped
        from bbmujoco.learning.rollout import make_env, rollout
    except ImportError:
        return None
    rig = rig_of(p)
    if rig is None:
        return None
    policy, s = shipped(rig), ArsSettings()
    directions = max(s.directions // 4, 1) if quick else s.directions
    rng = np.random.default_rng(1)
    deltas = rng.standard_normal((directions, policy.gains.size))
    trial = np.concatenate([policy.gains + s.noise * deltas, policy.gains - s.noise * deltas])
    seeds = rng.integers(2**31, size=s.episodes).tolist() * len(trial)  # as train() lays out
    gains = np.repeat(trial, s.episodes, axis=0)
    periods = s.periods
    scale = policy.scale()

    def work(trace: Trace | None) -> int:
        episodes = rollout(make_env(rig), seeds, gains, scale, periods, trace=trace)
        return int(episodes.periods.sum()) * steps_per(policy.period, timestep)

    return work


def _ars_rates(
    work: Callable[[Trace | None], int], bare: Callable[[], int], rounds: int
) -> dict[str, float]:
    """The batched rollout's rates over ``rounds``, steps/s, and bare stepping's beside.

    Each round runs the iteration three ways in turn: as ``train`` runs it, timed whole
    (``ars_rollout_steps_per_s``); again with a trace, its batch's steps timed alone
    (``ars_physics_steps_per_s``); and the traced episodes stepped again by bare
    ``mj_step`` on one core (``ars_replay_steps_per_s``,
    :func:`~bbmujoco.learning.rollout.replay`: the same drawn machines, states and
    controls, checked to end where the batch's did). Each rate is the best of the rounds;
    ``ars_rollout_over_replay`` and ``ars_physics_over_replay`` are the medians of the
    rounds' own ratios, each over its round's replay (a slow spell over one replay would
    flatter the best of them). Bare stepping of the nominal machine
    (``bare``) runs before and after each round, and its best rate over these rounds is
    returned too (``mj_step_per_s``), so the iterations are compared with bare stepping
    timed in the same minutes.

    Raises
    ------
    RuntimeError
        If a replay does not end every episode where the batch did (not the same work).
    """
    from bbmujoco.learning.rollout import Trace, replay

    best = dict.fromkeys(("whole", "physics", "replay"), 0.0)
    ratios: dict[str, list[float]] = {"whole_over_replay": [], "physics_over_replay": []}
    bare_rates = _best_rates({"mj_step_per_s": bare}, rounds=1)
    for _ in range(rounds):
        start = time.perf_counter()
        steps = work(None)
        whole = steps / (time.perf_counter() - start)
        trace = Trace()
        work(trace)
        seconds, finals = replay(trace)
        if not np.array_equal(finals, trace.finals):
            raise RuntimeError("bench: the bare replay did not end where the batch's episodes did")
        rates = {"whole": whole, "physics": steps / trace.physics, "replay": steps / seconds}
        best = {key: max(value, rates[key]) for key, value in best.items()}
        ratios["whole_over_replay"].append(rates["whole"] / rates["replay"])
        ratios["physics_over_replay"].append(rates["physics"] / rates["replay"])
        after = _best_rates({"mj_step_per_s": bare}, rounds=1)["mj_step_per_s"]
        bare_rates["mj_step_per_s"] = max(bare_rates["mj_step_per_s"], after)
    return {
        "ars_rollout_steps_per_s": best["whole"],
        "ars_physics_steps_per_s": best["physics"],
        "ars_replay_steps_per_s": best["replay"],
        "ars_rollout_over_replay": float(np.median(ratios["whole_over_replay"])),
        "ars_physics_over_replay": float(np.median(ratios["physics_over_replay"])),
        **bare_rates,
    }


def run_bench(p: BallBeamParams, seconds: float = 10.0, quick: bool = False) -> dict[str, float]:
    """Measure every rate; ``seconds`` of simulated time per closed-loop measurement."""
    if quick:
        seconds = 2.0
    plant = make_plant("mujoco", p, motor="native")
    nstep = round(seconds / plant.timestep)
    mid, target = 0.5 * p.beam_length, 0.6 * p.beam_length  # from mid-beam, a step up
    d = design(plant, mid)
    lqg = d.lqg(p)  # built once: the loop resets it; the bench times the loop alone

    def closed_loop() -> int:
        simulate(
            plant,
            lqg,
            [0.0, 0.0, mid, 0.0],
            seconds,
            reference=Reference.constant(target),
            noise=0.01,
            saturation=4.0,
            seed=1,
        )
        return nstep

    works = {"closed_loop_steps_per_s": closed_loop}
    env_loop = _env_loop(p, lqg, seconds, mid, target)
    if env_loop is not None:  # the gym extra is installed
        works["env_steps_per_s"] = env_loop
    batch = make_batch("mujoco", p, 16 if quick else 64)

    def batched() -> int:
        monte_carlo(batch, d, 0.01, seed=1, runs=batch.nsim, duration=seconds, settle=0.0)
        return batch.nsim * nstep

    # the closed loop's own plant: the same mjData, layout luck shared
    bare = _bare(plant, nstep, mid)
    rates = _best_rates(
        {
            "mj_step_per_s": bare,
            "callback_motor_steps_per_s": _bare(MujocoPlant(p, motor="callback"), nstep, mid),
            **works,
            "batch_steps_per_s": batched,
        },
        rounds=5,
    )

    ode = make_plant("ode", p)
    d_ode = design(ode, mid)
    ode_seconds = seconds / 4  # RK4 in Python: a shorter run

    def ode_loop() -> int:
        simulate(
            ode,
            d_ode.state_feedback(),
            [0.0, 0.0, mid, 0.0],
            ode_seconds,
            reference=Reference.constant(target),
            saturation=4.0,
        )
        return round(ode_seconds / ode.timestep)

    rates.update(_best_rates({"ode_steps_per_s": ode_loop}, rounds=2))
    ars_rollout = _ars_rollout(p, plant.timestep, quick)
    if ars_rollout is not None:  # ARS's batched episodes against bare stepping on one core
        ars = _ars_rates(ars_rollout, bare, rounds=2 if quick else 3)
        # against the best bare rate of the rounds above and of these: the machine's speed
        # moves by half within a minute, and a fast spell over the iterations alone would
        # flatter them (the other ratios keep the bare rate of their own rounds)
        ars_bare = max(rates["mj_step_per_s"], ars.pop("mj_step_per_s"))
        rates.update(ars)
        for part in ("rollout", "physics"):  # the whole iteration, and its batch's steps alone
            rates[f"ars_{part}_over_mj_step"] = rates[f"ars_{part}_steps_per_s"] / ars_bare
    rates.update(_render_fps(p, 30 if quick else 120))
    solve_case = "step-0.5-0.3" if quick else "step-0.2-0.8"
    rates.update(_solve_ms(p, "mpc", solve_case))
    rates.update(_solve_ms(p, "nmpc", solve_case))
    # one control period's physics at the bare rate, and an MPC solve on top of it
    rates["physics_ms_per_period"] = (
        1e3 * steps_per(SAMPLE_PERIOD, plant.timestep) / rates["mj_step_per_s"]
    )
    rates["mpc_p99_and_physics_over_period"] = (
        rates["mpc_solve_ms_p99"] + rates["physics_ms_per_period"]
    ) / (1e3 * SAMPLE_PERIOD)
    # the NMPC solves once per its own period (holding its move): its solve against that
    rates["nmpc_p99_over_period"] = rates["nmpc_solve_ms_p99"] / (1e3 * catalog.TRACKING.mpc_period)
    rates["real_time_factor"] = rates["closed_loop_steps_per_s"] * plant.timestep
    rates["closed_loop_over_mj_step"] = rates["closed_loop_steps_per_s"] / rates["mj_step_per_s"]
    rates["batch_over_mj_step"] = rates["batch_steps_per_s"] / rates["mj_step_per_s"]
    if "env_steps_per_s" in rates:  # time per control period: the env's over the loop's
        rates["env_over_closed_loop_time"] = (
            rates["closed_loop_steps_per_s"] / rates["env_steps_per_s"]
        )
    rates["callback_over_native"] = rates["callback_motor_steps_per_s"] / rates["mj_step_per_s"]
    return rates


def _env_loop(
    p: BallBeamParams, controller: Controller, seconds: float, r0: float, target: float
) -> Callable[[], int] | None:
    """The closed loop's run through the Gymnasium env, its controller as the policy.

    The same machine (native motor), controller, reference, noise and seed as the closed
    loop (from ``r0`` towards ``target``, m), made by ``gymnasium.make`` (with its wrappers,
    as a user makes it). None without the ``gym`` extra.
    """
    try:
        import gymnasium

        from bbmujoco.envs import ENV_ID, ControllerPolicy
    except ImportError:
        return None
    periods = round(seconds / SAMPLE_PERIOD)
    env = gymnasium.make(
        ENV_ID,
        params=p,
        motor="native",
        r0=r0,
        reference=target,
        noise=0.01,
        max_episode_steps=periods,
    )
    policy = ControllerPolicy(controller, env)
    step = env.step
    nstep = periods * steps_per(SAMPLE_PERIOD, env.unwrapped.plant.timestep)

    def work() -> int:
        observation, info = env.reset(seed=1)
        policy.reset(observation, info)
        for _ in range(periods):
            observation, _, _, _, info = step(policy(observation, info))
        return nstep

    return work


def _solve_ms(p: BallBeamParams, name: str, case_name: str) -> dict[str, float]:
    """Median and 99th percentile of the solves of the built-in ``name`` over a case, ms.

    ``mpc``: its OSQP solves; ``nmpc``: its whole real-time iterations (the linearization
    along the shifted plan and the QP). Keyed ``{name}_solve_ms_median`` and ``_p99``.
    """
    plant = make_plant("mujoco", p)
    controller = catalog.build(name, plant, "true")
    benchmark.run_on(suite.case(case_name, p.beam_length), plant, controller)
    median, p99 = np.percentile(1e3 * controller.solve_times, [50.0, 99.0])
    return {f"{name}_solve_ms_median": float(median), f"{name}_solve_ms_p99": float(p99)}


def _render_fps(p: BallBeamParams, frames: int) -> dict[str, float]:
    """Frames per second of the offscreen renderer at 640x480, with the rig and without.

    ``render_fps`` draws the rig as built (stand, motor, channel, sensor, ...),
    ``render_fps_bare`` the machine without the rig's drawn-only geoms, measured in turn;
    ``render_fps_ratio`` is the first over the second. NaN without OpenGL.
    """
    from bbmujoco.rendering.replay import Replayer

    nan = float("nan")
    try:
        drawn = Replayer(p, width=640, height=480)
        bare = Replayer(p, width=640, height=480, drawn=False)
    except RenderUnavailable:
        return {"render_fps": nan, "render_fps_bare": nan, "render_fps_ratio": nan}
    thetas = np.linspace(-0.3, 0.3, frames)
    mid = 0.5 * p.beam_length

    def work(replayer: Replayer) -> Callable[[], int]:
        def run() -> int:
            for th in thetas:
                replayer.frame(th, mid, r_ref=mid)
            return frames

        return run

    with drawn, bare:
        rates = _best_rates({"render_fps": work(drawn), "render_fps_bare": work(bare)}, rounds=3)
    rates["render_fps_ratio"] = rates["render_fps"] / rates["render_fps_bare"]
    return rates
